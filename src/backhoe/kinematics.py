"""Kinematics of the DH chain: frame transforms, the bucket tip, its Jacobian, inverse kinematics.

Standard DH: ``{i-1}T{i} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` with DH
``theta_i = q_i + theta_offset_i``. The origin of frame {i} is at the distal end of link i;
the bucket tip is the origin of the last frame. Arrays are batched along the leading axis:
``q`` has shape (n,) or (N, n) and results keep that leading shape.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._arrays import as_batch
from .errors import InputError
from .machine import Machine

__all__ = [
    "dh_transform",
    "frame_transforms",
    "tip_position",
    "com_positions",
    "tip_jacobian",
    "bucket_angle",
    "digging_plane",
    "inverse_kinematics",
    "IKResult",
]


def dh_transform(theta, d, a, alpha) -> np.ndarray:
    """Homogeneous transform ``Rz(theta) Tz(d) Tx(a) Rx(alpha)``.

    Parameters broadcast together (angles [rad], lengths [m]); result shape (..., 4, 4).
    """
    theta, d, a, alpha = np.broadcast_arrays(
        *(np.asarray(x, dtype=float) for x in (theta, d, a, alpha))
    )
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    T = np.zeros(theta.shape + (4, 4))
    T[..., 0, 0], T[..., 0, 1], T[..., 0, 2], T[..., 0, 3] = ct, -st * ca, st * sa, a * ct
    T[..., 1, 0], T[..., 1, 1], T[..., 1, 2], T[..., 1, 3] = st, ct * ca, -ct * sa, a * st
    T[..., 2, 1], T[..., 2, 2], T[..., 2, 3] = sa, ca, d
    T[..., 3, 3] = 1.0
    return T


def _frames(machine: Machine, q: np.ndarray) -> np.ndarray:
    """(N, n+1, 4, 4) transforms {0}T{i} for i = 0..n from a validated (N, n) batch."""
    N, n = q.shape
    local = dh_transform(q + machine.theta_offset, machine.d, machine.a, machine.alpha)
    out = np.empty((N, n + 1, 4, 4))
    out[:, 0] = np.eye(4)
    for i in range(n):
        out[:, i + 1] = out[:, i] @ local[:, i]
    return out


def frame_transforms(machine: Machine, q) -> np.ndarray:
    """Transforms of every DH frame in the base frame.

    Parameters
    ----------
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad].

    Returns
    -------
    ndarray, shape (n+1, 4, 4) or (N, n+1, 4, 4)
        ``{0}T{i}`` for i = 0 (the base, identity) to n (the bucket tip frame).
    """
    qb, single = as_batch("q", q, machine.n)
    T = _frames(machine, qb)
    return T[0] if single else T


def tip_position(machine: Machine, q) -> np.ndarray:
    """Bucket tip position in the base frame, shape (3,) or (N, 3) [m]."""
    qb, single = as_batch("q", q, machine.n)
    p = _frames(machine, qb)[:, -1, :3, 3]
    return p[0] if single else p


def com_positions(machine: Machine, q) -> np.ndarray:
    """Centres of mass of the links in the base frame, shape (n, 3) or (N, n, 3) [m]."""
    qb, single = as_batch("q", q, machine.n)
    T = _frames(machine, qb)[:, 1:]
    p = np.einsum("nijk,ik->nij", T[..., :3, :3], machine.com) + T[..., :3, 3]
    return p[0] if single else p


def _jacobian(T: np.ndarray) -> np.ndarray:
    z = T[:, :-1, :3, 2]
    o = T[:, :-1, :3, 3]
    tip = T[:, -1, :3, 3]
    J = np.empty((T.shape[0], 6, T.shape[1] - 1))
    J[:, :3, :] = np.cross(z, tip[:, None, :] - o).transpose(0, 2, 1)
    J[:, 3:, :] = z.transpose(0, 2, 1)
    return J


def tip_jacobian(machine: Machine, q) -> np.ndarray:
    """Geometric Jacobian of the bucket tip in the base frame.

    Returns
    -------
    ndarray, shape (6, n) or (N, 6, n)
        Rows 0-2 map joint rates [rad/s] to tip linear velocity [m/s], rows 3-5 to the
        angular velocity of the bucket [rad/s], all in the base frame.
    """
    qb, single = as_batch("q", q, machine.n)
    J = _jacobian(_frames(machine, qb))
    return J[0] if single else J


def _planar_start(machine: Machine) -> int:
    """Index of the boom joint: 0 for a 3-DOF machine, 1 when a swing comes first."""
    return machine.n - 3


def digging_plane(machine: Machine, q) -> np.ndarray:
    """Transform of the frame whose x-y plane is the digging plane, shape (4, 4) or (N, 4, 4).

    This is the base frame {0} for a 3-DOF machine and frame {1} (after the swing) for a
    4-DOF one; the boom, arm and bucket turn about its z axis.
    """
    qb, single = as_batch("q", q, machine.n)
    T = _frames(machine, qb)[:, _planar_start(machine)]
    return T[0] if single else T


def bucket_angle(machine: Machine, q) -> np.ndarray:
    """Angle of the bucket link (pivot to tip) to the digging plane's x axis [rad].

    It is theta_2 + theta_3 + theta_4 (DH angles) for a planar boom-arm-bucket; shape () or (N,).
    """
    qb, single = as_batch("q", q, machine.n)
    k = _planar_start(machine)
    phi = (qb[:, k:] + machine.theta_offset[k:]).sum(axis=1)
    return phi[0] if single else phi


@dataclass(frozen=True)
class IKResult:
    """Inverse kinematics outcome.

    Attributes
    ----------
    q : ndarray, shape (n,) or (N, n)
        Joint angles [rad] (NaN where no solution exists), wrapped into the joint limits when a
        2*pi shift can do it.
    success : bool or ndarray of bool, shape (N,)
    message : str or list of str
        "ok", or why the target cannot be reached.
    """

    q: np.ndarray
    success: np.ndarray | bool
    message: list[str] | str


BRANCHES = ("elbow-up", "elbow-down")


def _check_planar(machine: Machine) -> None:
    k = _planar_start(machine)
    if np.any(np.abs(np.sin(machine.alpha[k:])) > 1e-12):
        raise InputError(
            "inverse_kinematics needs a planar boom-arm-bucket (alpha = 0 or 180 deg for the last "
            f"three links); got alpha = {np.degrees(machine.alpha[k:]).tolist()} deg"
        )
    if k == 1 and abs(abs(machine.alpha[0]) - np.pi / 2) > 1e-12:
        raise InputError(
            "inverse_kinematics needs the swing link's alpha = +/-90 deg (vertical swing axis, "
            f"horizontal boom axis); got {np.degrees(machine.alpha[0])} deg"
        )
    if np.any(np.cos(machine.alpha[k:]) < 0):
        raise InputError("inverse_kinematics supports alpha = 0 for boom, arm and bucket links")


def _wrap_into(theta: float, lo: float, hi: float) -> float | None:
    """theta + 2 pi k inside [lo, hi], or None."""
    k = np.ceil((lo - theta) / (2 * np.pi))
    cand = theta + 2 * np.pi * k
    return float(cand) if cand <= hi + 1e-12 else None


def _planar_ik(machine, k, swing_angle, X, Y, phi, branch):
    """(q, "") or (q or None, reason) for a tip at (X, Y) in the digging plane."""
    a2, a3, a4 = machine.a[k:]
    wx, wy = X - a4 * np.cos(phi), Y - a4 * np.sin(phi)
    c3 = (wx * wx + wy * wy - a2 * a2 - a3 * a3) / (2 * a2 * a3)
    if abs(c3) > 1 + 1e-12:
        return None, (
            f"bucket pivot at {np.hypot(wx, wy):.4g} m from the boom joint is out of reach "
            f"[{abs(a2 - a3):.4g}, {a2 + a3:.4g}] m"
        )
    s3 = np.sqrt(max(0.0, 1 - c3 * c3)) * (-1 if branch == "elbow-up" else 1)
    t3 = np.arctan2(s3, min(1.0, max(-1.0, c3)))
    t2 = np.arctan2(wy, wx) - np.arctan2(a3 * s3, a2 + a3 * c3)
    theta = np.empty(machine.n)
    if k == 1:
        theta[0] = swing_angle
    theta[k], theta[k + 1], theta[k + 2] = t2, t3, phi - t2 - t3
    qr = theta - machine.theta_offset
    for j in range(machine.n):
        w = _wrap_into(qr[j], *machine.q_limits[j])
        if w is None:
            return qr, (
                f"{machine.joint_names[j]} angle {np.degrees(qr[j]) % 360:.3f} deg (mod 360) is "
                f"outside its limits {np.degrees(machine.q_limits[j]).round(3).tolist()} deg"
            )
        qr[j] = w
    return qr, ""


def _planar_ik_batch(machine, k, swing_angle, X, Y, phi, branch):
    """_planar_ik for many targets at once: (q (N, n), ok (N,)); rows not ok are left to
    _planar_ik, which tells why."""
    a2, a3, a4 = machine.a[k:]
    wx, wy = X - a4 * np.cos(phi), Y - a4 * np.sin(phi)
    c3 = (wx * wx + wy * wy - a2 * a2 - a3 * a3) / (2 * a2 * a3)
    ok = np.abs(c3) <= 1 + 1e-12
    s3 = np.sqrt(np.maximum(0.0, 1 - c3 * c3)) * (-1 if branch == "elbow-up" else 1)
    t3 = np.arctan2(s3, np.clip(c3, -1.0, 1.0))
    t2 = np.arctan2(wy, wx) - np.arctan2(a3 * s3, a2 + a3 * c3)
    theta = np.empty((X.size, machine.n))
    if k == 1:
        theta[:, 0] = swing_angle
    theta[:, k], theta[:, k + 1], theta[:, k + 2] = t2, t3, phi - t2 - t3
    qr = theta - machine.theta_offset
    lo, hi = machine.q_limits[:, 0], machine.q_limits[:, 1]
    qr = qr + 2 * np.pi * np.ceil((lo - qr) / (2 * np.pi))  # as _wrap_into
    ok &= np.all(qr <= hi + 1e-12, axis=1)
    return qr, ok


def inverse_kinematics(machine: Machine, tip, bucket_angle, branch: str = "elbow-up") -> IKResult:
    """Joint angles that put the bucket tip at `tip` with the bucket link at `bucket_angle`.

    Closed form: the swing (4-DOF) points the digging plane at the tip; the bucket pivot is
    ``tip - a_4 (cos phi, sin phi)`` in that plane; boom and arm solve the two-link triangle.

    Parameters
    ----------
    tip : array_like, shape (3,) or (N, 3)
        Bucket tip position in the base frame [m].
    bucket_angle : float or array_like, shape (N,)
        phi [rad], the bucket link's angle to the digging plane's x axis (see
        :func:`bucket_angle`).
    branch : {"elbow-up", "elbow-down"}
        "elbow-up" puts the boom-arm joint on the side where sin(theta_3) < 0 (the usual
        backhoe posture, as in Table I of the seed paper); "elbow-down" the other.

    Returns
    -------
    IKResult
        An unreachable target (too far, too near, off the plane, outside the joint limits) is
        reported with success False and the reason; it does not raise.
    """
    if branch not in BRANCHES:
        raise InputError(f"`branch` must be one of {BRANCHES}; got {branch!r}")
    _check_planar(machine)
    p, single = as_batch("tip", tip, 3)
    phi = np.broadcast_to(np.asarray(bucket_angle, dtype=float), (p.shape[0],))
    if not np.all(np.isfinite(phi)):
        raise InputError(f"`bucket_angle` must be finite; got {bucket_angle}")
    n, k = machine.n, _planar_start(machine)
    zc = float(np.sum(machine.d[k:]))  # the planar links' offset along z of the digging plane
    q = np.full((p.shape[0], n), np.nan)
    ok = np.zeros(p.shape[0], dtype=bool)
    # every target at once on its first candidate (the tip ahead of the swing axis); the rows
    # this does not solve go through the case analysis below, one by one
    x, y, z = p.T
    if k == 1:
        sa = np.sign(np.sin(machine.alpha[0]))
        lateral = -sa * zc
        rad2 = x * x + y * y
        inside = rad2 < lateral**2
        root = np.sqrt(np.where(inside, lateral**2, rad2) - lateral**2)
        swing = np.arctan2(y, x) - np.arctan2(lateral, root)
        qb, okb = _planar_ik_batch(
            machine, k, swing, root - machine.a[0], sa * (z - machine.d[0]), phi, branch
        )
        okb &= ~inside
    else:
        qb, okb = _planar_ik_batch(machine, k, None, x, y, phi, branch)
        okb &= np.abs(z - zc) <= 1e-9 * max(1.0, abs(zc))
    q[okb], ok[okb] = qb[okb], True
    msgs = []
    for r in range(p.shape[0]):
        if ok[r]:
            msgs.append("ok")
            continue
        x, y, z = p[r]
        if k == 1:
            # the tip's radius fixes the swing up to a half turn: try the tip ahead of the swing
            # axis first, then behind it (a boom raised past vertical)
            sa = np.sign(np.sin(machine.alpha[0]))
            a1, d1 = machine.a[0], machine.d[0]
            Y = sa * (z - d1)
            rad2 = x * x + y * y
            lateral = -sa * zc
            if rad2 < lateral**2:
                msgs.append(f"tip at radius {np.sqrt(rad2):.4g} m lies inside the swing offset")
                continue
            root = np.sqrt(rad2 - lateral**2)
            candidates = [
                (np.arctan2(y, x) - np.arctan2(lateral, fwd), fwd - a1, Y) for fwd in (root, -root)
            ]
        else:
            if abs(z - zc) > 1e-9 * max(1.0, abs(zc)):
                msgs.append(f"tip z = {z:.6g} m is off the digging plane z = {zc:.6g} m")
                continue
            candidates = [(None, x, y)]
        first_why = None
        for swing_angle, X, Y in candidates:
            qr, why = _planar_ik(machine, k, swing_angle, X, Y, phi[r], branch)
            if not why:
                q[r], ok[r] = qr, True
                break
            first_why = first_why or why
            if qr is not None and np.all(np.isnan(q[r])):
                q[r] = qr
        msgs.append("ok" if ok[r] else first_why)
    if single:
        return IKResult(q=q[0], success=bool(ok[0]), message=msgs[0])
    return IKResult(q=q, success=ok, message=msgs)
