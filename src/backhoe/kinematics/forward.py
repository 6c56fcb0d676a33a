"""Forward kinematics: frames, the bucket tip, its Jacobian, the centres of mass, the digging plane.

``q`` has shape (n,) or (N, n) [rad] and results keep that leading shape; positions are in the base
frame [m].
"""

from __future__ import annotations

import numpy as np

from backhoe.batching import (
    PerMachine,
    as_batch,
    check_machine,
    compiled_loaded,
    documents_fast,
    lean_rows,
    use_fast,
)
from backhoe.kinematics.chain import frames, jacobian_from_frames, planar_start
from backhoe.model.machine import Machine

__all__ = [
    "frame_transforms",
    "tip_position",
    "com_positions",
    "tip_jacobian",
    "bucket_angle",
    "digging_plane",
]

_kernels = None  # backhoe.kinematics.compiled once imported (it imports numba)
_packed = PerMachine(lambda m: _compiled().pack(m))  # machine -> compiled.pack(machine)
# the numpy path's cost [s] per call and per state, for use_fast (measured on this 2-core machine)
_TIP_S, _JAC_S = (5e-5, 1e-6), (1e-4, 1.5e-6)


def _compiled():
    global _kernels
    if _kernels is None:
        from backhoe.kinematics import compiled  # imports numba: only when the fast path runs

        _kernels = compiled
        compiled_loaded()
    return _kernels


def _fast(machine, q, jacobian: bool):
    """The compiled tip position (3,) / (N, 3) or Jacobian (6, n) / (N, 6, n) for q (n,) or
    (N, n); the kernels check finiteness and magnitude, anything else (or a bad value) is
    validated in full."""
    K = _kernels or _compiled()
    P = _packed(machine)
    one, many = (
        (K.tip_jacobian_one, K.tip_jacobians) if jacobian else (K.tip_position_one, K.tip_positions)
    )
    if type(q) is np.ndarray and q.ndim == 1:
        out = np.empty((6, P.shape[0]) if jacobian else 3)
        try:
            if one(P, q, out):
                return out
        except Exception:  # noqa: BLE001 - numba's typeof of odd input: validated below
            pass
    elif lean_rows(machine.n, (q,)):
        out = many(P, q, check=True)
        if out is not None:
            return out
    qb, single = as_batch("q", q, machine.n)
    out = many(P, np.ascontiguousarray(qb))
    return out[0] if single else out


def frame_transforms(machine: Machine, q) -> np.ndarray:
    """Transforms of every DH frame in the base frame.

    Parameters
    ----------
    machine : Machine
        The machine (:func:`backhoe.load_machine`).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad].

    Returns
    -------
    ndarray, shape (n+1, 4, 4) or (N, n+1, 4, 4)
        ``{0}T{i}`` for i = 0 (the base, identity) to n (the bucket tip frame).
    """
    qb, single = as_batch("q", q, machine.n)
    T = frames(machine, qb)
    return T[0] if single else T


@documents_fast
def tip_position(machine: Machine, q, *, fast: bool | None = None) -> np.ndarray:
    """Bucket tip position in the base frame, shape (3,) or (N, 3) [m].

    Parameters
    ----------
    machine : Machine
        The machine (:func:`backhoe.load_machine`).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad].
    {fast}

    Returns
    -------
    ndarray, shape (3,) or (N, 3)
        The origin of the last DH frame [m], base frame.
    """
    if use_fast(fast, q, *_TIP_S):
        return _fast(machine, q, False)
    check_machine(machine)
    qb, single = as_batch("q", q, machine.n)
    p = frames(machine, qb)[:, -1, :3, 3]
    return p[0] if single else p


def com_positions(machine: Machine, q) -> np.ndarray:
    """Centres of mass of the links in the base frame, shape (n, 3) or (N, n, 3) [m].

    Parameters
    ----------
    machine : Machine
        The machine (:func:`backhoe.load_machine`).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad].

    Returns
    -------
    ndarray, shape (n, 3) or (N, n, 3)
        Row i is link i's centre of mass [m], base frame.
    """
    qb, single = as_batch("q", q, machine.n)
    T = frames(machine, qb)[:, 1:]
    p = np.einsum("nijk,ik->nij", T[..., :3, :3], machine.com) + T[..., :3, 3]
    return p[0] if single else p


@documents_fast
def tip_jacobian(machine: Machine, q, *, fast: bool | None = None) -> np.ndarray:
    """Geometric Jacobian of the bucket tip in the base frame.

    Parameters
    ----------
    machine : Machine
        The machine (:func:`backhoe.load_machine`).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad].
    {fast}

    Returns
    -------
    ndarray, shape (6, n) or (N, 6, n)
        Rows 0-2 map joint rates [rad/s] to tip linear velocity [m/s], rows 3-5 to the
        angular velocity of the bucket [rad/s], all in the base frame.
    """
    if use_fast(fast, q, *_JAC_S):
        return _fast(machine, q, True)
    check_machine(machine)
    qb, single = as_batch("q", q, machine.n)
    J = jacobian_from_frames(frames(machine, qb))
    return J[0] if single else J


def digging_plane(machine: Machine, q) -> np.ndarray:
    """Transform of the frame whose x-y plane is the digging plane, shape (4, 4) or (N, 4, 4).

    This is the base frame {0} for a 3-DOF machine and frame {1} (after the swing) for a
    4-DOF one; the boom, arm and bucket turn about its z axis.

    Parameters
    ----------
    machine : Machine
        The machine (:func:`backhoe.load_machine`).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad].

    Returns
    -------
    ndarray, shape (4, 4) or (N, 4, 4)
        ``{0}T{k}`` (lengths [m]) of the digging plane's frame.
    """
    qb, single = as_batch("q", q, machine.n)
    T = frames(machine, qb)[:, planar_start(machine)]
    return T[0] if single else T


def bucket_angle(machine: Machine, q) -> np.ndarray:
    """Angle of the bucket link (pivot to tip) to the digging plane's x axis [rad].

    It is theta_2 + theta_3 + theta_4 (DH angles) for a planar boom-arm-bucket.

    Parameters
    ----------
    machine : Machine
        The machine (:func:`backhoe.load_machine`).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad].

    Returns
    -------
    ndarray, shape () or (N,)
        phi [rad], unwrapped (the plain sum of the DH angles).
    """
    qb, single = as_batch("q", q, machine.n)
    k = planar_start(machine)
    phi = (qb[:, k:] + machine.theta_offset[k:]).sum(axis=1)
    return phi[0] if single else phi
