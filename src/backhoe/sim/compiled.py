"""The runner on the compiled kernel (:mod:`backhoe.sim.kernel`): one rollout per call of
``codegen.run_fast``, the rollouts after the first on one thread per core (the kernel releases
the GIL and the rollouts are independent)."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from backhoe.sim.kernel import codegen, simd
from backhoe.sim.kernel import soil as kernel_soil
from backhoe.sim.memo import by_identity
from backhoe.sim.recording import Recording, stats_layout
from backhoe.sim.reference import plane_axes, stage_loads
from backhoe.soil.interaction import soil_state
from backhoe.soil.models import Soil

__all__ = ["run_compiled", "soil_args"]


def soil_args(run, j):
    """The kernel's soil arguments for rollout j, or None without soil."""
    if run.soil is None:
        return None
    m, plant = run.machine, run.plant
    pts = run.terrain.points
    density = plant.density
    return dict(
        P=kernel_soil.soil_parameters(run.soil_model, run.soil, j, m.bucket,
                                      m.a[-1] - m.hydraulics.tooth_length,
                                      plant.mobilisation_distance),
        px=np.ascontiguousarray(pts[:, 0]), py=np.ascontiguousarray(pts[:, 1]),
        capacity=m.bucket.heaped_capacity,
        density=float(np.ravel(density)[j] if np.ndim(density) else density),
        unit=plant.unit, dump=run.dump,
    )  # fmt: skip


def _recording(B, N, n, tip_force, keep):
    """(the recording the kernel fills, FS (B, N or 1, 2) its tip forces in the digging plane,
    CS (B, 7, N) or None the room for the cosines and sines the kernel computes the cylinder
    forces from after its loop, when they are kept with the commands they are computed from
    (codegen.run_fast's `cs`)).
    Every sample the kernel runs is written (and the recording is cut there), so only the tip
    force, left alone without loads or soil, is zeroed; FS is then one row the kernel writes
    over. An output not kept has one row per rollout, which the kernel writes over.

    The series (and CS) are disjoint views of one block (one allocation instead of ten): the C
    allocator keeps a block of this size on its heap between calls instead of returning it to
    the system, so a later run writes into resident pages instead of faulting in fresh ones
    (about 400 page faults, 0.9 ms, in every other call of paper-dig with separate arrays).
    Each series is writable and no two share an element; a series kept alive keeps the block."""
    late = keep[5] and keep[4]
    rows = [N if k else 1 for k in keep] + [N if keep[6] and tip_force else 1, 7 if late else 0]
    widths = (n, n, n, n, n, 3, 3, 1, 2, N)
    block = np.empty(B * sum(r * w for r, w in zip(rows, widths, strict=True)))
    views, start = [], 0
    for r, w in zip(rows, widths, strict=True):
        views.append(block[start : start + B * r * w].reshape(B, r, w))
        start += B * r * w
    q, qd, qdd, tau, cmd, f, F, V, FS, CS = views
    if not tip_force:
        F[...] = 0.0
    rec = Recording(q, qd, qdd, tau, cmd, f, F, V[:, :, 0], N, np.ones(B, dtype=bool),
                    stats=np.empty((B, stats_layout(n)["size"])),
                    ran=np.empty(B, dtype=np.int64))  # fmt: skip
    return rec, FS, CS if late else None


_SOIL_CHECKED: dict = {}


def _check_soil(run):
    """The numpy soil model once at the start, for its checks and errors (1.5-3 ms: McKyes'
    grid search in Python), remembered for a frozen machine and a single Soil with
    the same model, terrain and start, which a Monte Carlo or benchmark repeats."""

    def check():
        soil_state(run.machine, run.q0, run.qd0, run.soil, run.soil_model, run.terrain,
                   np.zeros(run.B))  # fmt: skip
        return True

    if not isinstance(run.soil, Soil) or run.soil.batch_shape:  # floats only: hash and == hold
        check()
        return
    start = (run.q0.tobytes(), run.qd0.tobytes(), run.terrain.points.tobytes())
    by_identity(_SOIL_CHECKED, (run.machine,), (run.soil, run.soil_model, start), check)


