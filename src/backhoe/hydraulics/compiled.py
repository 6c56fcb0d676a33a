"""Compiled cylinder kinematics (numba): lengths and ds/dq of the (boom, arm, bucket) cylinders,
the bucket cylinder through the four-bar, on the machine's numbers passed as an array (one
compile for every machine, 3-DOF and 4-DOF alike).

The geometry is the one of :func:`backhoe.hydraulics.geometry.cylinder_kinematics` on scalars,
in the same order of operations (circle intersection for the four-bar joint K, K's velocity per
unit bucket rate from differentiating its two link lengths). ``G`` (5, 4) is
:func:`backhoe.hydraulics.geometry.cylinder_constants` with the planar joints' theta offsets
[rad] in row 4, columns 1-3. Kernels are compiled with ``cache=True``; batches of
``PARALLEL_MIN`` states or more run on all cores. A pose where the four-bar cannot assemble
gives NaN; the kernels return the first such row (-1 for none) and the caller reports it.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import prange

from backhoe.hydraulics.geometry import cylinder_constants

__all__ = ["pack", "lengths", "jacobians", "lengths_one", "jacobian_one", "PARALLEL_MIN", "CHUNK"]

#: from this many states on the batch runs on all cores (benchmarks/bench_kinematics_compiled.py)
PARALLEL_MIN = 2048
#: states per parallel work item
CHUNK = 1024
#: |x| above this is rejected (backhoe.batching.MAX_MAGNITUDE; NaN fails the comparison too)
_MAX = 1e12

_jit = numba.njit(cache=True, fastmath=False, error_model="numpy", nogil=True)
_pjit = numba.njit(cache=True, fastmath=False, error_model="numpy", nogil=True, parallel=True)


def pack(machine) -> np.ndarray:
    """G (5, 4): the cylinder constants and the planar joints' theta offsets (module docstring)."""
    G = cylinder_constants(machine)
    G[4, 1:] = machine.theta_offset[machine.n - 3 :]
    return G


@_jit
def _ok(x):
    for v in x.flat:
        if not abs(v) <= _MAX:
            return False
    return True


@_jit
def _two_body(G, j, th):
    """(s, ds/dtheta) of the boom (j 0) or arm (j 1) cylinder at its joint's DH angle th."""
    c, s = math.cos(th), math.sin(th)
    px = c * G[j, 0] - s * G[j, 1]
    py = s * G[j, 0] + c * G[j, 1]
    rx, ry = px - G[j, 2], py - G[j, 3]
    L = math.sqrt(rx * rx + ry * ry)
    return L, (rx / L) * (-py) + (ry / L) * px


@_jit
def _bucket(G, th):
    """(s, ds/dtheta) of the bucket cylinder through the four-bar; NaN where it cannot assemble."""
    c, s = math.cos(th), math.sin(th)
    cx = c * G[2, 0] - s * G[2, 1]
    cy = s * G[2, 0] + c * G[2, 1]
    ax, ay, ls, lc = G[3, 0], G[3, 1], G[3, 2], G[3, 3]
    ux, uy = cx - ax, cy - ay
    d = math.sqrt(ux * ux + uy * uy)
    a = (ls * ls - lc * lc + d * d) / (2 * d)
    h2 = ls * ls - a * a
    h = math.sqrt(max(h2, 0.0)) if h2 >= -1e-12 * ls * ls else math.nan
    ux, uy = ux / d, uy / d
    sh = G[2, 2] * h
    kx = ax + a * ux + sh * (-uy)
    ky = ay + a * uy + sh * ux
    r1x, r1y = kx - ax, ky - ay
    r2x, r2y = kx - cx, ky - cy
    det = r1x * r2y - r1y * r2x
    rhs2 = r2x * (-cy) + r2y * cx
    kdx, kdy = -r1y * rhs2 / det, r1x * rhs2 / det
    ex, ey = kx - G[2, 3], ky - G[4, 0]
    L = math.sqrt(ex * ex + ey * ey)
    return L, (ex / L) * kdx + (ey / L) * kdy


