"""The regressor Y(q, qd, qdd) of the inverse dynamics with friction: tau = Y pi.

The inertial columns come from the symbolic Lagrange-Euler model
(:mod:`backhoe.dynamics.regressor`, generated and cached per structure, numba-compiled when
numba is installed); the friction columns (:mod:`backhoe.identify.parameters` for the model) are
qd and tanh(qd / eps) per joint, or (ds/dq)^T sd and (ds/dq)^T tanh(sd / eps_s) per cylinder
through the exact moment arms (:func:`backhoe.cylinder_jacobian`, :func:`backhoe.cylinder_rates`).
"""

from __future__ import annotations

import numpy as np

from backhoe.batching import HAS_NUMBA, documents_fast, joint_batches, use_fast
from backhoe.dynamics.regressor import inertial_regressor
from backhoe.hydraulics.api import cylinder_jacobian, cylinder_rates
from backhoe.identify.parameters import check_friction
from backhoe.model.friction import COULOMB_EPS, CYLINDER_COULOMB_EPS

__all__ = ["regressor", "friction_columns"]

# s per call and per state of the numpy path (for fast=None; measured: 4-DOF ~ 8 us per state)
_CALL_S, _STATE_S = 3e-4, 5e-6


def friction_columns(machine, q, qd, friction) -> np.ndarray:
    """The friction block of Y for validated batches q, qd (N, n): (N, n, 2 k), per joint or
    cylinder its viscous then Coulomb column (zero columns for friction=None: k = 0)."""
    N, n = q.shape
    if friction == "joint":
        F = np.zeros((N, n, 2 * n))
        for j in range(n):
            F[:, j, 2 * j] = qd[:, j]
            F[:, j, 2 * j + 1] = np.tanh(qd[:, j] / COULOMB_EPS)
        return F
    if friction == "cylinder":
        J = cylinder_jacobian(machine, q, fast=False)  # (N, 3, n) [m/rad]
        sd = cylinder_rates(machine, q, qd)  # (N, 3) [m/s]
        F = np.empty((N, n, 6))
        F[:, :, 0::2] = np.swapaxes(J * sd[:, :, None], 1, 2)
        F[:, :, 1::2] = np.swapaxes(J * np.tanh(sd / CYLINDER_COULOMB_EPS)[:, :, None], 1, 2)
        return F
    return np.zeros((N, n, 0))


@documents_fast
def regressor(machine, q, qd, qdd, *, friction=None, fast: bool | None = None) -> np.ndarray:
    """The regressor Y with tau = Y pi, pi = ``standard_parameters(machine, friction=...)``.

    Parameters
    ----------
    machine : Machine
        The machine (:func:`backhoe.load_machine`); its geometry, gravity and structure enter,
        not its masses (Y does not depend on them).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad] (DH theta = q + theta_offset).
    qd : array_like, shape (n,) or (N, n)
        Joint rates [rad/s]; a single row broadcasts against a batch.
    qdd : array_like, shape (n,) or (N, n)
        Joint accelerations [rad/s^2]; a single row broadcasts against a batch.
    friction : {None, "joint", "cylinder"}
        Friction columns appended (:mod:`backhoe.identify.parameters`); "cylinder" needs the
        machine's ``[hydraulics]``.
    {fast}

    Returns
    -------
    ndarray, shape (n, p) or (N, n, p)
        Y [units of tau per unit of each parameter]: Y @ pi is the joint torque [N m] of
        ``backhoe.inverse_dynamics(machine, q, qd, qdd)`` (physical conventions, no load) plus
        the friction torque.

    Examples
    --------
    >>> import backhoe
    >>> from backhoe.identify import standard_parameters
    >>> m = backhoe.load_machine("mini-backhoe")
    >>> st = m.state("paper-breakout")
    >>> Y = backhoe.regressor(m, st.q, st.qd, st.qdd)
    >>> Y.shape
    (3, 30)
    >>> tau = backhoe.inverse_dynamics(m, st.q, st.qd, st.qdd)
    >>> bool(abs(Y @ standard_parameters(m) - tau).max() < 1e-9 * abs(tau).max())
    True
    """
    b, single, _ = joint_batches(machine, q=q, qd=qd, qdd=qdd)
    check_friction(machine, friction)
    compiled = use_fast(fast, b["q"], _CALL_S, _STATE_S) and HAS_NUMBA
    Y = inertial_regressor(machine, b["q"], b["qd"], b["qdd"], fast=compiled)
    if friction is not None:
        Y = np.concatenate([Y, friction_columns(machine, b["q"], b["qd"], friction)], axis=2)
    return Y[0] if single else Y
