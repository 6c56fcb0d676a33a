"""The digging task driven through the hydraulic circuit (``action="spool"``): the machine's
``[circuit]`` model of ``simulate(actuation="hydraulic")`` (backhoe.sim.hydraulic), its run
built by :func:`backhoe.sim.hydraulic.prepare_hydraulic` with the agent as a held spool
controller. Each environment keeps the hydraulic kernel's own state between steps (its state
vector: q, qd, chamber pressures, spool positions, payload, mobilisation; the soil's warm
start, the dump's start and the Rosenbrock method's kept Jacobian), so an episode under a spool
sequence is the one simulate() run under that spool log, sample for sample.

Every array is batched along B episodes; units SI (pressures Pa gauge), angles in radians.
"""

from __future__ import annotations

import numpy as np

from backhoe.env.outcome import (
    ENERGY_FLOOR,
    RELIEF_PENALTY,
    STOP_PENALTY,
    set_timing_and_reward,
    step_outcome,
)
from backhoe.errors import InputError
from backhoe.hydraulics.api import joint_limits
from backhoe.machines import load_machine
from backhoe.sim import hydraulic as hyd
from backhoe.sim import kernel
from backhoe.sim.kernel import hydraulic as hk
from backhoe.sim.setup import real

__all__ = ["SpoolTask", "PRESSURE_BOUND"]

PRESSURE_BOUND = 1e9  # Pa: a chamber pressure beyond it ends an episode (a blow-up)


def _agent(t, q, qd, ref):  # the run's controller slot (mode "python"); the task sets xc itself
    raise AssertionError("the task steps the run itself")  # pragma: no cover


