"""Work cycles: cycle files (:mod:`.spec`), their sampling into trajectories (:mod:`.sampling`),
the analysis of a sampled cycle (:mod:`.analysis`: torques, cylinders, power, soil; :mod:`.pump`:
whether the circuit's pump can deliver it) and spool logs for driving the valves open loop
(:mod:`.joystick`)."""

from backhoe.cycles.analysis import (
    CycleResult,
    Peak,
    ReliefExceedance,
    analyze_cycle,
    relief_exceedance,
)
from backhoe.cycles.joystick import SpoolLog, load_spool_log
from backhoe.cycles.pump import PumpDemand, pump_demand
from backhoe.cycles.sampling import (
    Trajectory,
    fourier_series,
    profile,
    sample_cycle,
    trapezoid_timing,
)
from backhoe.cycles.spec import PROFILES, Cycle, Segment, cycle_from_dict, cycle_names, load_cycle

__all__ = [
    "PROFILES",
    "Cycle",
    "Segment",
    "cycle_from_dict",
    "cycle_names",
    "load_cycle",
    "Trajectory",
    "profile",
    "fourier_series",
    "sample_cycle",
    "trapezoid_timing",
    "CycleResult",
    "Peak",
    "analyze_cycle",
    "ReliefExceedance",
    "relief_exceedance",
    "SpoolLog",
    "load_spool_log",
    "PumpDemand",
    "pump_demand",
]
