"""Inverse kinematics of the boom, arm and bucket (and swing): closed form, both elbow branches."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from backhoe.batching import MAX_MAGNITUDE, as_batch
from backhoe.errors import InputError, short_repr
from backhoe.kinematics.chain import planar_start
from backhoe.model.machine import Machine

__all__ = ["inverse_kinematics", "IKResult", "BRANCHES"]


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
    k = planar_start(machine)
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


def _bucket_angles(bucket_angle, N: int) -> np.ndarray:
    """`bucket_angle` as (N,) finite angles [rad]: a scalar, or one per tip."""
    try:
        vals = np.atleast_1d(np.asarray(bucket_angle))
        if bucket_angle is None or vals.dtype.kind not in "iuf":
            raise TypeError
        phi = np.broadcast_to(vals.astype(float).ravel(), (N,)) if vals.ndim == 1 else None
    except (TypeError, ValueError):
        phi = None
    if phi is None:
        raise InputError(
            f"`bucket_angle` must be a real number or one per tip, shape ({N},) [rad]; got "
            f"{short_repr(bucket_angle)}"
        )
    bad = ~np.isfinite(phi) | (np.abs(phi) > MAX_MAGNITUDE)
    if bad.any():
        raise InputError(
            f"`bucket_angle` must be finite and within +-{MAX_MAGNITUDE:g} rad; got {phi[bad][0]}"
        )
    return phi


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


def inverse_kinematics(
    machine: Machine, tip, bucket_angle, *, branch: str = "elbow-up"
) -> IKResult:
    """Joint angles that put the bucket tip at `tip` with the bucket link at `bucket_angle`.

    Closed form: the swing (4-DOF) points the digging plane at the tip; the bucket pivot is
    ``tip - a_4 (cos phi, sin phi)`` in that plane; boom and arm solve the two-link triangle.

    Parameters
    ----------
    machine : Machine
        The machine (:func:`backhoe.load_machine`).
    tip : array_like, shape (3,) or (N, 3)
        Bucket tip position in the base frame [m].
    bucket_angle : float or array_like, shape () or (N,)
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
        raise InputError(f"`branch` must be one of {BRANCHES}; got {short_repr(branch)}")
    _check_planar(machine)
    p, single = as_batch("tip", tip, 3)
    phi = _bucket_angles(bucket_angle, p.shape[0])
    n, k = machine.n, planar_start(machine)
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
