"""The task's control steps on the compiled kernel (numba): the generated closed loop of
:mod:`backhoe.sim.kernel.codegen` with the agent's command held (its law 2, joint torques, or 3,
the swing's torques and the cylinders' forces through the moment arms at every sample), run for
the control period's samples per call and resumed from the state the last call left (angles,
rates, payload, mobilisation, the soil's warm start, the dump's start). The B environments are
split over one thread per core (the kernel releases the GIL). The numbers are the numpy task's
to rounding (``tests/env``)."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from types import SimpleNamespace

import numpy as np

from backhoe.errors import InputError
from backhoe.sim.compiled import soil_args
from backhoe.sim.recording import stats_layout
from backhoe.sim.reference import plane_axes, stage_loads

__all__ = ["KernelSteps", "numba_available"]

LAWS = {"torque": 2, "force": 3}  # the generated kernel's law codes of a held command
RESUME = 6  # resume state: payload [m^3], mobilisation [-], warm start (angle, cos, sin), dumped
CHUNK = 64  # environments per kernel call at least (one call per thread otherwise)


def numba_available() -> bool:
    try:
        import numba  # noqa: F401  (only whether it is installed)
    except ImportError:
        return False
    return True


class KernelSteps:
    """Control steps of a :class:`backhoe.env.core.Task` on the compiled kernel."""

    def __init__(self, task):
        if not numba_available():
            raise InputError("`fast=True` needs numba: pip install 'backhoe[fast]'")
        from backhoe.sim.kernel import codegen  # imports numba: only when used

        run, m, plant = task.run, task.m, task.run.plant
        soil = soil_args(run, 0)
        self.envs = codegen.build(m, None, None if soil is None else soil["unit"]).envs
        N, n = run.t_grid.size, m.n
        ref = run.ref.traj if run.ref is not None else SimpleNamespace(
            t=run.t_grid, q=np.zeros((N, n)), qd=np.zeros((N, n)), qdd=np.zeros((N, n)))  # fmt: skip
        loads = stage_loads(run.ref.traj) if run.loads_active else None
        self.tip = loads is not None or soil is not None
        keep = [1, 1, 0, 1, 1, 1, int(self.tip), 1]  # QDD not needed
        z = np.zeros(n)
        a = codegen.kernel_args(m, True, ref, run.q0[0], run.qd0[0], "computed-torque", z, z,
                                run.force_limits, run.end_stops, plant.stop_k, plant.stop_c,
                                plant.lo, plant.hi, loads=loads, soil=soil, keep=keep)  # fmt: skip
        self.a = a._replace(law=LAWS[task.action], T=np.ascontiguousarray(run.t_grid, float))
        self.keep, self.task = keep, task
        self.threads = os.cpu_count() or 1

    def run(self, q, qd, U, X, I0):
        """The kernel from (q, qd) (b, n) [rad, rad/s], resume state X (b, 6) (updated) at the
        samples I0 (b,) over task.sub steps under U (b, n) held. Returns (Q, QD, TAU, CMD, F,
        FS, PV: each (b, sub + 1, ...) over the samples run, and RAN (b,) where each stopped)."""
        b, n, s = q.shape[0], self.task.n, self.task.sub
        rows = [s + 1 if k else 1 for k in self.keep]
        widths = (n, n, n, n, n, 3, 2)
        out = [np.zeros((b, r, w)) for r, w in zip(rows[:7], widths, strict=True)]
        out.append(np.zeros((b, rows[7])))
        ST = np.zeros((b, stats_layout(n)["size"]))
        RAN = np.zeros(b, dtype=np.int64)
        q, qd, U = (np.ascontiguousarray(x, dtype=float) for x in (q, qd, U))
        I0 = np.ascontiguousarray(I0, dtype=np.int64)

        def call(lo_hi):
            return self.envs(self.a, *out, ST, q, qd, U, X, I0, RAN, lo_hi[0], lo_hi[1], s)

        step = max(CHUNK, -(-b // self.threads))
        chunks = [(lo, min(lo + step, b)) for lo in range(0, b, step)]
        if len(chunks) == 1:
            call(chunks[0])
        else:
            with ThreadPoolExecutor(max_workers=len(chunks)) as pool:
                list(pool.map(call, chunks))
        Q, QD, _, TAU, CMD, F, FS, PV = out
        return Q, QD, TAU, CMD, F, FS, PV, RAN

    def tip_force(self, Q, FS):
        """(b, 3) [N] base frame, of the last sample's tip force FS (b, 2) in the digging plane
        at angles Q (b, n)."""
        b = FS.shape[0]
        if not self.tip:
            return np.zeros((b, 3))
        if self.task.n == 3:  # the plane is the base's
            return np.concatenate([FS, np.zeros((b, 1))], axis=1)
        return np.einsum("bij,bj->bi", plane_axes(self.task.m, Q), FS)
