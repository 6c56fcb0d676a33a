"""Named convention sets: how the equations are read.

``physical`` (the default) is the consistent model: gravity torque G = dV/dq, the tip load
mapped by the Jacobian transpose. ``paper`` is the reading of the seed paper under which its
printed equations with Table I give its printed L-E torques (docs/paper.md):

* gravity torque of eq. (13) as printed, without the minus sign that follows from eq. (8),
  so G has the opposite sign of dV/dq;
* the load of eq. (14) (each joint gets a_i times a force component), with the normal
  component entering as F_n = -F_r sin(eta), i.e. the split angle eta = 0.1 rad read as -0.1.

Inertia, Coriolis terms and all geometry are the same in both.
"""

from __future__ import annotations

from dataclasses import dataclass

from backhoe.errors import InputError

__all__ = ["Conventions", "CONVENTIONS", "get_conventions"]


@dataclass(frozen=True)
class Conventions:
    """A convention set.

    Attributes
    ----------
    gravity_sign : float
        +1: G = dV/dq; -1: eq. (13) as printed.
    load_form : {"jacobian", "paper"}
        Default mapping of a ResistiveForce to joint torques.
    normal_sign : float
        Sign with which F_n enters the mapping.
    """

    name: str
    gravity_sign: float
    load_form: str
    normal_sign: float
    summary: str


CONVENTIONS = {
    "physical": Conventions(
        "physical", 1.0, "jacobian", 1.0, "G = dV/dq; tip load by Jacobian transpose"
    ),
    "paper": Conventions(
        "paper",
        -1.0,
        "paper",
        -1.0,
        "seed paper reading: eq. (13) gravity sign as printed; eq. (14) load with F_n = -F_r sin(eta)",
    ),
}


def get_conventions(conventions: str | Conventions) -> Conventions:
    """Look up a convention set by name (or pass one through).

    Parameters
    ----------
    conventions : {"physical", "paper"} or Conventions
        A name in ``CONVENTIONS``, or a Conventions instance (returned as it is).

    Returns
    -------
    Conventions
    """
    if type(conventions) is str and conventions in CONVENTIONS:  # the common case first
        return CONVENTIONS[conventions]
    if isinstance(conventions, Conventions):
        return conventions
    if conventions not in CONVENTIONS:
        raise InputError(f"`conventions` must be one of {sorted(CONVENTIONS)}; got {conventions!r}")
    return CONVENTIONS[conventions]
