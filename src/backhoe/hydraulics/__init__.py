"""Hydraulic actuation: cylinder and four-bar kinematics, forces, pressures, flows, ratings.

* :mod:`.api`: cylinder space for poses and motions (lengths, ds/dq, rates, forces, pressures,
  flows, power; joint angles and rates from cylinder lengths; stroke-limited joint ranges);
* :mod:`.ratings`: ISO 6015 / SAE J1179 digging-force (tool-force) ratings.

Cylinder arrays are ordered (boom, arm, bucket). The same names are re-exported from
:mod:`backhoe`.
"""

from backhoe.hydraulics.api import (
    CylinderState,
    cylinder_accelerations,
    cylinder_forces,
    cylinder_jacobian,
    cylinder_lengths,
    cylinder_rates,
    cylinder_state,
    joint_accelerations_from_cylinders,
    joint_angles_from_cylinders,
    joint_limits,
    joint_rates_from_cylinders,
)
from backhoe.hydraulics.ratings import (
    KINDS,
    STANDARDS,
    DiggingForce,
    digging_force,
    max_digging_force,
    positioned_digging_force,
)

__all__ = [
    "cylinder_lengths",
    "cylinder_jacobian",
    "cylinder_rates",
    "cylinder_accelerations",
    "joint_rates_from_cylinders",
    "joint_accelerations_from_cylinders",
    "joint_angles_from_cylinders",
    "joint_limits",
    "cylinder_forces",
    "cylinder_state",
    "CylinderState",
    "DiggingForce",
    "digging_force",
    "max_digging_force",
    "positioned_digging_force",
    "STANDARDS",
    "KINDS",
]
