"""Hydraulic actuation: cylinder and four-bar kinematics, forces, pressures, flows, ratings.

* :mod:`.api`: cylinder space for poses and motions (lengths, ds/dq, rates, forces, pressures,
  flows, power; joint angles and rates from cylinder lengths; stroke-limited joint ranges;
  lengths and ds/dq also compiled, :mod:`.compiled`, with numba);
* :mod:`.ratings`: ISO 6015 / SAE J1179 digging-force (tool-force) ratings;
* :mod:`.pins`: every named pin of the front at any pose (pin tables, pin loads);
* :mod:`.circuit`: component laws of the hydraulic circuit (orifice, spool areas, reliefs,
  checks, pump, chamber continuity); the circuit's data are ``machine.circuit``.

Cylinder arrays are ordered (boom, arm, bucket). The same names are re-exported from
:mod:`backhoe`.
"""

from backhoe.hydraulics import api, circuit, pins, ratings
from backhoe.hydraulics.api import *  # noqa: F403
from backhoe.hydraulics.circuit import *  # noqa: F403
from backhoe.hydraulics.pins import *  # noqa: F403
from backhoe.hydraulics.ratings import *  # noqa: F403

__all__ = [*api.__all__, *ratings.__all__, *circuit.__all__, *pins.__all__]
