"""Cylinder and four-bar kinematics in the digging plane, vectorized over N poses.

Each cylinder drives one joint and its length depends on that joint alone, so every quantity
is computed in the frame of the joint's parent body (base for the boom joint, boom for the
arm joint, arm for the bucket joint), where the joint axis is the origin:

* a point p on the moving body (given in that body's DH frame, at the distal end of the link of
  length a) sits at ``R(theta) (p + (a, 0))``; per unit joint rate its velocity is that vector
  turned +90 deg and its acceleration its negative (no angular acceleration);
* the bucket cylinder's rod end is the four-bar joint K: the side link turns about A (on the
  arm), the connecting link joins K to the bucket pin C; K's velocity and acceleration follow
  from differentiating |K - A| = const and |K - C| = const.

For a cylinder with ends P (moving) and F (fixed), ``e = (P - F)/s``::

    ds/dtheta   = e . v
    d2s/dtheta2 = (|v|^2 - (e . v)^2) / s + e . acc
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "cylinder_kinematics",
    "cylinder_kinematics_one",
    "four_bar_joint",
    "thetas_from_lengths",
    "cylinder_constants",
]


def _perp(v):
    return np.stack([-v[..., 1], v[..., 0]], -1)


def _rot(theta, w):
    """R(theta) w for theta (N,), w (2,) -> (N, 2)."""
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([c * w[0] - s * w[1], s * w[0] + c * w[1]], -1)


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def circle_intersection(p0, r0, p1, r1, sign):
    """Point at distance r0 from p0 and r1 from p1 with sign(cross(p1 - p0, x - p0)) = sign.

    p0, p1: (..., 2); r0, r1: scalars or (...); returns (..., 2) with NaN where none exists.
    """
    d_vec = p1 - p0
    d = np.linalg.norm(d_vec, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        a = (r0 * r0 - r1 * r1 + d * d) / (2 * d)
        h2 = r0 * r0 - a * a
        h = np.where(h2 >= -1e-12 * r0 * r0, np.sqrt(np.clip(h2, 0.0, None)), np.nan)
        u = d_vec / d[..., None]
    return p0 + a[..., None] * u + (sign * h)[..., None] * _perp(u)


def _moving_point(point, link_length):
    return np.asarray(point, dtype=float) + np.array([link_length, 0.0])


def four_bar_joint(machine, theta4):
    """K, its velocity and acceleration per unit bucket rate, and C, in the arm frame.

    Returns (K, Kd, Kdd, C), each (N, 2) [m, m/rad, m/rad^2]; NaN where it cannot assemble.
    """
    fb = machine.hydraulics.linkage
    a4 = machine.a[-1]
    C = _rot(theta4, _moving_point(fb.bucket_pin, a4))
    Cd, Cdd = _perp(C), -C
    A = np.broadcast_to(fb.side_pivot, C.shape)
    K = circle_intersection(A, fb.side_length, C, fb.connecting_length, fb.assembly)
    # (K - A) . Kd = 0 and (K - C) . (Kd - Cd) = 0
    r1, r2 = K - A, K - C
    det = _cross(r1, r2)
    rhs2 = _dot(r2, Cd)
    with np.errstate(invalid="ignore", divide="ignore"):
        Kd = np.stack([-r1[..., 1] * rhs2, r1[..., 0] * rhs2], -1) / det[..., None]
        # |Kd|^2 + (K - A) . Kdd = 0 and |Kd - Cd|^2 + (K - C) . (Kdd - Cdd) = 0
        b1 = -_dot(Kd, Kd)
        rel = Kd - Cd
        b2 = -_dot(rel, rel) + _dot(r2, Cdd)
        Kdd = np.stack([r2[..., 1] * b1 - r1[..., 1] * b2, -r2[..., 0] * b1 + r1[..., 0] * b2], -1)
        Kdd = Kdd / det[..., None]
    return K, Kd, Kdd, C


def _planar_theta(machine, q):
    k = machine.n - 3
    return q[:, k:] + machine.theta_offset[k:]


def _ends(machine, j, theta):
    """(P, v, acc, F) of cylinder j in its parent frame; theta (N,) the driven joint's DH angle."""
    cyl = machine.hydraulics.cylinders[j]
    k = machine.n - 3
    parent, child = ("base", "boom", "arm")[j], ("boom", "arm", "bucket")[j]
    if j < 2:
        a = machine.a[k + j]
        ends = {cyl.cap_body: cyl.cap_point, cyl.rod_body: cyl.rod_point}
        P = _rot(theta, _moving_point(ends[child], a))
        F = np.broadcast_to(np.asarray(ends[parent], dtype=float), P.shape)
        return P, _perp(P), -P, F
    K, Kd, Kdd, _ = four_bar_joint(machine, theta)
    fixed = cyl.cap_point if cyl.cap_body == "arm" else cyl.rod_point
    return K, Kd, Kdd, np.broadcast_to(np.asarray(fixed, dtype=float), K.shape)


