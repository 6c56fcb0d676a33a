"""The batched plant's rigid-body dynamics on the compiled kernel (numba): the machine's M and
C qd + G from backhoe.mass_matrix and backhoe.inverse_dynamics with ``fast=True`` on (B, n)
arrays, in place of the numpy closed forms; everything else (relief limits, end-stops, friction,
soil and payload) stays the plant's own."""

from __future__ import annotations

from backhoe.dynamics.api import inverse_dynamics, mass_matrix
from backhoe.errors import InputError
from backhoe.sim.plant import Plant

__all__ = ["compiled_plant", "CompiledRigid"]


class CompiledRigid:
    """M(theta) and C qd + G on the compiled kernel, with the interface of the plant's
    closed forms (``mass(th)``, ``tau(th, qd, qdd, g)``); th = q + theta_offset [rad]."""

    def __init__(self, machine):
        self.m = machine

    def mass(self, th):
        return mass_matrix(self.m, th - self.m.theta_offset, fast=True)

    def tau(self, th, qd, qdd, g):
        return inverse_dynamics(self.m, th - self.m.theta_offset, qd, qdd, fast=True)


def _numba() -> bool:
    try:
        import numba  # noqa: F401  (only whether it is installed)
    except ImportError:
        return False
    return True


def compiled_plant(task, fast) -> bool:
    """Put the task's plant on the compiled rigid-body kernel when `fast` (None: if numba is
    installed); True without numba is an InputError. Returns whether it did."""
    if fast is False:
        return False
    if not _numba():
        if fast:
            raise InputError("`fast=True` needs numba: pip install 'backhoe[fast]'")
        return False
    plant = task.run.plant
    if type(plant) is not Plant:  # pragma: no cover - the run builds a Plant
        raise InputError("the compiled path needs backhoe's Plant")
    fast_plant = Plant.__new__(Plant)
    fast_plant.__dict__.update(plant.__dict__)
    fast_plant.__dict__["cm"] = CompiledRigid(task.m)
    task.run.plant = fast_plant
    return True
