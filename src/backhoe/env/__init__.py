"""Gymnasium environments of the digging task (extra ``env``): :class:`DiggingEnv`, registered
as ``backhoe/Digging-v0`` on import, and :class:`DiggingVectorEnv` for many at once.
docs/env.md has the observation, action, reward and options."""

from __future__ import annotations

from backhoe.errors import BackhoeError

try:
    import gymnasium
except ImportError:  # pragma: no cover - exercised only without the extra
    raise BackhoeError("backhoe.env needs gymnasium: pip install 'backhoe[env]'") from None

from backhoe.env.digging import DiggingEnv
from backhoe.env.vector import DiggingVectorEnv

__all__ = ["DiggingEnv", "DiggingVectorEnv", "ENV_ID"]

ENV_ID = "backhoe/Digging-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="backhoe.env.digging:DiggingEnv",
        vector_entry_point="backhoe.env.vector:DiggingVectorEnv",
    )
