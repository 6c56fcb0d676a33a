"""Cylinder space: lengths, rates, forces, pressures, flows and power of the three circuits.

Cylinder order is always (boom, arm, bucket); arrays of cylinder quantities have shape (3,) or
(N, 3). Each cylinder drives one joint, so ds/dq is diagonal in the planar joints (and zero in
the swing column of a 4-DOF machine). Forces obey tau = (ds/dq)^T f: positive f pushes the pins
apart; the power f . ds/dt equals tau . dq/dt.

Pressures assume the return chamber at zero gauge pressure: a pushing force pressurises the cap
side (p_cap = f / (count A_cap)), a pulling force the rod side (p_rod = -f / (count A_rod)).
Flow is the supply flow into the growing chamber: count A_cap ds/dt when extending, count A_rod
|ds/dt| when retracting [m^3/s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from backhoe.batching import (
    PerMachine,
    as_batch,
    broadcast_rows,
    compiled_loaded,
    documents_fast,
    joint_batches,
    lean_rows,
    same_length,
    use_fast,
)
from backhoe.errors import InputError
from backhoe.hydraulics.geometry import (
    cylinder_constants,
    cylinder_kinematics,
    cylinder_kinematics_one,
    thetas_from_lengths,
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
]


_kernels = None  # backhoe.hydraulics.compiled once imported (it imports numba)
_NUMPY_CALL_S, _NUMPY_STATE_S = 3e-4, 4e-7  # s per call and per state on the numpy path


def _compiled():
    global _kernels
    if _kernels is None:
        from backhoe.hydraulics import compiled  # imports numba: only when the fast path runs

        _kernels = compiled
        compiled_loaded()
    return _kernels


def _pack(machine):
    machine.require_hydraulics()
    return _compiled().pack(machine)


_packed = PerMachine(_pack)  # machine -> compiled.pack(machine)


def _fast(machine, q, jacobian: bool):
    """The compiled lengths or ds/dq for q (n,) or (N, n), or None when the numpy path must
    run (a pose where the four-bar cannot assemble: it raises there)."""
    K = _kernels or _compiled()
    G = _packed(machine)
    if type(q) is np.ndarray and q.ndim == 1 and q.shape[0] == machine.n:
        out = np.empty((3, machine.n) if jacobian else 3)
        try:
            if (K.jacobian_one if jacobian else K.lengths_one)(G, q, out):
                return out
        except Exception:  # noqa: BLE001 - numba's typeof of odd input: validated below
            pass
    run = K.jacobians if jacobian else K.lengths
    if lean_rows(machine.n, (q,)):
        out = run(G, q.reshape(1, -1) if q.ndim == 1 else q, check=True)
        if out is not None:
            return out[0] if q.ndim == 1 else out
    b, single, _ = joint_batches(machine, q=q)
    out = run(G, b["q"])
    if out is None:
        return None
    return out[0] if single else out


def _kin(machine, q):
    machine.require_hydraulics()
    s, ds, dds = cylinder_kinematics(machine, q)
    if not np.all(np.isfinite(s)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(s), axis=1))[0])
        raise InputError(
            f"`q` row {bad} = {np.degrees(q[bad]).round(4).tolist()} deg: the bucket four-bar "
            "cannot assemble there"
        )
    return s, ds, dds


def _one_constants(machine):
    machine.require_hydraulics()
    return cylinder_constants(machine).tolist(), machine.theta_offset[machine.n - 3 :].tolist()


_constants = PerMachine(_one_constants)  # machine -> (cylinder constants, planar offsets)


def _kin_one(machine, q):
    """(s, ds, dds) of one validated pose q (n,) on floats (lists of 3), the numbers of
    :func:`_kin` (geometry.cylinder_kinematics_one); None where :func:`_kin` must run (it
    raises there: a pose where the four-bar cannot assemble)."""
    geo, offsets = _constants(machine)
    row = q.tolist()[machine.n - 3 :]
    try:
        kin = cylinder_kinematics_one(geo, [x + o for x, o in zip(row, offsets, strict=True)])
    except ZeroDivisionError:
        return None
    return kin if all(math.isfinite(x) for x in kin[0]) else None


def _out(x, single):
    return x[0] if single else x


@documents_fast
def cylinder_lengths(machine, q, *, fast: bool | None = None) -> np.ndarray:
    """Pin-to-pin lengths of the (boom, arm, bucket) cylinders, shape (3,) or (N, 3) [m].

    Parameters
    ----------
    machine : Machine
        A machine with a ``[hydraulics]`` section (BackhoeError otherwise).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad].
    {fast}

    Returns
    -------
    ndarray, shape (3,) or (N, 3)
        Lengths s [m].
    """
    if use_fast(fast, q, _NUMPY_CALL_S, _NUMPY_STATE_S):
        out = _fast(machine, q, False)
        if out is not None:
            return out
    b, single, _ = joint_batches(machine, q=q)
    kin = _kin_one(machine, b["q"][0]) if single else None
    if kin is not None:  # one pose: the same numbers on floats, without numpy's per-call cost
        return np.array(kin[0])
    return _out(_kin(machine, b["q"])[0], single)


@documents_fast
def cylinder_jacobian(machine, q, *, fast: bool | None = None) -> np.ndarray:
    """ds/dq, shape (3, n) or (N, 3, n) [m/rad]: row c is cylinder c, column j joint j.

    The nonzero entries are the cylinders' effective moment arms (signed).

    Parameters
    ----------
    machine : Machine
        A machine with a ``[hydraulics]`` section (BackhoeError otherwise).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad].
    {fast}

    Returns
    -------
    ndarray, shape (3, n) or (N, 3, n)
        ds/dq [m/rad].
    """
    if use_fast(fast, q, _NUMPY_CALL_S, _NUMPY_STATE_S):
        out = _fast(machine, q, True)
        if out is not None:
            return out
    b, single, N = joint_batches(machine, q=q)
    k = machine.n - 3
    kin = _kin_one(machine, b["q"][0]) if single else None
    if kin is not None:  # one pose, as in cylinder_lengths
        J = np.zeros((3, machine.n))
        J[(0, 1, 2), (k, k + 1, k + 2)] = kin[1]
        return J
    _, ds, _ = _kin(machine, b["q"])
    J = np.zeros((N, 3, machine.n))
    for c in range(3):
        J[:, c, k + c] = ds[:, c]
    return _out(J, single)


def cylinder_rates(machine, q, qd) -> np.ndarray:
    """Cylinder velocities ds/dt = (ds/dq) qd, shape (3,) or (N, 3) [m/s].

    Parameters
    ----------
    machine : Machine
        A machine with a ``[hydraulics]`` section (BackhoeError otherwise).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad].
    qd : array_like, shape (n,) or (N, n)
        Joint rates [rad/s].

    Returns
    -------
    ndarray, shape (3,) or (N, 3)
        ds/dt [m/s], > 0 extending.
    """
    b, single, _ = joint_batches(machine, q=q, qd=qd)
    k = machine.n - 3
    _, ds, _ = _kin(machine, b["q"])
    return _out(ds * b["qd"][:, k:], single)


def cylinder_accelerations(machine, q, qd, qdd) -> np.ndarray:
    """Cylinder accelerations ``s'' = (ds/dq) qdd + (d2s/dq2) qd^2``, shape (3,) or (N, 3) [m/s^2].

    Parameters
    ----------
    machine : Machine
        A machine with a ``[hydraulics]`` section (BackhoeError otherwise).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad].
    qd : array_like, shape (n,) or (N, n)
        Joint rates [rad/s].
    qdd : array_like, shape (n,) or (N, n)
        Joint accelerations [rad/s^2].

    Returns
    -------
    ndarray, shape (3,) or (N, 3)
        d2s/dt2 [m/s^2].
    """
    b, single, _ = joint_batches(machine, q=q, qd=qd, qdd=qdd)
    k = machine.n - 3
    _, ds, dds = _kin(machine, b["q"])
    return _out(ds * b["qdd"][:, k:] + dds * b["qd"][:, k:] ** 2, single)


def _cyl_batch(name, value, N=None):
    arr, single = as_batch(name, value, 3)
    return arr, single


def joint_rates_from_cylinders(machine, q, sd) -> np.ndarray:
    """Joint rates of boom, arm, bucket from cylinder velocities, shape (3,) or (N, 3) [rad/s].

    The general form of the seed paper's eqs. (23), (25), (27)-(31): qd = sd / (ds/dq).

    Parameters
    ----------
    machine : Machine
        A machine with a ``[hydraulics]`` section (BackhoeError otherwise).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad] (the pose; see :func:`joint_angles_from_cylinders`).
    sd : array_like, shape (3,) or (N, 3)
        Cylinder velocities [m/s].

    Returns
    -------
    ndarray, shape (3,) or (N, 3)
        Rates of boom, arm and bucket joints [rad/s].
    """
    b, single_q, N = joint_batches(machine, q=q)
    sd_, single_s = _cyl_batch("sd", sd)
    N = same_length(q=b["q"], sd=sd_)
    q_, sd_ = broadcast_rows(b["q"], N), broadcast_rows(sd_, N)
    _, ds, _ = _kin(machine, q_)
    return _out(sd_ / ds, single_q and single_s)


def joint_accelerations_from_cylinders(machine, q, qd, sdd) -> np.ndarray:
    """Joint accelerations of boom, arm, bucket from cylinder accelerations [rad/s^2].

    The general form of eqs. (24), (26), (28), (32): ``qdd = (sdd - (d2s/dq2) qd^2) / (ds/dq)``.

    Parameters
    ----------
    machine : Machine
        A machine with a ``[hydraulics]`` section (BackhoeError otherwise).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad].
    qd : array_like, shape (n,) or (N, n)
        Joint rates [rad/s].
    sdd : array_like, shape (3,) or (N, 3)
        Cylinder accelerations [m/s^2].

    Returns
    -------
    ndarray, shape (3,) or (N, 3)
        Accelerations of boom, arm and bucket joints [rad/s^2].
    """
    b, single_q, _ = joint_batches(machine, q=q, qd=qd)
    sdd_, single_s = _cyl_batch("sdd", sdd)
    N = same_length(q=b["q"], sdd=sdd_)
    q_, qd_, sdd_ = (broadcast_rows(x, N) for x in (b["q"], b["qd"], sdd_))
    k = machine.n - 3
    _, ds, dds = _kin(machine, q_)
    return _out((sdd_ - dds * qd_[:, k:] ** 2) / ds, single_q and single_s)


def joint_limits(machine) -> np.ndarray:
    """Joint ranges, shape (n, 2) [rad]: the file's limits narrowed to where every cylinder is
    within its stroke and the bucket four-bar assembles (machines without hydraulics: the file's).

    Parameters
    ----------
    machine : Machine
        Any machine.

    Returns
    -------
    ndarray, shape (n, 2)
        (lower, upper) joint angle per joint [rad].
    """
    if machine.hydraulics is None:
        return np.array(machine.q_limits)
    return np.array(machine.hydraulics.stroke_limits)


def joint_angles_from_cylinders(machine, s, *, swing=None) -> np.ndarray:
    """Joint angles from cylinder lengths: exact closure through the four-bar.

    Parameters
    ----------
    machine : Machine
        A machine with a ``[hydraulics]`` section (BackhoeError otherwise).
    s : array_like, shape (3,) or (N, 3)
        Pin-to-pin lengths of the boom, arm and bucket cylinders [m].
    swing : float or array_like, shape () or (N,); required for a 4-DOF machine
        Swing angle [rad] (no cylinder drives it).

    Returns
    -------
    ndarray, shape (n,) or (N, n)
        Joint angles [rad] inside :func:`joint_limits`; the four-bar's assembly branch is the
        machine file's. A length outside the stroke raises BackhoeError.
    """
    hyd = machine.require_hydraulics()
    s_, single = _cyl_batch("s", s)
    N = s_.shape[0]
    k = machine.n - 3
    if k == 1 and swing is None:
        raise InputError("`swing` [rad] is required for a 4-DOF machine: no cylinder drives it")
    q = np.zeros((N, machine.n))
    if k == 1:
        sw = np.broadcast_to(np.asarray(swing, dtype=float), (N,))
        if not np.all(np.isfinite(sw)):
            raise InputError(f"`swing` must be finite; got {swing}")
        q[:, 0] = sw
    limits = hyd.stroke_limits
    for c, cyl in enumerate(hyd.cylinders):
        col = s_[:, c]
        out = (col < cyl.length_min - 1e-12) | (col > cyl.length_max + 1e-12)
        if np.any(out):
            r = int(np.flatnonzero(out)[0])
            raise InputError(
                f"`s` row {r}: {cyl.name} cylinder length {col[r]:.6g} m is outside its stroke "
                f"[{cyl.length_min}, {cyl.length_max}] m"
            )
        cand = thetas_from_lengths(machine, c, col) - machine.theta_offset[k + c]
        lo, hi = limits[k + c]
        # shift each candidate by whole turns into [lo, hi] (with rounding slack)
        tol = 1e-9
        shifted = cand + 2 * np.pi * np.ceil((lo - tol - cand) / (2 * np.pi))
        inside = np.isfinite(shifted) & (shifted <= hi + tol)
        if not np.all(np.any(inside, axis=1)):
            r = int(np.flatnonzero(~np.any(inside, axis=1))[0])
            raise InputError(
                f"`s` row {r}: {cyl.name} cylinder length {col[r]:.6g} m gives no {cyl.name} angle "
                f"inside the joint range {np.degrees([lo, hi]).round(4).tolist()} deg"
            )
        pick = np.argmax(inside, axis=1)
        q[:, k + c] = np.clip(shifted[np.arange(N), pick], lo, hi)
    return q[0] if single else q


def cylinder_forces(machine, q, tau) -> np.ndarray:
    """Cylinder forces f with tau = (ds/dq)^T f, shape (3,) or (N, 3) [N]; f > 0 pushes.

    Parameters
    ----------
    machine : Machine
        A machine with a ``[hydraulics]`` section (BackhoeError otherwise).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad].
    tau : array_like, shape (n,) or (N, n)
        Joint torques [N m] (the swing torque, if any, is not carried by a cylinder).

    Returns
    -------
    ndarray, shape (3,) or (N, 3)
        Circuit forces f [N], > 0 pushing the pins apart.
    """
    b, single, _ = joint_batches(machine, q=q, tau=tau)
    k = machine.n - 3
    _, ds, _ = _kin(machine, b["q"])
    return _out(b["tau"][:, k:] / ds, single)


@dataclass(frozen=True)
class CylinderState:
    """Cylinder-space state of the (boom, arm, bucket) circuits; each array (3,) or (N, 3).

    length [m], velocity [m/s], acceleration [m/s^2], moment_arm = ds/dq [m/rad],
    force [N] (circuit total, > 0 pushes), cap_pressure and rod_pressure [Pa] (gauge),
    flow [m^3/s] (supply into the growing chamber), power [W] (f . ds/dt, > 0 when the
    cylinder does work), pressure_ratio = working pressure / relief pressure.
    """

    length: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    moment_arm: np.ndarray
    force: np.ndarray
    cap_pressure: np.ndarray
    rod_pressure: np.ndarray
    flow: np.ndarray
    power: np.ndarray
    pressure_ratio: np.ndarray

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def cylinder_state(machine, q, qd, qdd, tau) -> CylinderState:
    """Lengths, rates, forces, pressures, flows and power of the cylinders for a motion and the
    joint torques that produce it (see :func:`backhoe.inverse_dynamics`).

    Parameters
    ----------
    machine : Machine
        A machine with a ``[hydraulics]`` section (BackhoeError otherwise).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad].
    qd : array_like, shape (n,) or (N, n)
        Joint rates [rad/s].
    qdd : array_like, shape (n,) or (N, n)
        Joint accelerations [rad/s^2].
    tau : array_like, shape (n,) or (N, n)
        Joint torques [N m] (the swing torque, if any, is not carried by a cylinder).

    Returns
    -------
    CylinderState
        Each field shape (3,) or (N, 3), units in the class docstring.
    """
    hyd = machine.require_hydraulics()
    b, single, _ = joint_batches(machine, q=q, qd=qd, qdd=qdd, tau=tau)
    k = machine.n - 3
    s, ds, dds = _kin(machine, b["q"])
    qd_, qdd_ = b["qd"][:, k:], b["qdd"][:, k:]
    v = ds * qd_
    a = ds * qdd_ + dds * qd_**2
    f = b["tau"][:, k:] / ds
    count = np.array([c.count for c in hyd.cylinders], dtype=float)
    cap = count * np.array([c.cap_area for c in hyd.cylinders])
    rod = count * np.array([c.rod_area for c in hyd.cylinders])
    relief = np.array([c.relief_pressure for c in hyd.cylinders])
    p_cap = np.where(f > 0, f / cap, 0.0)
    p_rod = np.where(f < 0, -f / rod, 0.0)
    flow = np.where(v >= 0, cap * v, -rod * v)
    fields = dict(
        length=s,
        velocity=v,
        acceleration=a,
        moment_arm=ds,
        force=f,
        cap_pressure=p_cap,
        rod_pressure=p_rod,
        flow=flow,
        power=f * v,
        pressure_ratio=np.maximum(p_cap, p_rod) / relief,
    )
    return CylinderState(**{key: _out(val, single) for key, val in fields.items()})
