"""What a runner records: the time series of every rollout, rollout-major, and how far it got."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Recording", "stats_layout"]


def stats_layout(n: int) -> dict:
    """Slices of the kernel's outcome statistics ST (2 n + 5,) over the samples it ran: the
    largest |q_ref - q| per joint [rad] (NaN-skipping, NaN if every sample is NaN), samples past
    each joint's stroke range, samples with each cylinder's force limit acting (the relief
    clipped it, or with the limits off, beyond capacity), the first sample beyond the tracking
    tolerance (-1 if none) and the samples with a non-finite output."""
    return dict(err_max=slice(0, n), stops=slice(n, 2 * n), forces=slice(2 * n, 2 * n + 3),
                first=2 * n + 3, nonfinite=2 * n + 4, size=2 * n + 5)  # fmt: skip


@dataclass
class Recording:
    """Rollout-major outputs: q, qd, qdd, tau (applied), cmd (commanded), each (B, N, n)
    [rad, rad/s, rad/s^2, N m, N m]; f (B, N, 3) cylinder forces [N] or None; F (B, N, 3) tip
    force in the base frame [N]; V (B, N) payload [m^3]; an output left out of the recording
    (``simulate(record=...)``) is None. ``N`` samples were run; ``ok`` (B,) says which rollouts
    reached the end; ``message`` is the integrator's. ``stats`` (B, 2 n + 5) or None: the
    compiled kernel's outcome statistics over each rollout's ``ran`` (B,) samples
    (:func:`stats_layout`), which the outcomes are computed from when
    present."""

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
    stats: np.ndarray | None = None
    ran: np.ndarray | None = None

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
