"""The adaptive runner: scipy's DOP853 with the controller evaluated continuously, the output
sampled on the run's time grid; each stroke end reported as an event (one rollout).

A run that blows up ends as a failure instead of creeping on with ever smaller steps: the
integration stops when the state leaves ``BLOW_UP`` (|q| in rad, |qd| in rad/s) or the right-hand
side has been evaluated ``MAX_RHS_PER_SAMPLE`` times per output sample (plus a start budget).
"""

from __future__ import annotations

import numpy as np

from backhoe.hydraulics.geometry import cylinder_kinematics
from backhoe.sim.recording import Recording
from backhoe.sim.reference import dump_intervals

__all__ = ["run_ivp", "BLOW_UP", "MAX_RHS_PER_SAMPLE", "RHS_BUDGET_BASE"]

BLOW_UP = 1e6  # rad and rad/s: far beyond any joint range or rate of the machine
MAX_RHS_PER_SAMPLE = 100  # measured < 1 per sample on the tests' runs
RHS_BUDGET_BASE = 10_000


class _Abort(Exception):
    """Raised inside the right-hand side to end the integration with a message."""


def _events(run, unpack):
    """One non-terminal event per cylinder end (min, max) for a single rollout."""
    m = run.machine
    if m.hydraulics is None or run.B != 1:
        return []
    out = []
    for c, cyl in enumerate(m.hydraulics.cylinders):
        for end, bound in (("min", cyl.length_min), ("max", cyl.length_max)):

            def e(t, y, c=c, bound=bound):
                s, _, _ = cylinder_kinematics(m, unpack(y)[0])
                return s[0, c] - bound

            e.terminal = False
            e.name = (cyl.name, end)
            out.append(e)
    return out


def run_ivp(run) -> Recording:
    B, n, t_grid = run.B, run.n, run.t_grid
    plant, loop = run.plant, run.loop
    nz = loop.nz
    budget = [MAX_RHS_PER_SAMPLE * t_grid.size + RHS_BUDGET_BASE]

    def unpack(y):
        Y = y.reshape(B, 2 * n + 2 + nz)  # q, qd, payload, mobilisation, controller state
        return Y[:, :n], Y[:, n : 2 * n], Y[:, 2 * n], Y[:, 2 * n + 1], Y[:, 2 * n + 2 :]

    dumps = dump_intervals(t_grid, run.dump)

    def rhs(t, y):
        budget[0] -= 1
        if budget[0] < 0:
            raise _Abort(f"stopped at t = {t:.4f} s after too many steps ({MAX_RHS_PER_SAMPLE} "
                         "right-hand sides per output sample): the run is stiff or blowing up")  # fmt: skip
        if not np.all(np.abs(y) < 1e3 * BLOW_UP):  # a trial state past the blow-up event
            raise _Abort(f"the state blew up (|y| >= {1e3 * BLOW_UP:g}) at t = {t:.4f} s")
        qq, vv, pp, mm, zz = unpack(y)
        cmd, zr = loop.command(t, None, qq, vv, zz)
        tq, _ = plant.actuator(qq, cmd)
        a, _, r, mr = plant.accel(qq, vv, tq, pp, mm, run.load_at(t))
        for t0, t1 in dumps:  # a dump empties the bucket linearly, as on the fixed-step path
            if t0 <= t < t1:
                r = -pp / max(t1 - t, 1e-9)
        return np.concatenate([vv, a, r[:, None], mr[:, None], zr], axis=1).ravel()

    def blow_up(t, y):
        Y = y.reshape(B, -1)[:, : 2 * n]
        return BLOW_UP - np.max(np.abs(Y)) if np.all(np.isfinite(Y)) else -1.0

    blow_up.terminal, blow_up.direction = True, -1
    ev = _events(run, unpack)
    Y0 = np.concatenate([run.q0, run.qd0, np.zeros((B, 2 + nz))], axis=1)
    y0 = np.ascontiguousarray(Y0).ravel()
    rec = Recording.empty(B, t_grid.size, n, run.machine.hydraulics is not None)
    try:
        from scipy.integrate import solve_ivp  # 0.7 s import: only this integrator needs it

        sol = solve_ivp(rhs, (t_grid[0], t_grid[-1]), y0, method="DOP853", t_eval=t_grid,
                        rtol=run.rtol, atol=run.atol, events=[*ev, blow_up])  # fmt: skip
    except _Abort as stop:  # the start alone is recorded
        sol = None
        message = str(stop)
    if sol is not None:
        message = str(sol.message)
        if sol.status == 1:
            message = f"the state blew up (|q| or |qd| >= {BLOW_UP:g}) at t = {sol.t[-1]:.4f} s"
        for e, te in zip(ev, sol.t_events, strict=False):
            rec.events += [(float(x), *e.name) for x in te]
        rec.events.sort()
    ys = y0[:, None] if sol is None else sol.y
    M = ys.shape[1]
    for i in range(M):
        qq, vv, pp, mm, zz = unpack(ys[:, i])
        cmd, _ = loop.command(t_grid[i], i, qq, vv, zz)
        tq, f = plant.actuator(qq, cmd)
        a, F, *_ = plant.accel(qq, vv, tq, pp, mm, run.load_at(t_grid[i]))
        rec.record(i, qq, vv, a, tq, cmd, F, pp, f)
    rec.stop(M, message, ok=sol is not None and sol.status == 0 and M == t_grid.size)
    return rec