class SpoolTask:
    """B digging episodes driven by spool commands (docs/env.md, "Spool actions"); the options
    are :class:`backhoe.env.core.Task`'s, plus `pressure0` (as simulate's)."""

    def __init__(self, B=1, *, machine="mini-backhoe", soil="loam", terrain="flat:-0.8",
                 soil_model=None, cycle="work-cycle", q0=None, dt=1e-3, control_period=None,
                 episode_length=None, action="spool", normalize=True, torque_scale=None,
                 force_limits=True, end_stops=True, start_noise=0.0, energy_floor=ENERGY_FLOOR,
                 relief_penalty=RELIEF_PENALTY, stop_penalty=STOP_PENALTY, terminate_full=True, fast=None,
                 pressure0=None):  # fmt: skip
        m = load_machine(machine) if isinstance(machine, str) else machine
        if torque_scale is not None or normalize is not True:
            raise InputError('`torque_scale` and `normalize` are not for action="spool" '
                             "(spool commands are in [-1, 1])")  # fmt: skip
        if fast not in (None, True, False):
            raise InputError(f"`fast` must be None, True or False; got {fast!r}")
        self.m, self.n, self.k, self.B, self.action = m, m.n, 0, int(B), "spool"
        dt = set_timing_and_reward(
            self, dt, control_period, start_noise=start_noise, energy_floor=energy_floor,
            relief_penalty=relief_penalty, stop_penalty=stop_penalty, terminate_full=terminate_full,
        )  # fmt: skip
        if cycle is None and (q0 is None or episode_length is None):
            raise InputError("without a `cycle`, give `q0` [rad] (n,) and `episode_length` [s]")
        if soil is None and terrain is not None:
            raise InputError("`terrain` needs a `soil` (soil=None digs nothing)")
        self.run = hyd.prepare_hydraulic(
            m, cycle, _agent, soil, dt, "ros2", gains=None, soil_model=soil_model,
            terrain=terrain if soil is not None else None, q0=q0,
            qd0=None if q0 is None else np.zeros(m.n), duration=episode_length if cycle is None
            else None, end_stops=end_stops, hold=True, cycle_loads=True, oversample=1,
            rtol=1e-8, atol=1e-10, tracking_tolerance=None, pressure0=pressure0,
            force_limits=force_limits, record=[],
        )  # fmt: skip
        N = self.run.t_grid.size
        if cycle is not None and episode_length is not None:
            N = min(N, int(np.searchsorted(self.run.t_grid, real("episode_length", episode_length,
                                                                 low=0.0) + 1e-9 * dt)))  # fmt: skip
        self.steps = (N - 1) // self.sub
        if self.steps < 1:
            raise InputError(
                f"the episode is shorter than one `control_period` {self.sub * dt:g} s"
            )
        self.fast = fast if fast is not None else kernel.available()
        unit = self.run.plant.unit if self.run.soil is not None else None
        self.entry = hyd.entries(m, unit, compiled=self.fast).run
        self.args = hyd.args_for(self.run, 0)
        self.lo, self.hi = joint_limits(m).T
        self.capacity = m.bucket.heaped_capacity if m.bucket is not None else 0.0
        self.density = (
            float(np.ravel(self.run.plant.density)[0]) if self.run.soil is not None else 0.0
        )
        self.kernel = None  # the vector env groups episodes by sample index
        self.state = None

    def action_bounds(self):
        """(low, high) (3,): spool positions commanded [-]: boom, arm, bucket."""
        return -np.ones(3), np.ones(3)

    def observation_bounds(self):
        """(low, high) of the observation [q (3) rad, qd (3) rad/s, cap pressures (3) Pa, rod
        pressures (3) Pa, spool positions (3), tip force (3) N base frame, payload (1) m^3]."""
        p = np.full(6, PRESSURE_BOUND)
        low = np.r_[self.lo - 1.0, -np.full(3, 50.0), np.full(6, hk.VAPOUR_PRESSURE),
                    -np.ones(3), -np.full(3, 1e7), 0.0]  # fmt: skip
        high = np.r_[self.hi + 1.0, np.full(3, 50.0), p, np.ones(3), np.full(3, 1e7),
                     max(self.capacity, 1e-12)]  # fmt: skip
        return low, high

    def reset(self, rows, rng):
        """Start the episodes `rows` at the run's start (angles perturbed by +-start_noise [rad]
        from `rng`), at rest, with the run's start pressures and closed spools."""
        if self.state is None:
            self.state = dict(i=np.zeros(self.B, dtype=int), ws=[None] * self.B,
                              out=[None] * self.B)  # fmt: skip
        for j in np.atleast_1d(rows):
            ws = hyd.work()
            ws.y[:] = self.args.y0
            if self.start_noise > 0:
                ws.y[hk.IQ : hk.IQ + 3] += rng.uniform(-self.start_noise, self.start_noise, 3)
            st = np.zeros(hk.S_SIZE)
            st[hk.S_ERR : hk.S_ERR + 3], st[hk.S_FIRST] = np.nan, -1.0
            out = hyd.HydOut(np.zeros((1, hk.NY)), np.zeros((1, 3)), np.zeros((1, 3)),
                             np.zeros((1, hk.NAUX)), st)  # fmt: skip
            self.state["ws"][j], self.state["out"][j] = ws, out
            self.state["i"][j] = 0

    def _obs(self, j):
        y, aux = self.state["ws"][j].y, self.state["out"][j].AUX[0]
        tip = (aux[hk.A_SFX], aux[hk.A_SFY], 0.0)  # a 3-joint machine: the base's plane
        return np.r_[y[: hk.IX + 3], tip, y[hk.IPAY]]

    def observe(self, rows, cmd=None):
        """(observation (b, 19), within its bounds (b,)): the state, and the tip force of the
        last sample evaluated (0 at a reset)."""
        obs = np.array([self._obs(j) for j in np.atleast_1d(rows)])
        low, high = self.observation_bounds()
        ok = np.all(np.isfinite(obs) & (obs >= low) & (obs <= high), axis=1)
        return np.clip(np.nan_to_num(obs), low, high), ok

    def step(self, rows, action):
        """One control step of the episodes `rows` (sharing one sample index) under the spool
        commands `action` (b, 3) in [-1, 1]; as Task.step."""
        x = np.asarray(action, dtype=float).reshape(len(rows), 3)
        if not np.all(np.abs(x) <= 1.0):  # NaN too
            raise InputError(f"a spool action must be in [-1, 1] (boom, arm, bucket); got {x!r}")
        i0 = int(self.state["i"][rows[0]])
        b = len(rows)
        energy, relief, stops, start = np.zeros(b), np.zeros(b), np.zeros(b), np.zeros(b)
        blown = np.zeros(b, dtype=bool)
        T = self.run.t_grid
        for r, j in enumerate(rows):
            ws, out = self.state["ws"][j], self.state["out"][j]
            start[r] = ws.y[hk.IPAY]
            before = out.ST.copy()
            ws.xc[:] = x[r]
            for i in range(i0, i0 + self.sub):  # one sample a call: its power is read after it
                if self.entry(self.args, out, ws, i, i + 1) <= i:
                    blown[r] = True
                    break
                energy[r] += (T[i + 1] - T[i]) * out.AUX[0, hk.A_POW + hk.P_SHAFT]
            d = out.ST - before
            relief[r] = d[hk.S_FORCES : hk.S_FORCES + 3].sum()
            stops[r] = d[hk.S_STOPS : hk.S_STOPS + 3].sum()
        i1 = i0 + self.sub
        self.state["i"][rows] = i1
        obs, ok = self.observe(rows)
        payload = np.array([self.state["ws"][j].y[hk.IPAY] for j in rows])
        return step_outcome(self, obs, ok, payload, start, energy, relief, stops, blown, i1)
