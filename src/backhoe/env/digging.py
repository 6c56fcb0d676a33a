"""backhoe.env.DiggingEnv: one digging episode as a Gymnasium environment (docs/env.md)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from backhoe.env.core import Task

__all__ = ["DiggingEnv"]

_ROW = np.array([0])


class DiggingEnv(gym.Env):
    """The machine digging in the ground under an agent's joint torques or cylinder forces.

    Observation (float64, shape (2n + 7,)): q (n) [rad], qd (n) [rad/s], cylinder forces
    (boom, arm, bucket) [N], tip (soil) force (3) [N, base frame], payload [m^3]. Action (n,):
    torques [N m] or the swing's torque and the cylinders' forces [N m, N], normalised to
    [-1, 1] by default. Reward per control step: payload gained [kg] per kJ of actuator energy
    (plus `energy_floor`), less penalties per sample at a relief limit or past a stroke end.
    Every keyword is an option of :class:`backhoe.env.core.Task` (docs/env.md)."""

    metadata = {"render_modes": []}

    def __init__(self, **options):
        self.task = Task(1, **options)
        low, high = self.task.observation_bounds()
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float64)
        alow, ahigh = self.task.action_bounds()
        self.action_space = gym.spaces.Box(alow, ahigh, dtype=np.float64)
        self.dt = self.task.run.t_grid[1] * self.task.sub  # the control period [s]

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.task.reset(_ROW, self.np_random)
        obs, _ = self.task.observe(_ROW)
        return obs[0], {"t": 0.0}

    def step(self, action):
        if self.task.state is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        a = np.asarray(action, dtype=float).reshape(1, -1)
        obs, reward, terminated, truncated, info = self.task.step(_ROW, a)
        info = {key: float(v[0]) for key, v in info.items()}
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), info
