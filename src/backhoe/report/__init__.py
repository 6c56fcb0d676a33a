"""Reports: tables, CSV, JSON and figures of a cycle analysis (:mod:`.cycle`,
:mod:`.cycle_figures`) and of a simulation (:mod:`.simulation`); the helpers both use (text
tables, pose labels, the CSV writer, matplotlib set-up, colours and shared panels) are in
:mod:`.common`."""
