"""What a runner records: the time series of every rollout, rollout-major, and how far it got."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Recording"]


@dataclass
class Recording:
    """Rollout-major outputs: q, qd, qdd, tau (applied), cmd (commanded), each (B, N, n)
    [rad, rad/s, rad/s^2, N m, N m]; f (B, N, 3) cylinder forces [N] or None; F (B, N, 3) tip
    force in the base frame [N]; V (B, N) payload [m^3]. ``N`` samples were run; ``ok`` (B,)
    says which rollouts reached the end; ``message`` is the integrator's."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    cmd: np.ndarray
    f: np.ndarray | None
    F: np.ndarray
    V: np.ndarray
    N: int
    ok: np.ndarray
    message: str = "ok"
    events: list = field(default_factory=list)

    @classmethod
    def empty(cls, B: int, N: int, n: int, cylinders: bool) -> Recording:
        z = [np.zeros((B, N, n)) for _ in range(5)]
        f = np.zeros((B, N, 3)) if cylinders else None
        return cls(*z, f, np.zeros((B, N, 3)), np.zeros((B, N)), N, np.ones(B, dtype=bool))

    def record(self, i, q, qd, qdd, tau, cmd, F, V, f):
        """Write sample i of every rollout."""
        self.q[:, i], self.qd[:, i], self.qdd[:, i] = q, qd, qdd
        self.tau[:, i], self.cmd[:, i] = tau, cmd
        self.F[:, i], self.V[:, i] = F, V
        if self.f is not None:
            self.f[:, i] = f

    def stop(self, i: int, message: str, ok=False) -> None:
        """The run ended at sample i (exclusive) with `message`; `ok` for the rollouts."""
        self.N = i
        self.ok[:] = ok
        self.message = message
