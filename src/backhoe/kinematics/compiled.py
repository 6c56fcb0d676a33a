"""Compiled forward kinematics (numba): the bucket tip and its geometric Jacobian on the machine's
DH numbers passed as an array, so one compile serves every machine (3-DOF and 4-DOF alike).

The chain is the one of :func:`backhoe.kinematics.chain.frames` (standard DH,
``{i-1}T{i} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``) on scalars. Machine numbers are packed
by :func:`pack` into ``P``, shape (n, 5): a [m], d [m], cos alpha, sin alpha, theta_offset
[rad]. Kernels are compiled with ``cache=True`` (a second process reads them from disk); batches
of ``PARALLEL_MIN`` states or more run on all cores (``prange`` over chunks of ``CHUNK``).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import prange

__all__ = ["pack", "tip_position_one", "tip_jacobian_one", "tip_positions", "tip_jacobians",
           "PARALLEL_MIN", "CHUNK"]  # fmt: skip

#: from this many states on the batch runs on all cores (measured: benchmarks/
#: bench_kinematics_compiled.py; below it the threads' start-up costs more than they save)
PARALLEL_MIN = 2048
#: states per parallel work item
CHUNK = 1024
#: |x| above this is rejected (backhoe.batching.MAX_MAGNITUDE; NaN fails the comparison too)
_MAX = 1e12

_jit = numba.njit(cache=True, fastmath=False, error_model="numpy", nogil=True)
_pjit = numba.njit(cache=True, fastmath=False, error_model="numpy", nogil=True, parallel=True)


def pack(machine) -> np.ndarray:
    """The machine's DH numbers as the kernels read them, shape (n, 5) (module docstring)."""
    return np.ascontiguousarray(
        np.stack(
            [
                machine.a,
                machine.d,
                np.cos(machine.alpha),
                np.sin(machine.alpha),
                machine.theta_offset,
            ],
            axis=1,
        )  # fmt: skip
    )


@_jit
def _ok(x):
    """Every entry finite and within +-_MAX (the cheap check of the lean path)."""
    for v in x.flat:
        if not abs(v) <= _MAX:
            return False
    return True


@_jit
def _chain(P, q, Z, want_axes):
    """The tip origin (x, y, z) [m] of one state q (n,); with `want_axes` Z[j] (n, 6) gets the
    axis z_j and origin o_j of frame {j} (the joint j+1 axis), base frame."""
    n = P.shape[0]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    ox = oy = oz = 0.0
    for j in range(n):
        if want_axes:
            Z[j, 0], Z[j, 1], Z[j, 2] = r02, r12, r22
            Z[j, 3], Z[j, 4], Z[j, 5] = ox, oy, oz
        a, d, ca, sa = P[j, 0], P[j, 1], P[j, 2], P[j, 3]
        th = q[j] + P[j, 4]
        c, s = math.cos(th), math.sin(th)
        # {0}T{j+1} = {0}T{j} @ [[c, -s ca, s sa, a c], [s, c ca, -c sa, a s], [0, sa, ca, d]]
        ac, as_ = a * c, a * s
        ox, oy, oz = (r00 * ac + r01 * as_ + r02 * d + ox, r10 * ac + r11 * as_ + r12 * d + oy,
                      r20 * ac + r21 * as_ + r22 * d + oz)  # fmt: skip
        r00, r01, r02 = (r00 * c + r01 * s, r00 * (-s * ca) + r01 * (c * ca) + r02 * sa,
                         r00 * (s * sa) + r01 * (-c * sa) + r02 * ca)  # fmt: skip
        r10, r11, r12 = (r10 * c + r11 * s, r10 * (-s * ca) + r11 * (c * ca) + r12 * sa,
                         r10 * (s * sa) + r11 * (-c * sa) + r12 * ca)  # fmt: skip
        r20, r21, r22 = (r20 * c + r21 * s, r20 * (-s * ca) + r21 * (c * ca) + r22 * sa,
                         r20 * (s * sa) + r21 * (-c * sa) + r22 * ca)  # fmt: skip
    return ox, oy, oz


