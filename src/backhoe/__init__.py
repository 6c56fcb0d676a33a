"""backhoe: dynamics of hydraulic backhoe excavators.

Flat public namespace; see each module for details:
machine (machine files and presets), kinematics, dynamics, loads.
"""

from backhoe.cycles import (
    Cycle,
    SpoolLog,
    Trajectory,
    cycle_names,
    load_cycle,
    load_spool_log,
    sample_cycle,
)
from backhoe.cycles.analysis import CycleResult, Peak, analyze_cycle
from backhoe.cycles.pump import PumpDemand, pump_demand
from backhoe.dynamics import *  # noqa: F403
from backhoe.dynamics import __all__ as _dyn_all
from backhoe.errors import BackhoeError, InputError, MachineFileError
from backhoe.hydraulics.api import *  # noqa: F403
from backhoe.hydraulics.api import __all__ as _hyd_all
from backhoe.hydraulics.pins import PIN_NAMES, pin_positions
from backhoe.hydraulics.ratings import (
    DiggingForce,
    digging_force,
    max_digging_force,
    positioned_digging_force,
)
from backhoe.identify.regressor import regressor
from backhoe.kinematics import *  # noqa: F403
from backhoe.kinematics import __all__ as _kin_all
from backhoe.machines import load_machine, machine_from_dict, preset_names
from backhoe.model.loads import ResistiveForce
from backhoe.model.machine import Machine, OperatingPoint
from backhoe.sim.simulate import SimulationResult, simulate

__version__ = "0.1.0"

__all__ = [
    *_dyn_all,
    *_kin_all,
    *_hyd_all,
    "PIN_NAMES",
    "pin_positions",
    "DiggingForce",
    "digging_force",
    "max_digging_force",
    "positioned_digging_force",
    "BackhoeError",
    "InputError",
    "MachineFileError",
    "ResistiveForce",
    "SimulationResult",
    "simulate",
    "Cycle",
    "CycleResult",
    "Peak",
    "Trajectory",
    "analyze_cycle",
    "PumpDemand",
    "pump_demand",
    "cycle_names",
    "load_cycle",
    "sample_cycle",
    "SpoolLog",
    "load_spool_log",
    "Machine",
    "OperatingPoint",
    "load_machine",
    "machine_from_dict",
    "preset_names",
    "regressor",
]
