"""The reference a controlled run follows: the cycle sampled at the output step, its constant
segment loads and dump segments, and (for a continuous controller) the cycle sampled finer and
interpolated between samples.
"""

from __future__ import annotations

import hashlib
import pickle

import numpy as np

from backhoe.cycles.sampling import sample_cycle
from backhoe.cycles.spec import load_cycle
from backhoe.kinematics.chain import dh_transform
from backhoe.sim.memo import by_identity

__all__ = [
    "Reference",
    "sampled",
    "dump_intervals",
    "dump_fractions",
    "segment_loads_act",
    "stage_loads",
    "plane_axes",
]


class Reference:
    """The cycle sampled at `dt` (``traj``, a :class:`backhoe.cycles.sampling.Trajectory`) for
    B rollouts; with ``fine_dt`` also sampled at that finer step for :meth:`between`."""

    def __init__(self, machine, cycle, dt: float, B: int = 1, fine_dt: float | None = None):
        self.traj = sampled(machine, cycle, dt)
        self.B, self.n = B, machine.n
        self.fine = None if fine_dt is None else sampled(machine, cycle, fine_dt)
        if self.fine is not None:
            f = self.fine
            from scipy.interpolate import CubicHermiteSpline  # 0.6 s import: deferred

            self._q = CubicHermiteSpline(f.t, f.q, f.qd, axis=0)
            self._qd = self._q.derivative()

    def _batch(self, *xs):
        return tuple(np.broadcast_to(x, (self.B, self.n)) for x in xs)

    def at(self, i: int):
        """(q_ref, qd_ref, qdd_ref), each (B, n) [rad, rad/s, rad/s^2], at output sample i."""
        r = self.traj
        return self._batch(r.q[i], r.qd[i], r.qdd[i])

    def between(self, t: float):
        """The reference at time t [s] between the fine samples: cubic Hermite in q from (q, qd)
        at both ends, its derivative for qd, and qdd linear; each (B, n)."""
        r = self.fine
        i = min(max(int(np.searchsorted(r.t, t, side="right")) - 1, 0), r.t.size - 2)
        u = (t - r.t[i]) / (r.t[i + 1] - r.t[i])
        qdd = (1 - u) * r.qdd[i] + u * r.qdd[i + 1]
        return self._batch(self._q(t), self._qd(t), qdd)

    def spline_at(self, times):
        """(q, qd) (k, n) [rad, rad/s] of the fine reference's cubic Hermite spline at the k
        times [s] (as between, unbatched)."""
        return self._q(times), self._qd(times)

    def load_at(self, t: float):
        """The constant tip load (ResistiveForce or None) of the segment holding time t [s]."""
        r = self.traj
        i = min(max(int(np.searchsorted(r.t, t, side="left")), 0), r.t.size - 1)
        return r.loads[int(r.segment[i])]


_SAMPLED: dict = {}
_SAMPLED_MAX = 8  # trajectories kept; a Monte Carlo or a benchmark reruns the same cycle


def sampled(machine, cycle, dt: float):
    """sample_cycle(machine, cycle, dt=dt), kept for later runs of the same machine, cycle
    contents and step (its arrays read-only): sampling through the inverse kinematics costs
    about as much as a compiled run of the hydraulic kernel."""
    cyc = load_cycle(cycle)
    if not cyc.start.flags.writeable:  # a built-in cycle: immutable, so known by identity
        return by_identity(_BY_ID, (machine, cyc), float(dt),
                           lambda: _sampled(machine, cyc, dt), size=_SAMPLED_MAX)  # fmt: skip
    return _sampled(machine, cyc, dt)


_BY_ID: dict = {}


def _sampled(machine, cyc, dt: float):
    key = (machine.parameter_key(), hashlib.sha256(pickle.dumps(cyc)).hexdigest(), float(dt))
    traj = _SAMPLED.pop(key, None)
    if traj is None:
        traj = sample_cycle(machine, cyc, dt=dt)
        for name in ("t", "q", "qd", "qdd", "segment"):
            getattr(traj, name).setflags(write=False)
    _SAMPLED[key] = traj  # most recent last
    while len(_SAMPLED) > _SAMPLED_MAX:
        _SAMPLED.pop(next(iter(_SAMPLED)))
    return traj