@_jit
def _jacobian(P, q, Z, J):
    """J (6, n): rows 0-2 z_j x (tip - o_j), rows 3-5 z_j, of one state q (n,); Z (n, 6) scratch."""
    tx, ty, tz = _chain(P, q, Z, True)
    for j in range(P.shape[0]):
        zx, zy, zz = Z[j, 0], Z[j, 1], Z[j, 2]
        ex, ey, ez = tx - Z[j, 3], ty - Z[j, 4], tz - Z[j, 5]
        J[0, j] = zy * ez - zz * ey
        J[1, j] = zz * ex - zx * ez
        J[2, j] = zx * ey - zy * ex
        J[3, j], J[4, j], J[5, j] = zx, zy, zz


@_jit
def _tip_rows(P, q, out, lo, hi):
    Z = np.empty((0, 6))
    for i in range(lo, hi):
        out[i, 0], out[i, 1], out[i, 2] = _chain(P, q[i], Z, False)


@_jit
def _jacobian_rows(P, q, out, lo, hi):
    Z = np.empty((P.shape[0], 6))
    for i in range(lo, hi):
        _jacobian(P, q[i], Z, out[i])


@_jit
def _tip_serial(P, q, out):
    _tip_rows(P, q, out, 0, q.shape[0])


@_pjit
def _tip_parallel(P, q, out):
    N = q.shape[0]
    for c in prange((N + CHUNK - 1) // CHUNK):
        lo = c * CHUNK
        _tip_rows(P, q, out, lo, min(lo + CHUNK, N))


@_jit
def _jacobian_serial(P, q, out):
    _jacobian_rows(P, q, out, 0, q.shape[0])


@_pjit
def _jacobian_parallel(P, q, out):
    N = q.shape[0]
    for c in prange((N + CHUNK - 1) // CHUNK):
        lo = c * CHUNK
        _jacobian_rows(P, q, out, lo, min(lo + CHUNK, N))


# one state: explicit signatures (any float64 vector converts; anything else is a TypeError,
# not a new compile, and the caller validates); few arguments (numba's dispatch ~0.1 us each)
_V = numba.types.Array(numba.float64, 1, "A", readonly=True)
_PT = numba.types.Array(numba.float64, 2, "C", readonly=True)


def _jits(sig):
    return numba.njit(sig, cache=True, error_model="numpy", nogil=True)


@_jits(numba.boolean(_PT, _V, numba.float64[::1]))
def tip_position_one(P, q, out):
    """Tip position (3,) [m] of one state q (n,) into out; False when q is not (n,) or a value
    is not finite or beyond 1e12 (the caller then validates in full)."""
    if q.shape[0] != P.shape[0] or not _ok(q):
        return False
    out[0], out[1], out[2] = _chain(P, q, np.empty((0, 6)), False)
    return True


@_jits(numba.boolean(_PT, _V, numba.float64[:, ::1]))
def tip_jacobian_one(P, q, out):
    """Tip Jacobian (6, n) of one state q (n,) into out; False as tip_position_one."""
    if q.shape[0] != P.shape[0] or not _ok(q):
        return False
    _jacobian(P, q, np.empty((P.shape[0], 6)), out)
    return True


def tip_positions(P, q, *, check=False):
    """Tip positions (N, 3) [m] of a C-contiguous batch q (N, n); with `check` None when a value
    is not finite or beyond 1e12."""
    if check and not _ok(q):
        return None
    out = np.empty((q.shape[0], 3))
    (_tip_parallel if q.shape[0] >= PARALLEL_MIN else _tip_serial)(P, q, out)
    return out


def tip_jacobians(P, q, *, check=False):
    """Tip Jacobians (N, 6, n) of a C-contiguous batch q (N, n); `check` as tip_positions."""
    if check and not _ok(q):
        return None
    out = np.empty((q.shape[0], 6, P.shape[0]))
    (_jacobian_parallel if q.shape[0] >= PARALLEL_MIN else _jacobian_serial)(P, q, out)
    return out
