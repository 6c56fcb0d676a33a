"""The smoothing of Coulomb friction's sign, one home for the plant and the regressor (SI).

Coulomb friction is ``f_c tanh(v / eps)``: a smooth sign, so the plant's right-hand side stays
differentiable and the identification's regressor uses the very same function.
"""

__all__ = ["COULOMB_EPS", "CYLINDER_COULOMB_EPS"]

#: rad/s: the joints' Coulomb friction smoothed as tanh(qd / COULOMB_EPS) (backhoe.sim.plant)
COULOMB_EPS = 1e-3
#: m/s: the cylinders' Coulomb friction smoothed as tanh(sd / CYLINDER_COULOMB_EPS); the
#: hydraulic kernel's FRICTION_EPS (backhoe.sim.kernel.hydraulic, kept there: the kernel's
#: numba cache hashes that file) has the same value, checked by tests/identify
CYLINDER_COULOMB_EPS = 1e-3