def _run_simd(run, rec, euler, tol, keep, rollout) -> np.ndarray:
    """The batch on the SIMD kernel (simd.LANES rollouts per call, the calls on one thread per
    core) into `rec`; a lane it flags is rerun by `rollout` on the one-rollout kernel. Returns
    the samples run per rollout (B,)."""
    m, B, N, ctrl, plant = run.machine, run.B, run.t_grid.size, run.loop.ctrl, run.plant
    same = run.model is m or run.model.parameter_key() == m.parameter_key()
    kernel = simd.build(m, None if same else run.model)
    a = codegen.kernel_args(
        m, same, run.ref.traj, run.q0[0], run.qd0[0], run.controller, np.zeros(m.n),
        np.zeros(m.n), run.force_limits, run.end_stops, plant.stop_k, plant.stop_c, plant.lo,
        plant.hi, euler=euler, tol=tol, keep=keep,
    )  # fmt: skip
    kp, kd = (np.broadcast_to(x, (B, m.n)) for x in (ctrl.kp, ctrl.kd))
    works = simd.pack(run.q0, run.qd0, kp, kd)
    with ThreadPoolExecutor(max_workers=min(len(works), run.threads)) as pool:
        list(pool.map(lambda w: kernel(a, w, N), works))
    stats, last, bad = simd.unpack(works, B)
    rec.stats[:] = stats
    n = m.n
    for k, x in enumerate((rec.q, rec.qd, rec.qdd, rec.tau, rec.cmd)):  # the last sample's
        x[:, -1] = last[:, k * n : (k + 1) * n]
    rec.f[:, -1], rec.V[:, -1] = last[:, 5 * n :], 0.0
    ran = np.full(B, N)
    for j in np.flatnonzero(bad):
        ran[j] = rollout(j)
    rec.ran[:] = ran
    return ran


def run_compiled(run) -> Recording:
    m, B, N = run.machine, run.B, run.t_grid.size
    ctrl, plant = run.loop.ctrl, run.plant
    loads = stage_loads(run.ref.traj) if run.loads_active else None
    tip = loads is not None or run.soil is not None
    keep = list(run.record)
    if keep[6] and tip and m.n > 3:  # the base frame's tip force needs the swing angle
        keep[0] = True
    rec, FS, CS = _recording(B, N, run.n, tip_force=tip, keep=keep)
    keep_out = [*keep[:6], keep[6] and tip, keep[7]]  # FS: one row without a tip force
    euler = run.integrator == "semi-implicit-euler"
    tol = np.inf if run.tracking_tolerance is None else run.tracking_tolerance
    if run.soil is not None:  # the numpy soil model once: the same checks and errors
        _check_soil(run)

    def rollout(j):  # one rollout on the kernel, written into block j of the recording
        soil_j = soil_args(run, j)
        mine = (rec.q[j], rec.qd[j], rec.qdd[j], rec.tau[j], rec.cmd[j], rec.f[j],
                FS[j], rec.V[j], rec.stats[j])  # fmt: skip
        ran, Qf, *_, FSf, _, _ = codegen.run_fast(
            m, run.model, run.ref.traj, run.q0[j], run.qd0[j], run.controller,
            ctrl.kp[j] if ctrl.kp.ndim == 2 else ctrl.kp,
            ctrl.kd[j] if ctrl.kd.ndim == 2 else ctrl.kd, run.force_limits, run.end_stops,
            plant.stop_k, plant.stop_c, plant.lo, plant.hi, loads=loads, soil=soil_j, out=mine,
            euler=euler, tol=tol, keep=keep_out, cs=None if CS is None else CS[j],
        )  # fmt: skip
        if tip and keep[6] and m.n == 3:  # the plane is the base's
            rec.F[j, :, :2], rec.F[j, :, 2] = FSf, 0.0
        elif tip and keep[6]:  # the tip force in the base frame
            rec.F[j] = np.einsum("nij,nj->ni", plane_axes(m, Qf), FSf)
        rec.ran[j] = ran
        return ran

    if B >= simd.MIN_BATCH and simd.eligible(m, run.soil, loads, keep):
        ran = _run_simd(run, rec, euler, tol, keep, rollout)
    else:  # rollout 0 first (it compiles the kernel on a first call), then the rest in parallel
        ran = [rollout(0)]
        if B > 1:
            with ThreadPoolExecutor(max_workers=min(B - 1, run.threads)) as pool:
                ran += list(pool.map(rollout, range(1, B)))
        ran = np.array(ran)
    shortest = int(ran.min())
    if shortest < N:
        rec.stop(shortest, f"the state became non-finite at t = {run.t_grid[shortest]:.4f} s")
        rec.ok[:] = ran >= N
        if all(keep):  # the outcomes of the recording cut at the shortest rollout, as before
            rec.stats = None
    for name, k in zip(("q", "qd", "qdd", "tau", "cmd", "f", "F", "V"), run.record, strict=True):
        if not k:
            setattr(rec, name, None)
    return rec
