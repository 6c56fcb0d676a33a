"""What the torque/force task (core.Task) and the spool task (spool.SpoolTask) share: the
control period and reward settings they check, and what a control step returns (the reward,
termination and truncation, and the info dict)."""

from __future__ import annotations

import math

import numpy as np

from backhoe.errors import InputError
from backhoe.sim.setup import real

__all__ = ["step_outcome", "set_timing_and_reward", "ENERGY_FLOOR", "RELIEF_PENALTY",
           "STOP_PENALTY"]  # fmt: skip

ENERGY_FLOOR = 100.0  # J: added to a step's energy in the reward's denominator
RELIEF_PENALTY = 0.1  # reward per cylinder and sample at its relief limit
STOP_PENALTY = 0.1  # reward per joint and sample past its stroke end


def set_timing_and_reward(task, dt, control_period, *, start_noise, energy_floor,
                          relief_penalty, stop_penalty, terminate_full) -> float:  # fmt: skip
    """Check and set on `task` the substeps per control step (`sub`) and the reward settings;
    returns dt [s]."""
    dt = real("dt", dt, low=0.0)
    period = dt if control_period is None else real("control_period", control_period, low=0.0)
    task.sub = round(period / dt)
    if task.sub < 1 or not math.isclose(task.sub * dt, period, rel_tol=1e-9):
        raise InputError(f"`control_period` must be a whole multiple of `dt` {dt:g} s; "
                         f"got {period!r}")  # fmt: skip
    task.start_noise = real("start_noise", start_noise, low=0.0, strict=False)
    task.energy_floor = real("energy_floor", energy_floor, low=0.0)
    task.relief_penalty = real("relief_penalty", relief_penalty, low=0.0, strict=False)
    task.stop_penalty = real("stop_penalty", stop_penalty, low=0.0, strict=False)
    task.terminate_full = bool(terminate_full)
    return dt


def step_outcome(task, obs, ok, payload, start, energy, relief, stops, blown, i1):
    """(observation, reward, terminated, truncated, info) of a control step ending at the
    sample(s) i1 from its observation, whether it is in bounds `ok`, the payload [m^3] at
    its start and end, energy [J], relief and end-stop samples and `blown` (each (b,))."""
    gained = task.density * (payload - start)  # kg
    reward = (gained / (energy + task.energy_floor) * 1e3 - task.relief_penalty * relief
              - task.stop_penalty * stops)  # fmt: skip
    terminated = blown | ~ok
    if task.terminate_full and task.capacity > 0:
        terminated |= payload >= task.capacity
    truncated = ~terminated & (i1 >= task.steps * task.sub)
    info = dict(energy=energy, payload_gained=gained, relief_samples=relief, stop_samples=stops,
                t=np.broadcast_to(task.run.t_grid[i1], blown.shape).copy())  # fmt: skip
    return obs, np.where(np.isfinite(reward), reward, -1e3), terminated, truncated, info
