"""The digging task on a batch of B episodes: options checked, the run built by backhoe's own
:func:`backhoe.sim.setup.prepare`, and each control step made of the fixed-step samples of
:mod:`backhoe.sim.rk4` (the plant, soil, relief limits and end-stops exactly as simulate()
applies them). :class:`backhoe.env.DiggingEnv` is one episode of it, the vector env B.

Every array is batched along B episodes; units SI, angles in radians.
"""

from __future__ import annotations

import numpy as np

from backhoe.env.fast import KernelSteps, numba_available
from backhoe.env.outcome import (
    ENERGY_FLOOR,
    RELIEF_PENALTY,
    STOP_PENALTY,
    set_timing_and_reward,
    step_outcome,
)
from backhoe.env.spool import SpoolTask
from backhoe.errors import InputError
from backhoe.hydraulics.api import joint_limits
from backhoe.hydraulics.geometry import cylinder_kinematics
from backhoe.machines import load_machine
from backhoe.sim import rk4
from backhoe.sim.ivp import BLOW_UP
from backhoe.sim.setup import prepare, real

__all__ = ["Task", "make_task", "ACTIONS", "ENERGY_FLOOR", "RELIEF_PENALTY", "STOP_PENALTY", "RATE_BOUND",
           "ANGLE_MARGIN", "FORCE_BOUND"]  # fmt: skip

ACTIONS = ("torque", "force", "spool")
RATE_BOUND = 50.0  # rad/s: |qd| beyond it ends an episode (terminated: a blow-up)
ANGLE_MARGIN = 1.0  # rad: q beyond the stroke-limited range by this ends an episode
FORCE_BOUND = 1e7  # N: the observation's bound of the tip (soil) force components


def make_task(B, **options):
    """The task of B episodes for the options: :class:`Task` for torque and force actions,
    :class:`backhoe.env.spool.SpoolTask` for spool commands (``action="spool"``)."""
    if options.get("action") == "spool":
        return SpoolTask(B, **options)
    return Task(B, **options)


def _held(t, q, qd, ref):  # the run's controller slot; the task passes its commands itself
    raise AssertionError("the task steps the run itself")  # pragma: no cover


