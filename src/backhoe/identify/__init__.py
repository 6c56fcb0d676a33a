"""Identification of a machine's inertial and friction parameters from its logs.

The dynamics are linear in the links' standard inertial parameters (mass, first moments,
inertia about the link frame's origin) and in the joint or cylinder friction coefficients, so
tau = Y(q, qd, qdd) pi (Atkeson, An and Hollerbach 1986; Gautier and Khalil 1990 for the base
parameters; Wensing, Kim and Slotine 2017 for physical consistency; Tafazoli, Lawrence and
Salcudean 1999 for excavator arms).
"""

from backhoe.identify.api import Identification, identify
from backhoe.identify.base import BaseParameters, base_parameters
from backhoe.identify.excitation import Excitation, design_excitation
from backhoe.identify.fit import IdentificationWarning
from backhoe.identify.log import MachineLog, read_log
from backhoe.identify.parameters import (
    FRICTION_PARAMETERS,
    LINK_PARAMETERS,
    machine_with_parameters,
    parameter_names,
    standard_parameters,
)
from backhoe.identify.regressor import regressor
from backhoe.identify.signals import filter_log

__all__ = [
    "LINK_PARAMETERS",
    "FRICTION_PARAMETERS",
    "parameter_names",
    "standard_parameters",
    "machine_with_parameters",
    "regressor",
    "BaseParameters",
    "base_parameters",
    "identify",
    "Identification",
    "IdentificationWarning",
    "design_excitation",
    "Excitation",
    "read_log",
    "MachineLog",
    "filter_log",
]
