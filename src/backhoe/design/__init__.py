"""Design tools for the front's structure and the whole machine (docs/design.md).

* :mod:`.convert`: a machine file as DH links or as a pin table (``backhoe convert``);
* :mod:`.reactions`: the reaction at every pin for any state and load, in the base frame and
  in the frame of the body that carries it (an FEA load case);
* :mod:`.poses`: test poses from angles between named pins;
* :mod:`.envelope`: the ISO 7135 working-range dimensions and the tooth tip's envelope;
* :mod:`.lift`: ISO 10567 rated lift capacity and the tipping margin;
* :mod:`.sweep`: ratings, working range and lift capacity over a design space.

Pin names and positions come from :mod:`backhoe.hydraulics.pins`.
"""

from backhoe.design.convert import dh_table, pin_table, to_toml
from backhoe.design.envelope import DIMENSIONS, RangeDimension, WorkingRange, working_range
from backhoe.design.lift import (
    LiftChart,
    StabilityMargin,
    front_wrench,
    hydraulic_lift_capacity,
    lift_chart,
    lift_pose,
    stability_margin,
    tipping_load,
)
from backhoe.design.poses import joint_of_pin_angle, pin_angle, pose_from_pin_angles
from backhoe.design.reactions import (
    BalanceResiduals,
    CyclePinLoads,
    PinLoadPeak,
    PinLoads,
    balance_residuals,
    connections,
    cycle_pin_loads,
    pin_loads,
    rating_pin_loads,
)
from backhoe.design.sweep import (
    METRICS,
    DesignSpace,
    Metric,
    SweepResult,
    load_space,
    pareto_front,
    register_metric,
    run_sweep,
    write_results,
)

__all__ = [
    "dh_table",
    "pin_table",
    "to_toml",
    # pin loads (§3)
    "PinLoads",
    "BalanceResiduals",
    "PinLoadPeak",
    "CyclePinLoads",
    "pin_loads",
    "balance_residuals",
    "cycle_pin_loads",
    "connections",
    "rating_pin_loads",
    # sweep (sec. 6)
    "METRICS",
    "DesignSpace",
    "Metric",
    "SweepResult",
    "load_space",
    "pareto_front",
    "register_metric",
    "run_sweep",
    "write_results",
    # lift capacity and tipping (ISO 10567)
    "LiftChart",
    "StabilityMargin",
    "front_wrench",
    "hydraulic_lift_capacity",
    "lift_chart",
    "lift_pose",
    "stability_margin",
    "tipping_load",
]
__all__ += ["DIMENSIONS", "RangeDimension", "WorkingRange", "working_range"]  # working range
__all__ += ["pin_angle", "pose_from_pin_angles", "joint_of_pin_angle"]  # ratings (sec. 2)
