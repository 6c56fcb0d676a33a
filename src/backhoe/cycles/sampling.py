"""Sampling a cycle into trajectories: time-major arrays q (N, n), qd, qdd sampled at t (N,).

A cycle is a start pose and a list of segments, each of which begins where the previous one
ended, at rest, and ends at rest:

* ``joint``: every joint from its start to a target angle, each over its own duration (the seed
  paper plans each joint separately), with a rest-to-rest profile;
* ``cylinder``: the cylinder lengths from their start to targets (so a trapezoid profile gives a
  constant cylinder speed), mapped to joints exactly through the bucket four-bar;
* ``cartesian``: the bucket tip along a straight line or a circular arc in the digging plane, with
  the bucket angle going from its start to a target with the same profile as the path,
  through inverse kinematics (the swing is held);
* ``fourier``: every joint on a finite Fourier series (Swevers, Ganseman, Tukel, De Schutter and
  Van Brussel, "Optimal robot excitation and identification", IEEE T-RA 13(5), 1997), played for
  a whole number of periods; q, qd and qdd are evaluated analytically (:func:`fourier_series`).
  The coefficients are the joint rates' (deg/s in the file), constrained so that the segment
  starts and ends at rest where the previous segment ended.

At a boundary between segments the shared sample belongs to the earlier segment: where a
profile's acceleration jumps there (cubic, trapezoid), the sample shows the left-hand value.

Profiles p(tau) on tau = t / T in [0, 1], with p(0) = 0, p(1) = 1 and zero end rates:
``cubic`` 3 tau^2 - 2 tau^3 (the paper's "quadratic nonlinear" profile; docs/paper.md),
``quintic`` 10 tau^3 - 15 tau^4 + 6 tau^5 (zero end accelerations too), ``trapezoid`` (constant
acceleration, cruise, deceleration; the acceleration time is a fraction of T or follows from a
rate limit and an acceleration limit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from backhoe.cycles.spec import PROFILES, Segment, load_cycle
from backhoe.errors import InputError
from backhoe.hydraulics import api as hyd
from backhoe.hydraulics.api import joint_limits
from backhoe.kinematics.chain import frames
from backhoe.kinematics.inverse import inverse_kinematics
from backhoe.model.loads import ResistiveForce

__all__ = ["profile", "trapezoid_timing", "fourier_series", "Trajectory", "sample_cycle"]


def profile(kind: str, tau, *, accel_fraction: float = 0.25):
    """Normalized rest-to-rest profile: (p, dp/dtau, d2p/dtau2) at tau in [0, 1], arrays like tau.

    Parameters
    ----------
    kind : {"cubic", "quintic", "trapezoid"}
        The profile (see the module docstring).
    tau : float or array_like, shape (...)
        Normalized time t / T [-]; values outside [0, 1] are evaluated at the nearer end.
    accel_fraction : float
        Trapezoid only: share of the duration spent accelerating, and again decelerating [-],
        in (0, 0.5].

    Returns
    -------
    p, dp, ddp : ndarray, shape of tau
        Position [-] and its first and second derivatives with respect to tau [-].
    """
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    if kind == "cubic":
        return 3 * tau**2 - 2 * tau**3, 6 * tau * (1 - tau), 6 - 12 * tau
    if kind == "quintic":
        return (
            10 * tau**3 - 15 * tau**4 + 6 * tau**5,
            30 * tau**2 - 60 * tau**3 + 30 * tau**4,
            60 * tau - 180 * tau**2 + 120 * tau**3,
        )
    if kind == "trapezoid":
        b = accel_fraction
        if not 0 < b <= 0.5:
            raise InputError(f"`accel_fraction` must be in (0, 0.5]; got {b}")
        v = 1.0 / (1.0 - b)  # cruise rate so that the area is 1
        a = v / b
        p = np.where(
            tau < b,
            0.5 * a * tau**2,
            np.where(tau <= 1 - b, 0.5 * a * b**2 + v * (tau - b), 1 - 0.5 * a * (1 - tau) ** 2),
        )
        dp = np.where(tau < b, a * tau, np.where(tau <= 1 - b, v, a * (1 - tau)))
        ddp = np.where(tau < b, a, np.where(tau <= 1 - b, 0.0, -a))
        return p, dp, ddp
    raise InputError(f"`profile` must be one of {PROFILES}; got {kind!r}")


def trapezoid_timing(distance: float, rate_limit: float, accel_limit: float) -> tuple[float, float]:
    """(duration [s], accel_fraction) of the fastest trapezoid over |distance| within the limits.

    Falls back to a triangle (accel_fraction 0.5) when the rate limit is never reached. The three
    arguments share one unit of distance u (radians for joints, metres for cylinders).

    Parameters
    ----------
    distance : float
        Distance to travel [u]; its sign is ignored.
    rate_limit : float
        Largest rate [u/s], > 0.
    accel_limit : float
        Largest acceleration and deceleration [u/s^2], > 0.

    Returns
    -------
    duration : float
        [s]; 0 for a zero distance.
    accel_fraction : float
        Share of the duration spent accelerating [-], in (0, 0.5].
    """
    d = abs(distance)
    if rate_limit <= 0 or accel_limit <= 0:
        raise InputError(
            f"rate and acceleration limits must be positive; got {rate_limit}, {accel_limit}"
        )
    if d == 0:
        return 0.0, 0.5
    t_acc = rate_limit / accel_limit
    if accel_limit * t_acc**2 >= d:  # triangle
        t_acc = math.sqrt(d / accel_limit)
        return 2 * t_acc, 0.5
    T = d / rate_limit + t_acc
    return T, t_acc / T


@dataclass(frozen=True)
class Trajectory:
    """A sampled motion.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Time [s].
    q, qd, qdd : ndarray, shape (N, n)
        Joint angles [rad], rates [rad/s], accelerations [rad/s^2].
    segment : ndarray of int, shape (N,)
        Index of the segment each sample belongs to; ``segment_names`` names them.
    loads : list of ResistiveForce or None
        The tip load of each segment.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    segment: np.ndarray
    segment_names: tuple[str, ...]
    loads: tuple
    name: str = ""
    dump_segments: tuple = ()


