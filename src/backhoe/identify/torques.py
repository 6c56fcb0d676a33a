"""From chamber pressures to joint torques through the exact moment arms, and back.

A circuit of ``count`` identical cylinders with cap area A_cap and annulus area A_rod
(:class:`backhoe.model.hydraulics.Cylinder`) at gauge pressures p_cap, p_rod pushes its pins
apart with f = count (p_cap A_cap - p_rod A_rod) [N] (the sign of
:mod:`backhoe.hydraulics.api`: f > 0 extends). The joint torques are tau = (ds/dq)^T f with
ds/dq from :func:`backhoe.cylinder_jacobian` (the bucket's through the four-bar, exact), the
inverse of :func:`backhoe.cylinder_forces`; f . ds/dt = tau . dq/dt (virtual power).

The inverse split (:func:`chamber_pressures`) needs one more number, the return chamber's back
pressure: the chamber that does not push is held at `back_pressure` [Pa gauge] (the tank line
and the return-side metering keep it a few bar above tank on a real machine), and the other
chamber carries the force plus what the back pressure takes away.
"""

from __future__ import annotations

import numpy as np

from backhoe.batching import as_batch
from backhoe.errors import InputError
from backhoe.hydraulics.api import cylinder_jacobian

__all__ = [
    "cylinder_areas",
    "cylinder_force_from_pressures",
    "chamber_pressures",
    "joint_torques",
]


def cylinder_areas(machine) -> tuple[np.ndarray, np.ndarray]:
    """(count A_cap, count A_rod) of the (boom, arm, bucket) circuits, each (3,) [m^2]."""
    cyl = machine.require_hydraulics().cylinders
    count = np.array([c.count for c in cyl], dtype=float)
    return count * np.array([c.cap_area for c in cyl]), count * np.array([c.rod_area for c in cyl])


def cylinder_force_from_pressures(machine, p_cap, p_rod) -> np.ndarray:
    """Circuit forces f = count (p_cap A_cap - p_rod A_rod), shape (3,) or (N, 3) [N], > 0 push.

    Parameters
    ----------
    machine : Machine
        A machine with a ``[hydraulics]`` section.
    p_cap, p_rod : array_like, shape (3,) or (N, 3)
        Cap and rod chamber pressures [Pa gauge] of the boom, arm, bucket cylinders.
    """
    cap, rod = cylinder_areas(machine)
    pc, single = as_batch("p_cap", p_cap, 3)
    pr, _ = as_batch("p_rod", p_rod, 3)
    if pc.shape != pr.shape:
        raise InputError(f"`p_rod` has shape {pr.shape}; expected {pc.shape} as `p_cap`")
    f = pc * cap - pr * rod
    return f[0] if single else f


def chamber_pressures(machine, force, *, back_pressure: float) -> tuple[np.ndarray, np.ndarray]:
    """(p_cap, p_rod) [Pa gauge], each (3,) or (N, 3), that give `force` with the return chamber
    at `back_pressure`: pushing (f >= 0) p_rod = p_b, p_cap = (f + p_b A_rod) / A_cap; pulling
    p_cap = p_b, p_rod = (p_b A_cap - f) / A_rod (areas times count).

    Parameters
    ----------
    machine : Machine
        A machine with a ``[hydraulics]`` section.
    force : array_like, shape (3,) or (N, 3)
        Circuit forces [N], > 0 pushing the pins apart.
    back_pressure : float
        Return-chamber pressure [Pa gauge], >= 0.
    """
    if (
        not (isinstance(back_pressure, int | float) and np.isfinite(back_pressure))
        or back_pressure < 0
    ):
        raise InputError(
            f"`back_pressure` must be a finite pressure >= 0 Pa; got {back_pressure!r}"
        )
    cap, rod = cylinder_areas(machine)
    f, single = as_batch("force", force, 3)
    push = f >= 0
    p_cap = np.where(push, (f + back_pressure * rod) / cap, back_pressure)
    p_rod = np.where(push, back_pressure, (back_pressure * cap - f) / rod)
    return (p_cap[0], p_rod[0]) if single else (p_cap, p_rod)


def joint_torques(machine, q, force, *, swing_torque=None) -> np.ndarray:
    """Joint torques tau = (ds/dq)^T f, shape (n,) or (N, n) [N m], the swing's given.

    Parameters
    ----------
    machine : Machine
        A machine with a ``[hydraulics]`` section.
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad].
    force : array_like, shape (3,) or (N, 3)
        Circuit forces [N], > 0 pushing the pins apart (rows match q's).
    swing_torque : array_like, shape () or (N,); required for a 4-joint machine
        The swing joint's torque [N m] (no cylinder drives it).

    Returns
    -------
    ndarray, shape (n,) or (N, n)
        Joint torques [N m]; :func:`backhoe.cylinder_forces` of them returns `force`.
    """
    J = cylinder_jacobian(machine, q)
    f, single_f = as_batch("force", force, 3)
    single = J.ndim == 2 and single_f
    J = J.reshape(-1, 3, machine.n)
    N = max(J.shape[0], f.shape[0])
    if {J.shape[0], f.shape[0]} - {1, N}:
        raise InputError(f"`force` has {f.shape[0]} rows; `q` has {J.shape[0]}")
    J, f = np.broadcast_to(J, (N, 3, machine.n)), np.broadcast_to(f, (N, 3))
    tau = np.einsum("ncj,nc->nj", J, f)
    if machine.has_swing:
        if swing_torque is None:
            raise InputError("`swing_torque` [N m] is required for a 4-joint machine")
        sw = np.asarray(swing_torque, dtype=float)
        if sw.ndim > 1 or (sw.ndim == 1 and sw.shape[0] not in (1, tau.shape[0])):
            raise InputError(
                f"`swing_torque` has shape {sw.shape}; expected () or ({tau.shape[0]},)"
            )
        if not np.all(np.isfinite(sw)):
            raise InputError("`swing_torque` must be finite")
        tau[:, 0] = sw
    elif swing_torque is not None:
        raise InputError("`swing_torque` is given; the machine has no swing joint")
    return tau[0] if single else tau
