"""Loads at the bucket tip: a resistive force F_r resolved into tangential and normal parts.

Geometry (all in the digging plane, the x-y plane of the frame the boom joint turns in:
the base frame {0} of a 3-DOF machine, frame {1} of a 4-DOF one)::

    t = (cos rho, sin rho)      tangential direction, at the digging angle rho to x
    n = (sin rho, -cos rho)     normal direction (t turned -90 deg)
    F_t = F_r cos(eta),  F_n = F_r sin(eta)          eta: the split angle
    F_soil = -(F_t t + F_n n) = -F_r (cos(rho - eta), sin(rho - eta))
                                force of the soil on the bucket tip

The physical joint torque the actuators supply to balance it is ``-J^T F_soil``
(``form="jacobian"``, the default). The seed paper's eq. (14) (``form="paper"``) gives each
joint instead a_i times a force component (see docs/paper.md). With the paper's numbers
(F_r = 7626 N, rho = 75.82 deg, eta = 0.1 rad) F_soil points at -109.9 deg, against the
tip's motion at Table I's state; it is the force under which eq. (14) gives the paper's torques.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from backhoe.errors import InputError, short_repr
from backhoe.model.base import MAX_FORCE

__all__ = ["ResistiveForce", "LOAD_FORMS"]

LOAD_FORMS = ("jacobian", "paper")


def _is_real(v) -> bool:
    """A real scalar (not None, a boolean, a string, complex or an array)."""
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)


@dataclass(frozen=True)
class ResistiveForce:
    """A resistive force at the bucket tip.

    Parameters
    ----------
    force : float
        Magnitude F_r [N], >= 0.
    digging_angle : float
        rho [rad]: angle of the tangential direction to the x axis of the digging plane.
    split_angle : float
        eta [rad]: F_t = F_r cos(eta), F_n = F_r sin(eta).
    form : {"jacobian", "paper"} or None
        How it maps to joint torques; None lets the convention set decide.
    """

    force: float
    digging_angle: float
    split_angle: float
    form: Literal["jacobian", "paper"] | None = None

    def __post_init__(self):
        for name in ("force", "digging_angle", "split_angle"):
            v = getattr(self, name)
            if not _is_real(v):
                raise InputError(
                    f"ResistiveForce `{name}` must be a real number; got {short_repr(v)}"
                )
            if not np.isfinite(float(v) if abs(v) < 1e308 else np.inf):
                raise InputError(f"ResistiveForce `{name}` must be finite; got {short_repr(v)}")
        if not 0 <= self.force <= MAX_FORCE:
            raise InputError(
                f"ResistiveForce `force` must be in [0, {MAX_FORCE:g}] N; got {short_repr(self.force)}"
            )
        if self.form not in (None, *LOAD_FORMS):
            raise InputError(
                f"ResistiveForce `form` must be one of {LOAD_FORMS} or None; got {short_repr(self.form)}"
            )

    def components(self, normal_sign: float = 1.0) -> tuple[float, float]:
        """(F_t, F_n) [N]; `normal_sign` -1 flips F_n (the paper reading of eq. (14))."""
        return (
            self.force * np.cos(self.split_angle),
            normal_sign * self.force * np.sin(self.split_angle),
        )

    def soil_force_in_plane(self, normal_sign: float = 1.0) -> np.ndarray:
        """Force of the soil on the bucket tip in the digging plane, shape (2,) [N]."""
        ft, fn = self.components(normal_sign)
        r = self.digging_angle
        t = np.array([np.cos(r), np.sin(r)])
        n = np.array([np.sin(r), -np.cos(r)])
        return -(ft * t + fn * n)
