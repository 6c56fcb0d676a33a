"""Reports: tables, CSV, JSON and figures of a cycle analysis (:mod:`.cycle`,
:mod:`.cycle_figures`) and of a simulation (:mod:`.simulation`)."""