def _times(T: float, dt: float) -> np.ndarray:
    n = max(1, int(math.ceil(T / dt - 1e-9)))
    return np.linspace(0.0, T, n + 1)


def _joint_segment(machine, seg: Segment, q0: np.ndarray, dt: float):
    n = machine.n
    if len(seg.target_deg) != n:
        raise InputError(
            f"segment '{seg.name}': `target_deg` needs {n} values; got {len(seg.target_deg)}"
        )
    q1 = np.radians(seg.target_deg)
    dq = q1 - q0
    if seg.duration is None:
        timing = [
            trapezoid_timing(
                d, math.radians(seg.rate_limit_deg_s), math.radians(seg.accel_limit_deg_s2)
            )
            for d in dq
        ]
        Tj = np.array([max(t, 1e-12) for t, _ in timing])
        fr = [f for _, f in timing]
    else:
        if np.ndim(seg.duration) and len(seg.duration) != n:
            raise InputError(
                f"segment '{seg.name}': `duration` needs 1 or {n} values; got {len(seg.duration)}"
            )
        Tj = np.broadcast_to(np.asarray(seg.duration, dtype=float), (n,)).copy()
        fr = [seg.accel_fraction] * n
    dq = np.where(np.abs(dq) <= 1e-12, 0.0, dq)  # a joint that only rounds is held, not moved
    t = _times(float(Tj.max()), dt)
    q = np.empty((t.size, n))
    qd = np.empty_like(q)
    qdd = np.empty_like(q)
    for j in range(n):
        p, dp, ddp = profile(seg.profile, t / Tj[j], accel_fraction=fr[j])
        moving = t <= Tj[j]
        q[:, j] = q0[j] + dq[j] * p
        qd[:, j] = np.where(moving, dq[j] * dp / Tj[j], 0.0)
        qdd[:, j] = np.where(moving, dq[j] * ddp / Tj[j] ** 2, 0.0)
    return t, q, qd, qdd


