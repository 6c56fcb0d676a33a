"""The controller inside the loop: what it measures (with noise), which reference it sees, and
its own state when that state is integrated with the plant's."""

from __future__ import annotations

import numpy as np

__all__ = ["Loop"]


class Loop:
    """The torque command of `ctrl` (None: passive) for B rollouts of n joints.

    A controller with a state of its own (``law`` and ``state_size``, the cylinder PID's
    integral) has that state integrated with the plant's when `stateful` (a continuous
    controller); otherwise it keeps it itself (a digital one, called once per step)."""

    def __init__(self, ctrl, reference, B: int, n: int, noise: float, rng, stateful: bool):
        self.ctrl, self.ref, self.B, self.n = ctrl, reference, B, n
        self.noise, self.rng = noise, rng
        self.stateful = stateful
        self.nz = ctrl.state_size if stateful else 0

    def command(self, t, i, q, qd, z):
        """(torque command (B, n) [N m], rate of the controller's state (B, nz)) at time t [s];
        the reference of output sample i, or interpolated at t when i is None."""
        if self.ctrl is None:
            return np.zeros((self.B, self.n)), np.zeros((self.B, 0))
        qm, qdm = q, qd
        if self.noise > 0:
            qm = q + self.rng.normal(scale=self.noise, size=q.shape)
            qdm = qd + self.rng.normal(scale=self.noise, size=qd.shape)
        r = self.ref.at(i) if i is not None else self.ref.between(t)
        if self.stateful:
            return np.asarray(self.ctrl.law(t, qm, qdm, r, z), dtype=float), self.ctrl.error(qm, r)
        return np.asarray(self.ctrl(t, qm, qdm, r), dtype=float), np.zeros((self.B, 0))
