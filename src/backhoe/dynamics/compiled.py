"""Generic compiled dynamics (numba): Newton-Euler, the mass matrix and forward dynamics on the
machine's numbers passed as an array, so one compile serves every machine.

The recursion is the one of :mod:`backhoe.dynamics.newton_euler` (Fu, Gonzalez & Lee 1987,
sec. 3.3) on scalars; M(q) is ``sum_i m_i Jv_i^T Jv_i + Jw_i^T R_i I_i R_i^T Jw_i`` over the
links' centre-of-mass Jacobians (Spong, Hutchinson & Vidyasagar, "Robot Modeling and Control"
(2006), eq. 7.61); forward dynamics solves M qdd = tau - bias by Cholesky. A tip force F in the
base frame adds ``-J^T F`` (J the tip's linear Jacobian).

Machine numbers are packed by :func:`pack` into ``P``, shape (n, 18): a, d [m], cos alpha,
sin alpha, theta_offset [rad], mass [kg], com (3) [m] in frame {i}, inertia (9) [kg m^2] about
the COM in frame {i}. The kernels are compiled with ``cache=True`` (numba's cache next to this
file, or its per-user folder when that is not writable), so a second process does not compile.
Batches of ``PARALLEL_MIN`` states or more run on all cores (``prange`` over chunks); from
``STRUCTURED_MIN`` states on, and for :func:`coriolis` at every size, the straight-line code of
the machine's structure runs instead (:mod:`backhoe.dynamics.tracing`: the tip load as a force
on the last link, the input check in the same loop; forward dynamics solves by L D L^T with the
structural zeros of M skipped).
"""

from __future__ import annotations

import numba
import numpy as np
from numba import prange

from backhoe.dynamics import cache, newton_euler, tracing

__all__ = [
    "pack",
    "inverse",
    "mass",
    "forward",
    "inverse_one",
    "forward_one",
    "gravity_one",
    "mass_one",
    "coriolis",
    "PARALLEL_MIN",
    "STRUCTURED_MIN",
    "LOADED_MIN",
    "CHUNK",
]

#: below this many states the serial kernel is used (threads cost ~10-20 us to start)
PARALLEL_MIN = 4096
#: states per parallel work item (scratch arrays are allocated once per chunk)
CHUNK = 1024
#: from this many states on, the straight-line code of the machine's structure runs
#: (:mod:`backhoe.dynamics.tracing`; compiled once per structure, then read from the disk cache)
STRUCTURED_MIN = 100_000
#: once this process has the structure's straight-line code loaded, batches from this many
#: states use it too (it is ~6x faster per state than the generic kernels; below this the call's
#: fixed cost dominates either way)
LOADED_MIN = 256
#: |x| above this is rejected (backhoe.batching.MAX_MAGNITUDE; NaN fails the comparison too)
_MAX = 1e12

_jit = numba.njit(cache=True, fastmath=False, error_model="numpy", nogil=True)
_pjit = numba.njit(cache=True, fastmath=False, error_model="numpy", nogil=True, parallel=True)


def _snap(x: float) -> float:
    # as newton_euler._const: rounding noise of cos/sin of 90 deg is an exact 0
    return 0.0 if abs(x) < 1e-15 else float(x)


def pack(machine) -> np.ndarray:
    """The machine's numbers as the kernels read them, shape (n, 18) (module docstring)."""
    n = machine.n
    P = np.zeros((n, 18))
    snap = np.vectorize(_snap)
    P[:, 0] = snap(machine.a)
    P[:, 1] = machine.d
    P[:, 2] = snap(np.cos(machine.alpha))
    P[:, 3] = snap(np.sin(machine.alpha))
    P[:, 4] = machine.theta_offset
    P[:, 5] = machine.mass
    P[:, 6:9] = snap(machine.com)
    P[:, 9:18] = snap(machine.inertia.reshape(n, 9))
    return P


@_jit
def _ok(x):
    """Every entry finite and within +-_MAX (a cheap re-check of the validated contract)."""
    for v in x.flat:
        if not abs(v) <= _MAX:
            return False
    return True