def dump_intervals(t, dump) -> list:
    """[(t_start, t_end)] [s] of the dump segments marked in `dump` (dump_fractions on the
    grid t (N,) [s]; None: none). Over each the payload falls linearly to zero, which an
    integrator with its own steps follows as V' = -V / (t_end - t)."""
    if dump is None:
        return []
    on = np.isfinite(dump)
    edges = np.flatnonzero(np.diff(np.r_[0, on.astype(int), 0]))
    return [(t[max(i - 1, 0)], t[min(j - 1, t.size - 1)])
            for i, j in zip(edges[::2], edges[1::2], strict=True)]  # fmt: skip


def dump_fractions(ref) -> np.ndarray:
    """(N,): at the samples of a ``dump = true`` segment the fraction of the payload still in the
    bucket, falling linearly to 0 at the segment's end as in soil_along_path; NaN elsewhere."""
    frac = np.full(ref.t.size, np.nan)
    for idx in ref.dump_segments:
        sel = np.flatnonzero(ref.segment == idx)
        if sel.size:
            t0 = ref.t[sel[0] - 1] if sel[0] > 0 else ref.t[sel[0]]
            span = max(ref.t[sel[-1]] - t0, 1e-12)
            frac[sel] = 1.0 - (ref.t[sel] - t0) / span
    return frac


def segment_loads_act(ref, soil, cycle_loads: bool) -> bool:
    """Whether a run applies its cycle's constant segment loads: asked for, a cycle with some,
    and no soil model (which gives the tip force instead)."""
    return (
        cycle_loads and ref is not None and soil is None
        and any(x is not None for x in ref.traj.loads)
    )  # fmt: skip


def stage_loads(ref) -> np.ndarray:
    """(N, 3, 2): each cycle segment's constant tip force in the digging plane [N] at every step's
    start, middle and end, the segment found as :meth:`Reference.load_at` finds it."""
    t = ref.t
    h = np.diff(t, append=t[-1])
    forces = np.array(
        [np.zeros(2) if x is None else x.soil_force_in_plane(1.0) for x in ref.loads]
    )  # the physical conventions' normal sign
    out = np.empty((t.size, 3, 2))
    for s, tt in enumerate((t, t + 0.5 * h, t + h)):
        i = np.clip(np.searchsorted(t, tt, side="left"), 0, t.size - 1)
        out[:, s] = forces[ref.segment[i]]
    return out


def plane_axes(machine, q) -> np.ndarray:
    """(N, 3, 2): the digging plane's x and y axes in the base frame (frame {k}, k = n - 3, is
    the base for 3 joints and turns with the swing for 4)."""
    k = machine.n - 3
    if k == 1:  # a swing joint: Rz(theta) Rx(alpha)'s first two columns as dh_transform forms
        # them (its full transform and the product with the identity took 7 ms on a 20 s record)
        th = q[:, 0] + machine.theta_offset[0]
        ct, st = np.cos(th), np.sin(th)
        ca, sa = np.cos(machine.alpha[0]), np.sin(machine.alpha[0])
        R = np.empty((q.shape[0], 3, 2))
        R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1] = ct, -st * ca, st, ct * ca
        R[:, 2, 0], R[:, 2, 1] = 0.0, sa
        return R
    R = np.broadcast_to(np.eye(3), (q.shape[0], 3, 3))
    for j in range(k):
        T = dh_transform(
            q[:, j : j + 1] + machine.theta_offset[j],
            machine.d[j : j + 1], machine.a[j : j + 1], machine.alpha[j : j + 1],
        )  # fmt: skip
        R = R @ T[:, 0, :3, :3]
    return R[:, :, :2]
