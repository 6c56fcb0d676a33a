"""The DH chain: one link's transform, every frame of a batch, the geometric Jacobian.

Standard DH: ``{i-1}T{i} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` with DH
``theta_i = q_i + theta_offset_i``. The origin of frame {i} is at the distal end of link i;
the bucket tip is the origin of the last frame. These work on validated (N, n) batches and are
shared by every layer above; the public, validating functions are in :mod:`.forward`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["dh_transform", "frames", "jacobian_from_frames", "planar_start"]


def dh_transform(theta, d, a, alpha) -> np.ndarray:
    """Homogeneous transform ``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` (standard DH).

    Parameters
    ----------
    theta : float or array_like, shape (...)
        Joint angle about z_{i-1} [rad]; the four arguments broadcast together.
    d : float or array_like, shape (...)
        Offset along z_{i-1} [m].
    a : float or array_like, shape (...)
        Link length along x_i [m].
    alpha : float or array_like, shape (...)
        Twist about x_i [rad].

    Returns
    -------
    ndarray, shape (..., 4, 4)
        ``{i-1}T{i}`` (lengths [m]) for the broadcast shape of the arguments.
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


def frames(machine, q: np.ndarray) -> np.ndarray:
    """(N, n+1, 4, 4) transforms {0}T{i} for i = 0..n from a validated (N, n) batch."""
    N, n = q.shape
    local = dh_transform(q + machine.theta_offset, machine.d, machine.a, machine.alpha)
    out = np.empty((N, n + 1, 4, 4))
    out[:, 0] = np.eye(4)
    for i in range(n):
        out[:, i + 1] = out[:, i] @ local[:, i]
    return out


def jacobian_from_frames(T: np.ndarray) -> np.ndarray:
    """(N, 6, n) geometric Jacobians of the tip (linear rows, then angular) from frames (N, n+1, 4, 4)."""
    z = T[:, :-1, :3, 2]
    o = T[:, :-1, :3, 3]
    tip = T[:, -1, :3, 3]
    J = np.empty((T.shape[0], 6, T.shape[1] - 1))
    J[:, :3, :] = np.cross(z, tip[:, None, :] - o).transpose(0, 2, 1)
    J[:, 3:, :] = z.transpose(0, 2, 1)
    return J


def planar_start(machine) -> int:
    """Index of the boom joint: 0 for a 3-DOF machine, 1 when a swing comes first."""
    return machine.n - 3