def cylinder_kinematics(machine, q):
    """Lengths s, ds/dtheta and d2s/dtheta2 of (boom, arm, bucket), each (N, 3).

    q : (N, n) joint angles [rad]. NaN where the four-bar cannot assemble.
    """
    theta = _planar_theta(machine, q)
    N = q.shape[0]
    s, ds, dds = (np.empty((N, 3)) for _ in range(3))
    for j in range(3):
        P, v, acc, F = _ends(machine, j, theta[:, j])
        r = P - F
        s[:, j] = np.linalg.norm(r, axis=-1)
        e = r / s[:, j, None]
        ds[:, j] = _dot(e, v)
        dds[:, j] = (_dot(v, v) - ds[:, j] ** 2) / s[:, j] + _dot(e, acc)
    return s, ds, dds


def _four_bar_one(geo, c, s):
    """four_bar_joint on floats: K, Kd, Kdd (x, y each) in the arm frame at the bucket joint's
    cos and sin; the same operations in the same order (NaN where it cannot assemble)."""
    (w0, w1, sign, _), (ax, ay, ls, lc) = geo[2], geo[3]
    cx, cy = c * w0 - s * w1, s * w0 + c * w1
    cdx, cdy = -cy, cx  # Cd = perp(C); Cdd = -C
    ux, uy = cx - ax, cy - ay  # circle_intersection(A, ls, C, lc, sign)
    d = math.sqrt(ux * ux + uy * uy)
    a = (ls * ls - lc * lc + d * d) / (2 * d)
    h2 = ls * ls - a * a
    h = math.sqrt(max(h2, 0.0)) if h2 >= -1e-12 * ls * ls else math.nan
    ux, uy = ux / d, uy / d
    sh = sign * h
    kx, ky = ax + a * ux + sh * -uy, ay + a * uy + sh * ux
    r1x, r1y, r2x, r2y = kx - ax, ky - ay, kx - cx, ky - cy
    det = r1x * r2y - r1y * r2x
    rhs2 = r2x * cdx + r2y * cdy
    kdx, kdy = -r1y * rhs2 / det, r1x * rhs2 / det
    b1 = -(kdx * kdx + kdy * kdy)
    rx, ry = kdx - cdx, kdy - cdy
    b2 = -(rx * rx + ry * ry) + (r2x * -cx + r2y * -cy)
    kddx, kddy = (r2y * b1 - r1y * b2) / det, (-r2x * b1 + r1x * b2) / det
    return kx, ky, kdx, kdy, kddx, kddy


def cylinder_kinematics_one(geo, theta):
    """cylinder_kinematics of one pose on floats (no numpy arrays: a caller's own loop).

    geo : ``cylinder_constants(machine).tolist()``; theta : the three planar joints' DH angles
    [rad] (q + theta_offset). Returns (s, ds, dds), each a list of 3 floats (boom, arm, bucket)
    [m, m/rad, m/rad^2], NaN where the four-bar cannot assemble: the numbers of
    :func:`cylinder_kinematics` bit for bit (the same operations in the same order, numpy's
    cos and sin). A zero distance raises ZeroDivisionError (numpy's path gives inf or NaN there).
    """
    s, ds, dds = [], [], []
    for j in range(3):
        c, sn = float(np.cos(theta[j])), float(np.sin(theta[j]))
        if j < 2:
            w0, w1, fx, fy = geo[j]
            px, py = c * w0 - sn * w1, sn * w0 + c * w1
            vx, vy, ax, ay = -py, px, -px, -py
        else:
            px, py, vx, vy, ax, ay = _four_bar_one(geo, c, sn)
            fx, fy = geo[2][3], geo[4][0]
        rx, ry = px - fx, py - fy
        L = math.sqrt(rx * rx + ry * ry)
        ex, ey = rx / L, ry / L
        d1 = ex * vx + ey * vy
        s.append(L)
        ds.append(d1)
        dds.append(((vx * vx + vy * vy) - d1 * d1) / L + (ex * ax + ey * ay))
    return s, ds, dds