@_jit
def _rnea(P, q, qd, qdd, g, use_v, use_a, S):
    """Torques of one state (rows q, qd, qdd (n,)) into S[:, 0]; S is (n, 9) scratch."""
    n = P.shape[0]
    wx = wy = wz = 0.0
    ax = ay = az = 0.0  # angular acceleration
    vx, vy, vz = -g[0], -g[1], -g[2]  # linear acceleration of the frame origin
    for j in range(n):
        a, d, ca, sa = P[j, 0], P[j, 1], P[j, 2], P[j, 3]
        th = q[j] + P[j, 4]
        c, s = np.cos(th), np.sin(th)
        S[j, 1], S[j, 2] = c, s
        dq = qd[j] if use_v else 0.0
        dd = qdd[j] if use_a else 0.0
        # wd + (0, 0, qdd) + w x (0, 0, qd), then into frame {j}
        bx, by, bz = ax + wy * dq, ay - wx * dq, az + dd
        x = c * bx + s * by
        y = -s * bx + c * by
        ax, ay, az = x, ca * y + sa * bz, -sa * y + ca * bz
        bx, by, bz = wx, wy, wz + dq
        x = c * bx + s * by
        y = -s * bx + c * by
        wx, wy, wz = x, ca * y + sa * bz, -sa * y + ca * bz
        px, py, pz = a, d * sa, d * ca
        x = c * vx + s * vy
        y = -s * vx + c * vy
        ux, uy, uz = x, ca * y + sa * vz, -sa * y + ca * vz
        # vd = wd x p + w x (w x p) + R^T vd
        tx, ty, tz = wy * pz - wz * py, wz * px - wx * pz, wx * py - wy * px
        vx = ay * pz - az * py + wy * tz - wz * ty + ux
        vy = az * px - ax * pz + wz * tx - wx * tz + uy
        vz = ax * py - ay * px + wx * ty - wy * tx + uz
        cx, cy, cz = P[j, 6], P[j, 7], P[j, 8]
        tx, ty, tz = wy * cz - wz * cy, wz * cx - wx * cz, wx * cy - wy * cx
        m = P[j, 5]
        S[j, 3] = m * (ay * cz - az * cy + wy * tz - wz * ty + vx)
        S[j, 4] = m * (az * cx - ax * cz + wz * tx - wx * tz + vy)
        S[j, 5] = m * (ax * cy - ay * cx + wx * ty - wy * tx + vz)
        In = P[j, 9:18]
        ix = In[0] * wx + In[1] * wy + In[2] * wz
        iy = In[3] * wx + In[4] * wy + In[5] * wz
        iz = In[6] * wx + In[7] * wy + In[8] * wz
        S[j, 6] = In[0] * ax + In[1] * ay + In[2] * az + wy * iz - wz * iy
        S[j, 7] = In[3] * ax + In[4] * ay + In[5] * az + wz * ix - wx * iz
        S[j, 8] = In[6] * ax + In[7] * ay + In[8] * az + wx * iy - wy * ix
    fx = fy = fz = 0.0
    nx = ny = nz = 0.0
    for j in range(n - 1, -1, -1):
        if j + 1 < n:  # f, n of link j+1 into frame {j}
            c, s, ca, sa = S[j + 1, 1], S[j + 1, 2], P[j + 1, 2], P[j + 1, 3]
            y = ca * fy - sa * fz
            z = sa * fy + ca * fz
            fx, fy, fz = c * fx - s * y, s * fx + c * y, z
            y = ca * ny - sa * nz
            z = sa * ny + ca * nz
            nx, ny, nz = c * nx - s * y, s * nx + c * y, z
        a, d, ca, sa = P[j, 0], P[j, 1], P[j, 2], P[j, 3]
        px, py, pz = a, d * sa, d * ca
        lx, ly, lz = px + P[j, 6], py + P[j, 7], pz + P[j, 8]
        Fx, Fy, Fz = S[j, 3], S[j, 4], S[j, 5]
        nx += py * fz - pz * fy + ly * Fz - lz * Fy + S[j, 6]
        ny += pz * fx - px * fz + lz * Fx - lx * Fz + S[j, 7]
        nz += px * fy - py * fx + lx * Fy - ly * Fx + S[j, 8]
        fx, fy, fz = fx + Fx, fy + Fy, fz + Fz
        S[j, 0] = sa * ny + ca * nz


