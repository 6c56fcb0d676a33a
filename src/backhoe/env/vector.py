"""backhoe.env.DiggingVectorEnv: B digging episodes stepped as one batch (Gymnasium's
VectorEnv, next-step autoreset). The episodes at the same sample index (all of them, unless
some were reset) are stepped in one call of the batched plant."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from backhoe.env.core import Task
from backhoe.env.fast import compiled_plant
from backhoe.errors import InputError

__all__ = ["DiggingVectorEnv"]


class DiggingVectorEnv(gym.vector.VectorEnv):
    """`num_envs` copies of :class:`backhoe.env.DiggingEnv` with the same options, stepped
    together. `fast` (None, True, False): the rigid-body dynamics of the batch on the compiled
    kernel (numba, extra ``fast``) instead of numpy; None uses it when numba is installed."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs=1, *, fast=None, **options):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise InputError(f"`num_envs` must be an integer >= 1; got {num_envs!r}")
        if fast not in (None, True, False):
            raise InputError(f"`fast` must be None, True or False; got {fast!r}")
        self.num_envs = int(num_envs)
        self.task = Task(self.num_envs, **options)
        self.fast = compiled_plant(self.task, fast)
        low, high = self.task.observation_bounds()
        self.single_observation_space = gym.spaces.Box(low, high, dtype=np.float64)
        alow, ahigh = self.task.action_bounds()
        self.single_action_space = gym.spaces.Box(alow, ahigh, dtype=np.float64)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._done = np.zeros(self.num_envs, dtype=bool)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        rows = np.arange(self.num_envs)
        self.task.reset(rows, self.np_random)
        self._done[:] = False
        obs, _ = self.task.observe(rows)
        return obs, {}

    def step(self, actions):
        if self.task.state is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        a = np.asarray(actions, dtype=float).reshape(self.num_envs, -1)
        B = self.num_envs
        obs = np.zeros((B, self.single_observation_space.shape[0]))
        reward, term, trunc = np.zeros(B), np.zeros(B, dtype=bool), np.zeros(B, dtype=bool)
        info = {key: np.zeros(B) for key in ("energy", "payload_gained", "relief_samples",
                                              "stop_samples", "t")}  # fmt: skip
        again = np.flatnonzero(self._done)
        if again.size:  # next-step autoreset: these start over and are not stepped
            self.task.reset(again, self.np_random)
            obs[again] = self.task.observe(again)[0]
        live = np.flatnonzero(~self._done)
        index = self.task.state["i"][live]
        for i in np.unique(index):
            rows = live[index == i]
            o, r, te, tr, inf = self.task.step(rows, a[rows])
            obs[rows], reward[rows], term[rows], trunc[rows] = o, r, te, tr
            for key, v in inf.items():
                info[key][rows] = v
        self._done = term | trunc
        return obs, reward, term, trunc, info