def _cylinder_segment(machine, seg: Segment, q0: np.ndarray, dt: float):

    machine.require_hydraulics()
    if len(seg.target_length) != 3:
        raise InputError(
            f"segment '{seg.name}': `target_length` needs 3 values (boom, arm, bucket)"
        )
    s0 = hyd.cylinder_lengths(machine, q0)
    ds = np.array(seg.target_length) - s0
    ds = np.where(np.abs(ds) <= 1e-12, 0.0, ds)  # a cylinder that only rounds is held
    if np.ndim(seg.duration):
        raise InputError(
            f"segment '{seg.name}': a cylinder segment takes one `duration` [s]; got {seg.duration}"
        )
    if seg.duration is None:
        timing = [trapezoid_timing(d, seg.rate_limit_m_s, seg.accel_limit_m_s2) for d in ds]
        Tc = np.array([max(t, 1e-12) for t, _ in timing])
        fr = [f for _, f in timing]
    else:
        Tc = np.full(3, float(seg.duration))
        fr = [seg.accel_fraction] * 3
    t = _times(float(Tc.max()), dt)
    s = np.empty((t.size, 3))
    sd = np.empty_like(s)
    sdd = np.empty_like(s)
    for c in range(3):
        p, dp, ddp = profile(seg.profile, t / Tc[c], accel_fraction=fr[c])
        moving = t <= Tc[c]
        s[:, c] = s0[c] + ds[c] * p
        sd[:, c] = np.where(moving, ds[c] * dp / Tc[c], 0.0)
        sdd[:, c] = np.where(moving, ds[c] * ddp / Tc[c] ** 2, 0.0)
    k = machine.n - 3
    swing = np.full(t.size, q0[0]) if k == 1 else None
    for c, cyl in enumerate(machine.hydraulics.cylinders):
        out = (s[:, c] < cyl.length_min - 1e-12) | (s[:, c] > cyl.length_max + 1e-12)
        if np.any(out):
            i = int(np.flatnonzero(out)[0])
            raise InputError(
                f"segment '{seg.name}' at t = {t[i]:.3f} s into the segment: {cyl.name} cylinder "
                f"length {s[i, c]:.4f} m is outside its stroke [{cyl.length_min}, {cyl.length_max}] m"
            )
    try:
        q = hyd.joint_angles_from_cylinders(machine, s, swing=swing)
    except InputError as err:
        raise InputError(f"segment '{seg.name}': {err}") from None
    qd = np.zeros_like(q)
    qdd = np.zeros_like(q)
    qd[:, k:] = hyd.joint_rates_from_cylinders(machine, q, sd)
    qdd[:, k:] = hyd.joint_accelerations_from_cylinders(machine, q, qd, sdd)
    return t, q, qd, qdd


def _plane_tip(machine, q):
    """Tip (x, y) in the digging plane and bucket angle phi for poses q (N, n)."""
    k = machine.n - 3
    T = frames(machine, q)
    inv = np.linalg.inv(T[:, k])
    tip = np.einsum("nij,nj->ni", inv, T[:, -1, :, 3])[:, :2]
    phi = (q[:, k:] + machine.theta_offset[k:]).sum(axis=1)
    return tip, phi