@_jit
def _frames(P, q, R, o):
    """Rotations R (n+1, 3, 3) and origins o (n+1, 3) of frames {0}..{n} at the angles q (n,)."""
    n = P.shape[0]
    R[0, :, :] = 0.0
    R[0, 0, 0] = R[0, 1, 1] = R[0, 2, 2] = 1.0
    o[0, :] = 0.0
    for j in range(n):
        a, d, ca, sa = P[j, 0], P[j, 1], P[j, 2], P[j, 3]
        th = q[j] + P[j, 4]
        c, s = np.cos(th), np.sin(th)
        for r in range(3):
            r0, r1, r2 = R[j, r, 0], R[j, r, 1], R[j, r, 2]
            R[j + 1, r, 0] = r0 * c + r1 * s
            R[j + 1, r, 1] = -r0 * s * ca + r1 * c * ca + r2 * sa
            R[j + 1, r, 2] = r0 * s * sa - r1 * c * sa + r2 * ca
            o[j + 1, r] = o[j, r] + r0 * a * c + r1 * a * s + r2 * d


@_jit
def _tip_load(P, q, F, r, plane, k, R, o, S):
    """Subtract J^T F at the angles q (n,) from S[:, 0]; F[r] (3,) is the base-frame tip force,
    or with `plane` its (x, y) components along the x and y axes of frame {k}."""
    n = P.shape[0]
    _frames(P, q, R, o)
    if plane:
        f0 = F[r, 0] * R[k, 0, 0] + F[r, 1] * R[k, 0, 1]
        f1 = F[r, 0] * R[k, 1, 0] + F[r, 1] * R[k, 1, 1]
        f2 = F[r, 0] * R[k, 2, 0] + F[r, 1] * R[k, 2, 1]
    else:
        f0, f1, f2 = F[r, 0], F[r, 1], F[r, 2]
    for j in range(n):
        zx, zy, zz = R[j, 0, 2], R[j, 1, 2], R[j, 2, 2]
        ex, ey, ez = o[n, 0] - o[j, 0], o[n, 1] - o[j, 1], o[n, 2] - o[j, 2]
        S[j, 0] -= (zy * ez - zz * ey) * f0 + (zz * ex - zx * ez) * f1 + (zx * ey - zy * ex) * f2


@_jit
def _mass(P, q, R, o, W, Mo):
    """M(q) at the angles q (n,) into Mo (n, n) from the links' centre-of-mass Jacobians; W is (2n+1, 3)
    scratch."""
    n = P.shape[0]
    _frames(P, q, R, o)
    Mo[:, :] = 0.0
    for L in range(n):
        Rl = R[L + 1]
        pc = W[2 * n]
        for r in range(3):
            pc[r] = o[L + 1, r] + Rl[r, 0] * P[L, 6] + Rl[r, 1] * P[L, 7] + Rl[r, 2] * P[L, 8]
        jv = W[:n]
        u = W[n : 2 * n]
        for j in range(L + 1):
            zx, zy, zz = R[j, 0, 2], R[j, 1, 2], R[j, 2, 2]
            ex, ey, ez = pc[0] - o[j, 0], pc[1] - o[j, 1], pc[2] - o[j, 2]
            jv[j, 0], jv[j, 1], jv[j, 2] = zy * ez - zz * ey, zz * ex - zx * ez, zx * ey - zy * ex
            for r in range(3):  # the joint axis in the link's frame: R_L^T z_j
                u[j, r] = Rl[0, r] * zx + Rl[1, r] * zy + Rl[2, r] * zz
        m = P[L, 5]
        In = P[L, 9:18]
        for j in range(L + 1):
            Iu0 = In[0] * u[j, 0] + In[1] * u[j, 1] + In[2] * u[j, 2]
            Iu1 = In[3] * u[j, 0] + In[4] * u[j, 1] + In[5] * u[j, 2]
            Iu2 = In[6] * u[j, 0] + In[7] * u[j, 1] + In[8] * u[j, 2]
            for k in range(j + 1):
                v = m * (jv[j, 0] * jv[k, 0] + jv[j, 1] * jv[k, 1] + jv[j, 2] * jv[k, 2])
                v += Iu0 * u[k, 0] + Iu1 * u[k, 1] + Iu2 * u[k, 2]
                Mo[j, k] += v
    for j in range(n):
        for k in range(j):
            Mo[k, j] = Mo[j, k]


