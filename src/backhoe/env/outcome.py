"""What a control step returns, shared by the torque/force task (core.Task) and the spool task
(spool.SpoolTask): the reward, termination and truncation, and the info dict."""

from __future__ import annotations

import numpy as np

__all__ = ["step_outcome"]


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