def _cartesian_segment(machine, seg: Segment, q0: np.ndarray, dt: float):
    k = machine.n - 3
    (p0,), (phi0,) = _plane_tip(machine, q0[None])
    p1 = np.array(seg.target_tip, dtype=float)
    if p1.shape != (2,):
        raise InputError(
            f"segment '{seg.name}': `target_tip` needs (x, y) in the digging plane [m]"
        )
    phi1 = phi0 + _wrap_pi(math.radians(seg.bucket_angle_deg) - phi0)
    T = float(np.max(seg.duration))
    t = _times(T, dt)
    u, du, ddu = profile(seg.profile, t / T, accel_fraction=seg.accel_fraction)
    du, ddu = du / T, ddu / T**2
    if seg.path == "line":
        d = p1 - p0
        P = p0 + u[:, None] * d
        V = du[:, None] * d
        A = ddu[:, None] * d
    else:
        c = np.array(seg.arc_center, dtype=float)
        if c.shape != (2,):
            raise InputError(
                f"segment '{seg.name}': `arc_center` needs (x, y) in the digging plane [m]; "
                f"got {seg.arc_center}"
            )
        r0, r1 = np.linalg.norm(p0 - c), np.linalg.norm(p1 - c)
        if abs(r0 - r1) > 1e-6 * max(r0, 1e-9):
            raise InputError(
                f"segment '{seg.name}': the arc's start and end are {r0:.6g} m and {r1:.6g} m from "
                "`arc_center`; they must be equally far"
            )
        a0 = math.atan2(*(p0 - c)[::-1])
        sweep = _wrap_pi(math.atan2(*(p1 - c)[::-1]) - a0)
        ang = a0 + u * sweep
        w, wd = du * sweep, ddu * sweep
        e = np.stack([np.cos(ang), np.sin(ang)], 1)
        ep = np.stack([-np.sin(ang), np.cos(ang)], 1)
        P = c + r0 * e
        V = r0 * w[:, None] * ep
        A = r0 * (wd[:, None] * ep - (w**2)[:, None] * e)
    phi = phi0 + u * (phi1 - phi0)
    phid, phidd = du * (phi1 - phi0), ddu * (phi1 - phi0)
    # inverse kinematics in the digging plane, swing held
    Tp = frames(machine, np.tile(q0, (t.size, 1)))[:, k]
    tip3 = np.einsum(
        "nij,nj->ni",
        Tp,
        np.column_stack([P, np.full(t.size, float(np.sum(machine.d[k:]))), np.ones(t.size)]),
    )[:, :3]
    res = inverse_kinematics(machine, tip3, phi, branch=seg.branch)
    if not np.all(res.success):
        i = int(np.flatnonzero(~res.success)[0])
        raise InputError(
            f"segment '{seg.name}' at t = {t[i]:.3f} s (tip {P[i].round(4).tolist()} m): {res.message[i]}"
        )
    q = res.q
    # keep the path continuous across 2 pi wraps
    q = q0 + np.unwrap(q - q0, axis=0) - 2 * np.pi * np.round((q[0] - q0) / (2 * np.pi))
    if np.max(np.abs(q[0] - q0)) > 1e-6:
        raise InputError(
            f"segment '{seg.name}': the start pose is not on the '{seg.branch}' inverse-kinematics "
            "branch; set `branch` to the other one"
        )
    # rates and accelerations from the planar Jacobian: [pd, phid] = J qd, every sample at once
    qd = np.zeros_like(q)
    qdd = np.zeros_like(q)
    a = machine.a[k:]
    cum = np.cumsum(q[:, k:] + machine.theta_offset[k:], axis=1)
    J = np.ones((t.size, 3, 3))
    J[:, 0] = -np.cumsum((a * np.sin(cum))[:, ::-1], axis=1)[:, ::-1]  # sum over links m >= j
    J[:, 1] = np.cumsum((a * np.cos(cum))[:, ::-1], axis=1)[:, ::-1]
    qd_ = np.linalg.solve(J, np.column_stack([V, phid])[..., None])[..., 0]
    w2 = np.cumsum(qd_, axis=1) ** 2
    bias = -np.column_stack(
        [
            np.sum(a * w2 * np.cos(cum), axis=1),
            np.sum(a * w2 * np.sin(cum), axis=1),
            np.zeros(t.size),
        ]
    )
    qdd_ = np.linalg.solve(J, (np.column_stack([A, phidd]) - bias)[..., None])[..., 0]
    qd[:, k:], qdd[:, k:] = qd_, qdd_
    return t, q, qd, qdd