@_jit
def _solve(Mo, b):
    """b <- M^-1 b in place by Cholesky (M symmetric positive definite, overwritten)."""
    n = Mo.shape[0]
    for j in range(n):
        s = Mo[j, j]
        for k in range(j):
            s -= Mo[j, k] * Mo[j, k]
        Mo[j, j] = np.sqrt(s)
        for r in range(j + 1, n):
            s = Mo[r, j]
            for k in range(j):
                s -= Mo[r, k] * Mo[j, k]
            Mo[r, j] = s / Mo[j, j]
    for j in range(n):
        s = b[j]
        for k in range(j):
            s -= Mo[j, k] * b[k]
        b[j] = s / Mo[j, j]
    for j in range(n - 1, -1, -1):
        s = b[j]
        for k in range(j + 1, n):
            s -= Mo[k, j] * b[k]
        b[j] = s / Mo[j, j]


@_jit
def _state(op, P, q, qd, x, g, F, r, plane, k, use_v, use_a, out, S, R, o, W, Mo):
    """One state (rows (n,)): op 0 inverse (x = qdd), 1 forward (x = tau); F[r] the tip
    force, none for r < 0."""
    n = P.shape[0]
    _rnea(P, q, qd, x, g, use_v, use_a and op == 0, S)
    if r >= 0:
        _tip_load(P, q, F, r, plane, k, R, o, S)
    if op == 0:
        for j in range(n):
            out[j] = S[j, 0]
        return
    _mass(P, q, R, o, W, Mo)
    for j in range(n):
        out[j] = x[j] - S[j, 0]
    _solve(Mo, out)


@_jit
def _chunk(op, P, q, qd, x, g, F, plane, k, use_v, use_a, out, lo, hi):
    """States lo..hi of a batch (N, n); F (1 or N, 3) or (0, 3) for no load."""
    n = P.shape[0]
    S = np.empty((n, 9))
    R = np.empty((n + 1, 3, 3))
    o = np.empty((n + 1, 3))
    W = np.empty((2 * n + 1, 3))
    Mo = np.empty((n, n))
    rows = F.shape[0]
    for i in range(lo, hi):
        r = i if rows > 1 else rows - 1  # -1: no load
        _state(op, P, q[i], qd[i], x[i], g, F, r, plane, k, use_v, use_a, out[i], S, R, o, W, Mo)


@_jit
def _serial(op, P, q, qd, x, g, F, plane, k, use_v, use_a, out):
    _chunk(op, P, q, qd, x, g, F, plane, k, use_v, use_a, out, 0, q.shape[0])


