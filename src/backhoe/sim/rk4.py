"""The fixed-step runners on the numpy path: classical Runge-Kutta, with the controller sampled
once per step and held (``hold=True``, a digital controller at 1/dt) or evaluated at every stage
against the interpolated reference (``hold=False``); and semi-implicit (symplectic) Euler, one
evaluation of the plant per step: qd += h qdd(q, qd), then q += h qd (the new rate)."""

from __future__ import annotations

import numpy as np

from backhoe.errors import InputError
from backhoe.sim.ivp import BLOW_UP
from backhoe.sim.recording import Recording

__all__ = ["run_rk4", "outputs", "advance", "stage"]


def _stage(run, z_size, hold):
    plant, loop = run.plant, run.loop

    def deriv(q, qd, payload, mob, z, t, cmd):
        """(qd, qdd, payload rate, mobilisation rate, controller-state rate) at a Runge-Kutta
        stage."""
        zr = np.zeros((q.shape[0], z_size))
        if not hold and loop.ctrl is not None:
            cmd, zr = loop.command(t, None, q, qd, z)
        tau, _ = plant.actuator(q, cmd)
        a, _, rate, m_rate = plant.accel(q, qd, tau, payload, mob, run.load_at(t))
        return qd, a, rate, m_rate, zr

    return deriv


def _step(deriv, x0, k1, t, h, cmd):
    """One classical Runge-Kutta step of (q, qd, payload, mobilisation, z) from x0 with slopes k1 at t."""
    k2 = deriv(*(x + 0.5 * h * d for x, d in zip(x0, k1, strict=True)), t + 0.5 * h, cmd)
    k3 = deriv(*(x + 0.5 * h * d for x, d in zip(x0, k2, strict=True)), t + 0.5 * h, cmd)
    k4 = deriv(*(x + h * d for x, d in zip(x0, k3, strict=True)), t + h, cmd)
    return tuple(
        x + h / 6 * (d1 + 2 * d2 + 2 * d3 + d4)
        for x, d1, d2, d3, d4 in zip(x0, k1, k2, k3, k4, strict=True)
    )


def _euler(x0, k1, h):
    """One semi-implicit Euler step of (q, qd, payload, mobilisation, z): the rates first, the
    angles with the new rates."""
    q, qd, payload, mob, z = x0
    _, qdd, rate, m_rate, zrate = k1
    qd = qd + h * qdd
    return q + h * qd, qd, payload + h * rate, mob + h * m_rate, z + h * zrate


def stage(run):
    """The right-hand side of one Runge-Kutta stage of `run` (what :func:`advance` takes)."""
    return _stage(run, run.loop.nz, run.hold)


def outputs(run, t, q, qd, payload, mob, cmd):
    """(applied torque, cylinder forces or None, qdd, tip force, sweep rate, mobilisation rate)
    of the rollouts in state (q, qd, payload, mob) at time t [s] under the commanded torque cmd
    (b, n) [N m]: the plant's relief limits, then its accelerations. Any b rows of the run."""
    tau, f = run.plant.actuator(q, cmd)
    qdd, F, rate, m_rate = run.plant.accel(q, qd, tau, payload, mob, run.load_at(t))
    return tau, f, qdd, F, rate, m_rate


def advance(run, deriv, i, x0, k1, cmd, dumped):
    """The state (q, qd, payload, mob, z) at sample i + 1 from x0 at sample i with its slopes
    k1 = (qd, qdd, sweep rate, mobilisation rate, controller-state rate) under the held command
    cmd; `dumped` (b,) is the payload as the current dump segment started. Returns (new state,
    dumped). A blown-up stage state raises InputError."""
    t, h = run.t_grid[i], run.t_grid[i + 1] - run.t_grid[i]
    if run.integrator == "semi-implicit-euler":
        q, qd, payload, mob, z = _euler(x0, k1, h)
    else:
        q, qd, payload, mob, z = _step(deriv, x0, k1, t, h, cmd)
    if run.soil is not None:
        payload = np.minimum(payload, run.machine.bucket.heaped_capacity)
        dump = run.dump
        if dump is not None and np.isfinite(dump[i + 1]):  # a dump empties it linearly
            if i == 0 or not np.isfinite(dump[i]):  # the dump starts at sample i
                dumped = x0[2].copy()
            payload = dumped * dump[i + 1]
    return (q, qd, payload, mob, z), dumped


def run_rk4(run) -> Recording:
    """Step the run over its time grid (RK4, or semi-implicit Euler when the run's integrator
    is "semi-implicit-euler"); stops at the first non-finite state."""
    t_grid, B, n = run.t_grid, run.B, run.n
    loop = run.loop
    N = t_grid.size
    rec = Recording.empty(B, N, n, run.machine.hydraulics is not None)
    q, qd, payload, mob = run.q0.copy(), run.qd0.copy(), np.zeros(B), np.zeros(B)
    z = np.zeros((B, loop.nz))
    deriv = stage(run)
    dumped = payload.copy()  # the payload as the current dump segment started
    for i in range(N):
        t = t_grid[i]
        if not (np.all(np.abs(q) < BLOW_UP) and np.all(np.abs(qd) < BLOW_UP)):  # NaN too
            rec.stop(i, f"the state became non-finite (or beyond {BLOW_UP:g}) at t = {t:.4f} s")
            break
        cmd, zrate = loop.command(t, i, q, qd, z)
        tau, f, qdd, F, rate, m_rate = outputs(run, t, q, qd, payload, mob, cmd)
        rec.record(i, q, qd, qdd, tau, cmd, F, payload, f)
        if i == N - 1:
            break
        x0 = (q, qd, payload, mob, z)
        k1 = (qd, qdd, rate, m_rate, zrate)
        try:  # the arguments are checked: only a blown-up stage state is refused in here
            (q, qd, payload, mob, z), dumped = advance(run, deriv, i, x0, k1, cmd, dumped)
        except InputError as err:
            rec.stop(i + 1, f"the state blew up in the step from t = {t:.4f} s ({err})")
            break
    return rec