class Task:
    """B digging episodes of one machine in one ground, stepped together (see
    docs/env.md for the options)."""

    def __init__(self, B=1, *, machine="mini-backhoe", soil="loam", terrain="flat:-0.8",
                 soil_model=None, cycle="work-cycle", q0=None, dt=1e-2, control_period=None,
                 episode_length=None, action="torque", normalize=True, torque_scale=None,
                 force_limits=True, end_stops=True, start_noise=0.0,
                 energy_floor=ENERGY_FLOOR, relief_penalty=RELIEF_PENALTY,
                 stop_penalty=STOP_PENALTY, terminate_full=True, fast=False):  # fmt: skip
        m = load_machine(machine) if isinstance(machine, str) else machine
        if m.hydraulics is None:
            raise InputError("`machine` needs cylinders ([hydraulics]) for the digging task")
        if action not in ACTIONS:
            raise InputError(f"`action` must be one of {ACTIONS}; got {action!r}")
        if not isinstance(normalize, bool):
            raise InputError(f"`normalize` must be True or False; got {normalize!r}")
        self.m, self.n, self.k, self.B = m, m.n, m.n - 3, int(B)
        self.action, self.normalize = action, normalize
        dt = set_timing_and_reward(
            self, dt, control_period, start_noise=start_noise, energy_floor=energy_floor,
            relief_penalty=relief_penalty, stop_penalty=stop_penalty, terminate_full=terminate_full,
        )  # fmt: skip
        if cycle is None and q0 is None:
            raise InputError("without a `cycle`, give the start pose `q0` [rad] (n,)")
        if cycle is None and episode_length is None:
            raise InputError("without a `cycle`, give `episode_length` [s] > 0")
        if episode_length is not None:
            episode_length = real("episode_length", episode_length, low=0.0)
        ground = dict(soil=soil, terrain=terrain, soil_model=soil_model) if soil is not None else {}
        if soil is None and terrain is not None:
            raise InputError("`terrain` needs a `soil` (soil=None digs nothing)")
        q0 = None if q0 is None else np.broadcast_to(np.asarray(q0, dtype=float), (self.B, m.n))
        self.run = prepare(
            m, cycle, None if cycle is None else _held, ground.get("soil"), dt, "rk4",
            gains=None, model=None, noise=0.0, seed=0, soil_model=ground.get("soil_model"),
            terrain=ground.get("terrain"), q0=q0,
            qd0=None if q0 is None else np.zeros((self.B, m.n)),
            duration=episode_length if cycle is None else None, force_limits=force_limits,
            end_stops=end_stops, hold=True, cycle_loads=True, fast=False, oversample=1,
            rtol=1e-8, atol=1e-10, tracking_tolerance=None,
        )  # fmt: skip
        if self.run.B != self.B:
            self.run.q0 = np.repeat(self.run.q0[:1], self.B, axis=0)
            self.run.qd0 = np.repeat(self.run.qd0[:1], self.B, axis=0)
        N = self.run.t_grid.size
        if cycle is not None and episode_length is not None:
            N = min(N, int(np.searchsorted(self.run.t_grid, episode_length + 1e-9 * dt)))
        self.steps = (N - 1) // self.sub  # control steps per episode
        if self.steps < 1:
            raise InputError(f"the episode ({self.run.t_grid[N - 1]:g} s) is shorter than one "
                             f"`control_period` {self.sub * dt:g} s")  # fmt: skip
        self.deriv = rk4.stage(self.run)
        self.lo, self.hi = joint_limits(m).T
        hyd = m.hydraulics.cylinders
        self.push = np.array([c.push_capacity for c in hyd])
        self.pull = np.array([c.pull_capacity for c in hyd])
        self.capacity = m.bucket.heaped_capacity if m.bucket is not None else 0.0
        self.density = getattr(self.run.plant, "density", 0.0)
        self.scale = self._scale(torque_scale)
        self.state = None
        if fast not in (None, True, False):
            raise InputError(f"`fast` must be None, True or False; got {fast!r}")
        use = fast if fast is not None else numba_available()
        self.kernel = KernelSteps(self) if use else None  # the compiled steps, or numpy

    # ---- spaces -----------------------------------------------------------------------------

    def _scale(self, torque_scale):
        """(n,) [N m] of a normalised torque action: per cylinder joint the largest torque its
        cylinder applies at relief over the stroke-limited range; others from `torque_scale`."""
        s = np.linspace(0.0, 1.0, 201)[:, None]
        q = self.lo + s * (self.hi - self.lo)
        _, ds, _ = cylinder_kinematics(self.m, q)
        scale = np.full(self.n, np.nan)
        scale[self.k :] = np.nanmax(np.abs(ds), axis=0) * np.maximum(self.push, self.pull)
        if torque_scale is not None:
            given = np.asarray(torque_scale, dtype=float)
            if given.shape != (self.n,) or not np.all(np.isfinite(given) & (given > 0)):
                raise InputError(
                    f"`torque_scale` must be {self.n} positive N m; got {torque_scale!r}"
                )
            scale = given
        if self.normalize and not np.all(np.isfinite(scale)):
            raise InputError("a normalised action on a machine with a swing needs "
                             f"`torque_scale` ({self.n} values, N m)")  # fmt: skip
        return scale

    def action_bounds(self):
        """(low, high) (n,) of the action: [-1, 1] normalised, else N m (torque) or N m and N
        (the swing's torque, then the cylinders' forces)."""
        if self.normalize:
            return -np.ones(self.n), np.ones(self.n)
        if self.action == "torque":
            return -self.scale, self.scale
        lo, hi = -self.scale.copy(), self.scale.copy()
        lo[self.k :], hi[self.k :] = -self.pull, self.push
        return lo, hi

    def observation_bounds(self):
        """(low, high) of the observation [q (n) rad, qd (n) rad/s, cylinder forces (3) N, tip
        force (3) N base frame, payload (1) m^3]."""
        big = np.inf if not self.run.plant.force_limits else None
        flo = np.full(3, -np.inf) if big else -self.pull
        fhi = np.full(3, np.inf) if big else self.push
        low = np.r_[self.lo - ANGLE_MARGIN, -np.full(self.n, RATE_BOUND), flo,
                    -np.full(3, FORCE_BOUND), 0.0]  # fmt: skip
        high = np.r_[self.hi + ANGLE_MARGIN, np.full(self.n, RATE_BOUND), fhi,
                     np.full(3, FORCE_BOUND), max(self.capacity, 1e-12)]  # fmt: skip
        return low, high

    # ---- episodes ---------------------------------------------------------------------------

    def reset(self, rows, rng):
        """Start the episodes `rows` (indices) at the run's start pose, perturbed by a uniform
        draw of +-start_noise [rad] from `rng` (numpy Generator)."""
        if self.state is None:
            B, n = self.B, self.n
            self.state = dict(q=np.zeros((B, n)), qd=np.zeros((B, n)), payload=np.zeros(B),
                              mob=np.zeros(B), dumped=np.zeros(B), i=np.zeros(B, dtype=int),
                              cmd=np.zeros((B, n)), warm=np.full((B, 3), np.nan))  # fmt: skip
        s = self.state
        q = self.run.q0[rows].copy()
        if self.start_noise > 0:
            q = q + rng.uniform(-self.start_noise, self.start_noise, size=q.shape)
        s["q"][rows], s["qd"][rows] = q, self.run.qd0[rows]
        for key in ("payload", "mob", "dumped", "i"):
            s[key][rows] = 0
        s["cmd"][rows], s["warm"][rows] = 0.0, np.nan

    def held(self, action):
        """The command (b, n) held over a control step for the actions (b, n): joint torques
        [N m], or the swing's torques [N m] and the cylinders' forces [N]."""
        a = np.asarray(action, dtype=float)
        if self.action == "torque":
            return a * self.scale if self.normalize else a.copy()
        out = a.copy()
        if self.normalize:
            f = a[:, self.k :]
            out[:, : self.k] *= self.scale[: self.k]
            out[:, self.k :] = np.where(f >= 0, f * self.push, f * self.pull)
        return out

    def command(self, rows, action, q):
        """The torque command (b, n) [N m] at angles q (b, n) for the actions (b, n)."""
        a = np.asarray(action, dtype=float)
        if self.action == "torque":
            return a * self.scale if self.normalize else a.copy()
        f = a[:, self.k :]
        if self.normalize:
            f = np.where(f >= 0, f * self.push, f * self.pull)
        _, ds, _ = cylinder_kinematics(self.m, q)
        cmd = np.empty_like(a)
        cmd[:, : self.k] = a[:, : self.k] * (self.scale[: self.k] if self.normalize else 1.0)
        cmd[:, self.k :] = ds * f
        return cmd

    def step(self, rows, action):
        """One control step of the episodes `rows` (indices sharing one sample index) under
        `action` (b, n). Returns (observation (b, 3 + 2n + 4), reward (b,), terminated (b,),
        truncated (b,), info dict of (b,) arrays). On the compiled kernel the rows may be at
        different sample indices."""
        if self.kernel is not None:
            return self._step_kernel(rows, action)
        s, run = self.state, self.run
        i0 = int(s["i"][rows[0]])
        q, qd = s["q"][rows], s["qd"][rows]
        payload, mob, dumped = s["payload"][rows], s["mob"][rows], s["dumped"][rows]
        z = np.zeros((len(rows), 0))
        energy, relief, stops = (np.zeros(len(rows)) for _ in range(3))
        blown = np.zeros(len(rows), dtype=bool)
        start = payload.copy()
        for i in range(i0, i0 + self.sub):
            t = run.t_grid[i]
            cmd = self.command(rows, action, q)
            tau, f, qdd, F, rate, m_rate = rk4.outputs(run, t, q, qd, payload, mob, cmd)
            h = run.t_grid[i + 1] - t
            energy += h * np.sum(np.maximum(tau * qd, 0.0), axis=1)
            relief += np.sum(
                np.abs(tau - cmd)[:, self.k :] > 1e-9 * (np.abs(cmd[:, self.k :]) + 1), axis=1
            )
            stops += np.sum((q > self.hi) | (q < self.lo), axis=1)
            x0, k1 = (q, qd, payload, mob, z), (qd, qdd, rate, m_rate, z)
            try:
                (q, qd, payload, mob, z), dumped = rk4.advance(run, self.deriv, i, x0, k1, cmd,
                                                               dumped)  # fmt: skip
            except InputError:
                blown[:] = True
                break
        i1 = i0 + self.sub
        s["q"][rows], s["qd"][rows], s["payload"][rows] = q, qd, payload
        s["mob"][rows], s["dumped"][rows], s["i"][rows], s["cmd"][rows] = mob, dumped, i1, cmd
        obs, ok = self.observe(rows, cmd)
        return step_outcome(self, obs, ok, payload, start, energy, relief, stops, blown, i1)

    def _step_kernel(self, rows, action):
        """Task.step on the compiled kernel (backhoe.env.fast)."""
        s, k, c = self.state, self.sub, self.k
        X = np.column_stack([s["payload"][rows], s["mob"][rows], s["warm"][rows],
                             s["dumped"][rows]])  # fmt: skip
        I0 = s["i"][rows].copy()
        Q, QD, TAU, CMD, F, FS, PV, RAN = self.kernel.run(s["q"][rows], s["qd"][rows],
                                                          self.held(action), X, I0)  # fmt: skip
        h = np.diff(self.run.t_grid)[I0[:, None] + np.arange(k)]  # (b, k) [s]
        energy = np.sum(h * np.sum(np.maximum(TAU[:, :k] * QD[:, :k], 0.0), axis=2), axis=1)
        tc, uc = TAU[:, :k, c:], CMD[:, :k, c:]
        relief = np.sum(np.abs(tc - uc) > 1e-9 * (np.abs(uc) + 1), axis=(1, 2)).astype(float)
        stops = np.sum((Q[:, :k] > self.hi) | (Q[:, :k] < self.lo), axis=(1, 2)).astype(float)
        blown = RAN < I0 + k + 1
        q, qd = (
            np.where(blown[:, None], np.nan, Q[:, k]),
            np.where(blown[:, None], np.nan, QD[:, k]),
        )
        start, payload = s["payload"][rows].copy(), PV[:, k]
        s["q"][rows], s["qd"][rows], s["payload"][rows], s["mob"][rows] = q, qd, payload, X[:, 1]
        s["warm"][rows], s["dumped"][rows], s["cmd"][rows] = X[:, 2:5], X[:, 5], CMD[:, k]
        s["i"][rows] = I0 + k
        obs = np.concatenate([q, qd, F[:, k], self.kernel.tip_force(q, FS[:, k]),
                              payload[:, None]], axis=1)  # fmt: skip
        obs, ok = self._box(obs, ~blown & np.all(np.abs(q) < BLOW_UP, axis=1))
        return step_outcome(self, obs, ok, payload, start, energy, relief, stops, blown, I0 + k)

    def observe(self, rows, cmd=None):
        """(observation (b, 2n + 7), within its bounds (b,)) of the episodes `rows`: q, qd, the
        cylinder forces and tip force under the last command (the state's own at a reset), the
        payload."""
        s, run = self.state, self.run
        q, qd = s["q"][rows], s["qd"][rows]
        cmd = s["cmd"][rows] if cmd is None else cmd
        finite = np.all(np.isfinite(q) & (np.abs(q) < BLOW_UP) & np.isfinite(qd), axis=1)
        t = run.t_grid[int(s["i"][rows[0]])]
        qs, qds = np.where(finite[:, None], q, 0.0), np.where(finite[:, None], qd, 0.0)
        _, f, _, F, _, _ = rk4.outputs(run, t, qs, qds, s["payload"][rows], s["mob"][rows], cmd)
        obs = np.concatenate([q, qd, f, F, s["payload"][rows, None]], axis=1)
        return self._box(obs, finite)

    def _box(self, obs, finite):
        """(the observation clipped into its box, within it and finite (b,))."""
        low, high = self.observation_bounds()
        ok = finite & np.all((obs >= low) & (obs <= high), axis=1)
        obs = np.clip(np.nan_to_num(obs), low, high)
        return obs.astype(np.float64), ok