@_pjit
def _parallel(op, P, q, qd, x, g, F, plane, k, use_v, use_a, out):
    N = q.shape[0]
    for c in prange((N + CHUNK - 1) // CHUNK):
        lo = c * CHUNK
        _chunk(op, P, q, qd, x, g, F, plane, k, use_v, use_a, out, lo, min(lo + CHUNK, N))


@_jit
def _all_ok(q, qd, x):
    return _ok(q) and _ok(qd) and _ok(x)


@_jit
def _mass_rows(P, q, out, lo, hi):
    n = P.shape[0]
    R = np.empty((n + 1, 3, 3))
    o = np.empty((n + 1, 3))
    W = np.empty((2 * n + 1, 3))
    for i in range(lo, hi):
        _mass(P, q[i], R, o, W, out[i])


@_jit
def _mass_serial(P, q, out):
    _mass_rows(P, q, out, 0, q.shape[0])


@_pjit
def _mass_parallel(P, q, out):
    N = q.shape[0]
    for c in prange((N + CHUNK - 1) // CHUNK):
        lo = c * CHUNK
        _mass_rows(P, q, out, lo, min(lo + CHUNK, N))


@_jit
def _mass_checked_one(P, q, out):
    if not _ok(q):
        return False
    n = P.shape[0]
    _mass(P, q, np.empty((n + 1, 3, 3)), np.empty((n + 1, 3)), np.empty((2 * n + 1, 3)), out)
    return True


# one state, no load: entries with few arguments (numba's dispatch costs ~0.1 us per argument)
_NO_LOAD = np.zeros((0, 3))


@_jit
def _one(op, P, q, qd, x, g, use_v, use_a, out):
    n = P.shape[0]
    S = np.empty((n, 9))
    R = np.empty((n + 1, 3, 3))
    o = np.empty((n + 1, 3))
    W = np.empty((2 * n + 1, 3))
    Mo = np.empty((n, n))
    _state(op, P, q, qd, x, g, _NO_LOAD, -1, False, 0, use_v, use_a, out, S, R, o, W, Mo)


@_jit
def _rnea_one(P, q, qd, qdd, g, use_v, use_a, out):
    """Inverse dynamics of one state into out (n,): the recursion's scratch only."""
    n = P.shape[0]
    S = np.empty((n, 9))
    _rnea(P, q, qd, qdd, g, use_v, use_a, S)
    for j in range(n):
        out[j] = S[j, 0]


@_jit
def _static_gravity(P, q, g, out):
    """G (n,) of one state from the links' weights: ``G_j = -g . (z_j x sum_l>=j m_l (p_l -
    o_j))`` (p_l the centre of mass of link l, o_j and z_j the origin and axis of frame {j}),
    the RNEA's torque at qd = qdd = 0 (virtual work), with suffix sums of m_l and m_l p_l."""
    n = P.shape[0]
    W = np.empty((n, 10))  # z_j, o_j, m_j p_j, m_j
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    ox = oy = oz = 0.0
    for j in range(n):
        W[j, 0], W[j, 1], W[j, 2], W[j, 3], W[j, 4], W[j, 5] = r02, r12, r22, ox, oy, oz
        a, d, ca, sa = P[j, 0], P[j, 1], P[j, 2], P[j, 3]
        th = q[j] + P[j, 4]
        c, s = np.cos(th), np.sin(th)
        ac, as_, sca, ssa, cca, csa = a * c, a * s, s * ca, s * sa, c * ca, c * sa
        ox, oy, oz = (ox + r00 * ac + r01 * as_ + r02 * d, oy + r10 * ac + r11 * as_ + r12 * d,
                      oz + r20 * ac + r21 * as_ + r22 * d)  # fmt: skip
        r00, r01, r02 = (r00 * c + r01 * s, -r00 * sca + r01 * cca + r02 * sa,
                         r00 * ssa - r01 * csa + r02 * ca)  # fmt: skip
        r10, r11, r12 = (r10 * c + r11 * s, -r10 * sca + r11 * cca + r12 * sa,
                         r10 * ssa - r11 * csa + r12 * ca)  # fmt: skip
        r20, r21, r22 = (r20 * c + r21 * s, -r20 * sca + r21 * cca + r22 * sa,
                         r20 * ssa - r21 * csa + r22 * ca)  # fmt: skip
        m, cx, cy, cz = P[j, 5], P[j, 6], P[j, 7], P[j, 8]
        W[j, 6] = m * (ox + r00 * cx + r01 * cy + r02 * cz)
        W[j, 7] = m * (oy + r10 * cx + r11 * cy + r12 * cz)
        W[j, 8] = m * (oz + r20 * cx + r21 * cy + r22 * cz)
        W[j, 9] = m
    fm = mx = my = mz = 0.0
    for j in range(n - 1, -1, -1):
        fm += W[j, 9]
        mx, my, mz = mx + W[j, 6], my + W[j, 7], mz + W[j, 8]
        ex, ey, ez = mx - fm * W[j, 3], my - fm * W[j, 4], mz - fm * W[j, 5]
        zx, zy, zz = W[j, 0], W[j, 1], W[j, 2]
        out[j] = -(g[0] * (zy * ez - zz * ey) + g[1] * (zz * ex - zx * ez)
                   + g[2] * (zx * ey - zy * ex))  # fmt: skip


# explicit signatures: any float64 vector (read-only, strided) converts to `_V`; anything else
# (a list, ints, a matrix) is a TypeError instead of a new compile, and the caller validates
_V = numba.types.Array(numba.float64, 1, "A", readonly=True)
_PT = numba.types.Array(numba.float64, 2, "C", readonly=True)
_OUT = numba.float64[::1]
_sig = numba.types.boolean


@_jit
def _fits(P, x):
    """The array's first dimension is n."""
    return x.shape[0] == P.shape[0]


def _jits(sig):
    return numba.njit(sig, cache=True, error_model="numpy", nogil=True)


@_jits(_sig(_PT, _V, _V, _V, _V, _OUT))
def inverse_one(P, q, qd, qdd, g, out):
    """tau (n,) [N m] of one state (n,) into out, no load; False when a value is bad."""
    if not (
        _fits(P, q)
        and _fits(P, qd)
        and _fits(P, qdd)
        and _fits(P, out)
        and _ok(q)
        and _ok(qd)
        and _ok(qdd)
    ):
        return False
    _rnea_one(P, q, qd, qdd, g, True, True, out)
    return True


@_jits(_sig(_PT, _V, _V, _V, _V, _OUT))
def forward_one(P, q, qd, tau, g, out):
    """qdd (n,) [rad/s^2] of one state (n,) into out, no load; False when a value is bad."""
    if not (
        _fits(P, q)
        and _fits(P, qd)
        and _fits(P, tau)
        and _fits(P, out)
        and _ok(q)
        and _ok(qd)
        and _ok(tau)
    ):
        return False
    _one(1, P, q, qd, tau, g, True, False, out)
    return True


@_jits(_sig(_PT, _V, _V, _OUT))
def gravity_one(P, q, g, out):
    """G (n,) [N m] at one state q (n,) into out; False when a value is bad."""
    if not (_fits(P, q) and _fits(P, out) and _ok(q)):
        return False
    _static_gravity(P, q, g, out)
    return True


@_jits(_sig(_PT, _V, numba.float64[:, ::1]))
def mass_one(P, q, out):
    """M (n, n) [kg m^2] at one state q (n,) into out; False when a value is bad."""
    if not (_fits(P, q) and _fits(P, out) and _ok(q)):
        return False
    n = P.shape[0]
    _mass(P, q, np.empty((n + 1, 3, 3)), np.empty((n + 1, 3)), np.empty((2 * n + 1, 3)), out)
    return True


_DEPENDS = (
    cache.file_hash(tracing.__file__, newton_euler.__file__),
    cache.versions("numba", "numpy"),
)
_structured: dict = {}


def structured(P, g):
    """The generated module of the structure of (P, g) (tracing.module_source), loaded from the
    disk cache or written and compiled on first use (numba cache=True next to it)."""
    st = tracing.structure(P, g)
    mod = _structured.get(st)
    if mod is None:
        name = cache.key(st, *_DEPENDS)
        names = tuple(f"{k}_{w}" for k in tracing.KINDS for w in ("serial", "parallel"))
        mod, hit = cache.load_module(
            "dynamics", name, lambda c: tracing.module_source(st, c, CHUNK), names
        )
        if not hit:
            cache.notice("compiling the dynamics for this machine structure (once; cached)")
        _structured[st] = mod
    return mod


def _straight_module(P, g, N: int):
    """The straight-line module for N states of (P, g), or None for the generic kernels: from
    STRUCTURED_MIN, where its compile (or disk load) pays, or from LOADED_MIN once the
    structure's code is loaded anyway."""
    if N >= STRUCTURED_MIN:
        return structured(P, g)
    if N >= LOADED_MIN and _structured:
        return _structured.get(tracing.structure(P, g))
    return None


def _straight(kind, mod, P, q, g, out, *arrays) -> bool:  # arrays: qd, x (and F) as kind takes
    """The structure's straight-line code on all rows; False when an input row is not finite
    or beyond 1e12 (checked in the same pass)."""
    run = getattr(mod, f"{kind}_parallel" if q.shape[0] >= PARALLEL_MIN else f"{kind}_serial")
    return run(P, q, *arrays, g, out) == 0


def _run(op, P, q, qd, x, g, F, plane, k, use_v, use_a, out, check):
    F = _NO_LOAD if F is None else F
    if q.ndim == 1:  # one state with a load: as a batch of one row
        return _run(
            op, P, q[None], qd[None], x[None], g, F, plane, k, use_v, use_a, out[None], check
        )
    loaded = F.shape[0] > 0
    mod = None
    if (op == 1 or use_v == use_a) and (use_v or not loaded):
        mod = _straight_module(P, g, q.shape[0])
    if mod is not None:
        return _run_straight(op, mod, P, q, qd, x, g, F, plane, k, use_v, out, check)
    if check and not _all_ok(q, qd, x):
        return False
    run = _parallel if q.shape[0] >= PARALLEL_MIN else _serial
    run(op, P, q, qd, x, g, F, plane, k, use_v, use_a, out)
    return True


def _run_straight(op, mod, P, q, qd, x, g, F, plane, k, use_v, out, check) -> bool:
    """Large batches: the straight-line kernels check their own inputs as they read them (no
    separate pass); a tip load F enters the recursion as a force on the last link (in frame
    {k}: the plane's (x, y) components with `plane`, else base-frame rows)."""
    if F.shape[0] == 0:
        if op == 0 and use_v:
            return _straight("inverse", mod, P, q, g, out, qd, x) or not check
        if op == 0:
            return _straight("gravity", mod, P, q, g, out) or not check
        return _straight("forward", mod, P, q, g, out, qd, x) or not check
    if plane:
        F = np.array([[F[0, 0], F[0, 1], 0.0]])
    kind = f"{'inverse' if op == 0 else 'forward'}_load{k if plane else 0}"
    return _straight(kind, mod, P, q, g, out, qd, x, F) or not check


def inverse(P, q, qd, qdd, g, F=None, plane=False, k=0, *, check=False):
    """tau (N, n) [N m] = M qdd + C qd + G(g) - J^T F for q, qd, qdd (N, n), or one state
    (n,) with `check`; qd or qdd None means zero; F (1 or N, 3) [N] or None. With `check`,
    None when an input is not finite or beyond 1e12 (the caller then reports it)."""
    out = np.empty(q.shape)
    ok = _run(0, P, q, q if qd is None else qd, q if qdd is None else qdd, g, F, plane, k,
              qd is not None, qdd is not None, out, check)  # fmt: skip
    return out if ok else None


def forward(P, q, qd, tau, g, F=None, plane=False, k=0, *, check=False):
    """qdd (N, n) [rad/s^2] = M^-1 (tau - C qd - G(g) + J^T F); with `check` as inverse()."""
    out = np.empty(q.shape)
    ok = _run(1, P, q, qd, tau, g, F, plane, k, True, False, out, check)
    return out if ok else None


def mass(P, q, g, *, check=False):
    """M(q), shape (N, n, n) [kg m^2] for q (N, n), or (n, n) for one state (n,) with `check`
    (g (3,), the machine's gravity, is not used by M);
    with `check` None when a value is bad, as inverse()."""
    n = q.shape[-1]
    out = np.empty(q.shape + (n,))
    if check and q.ndim == 1:
        return out if _mass_checked_one(P, q, out) else None
    mod = _straight_module(P, g, q.shape[0])  # g only picks the module of the structure
    if mod is not None:
        if not _straight("mass", mod, P, q, g, out) and check:
            return None
    else:
        if check and not _ok(q):
            return None
        (_mass_parallel if q.shape[0] >= PARALLEL_MIN else _mass_serial)(P, q, out)
    return out


def coriolis(P, q, qd, g, *, check=False):
    """C(q, qd), shape (N, n, n) [kg m^2/s] for q, qd (N, n): the Christoffel form of
    lagrange.py by the structure's straight-line code at every batch size (g only picks the
    module); with `check` None when a value is bad, as inverse()."""
    if q.ndim == 1:
        out = coriolis(P, q[None], qd[None], g, check=check)
        return None if out is None else out[0]
    out = np.empty(q.shape + (q.shape[1],))
    ok = _straight("coriolis", structured(P, g), P, q, g, out, qd)
    return out if ok or not check else None
