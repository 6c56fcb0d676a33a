"""The seed paper's cylinder equations (23)-(32), typed in as printed, and their geometry.

Section VIII-B of the seed paper gives the joint rates and accelerations of boom (theta_2), arm
(theta_3) and bucket (theta_4) from the cylinder velocities V and accelerations alpha, through
triangles with vertices A1..A12 and angles gamma, delta, epsilon, zeta. The functions ``eq23`` ..
``eq32`` are those equations exactly as printed (the errata are kept: see the ``*_corrected``
functions and docs/paper.md, section 6); :func:`paper_geometry` gives the quantities they use
for any machine with hydraulics, so they can be compared with the general mapping of
:mod:`backhoe.hydraulics.api` (``qd = sd / (ds/dq)``).

Identification with our geometry (all points in the digging plane, in the parent body's DH frame
of the joint concerned; the joint axis is that frame's origin):

* eq. (23)/(24), boom: A1 = boom pivot (origin of the base frame); A5 = the boom cylinder's pin on
  the base, A6 its pin on the boom (the equations are symmetric in A5, A6); A5A6 = cylinder
  length s. ``pi - gamma1 - gamma2 - theta2`` is the triangle angle at A1 between A1->A6 and
  A1->A5, taken signed so that its derivative with respect to theta_2 is -1 (it is
  ``arg(A5) - arg(A6)`` mod 2 pi); only the sum gamma1 + gamma2 is fixed by the equations.
* eq. (25)/(26), arm: the same with A2 = arm pivot (origin of the boom frame), A7 = arm cylinder
  pin on the boom, A8 = its pin on the arm, ``3 pi - delta1 - delta2 - theta3`` the angle at A2.
* eqs. (27)-(32), bucket, in the arm frame: A3 = bucket pivot O3 = (0, 0), A9 = the bucket
  cylinder's base D on the arm, A10 = the four-bar joint K (the cylinder's rod end), A11 = the
  bucket pin C, A12 = the side-link pivot A. With sigma = +1 when the quadrilateral
  A12-A3-A11-A10 (A, O3, C, K) runs counter-clockwise, -1 otherwise, its interior angles are
  zeta1 (at A12, between A12->A3 and A12->A10), zeta2 (at A11, between A11->A3 and A11->A10),
  zeta3 (at A10, between A10->A12 and A10->A11) and, at A3, ``sigma (arg A - arg C)``; so
  ``theta4 = sigma (zeta1 + zeta2 + zeta3) + const`` (eq. (29) with zeta = zeta3).
  ``2 pi - eps1 - zeta1`` is the angle at A12 of the triangle A9-A12-A10, from A12->A10 to
  A12->A9 in the sense sigma (its derivative is -zeta1'); eps1 is the fixed angle from A12->A9
  to A12->A3 in that sense.

Angles are in rad, lengths in m, V in m/s, alpha in m/s^2; every function broadcasts numpy arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from backhoe.batching import as_batch
from backhoe.hydraulics.geometry import _cross, _moving_point, _planar_theta, _rot, four_bar_joint

__all__ = [
    "eq23_boom_rate",
    "eq24_boom_acceleration",
    "eq24_boom_acceleration_corrected",
    "eq25_arm_rate",
    "eq26_arm_acceleration",
    "eq26_arm_acceleration_corrected",
    "eq27_zeta1_rate",
    "eq28_zeta1_acceleration",
    "eq28_zeta1_acceleration_corrected",
    "eq30_zeta2_rate",
    "eq31_bucket_rate",
    "eq32_bucket_acceleration",
    "eq32_bucket_acceleration_corrected",
    "zeta3_rate_closed",
    "PinTriangle",
    "BucketLinkage",
    "PaperGeometry",
    "LinkageRates",
    "pin_triangle",
    "bucket_linkage",
    "paper_geometry",
    "linkage_rates",
]

TWO_PI = 2 * np.pi


# --- the printed equations ------------------------------------------------------------------


def _pin_rate(V, s, r1, r2, angle):
    return V * s / (-r1 * r2 * np.sin(angle))


def _pin_acceleration_printed(alpha, V, rate, s, r1, r2, angle):
    c, si = np.cos(angle), np.sin(angle)
    return s / (r1 * r2) * (c * rate * V - si * alpha) / si**2


def _pin_acceleration_corrected(alpha, V, rate, s, r1, r2, angle):
    # d/dt of rate = -V s / (r1 r2 sin(angle)) with d(angle)/dt = -rate and ds/dt = V
    c, si = np.cos(angle), np.sin(angle)
    return -(s / (r1 * r2)) * (c * rate * V + si * alpha) / si**2 - V**2 / (r1 * r2 * si)


def eq23_boom_rate(V, a5a6, a1a5, a1a6, angle):
    """Eq. (23): theta_2' = V_A5A6 (A5A6) / (-(A1A5)(A1A6) sin(pi - gamma1 - gamma2 - theta2)).

    V: boom cylinder velocity ds/dt [m/s]; a5a6: its length s [m]; a1a5, a1a6: distances from the
    boom pivot A1 (base-frame origin) to the cylinder's base pin A5 and boom pin A6 [m]; angle:
    ``pi - gamma1 - gamma2 - theta2``, the angle at A1 from A1->A6 to A1->A5 (d/dtheta2 = -1),
    :attr:`PinTriangle.angle`. Agrees with the general mapping.
    """
    return _pin_rate(V, a5a6, a1a5, a1a6, angle)


def eq24_boom_acceleration(alpha, V, theta2_dot, a5a6, a1a5, a1a6, angle):
    """Eq. (24) as printed: theta_2'' = (A5A6)/((A1A5)(A1A6)) {cos(.) theta_2' V - sin(.) alpha}
    / sin^2(.), with (.) = pi - gamma1 - gamma2 - theta2.

    alpha: boom cylinder acceleration d2s/dt2 [m/s^2]; theta2_dot from eq. (23); the rest as in
    :func:`eq23_boom_rate`. **Erratum**: this is not the time derivative of eq. (23): the sign of
    the cos term is flipped and the V^2 term of d(V s)/dt is missing; see
    :func:`eq24_boom_acceleration_corrected`.
    """
    return _pin_acceleration_printed(alpha, V, theta2_dot, a5a6, a1a5, a1a6, angle)


def eq24_boom_acceleration_corrected(alpha, V, theta2_dot, a5a6, a1a5, a1a6, angle):
    """The time derivative of eq. (23) (what eq. (24) should be)::

        theta_2'' = -(A5A6)/((A1A5)(A1A6)) {cos(.) theta_2' V + sin(.) alpha} / sin^2(.)
                    - V^2 / ((A1A5)(A1A6) sin(.))

    Arguments as in :func:`eq24_boom_acceleration`.
    """
    return _pin_acceleration_corrected(alpha, V, theta2_dot, a5a6, a1a5, a1a6, angle)


def eq25_arm_rate(V, a7a8, a2a7, a2a8, angle):
    """Eq. (25): theta_3' = v_A7A8 (A7A8) / (-(A2A7)(A2A8) sin(3 pi - delta1 - delta2 - theta3)).

    V: arm cylinder velocity [m/s]; a7a8: its length [m]; a2a7, a2a8: distances from the arm pivot
    A2 (boom-frame origin) to the cylinder's pin A7 on the boom and A8 on the arm [m]; angle:
    ``3 pi - delta1 - delta2 - theta3``, the angle at A2 from A2->A8 to A2->A7 (d/dtheta3 = -1).
    Agrees with the general mapping.
    """
    return _pin_rate(V, a7a8, a2a7, a2a8, angle)


def eq26_arm_acceleration(alpha, V, theta3_dot, a7a8, a2a7, a2a8, angle):
    """Eq. (26) as printed: theta_3'' = (A7A8)/((A2A7)(A2A8)) {cos(.) theta_3' V - sin(.) alpha}
    / sin^2(.), with (.) = 3 pi - delta1 - delta2 - theta3.

    **Erratum**, as eq. (24): cos-term sign flipped, V^2 term missing; see
    :func:`eq26_arm_acceleration_corrected`.
    """
    return _pin_acceleration_printed(alpha, V, theta3_dot, a7a8, a2a7, a2a8, angle)


def eq26_arm_acceleration_corrected(alpha, V, theta3_dot, a7a8, a2a7, a2a8, angle):
    """The time derivative of eq. (25)::

    theta_3'' = -(A7A8)/((A2A7)(A2A8)) {cos(.) theta_3' V + sin(.) alpha} / sin^2(.)
                - V^2 / ((A2A7)(A2A8) sin(.))
    """
    return _pin_acceleration_corrected(alpha, V, theta3_dot, a7a8, a2a7, a2a8, angle)


def eq27_zeta1_rate(V, a9a10, a9a12, a10a12, angle):
    """Eq. (27): zeta_1' = V_A9A10 (A9A10) / (-(A9A12)(A10A12) sin(2 pi - eps1 - zeta1)).

    V: bucket cylinder velocity [m/s]; a9a10: its length |K - D| [m]; a9a12 = |D - A| (cylinder
    base to side-link pivot), a10a12 = |K - A| (side-link length) [m]; angle: ``2 pi - eps1 -
    zeta1``, the angle at A12 of triangle A9-A12-A10 (:attr:`BucketLinkage.angle`). Agrees with
    the geometric rate of zeta1.
    """
    return _pin_rate(V, a9a10, a9a12, a10a12, angle)


def eq28_zeta1_acceleration(alpha, V, zeta1_dot, a9a10, a9a12, a10a12, angle):
    """Eq. (28) as printed: zeta_1'' = -(A9A10)/((A9A12)(A10A12)) {cos(.) zeta_1' V - sin(.)
    alpha} / sin^2(.), with (.) = 2 pi - eps1 - zeta1.

    **Erratum**: not the time derivative of eq. (27): the sign of the alpha term is flipped (eq.
    (24) flips the cos term instead; the two differ by their overall sign) and the V^2 term is
    missing; see :func:`eq28_zeta1_acceleration_corrected`.
    """
    return -_pin_acceleration_printed(alpha, V, zeta1_dot, a9a10, a9a12, a10a12, angle)


def eq28_zeta1_acceleration_corrected(alpha, V, zeta1_dot, a9a10, a9a12, a10a12, angle):
    """The time derivative of eq. (27)::

    zeta_1'' = -(A9A10)/((A9A12)(A10A12)) {cos(.) zeta_1' V + sin(.) alpha} / sin^2(.)
               - V^2 / ((A9A12)(A10A12) sin(.))
    """
    return _pin_acceleration_corrected(alpha, V, zeta1_dot, a9a10, a9a12, a10a12, angle)


def _ratio(a3a12, a10a12, a3a11, a10a11):
    return a3a12 * a10a12 / (a3a11 * a10a11)


def eq30_zeta2_rate(zeta1_dot, zeta1, zeta2, a3a12, a10a12, a3a11, a10a11):
    """Eq. (30): zeta_2' = [(A3A12)(A10A12) sin zeta1 / ((A3A11)(A10A11) sin zeta2)] zeta_1'.

    From the two law-of-cosines expressions of the diagonal A3A10 (|K - O3|). a3a12 = |A| (bucket
    pivot to side-link pivot), a10a12 = side-link length, a3a11 = |C| (bucket pivot to bucket pin),
    a10a11 = connecting-link length [m]; zeta1, zeta2 the interior angles at A12 (A) and A11 (C).
    Agrees with the geometric rate of zeta2.
    """
    return _ratio(a3a12, a10a12, a3a11, a10a11) * np.sin(zeta1) / np.sin(zeta2) * zeta1_dot


def eq31_bucket_rate(zeta1_dot, zeta3_dot, zeta1, zeta2, a3a12, a10a12, a3a11, a10a11):
    """Eq. (31): theta_4' = zeta_1' [1 + (A3A12)(A10A12) sin zeta1 / ((A3A11)(A10A11) sin zeta2)]
    + zeta_3'.

    Eq. (30) substituted into eq. (29), zeta1' + zeta2' = theta4' - zeta3'. Holds (for sigma = +1,
    a counter-clockwise A12-A3-A11-A10; else theta_4' is its negative) with zeta3 the interior
    angle at A10 (K) between the side link and the connecting link. The paper never gives
    zeta_3' in terms of V; :func:`zeta3_rate_closed` does.
    """
    r = _ratio(a3a12, a10a12, a3a11, a10a11)
    return zeta1_dot * (1 + r * np.sin(zeta1) / np.sin(zeta2)) + zeta3_dot


def eq32_bucket_acceleration(
    zeta1_dot, zeta2_dot, zeta1_ddot, zeta3_ddot, zeta1, zeta2, a3a12, a10a12, a3a11, a10a11
):
    """Eq. (32) as printed::

        theta_4'' = zeta_1' [R {sin z2 cos z1 zeta_1' - cos z1 sin z2 zeta_2'} / sin^2 z2]
                    + zeta_1'' [1 + R sin z1 / sin z2] + zeta_3'',
        R = (A3A12)(A10A12) / ((A3A11)(A10A11)).

    **Erratum**: the quotient rule gives ``sin z2 cos z1 zeta_1' - sin z1 cos z2 zeta_2'`` (see
    :func:`eq32_bucket_acceleration_corrected`).
    """
    r = _ratio(a3a12, a10a12, a3a11, a10a11)
    s1, c1, s2 = np.sin(zeta1), np.cos(zeta1), np.sin(zeta2)
    num = s2 * c1 * zeta1_dot - c1 * s2 * zeta2_dot
    return zeta1_dot * (r * num / s2**2) + zeta1_ddot * (1 + r * s1 / s2) + zeta3_ddot


def eq32_bucket_acceleration_corrected(
    zeta1_dot, zeta2_dot, zeta1_ddot, zeta3_ddot, zeta1, zeta2, a3a12, a10a12, a3a11, a10a11
):
    """The time derivative of eq. (31): eq. (32) with the numerator
    ``sin z2 cos z1 zeta_1' - sin z1 cos z2 zeta_2'``."""
    r = _ratio(a3a12, a10a12, a3a11, a10a11)
    s1, c1, s2, c2 = np.sin(zeta1), np.cos(zeta1), np.sin(zeta2), np.cos(zeta2)
    num = s2 * c1 * zeta1_dot - s1 * c2 * zeta2_dot
    return zeta1_dot * (r * num / s2**2) + zeta1_ddot * (1 + r * s1 / s2) + zeta3_ddot


def zeta3_rate_closed(zeta1_dot, zeta2_dot, zeta1, beta1, beta2, a3a10, a3a12, a10a12, a3a11):
    """zeta_3' in terms of zeta_1' (so of V, through eq. (27)); not in the paper.

    The diagonal A3A10 = d = |K - O3| splits the interior angle at A3 into beta1 (triangle
    A12-A3-A10) and beta2 (triangle A11-A3-A10). From d d' = (A3A12)(A10A12) sin(zeta1) zeta1' and
    the law of cosines in each triangle,
    ``beta_i' = d' ((A3 X) cos beta_i - d) / ((A3 X) d sin beta_i)`` with X = A12, A11; the
    quadrilateral's angle sum gives ``zeta3' = -(zeta1' + zeta2') - (beta1' + beta2')``, and so
    ``theta4' = sigma (zeta1' + zeta2' + zeta3') = -sigma (beta1' + beta2')``. zeta2_dot from
    eq. (30); a3a10 = d, beta1, beta2 from :class:`BucketLinkage`. Assumes the diagonal is inside
    the quadrilateral (convex, or concave only at A3 or A10).
    """
    d = a3a10
    d_dot = a3a12 * a10a12 * np.sin(zeta1) * zeta1_dot / d
    b1 = d_dot * (a3a12 * np.cos(beta1) - d) / (a3a12 * d * np.sin(beta1))
    b2 = d_dot * (a3a11 * np.cos(beta2) - d) / (a3a11 * d * np.sin(beta2))
    return -(zeta1_dot + zeta2_dot) - (b1 + b2)


# --- geometry -------------------------------------------------------------------------------


@dataclass(frozen=True)
class PinTriangle:
    """Triangle pivot - fixed pin - moving pin of the boom (eqs. (23)/(24)) or arm ((25)/(26)).

    length : (N,) cylinder length A5A6 / A7A8 [m].
    pivot_fixed, pivot_moving : float, A1A5 / A2A7 and A1A6 / A2A8 [m].
    angle : (N,) the printed ``pi - gamma1 - gamma2 - theta2`` / ``3 pi - delta1 - delta2 -
        theta3``: from pivot->moving pin to pivot->fixed pin, in [0, 2 pi) [rad].
    angle_sum : float, gamma1 + gamma2 / delta1 + delta2 (mod 2 pi), with theta the DH angle [rad].
    """

    length: np.ndarray
    pivot_fixed: float
    pivot_moving: float
    angle: np.ndarray
    angle_sum: float


@dataclass(frozen=True)
class BucketLinkage:
    """The bucket four-bar and cylinder triangle of eqs. (27)-(32), in the arm frame.

    a9a10 : (N,) bucket cylinder length |K - D| [m]; a9a12 = |D - A|, a10a12 = |K - A| (side
    link), a3a12 = |A|, a3a11 = |C|, a10a11 = |K - C| (connecting link) [m], floats.
    angle : (N,) ``2 pi - eps1 - zeta1``, in [0, 2 pi); eps1 : float [rad].
    zeta1, zeta2, zeta3 : (N,) interior angles at A12 (A), A11 (C), A10 (K) [rad].
    sigma : float, +1 when A12-A3-A11-A10 runs counter-clockwise, -1 otherwise.
    a3a10 : (N,) the diagonal |K| [m]; beta1, beta2 : (N,) the angles at A3 of the triangles
    A12-A3-A10 and A11-A3-A10 (unsigned) [rad].
    """

    a9a10: np.ndarray
    a9a12: float
    a10a12: float
    a3a12: float
    a3a11: float
    a10a11: float
    angle: np.ndarray
    eps1: float
    zeta1: np.ndarray
    zeta2: np.ndarray
    zeta3: np.ndarray
    sigma: float
    a3a10: np.ndarray
    beta1: np.ndarray
    beta2: np.ndarray

    def lengths(self) -> dict:
        """The four lengths of eqs. (30)-(32) as keyword arguments."""
        return dict(a3a12=self.a3a12, a10a12=self.a10a12, a3a11=self.a3a11, a10a11=self.a10a11)


@dataclass(frozen=True)
class PaperGeometry:
    boom: PinTriangle
    arm: PinTriangle
    bucket: BucketLinkage


def _arg(v):
    return np.arctan2(v[..., 1], v[..., 0])


def _angle_between(u, w):
    """Unsigned angle between vectors u and w [rad], in [0, pi]."""
    return np.abs(np.arctan2(_cross(u, w), np.einsum("...i,...i->...", u, w)))


def _poses(machine, q):
    machine.require_hydraulics()
    q_, _ = as_batch("q", q, machine.n)
    return _planar_theta(machine, q_)


def pin_triangle(machine, j, q) -> PinTriangle:
    """Quantities of eq. (23) (j = 0, boom) or eq. (25) (j = 1, arm) at poses q ((n,) or (N, n))."""
    theta = _poses(machine, q)[:, j]
    cyl = machine.hydraulics.cylinders[j]
    k = machine.n - 3
    parent, child = ("base", "boom")[j], ("boom", "arm")[j]
    ends = {cyl.cap_body: cyl.cap_point, cyl.rod_body: cyl.rod_point}
    w = _moving_point(ends[child], machine.a[k + j])
    F = np.asarray(ends[parent], dtype=float)
    P = _rot(theta, w)
    const = _arg(F) - _arg(w)
    return PinTriangle(
        length=np.linalg.norm(P - F, axis=-1),
        pivot_fixed=float(np.hypot(*F)),
        pivot_moving=float(np.hypot(*w)),
        angle=np.mod(const - theta, TWO_PI),
        angle_sum=float(np.mod(np.pi - const, TWO_PI)),
    )


def bucket_linkage(machine, q) -> BucketLinkage:
    """Quantities of eqs. (27)-(32) at poses q ((n,) or (N, n)); NaN where it cannot assemble."""
    theta4 = _poses(machine, q)[:, 2]
    hyd = machine.hydraulics
    fb, cyl = hyd.linkage, hyd.cylinders[2]
    K, _, _, C = four_bar_joint(machine, theta4)
    A = np.asarray(fb.side_pivot, dtype=float)
    D = np.asarray(cyl.cap_point if cyl.cap_body == "arm" else cyl.rod_point, dtype=float)
    origin = np.zeros(2)
    # orientation of A12 -> A3 -> A11 -> A10 (shoelace; same at every assembled pose)
    pts = [np.broadcast_to(A, K.shape), np.broadcast_to(origin, K.shape), C, K]
    area = sum(_cross(pts[i], pts[(i + 1) % 4]) for i in range(4))
    sigma = float(np.sign(np.nanmedian(area)))
    zeta1 = np.mod(sigma * (_arg(K - A) - _arg(origin - A)), TWO_PI)
    zeta2 = np.mod(sigma * (_arg(origin - C) - _arg(K - C)), TWO_PI)
    zeta3 = np.mod(sigma * (_arg(C - K) - _arg(A - K)), TWO_PI)
    angle = np.mod(sigma * (_arg(D - A) - _arg(K - A)), TWO_PI)
    eps1 = float(np.mod(sigma * (_arg(origin - A) - _arg(D - A)), TWO_PI))
    return BucketLinkage(
        a9a10=np.linalg.norm(K - D, axis=-1),
        a9a12=float(np.hypot(*(D - A))),
        a10a12=float(fb.side_length),
        a3a12=float(np.hypot(*A)),
        a3a11=float(np.hypot(*_moving_point(fb.bucket_pin, machine.a[-1]))),
        a10a11=float(fb.connecting_length),
        angle=angle,
        eps1=eps1,
        zeta1=zeta1,
        zeta2=zeta2,
        zeta3=zeta3,
        sigma=sigma,
        a3a10=np.linalg.norm(K, axis=-1),
        beta1=_angle_between(A - origin, K),
        beta2=_angle_between(C, K),
    )


def paper_geometry(machine, q) -> PaperGeometry:
    """Side lengths and angles of every triangle of eqs. (23)-(32) at poses q ((n,) or (N, n))."""
    return PaperGeometry(
        boom=pin_triangle(machine, 0, q),
        arm=pin_triangle(machine, 1, q),
        bucket=bucket_linkage(machine, q),
    )


@dataclass(frozen=True)
class LinkageRates:
    """Rates [rad/s] and accelerations [rad/s^2] of zeta1, zeta2, zeta3, each (N,), from the
    bucket joint's motion and the four-bar geometry (independent of the paper's equations)."""

    zeta1_dot: np.ndarray
    zeta2_dot: np.ndarray
    zeta3_dot: np.ndarray
    zeta1_ddot: np.ndarray
    zeta2_ddot: np.ndarray
    zeta3_ddot: np.ndarray


def _arg_rates(r, rd, rdd):
    """First and second time derivatives of arg(r) for r(t) with derivatives rd, rdd."""
    n2 = np.einsum("...i,...i->...", r, r)
    w = _cross(r, rd) / n2
    wd = _cross(r, rdd) / n2 - 2 * np.einsum("...i,...i->...", r, rd) * w / n2
    return w, wd


def linkage_rates(machine, q, qd, qdd) -> LinkageRates:
    """zeta rates and accelerations from joint motion q, qd, qdd ((n,) or (N, n))."""
    theta4 = _poses(machine, q)[:, 2]
    w4 = as_batch("qd", qd, machine.n)[0][:, -1]
    a4 = as_batch("qdd", qdd, machine.n)[0][:, -1]
    sigma = bucket_linkage(machine, q).sigma
    A = np.asarray(machine.hydraulics.linkage.side_pivot, dtype=float)
    K, Kd, Kdd, C = four_bar_joint(machine, theta4)
    Cd, Cdd = np.stack([-C[:, 1], C[:, 0]], -1), -C

    def motion(p, pd, pdd):
        return p, pd * w4[:, None], pdd * w4[:, None] ** 2 + pd * a4[:, None]

    k, kd, kdd = motion(K, Kd, Kdd)
    c, cd, cdd = motion(C, Cd, Cdd)
    # arg(O - A) is fixed; arg(A - K), arg(C - K) differ from arg(K - A), arg(K - C) by pi
    ka = _arg_rates(k - A, kd, kdd)
    kc = _arg_rates(k - c, kd - cd, kdd - cdd)
    oc = _arg_rates(-c, -cd, -cdd)  # arg(O - C)
    return LinkageRates(
        zeta1_dot=sigma * ka[0],
        zeta2_dot=sigma * (oc[0] - kc[0]),
        zeta3_dot=sigma * (kc[0] - ka[0]),
        zeta1_ddot=sigma * ka[1],
        zeta2_ddot=sigma * (oc[1] - kc[1]),
        zeta3_ddot=sigma * (kc[1] - ka[1]),
    )