def thetas_from_lengths(machine, j, s):
    """All DH angles of joint j (mod 2 pi) that give cylinder j the length s.

    s : (N,) [m]. Returns (N, m) candidate angles (NaN where a candidate does not exist): m = 2
    for boom and arm (law of cosines), m = 4 for the bucket (two four-bar joints K for the
    cylinder, two bucket pins C for each), filtered to the file's assembly side.
    """
    cyl = machine.hydraulics.cylinders[j]
    k = machine.n - 3
    parent, child = ("base", "boom", "arm")[j], ("boom", "arm", "bucket")[j]
    s = np.asarray(s, dtype=float)
    if j < 2:
        ends = {cyl.cap_body: cyl.cap_point, cyl.rod_body: cyl.rod_point}
        w = _moving_point(ends[child], machine.a[k + j])
        F = np.asarray(ends[parent], dtype=float)
        rw, rf = np.hypot(*w), np.hypot(*F)
        with np.errstate(invalid="ignore"):
            c = (rw * rw + rf * rf - s * s) / (2 * rw * rf)
            ang = np.where(np.abs(c) <= 1 + 1e-12, np.arccos(np.clip(c, -1, 1)), np.nan)
        base = np.arctan2(F[1], F[0]) - np.arctan2(w[1], w[0])
        return np.stack([base + ang, base - ang], -1)
    fb = machine.hydraulics.linkage
    fixed = np.asarray(cyl.cap_point if cyl.cap_body == "arm" else cyl.rod_point, dtype=float)
    wc = _moving_point(fb.bucket_pin, machine.a[-1])
    rc = np.hypot(*wc)
    A = np.broadcast_to(fb.side_pivot, s.shape + (2,))
    D = np.broadcast_to(fixed, s.shape + (2,))
    pivot = np.zeros(s.shape + (2,))  # the bucket joint axis, origin of the arm frame
    out = []
    for sk in (1.0, -1.0):
        K = circle_intersection(A, fb.side_length, D, s, sk)
        for sc in (1.0, -1.0):
            C = circle_intersection(pivot, rc, K, fb.connecting_length, sc)
            th = np.arctan2(C[..., 1], C[..., 0]) - np.arctan2(wc[1], wc[0])
            side = np.sign(_cross(C - A, K - A))
            out.append(np.where(side == fb.assembly, th, np.nan))
    return np.stack(out, -1)


def cylinder_constants(machine) -> np.ndarray:
    """The constants of the cylinder kinematics packed for compiled code, shape (5, 4) [m; the
    four-bar's assembly sign]: rows 0-1 the boom and arm cylinders' moving end in the child's
    DH frame shifted by the child's a (as :func:`_moving_point`) and their fixed end; row 2 the
    bucket pin shifted likewise, the assembly sign and the x of the bucket cylinder's end on
    the arm; row 3 the side link's pivot A (x, y), the side and connecting link lengths; row 4
    the y of the bucket cylinder's end on the arm (the layout of
    :func:`backhoe.sim.kernel.arms.geometry`)."""
    hyd = machine.hydraulics
    k = machine.n - 3
    geo = np.zeros((5, 4))
    for j, (parent, child) in enumerate((("base", "boom"), ("boom", "arm"))):
        cyl = hyd.cylinders[j]
        ends = {cyl.cap_body: cyl.cap_point, cyl.rod_body: cyl.rod_point}
        geo[j, :2] = _moving_point(ends[child], machine.a[k + j])
        geo[j, 2:] = ends[parent]
    fb = hyd.linkage
    cyl = hyd.cylinders[2]
    fixed = cyl.cap_point if cyl.cap_body == "arm" else cyl.rod_point
    geo[2, :2] = _moving_point(fb.bucket_pin, machine.a[-1])
    geo[2, 2], geo[2, 3], geo[4, 0] = fb.assembly, fixed[0], fixed[1]
    geo[3] = [fb.side_pivot[0], fb.side_pivot[1], fb.side_length, fb.connecting_length]
    return geo