@_jit
def _rows(G, q, S, J, lo, hi):
    """Lengths into S (N, 3) or ds/dq into J (N, 3, n) (whichever has N rows) for states lo..hi;
    the first row where the four-bar does not assemble, or -1."""
    k = q.shape[1] - 3
    jac = J.shape[0] > 0
    bad = -1
    for i in range(lo, hi):
        sa, da = _two_body(G, 0, q[i, k] + G[4, 1])
        sb, db = _two_body(G, 1, q[i, k + 1] + G[4, 2])
        sc, dc = _bucket(G, q[i, k + 2] + G[4, 3])
        if bad < 0 and not math.isfinite(sc):
            bad = i
        if jac:
            J[i, :, :] = 0.0
            J[i, 0, k], J[i, 1, k + 1], J[i, 2, k + 2] = da, db, dc
        else:
            S[i, 0], S[i, 1], S[i, 2] = sa, sb, sc
    return bad


@_jit
def _serial(G, q, S, J):
    return _rows(G, q, S, J, 0, q.shape[0])


@_pjit
def _parallel(G, q, S, J):
    N = q.shape[0]
    chunks = (N + CHUNK - 1) // CHUNK
    bad = np.empty(chunks, dtype=np.int64)
    for c in prange(chunks):
        lo = c * CHUNK
        bad[c] = _rows(G, q, S, J, lo, min(lo + CHUNK, N))
    for c in range(chunks):
        if bad[c] >= 0:
            return bad[c]
    return -1


# one state: explicit signatures (any float64 vector converts; anything else is a TypeError,
# not a new compile, and the caller validates); few arguments (numba's dispatch ~0.1 us each)
_V = numba.types.Array(numba.float64, 1, "A", readonly=True)
_GT = numba.types.Array(numba.float64, 2, "C", readonly=True)


def _jits(sig):
    return numba.njit(sig, cache=True, error_model="numpy", nogil=True)


@_jits(numba.boolean(_GT, _V, numba.float64[::1]))
def lengths_one(G, q, out):
    """Cylinder lengths (3,) [m] of one state q (n,), n = 3 or 4, into out; False when a value
    is not finite or beyond 1e12 or the four-bar does not assemble (the caller then
    validates and reports)."""
    k = q.shape[0] - 3
    if k < 0 or k > 1 or not _ok(q):
        return False
    out[0] = _two_body(G, 0, q[k] + G[4, 1])[0]
    out[1] = _two_body(G, 1, q[k + 1] + G[4, 2])[0]
    out[2] = _bucket(G, q[k + 2] + G[4, 3])[0]
    return math.isfinite(out[2])


@_jits(numba.boolean(_GT, _V, numba.float64[:, ::1]))
def jacobian_one(G, q, out):
    """ds/dq (3, n) [m/rad] of one state q (n,) into out; False as lengths_one."""
    k = q.shape[0] - 3
    if k < 0 or k > 1 or out.shape[1] != q.shape[0] or not _ok(q):
        return False
    out[:, :] = 0.0
    out[0, k] = _two_body(G, 0, q[k] + G[4, 1])[1]
    out[1, k + 1] = _two_body(G, 1, q[k + 1] + G[4, 2])[1]
    out[2, k + 2] = _bucket(G, q[k + 2] + G[4, 3])[1]
    return math.isfinite(out[2, k + 2])


def _run(G, q, S, J, check):
    if check and not _ok(q):
        return False
    return (_parallel if q.shape[0] >= PARALLEL_MIN else _serial)(G, q, S, J) < 0


def lengths(G, q, *, check=False):
    """Cylinder lengths (N, 3) [m] of a C-contiguous batch q (N, n); None when the four-bar
    cannot assemble at a row or (with `check`) a value is not finite or beyond 1e12."""
    S = np.empty((q.shape[0], 3))
    return S if _run(G, q, S, np.empty((0, 3, q.shape[1])), check) else None


def jacobians(G, q, *, check=False):
    """ds/dq (N, 3, n) [m/rad] of a C-contiguous batch q (N, n); None as lengths()."""
    J = np.empty((q.shape[0], 3, q.shape[1]))
    return J if _run(G, q, np.empty((0, 3)), J, check) else None