def fourier_series(q0, a, b, base_frequency: float, t):
    """A finite Fourier series that leaves q0 at rest (Swevers et al. 1997, eq. for q_i(t)).

    With w = 2 pi f and harmonics k = 1..H, joint j follows
    qd_j(t) = sum_k a_jk cos(w k t) + b_jk sin(w k t), hence
    q_j(t) = q0_j + sum_k a_jk / (w k) sin(w k t) - b_jk / (w k) (cos(w k t) - 1),
    so q(0) = q0; qd(0) = sum_k a_jk and qdd(0) = w sum_k k b_jk, which the caller keeps zero.

    Parameters
    ----------
    q0 : array_like, shape (n,)
        Joint angles at t = 0 [rad].
    a, b : array_like, shape (n, H)
        Cosine and sine coefficients of the joint rates [rad/s].
    base_frequency : float
        f [Hz], > 0.
    t : array_like, shape (N,)
        Times [s].

    Returns
    -------
    q, qd, qdd : ndarray, shape (N, n)
        Joint angles [rad], rates [rad/s] and accelerations [rad/s^2].
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    wk = 2 * math.pi * base_frequency * np.arange(1, a.shape[1] + 1)  # (H,) [rad/s]
    phase = np.asarray(t, dtype=float)[:, None] * wk  # (N, H)
    c, s = np.cos(phase), np.sin(phase)
    q = np.asarray(q0, dtype=float) + (s / wk) @ a.T - ((c - 1) / wk) @ b.T
    return q, c @ a.T + s @ b.T, (c * wk) @ b.T - (s * wk) @ a.T


def _fourier_segment(machine, seg: Segment, q0: np.ndarray, dt: float):
    n = machine.n
    if len(seg.fourier_a_deg_s) != n:
        raise InputError(
            f"segment '{seg.name}': `fourier_a_deg_s` needs {n} rows (one per joint); "
            f"got {len(seg.fourier_a_deg_s)}"
        )
    t = _times(seg.periods / seg.base_frequency_hz, dt)
    a, b = np.radians(seg.fourier_a_deg_s), np.radians(seg.fourier_b_deg_s)
    return (t, *fourier_series(q0, a, b, seg.base_frequency_hz, t))


def _wrap_pi(x: float) -> float:
    return (x + math.pi) % (2 * math.pi) - math.pi


_KINDS = {
    "joint": _joint_segment,
    "cylinder": _cylinder_segment,
    "cartesian": _cartesian_segment,
    "fourier": _fourier_segment,
}


def _check_limits(machine, seg_name, t, q, t0):

    lim = joint_limits(machine)
    tol = 1e-9
    bad = (q < lim[:, 0] - tol) | (q > lim[:, 1] + tol)
    if np.any(bad):
        i, j = map(int, np.argwhere(bad)[0])
        what = "stroke and joint limits" if machine.hydraulics is not None else "joint limits"
        raise InputError(
            f"segment '{seg_name}' at t = {t0 + t[i]:.3f} s: {machine.joint_names[j]} angle "
            f"{math.degrees(q[i, j]):.3f} deg is outside its {what} "
            f"{np.degrees(lim[j]).round(3).tolist()} deg"
        )


def sample_cycle(machine, cycle, *, dt: float = 0.01) -> Trajectory:
    """Sample a cycle (name, file or :class:`Cycle`) at step `dt` [s], checking every sample
    against the joint limits and cylinder strokes (:func:`backhoe.joint_limits`).

    Parameters
    ----------
    machine : Machine
        The machine the cycle is for (its joint count must match the cycle's start pose).
    cycle : str, path or Cycle
        A built-in cycle name, a cycle file or a :class:`Cycle` (:func:`load_cycle`).
    dt : float
        Largest sampling step [s], > 0; each segment is split into equal steps no longer.

    Returns
    -------
    Trajectory
        t (N,) [s] and q, qd, qdd (N, n) [rad, rad/s, rad/s^2], segment by segment.
    """
    cyc = load_cycle(cycle)
    if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
        raise InputError(f"`dt` must be a positive number of seconds; got {dt!r}")
    if cyc.machine_dof is not None and cyc.machine_dof != machine.n:
        raise InputError(
            f"cycle '{cyc.name}' is for a {cyc.machine_dof}-DOF machine; "
            f"'{machine.name}' has {machine.n} joints"
        )
    if len(cyc.start) != machine.n:
        raise InputError(
            f"cycle '{cyc.name}' starts from {len(cyc.start)} joint angles; machine '{machine.name}' has {machine.n}"
        )
    q0 = np.array(cyc.start, dtype=float)
    _check_limits(machine, "start", np.zeros(1), q0[None], 0.0)
    ts, qs, qds, qdds, segs, loads = [], [], [], [], [], []
    t0 = 0.0
    for idx, seg in enumerate(cyc.segments):
        t, q, qd, qdd = _KINDS[seg.kind](machine, seg, q0, dt)
        _check_limits(machine, seg.name, t, q, t0)
        first = 0 if idx == 0 else 1  # the joint sample is shared with the previous segment
        ts.append(t0 + t[first:])
        qs.append(q[first:])
        qds.append(qd[first:])
        qdds.append(qdd[first:])
        segs.append(np.full(t.size - first, idx))
        loads.append(
            None
            if seg.load is None
            else ResistiveForce(
                seg.load.force,
                math.radians(seg.load.digging_angle_deg),
                math.radians(seg.load.split_angle_deg),
            )
        )
        t0 += t[-1]
        q0 = q[-1]
    return Trajectory(
        t=np.concatenate(ts),
        q=np.concatenate(qs),
        qd=np.concatenate(qds),
        qdd=np.concatenate(qdds),
        segment=np.concatenate(segs),
        segment_names=tuple(s.name for s in cyc.segments),
        loads=tuple(loads),
        name=cyc.name,
        dump_segments=tuple(i for i, s in enumerate(cyc.segments) if s.dump),
    )
