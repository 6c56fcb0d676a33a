"""The result of a simulated run and its named outcomes: did it integrate, track, stay off the
relief limits and the end-stops? ``success`` is true only when every check that applies holds.

The checks (per rollout):

* ``integration_ok``: the integrator reached the end of the run and every recorded q, qd, qdd,
  tau, commanded tau, cylinder and tip force and the energy is finite.
* ``tracking_ok`` (controlled runs; None when passive): max over time and joints of
  |q_ref - q| <= ``tracking_tolerance`` [rad] (default 1 deg, settable).
* ``force_limits_ok`` (with ``force_limits=True`` and cylinders; None otherwise): the
  relief-pressure limits never acted, i.e. at no sample did the controller ask a cylinder force
  beyond [-pull, push] capacity (``force_limit_share`` per cylinder is the share of samples at
  which they did; with the limits off, the share of samples beyond capacity is reported).
* ``end_stops_ok`` (with ``end_stops=True``; None otherwise): no joint went past the
  stroke-limited range where the end-stop springs act (``end_stop_share`` per joint).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from backhoe.batching import MAX_MAGNITUDE
from backhoe.dynamics import api as dyn
from backhoe.errors import InputError
from backhoe.sim.recording import stats_layout

__all__ = ["SimulationResult", "Outcomes", "outcomes_of", "verdict"]

CYLINDERS = ("boom", "arm", "bucket")


@dataclass(frozen=True)
class Outcomes:
    """The checks of one run; per rollout arrays have a leading (B,) axis when batched.

    success, integration_ok: bool or (B,); tracking_ok, force_limits_ok, end_stops_ok: same or
    None when not checked; tracking_tolerance [rad] or None; tracking_error_max (n,) [rad] per
    joint; tracking_exceeded_at [s]: first time beyond the tolerance (NaN if never);
    force_limit_share (3,) (boom, arm, bucket) or None without cylinders; end_stop_share (n,).
    """

    success: object
    integration_ok: object
    tracking_ok: object
    force_limits_ok: object
    end_stops_ok: object
    tracking_tolerance: float | None
    tracking_error_max: np.ndarray | None
    tracking_exceeded_at: object
    force_limit_share: np.ndarray | None
    end_stop_share: np.ndarray
    joint_names: tuple = ()


@dataclass(frozen=True)
class SimulationResult:
    """A simulated run; arrays time-major, (N,) or (N, n) [, B rollouts as a leading axis when
    batched: (B, N, n)].

    t [s]; q, qd, qdd [rad, rad/s, rad/s^2]; tau: the torque applied by the actuators after the
    force limits [N m]; tau_command: what the controller asked [N m]; q_ref, qd_ref (None when
    passive); cylinder_force [N] (None without hydraulics); soil_force (N, 3) [N];
    payload_volume [m^3]; energy: kinetic plus potential [J]; end_stop_events: (time [s],
    cylinder name, "min"/"max") from solve_ivp; success: every check of ``outcomes`` holds
    (all rollouts); message: the integrator's; outcomes: :class:`Outcomes`.

    With actuation="hydraulic" (else None): pressure (N, 3, 2) chamber pressures [Pa gauge],
    cap then rod, per cylinder (boom, arm, bucket); spool (N, 3) spool positions [-1..1];
    spool_command (N, 3) [-1..1]; pump_pressure (N,) [Pa]; pump_flow (N,) [m^3/s] delivered;
    relief_flow (N, 3) port-relief flow per cylinder [m^3/s]; power (N, 12) the power flows [W]
    (backhoe.sim.kernel.hydraulic.POWER_NAMES); energy_audit (the balance, [J]). tau is then the
    cylinders' torque and tau_command equals it (the command is the spools).

    From the compiled kernel the recorded series are disjoint, writable views of one allocation
    (their ``.base``): writing one never changes another, and one series kept alive keeps the
    whole block (copy it to keep only that series).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    tau_command: np.ndarray
    q_ref: np.ndarray | None
    qd_ref: np.ndarray | None
    cylinder_force: np.ndarray | None
    soil_force: np.ndarray
    payload_volume: np.ndarray
    _machine: object = field(repr=False)
    end_stop_events: list
    success: bool
    message: str
    outcomes: Outcomes | None = None
    actuation: str = "torque"
    pressure: np.ndarray | None = None
    spool: np.ndarray | None = None
    spool_command: np.ndarray | None = None
    pump_pressure: np.ndarray | None = None
    pump_flow: np.ndarray | None = None
    relief_flow: np.ndarray | None = None
    power: np.ndarray | None = None
    _audit: object = field(default=None, repr=False)

    @functools.cached_property
    def energy_audit(self) -> dict | list | None:
        """actuation="hydraulic": the energy audit [J] (backhoe.sim.hydraulic.ENERGY_TERMS:
        pump shaft energy and where it went: pump losses, throttling in the valves, reliefs,
        make-up checks and cavitation, leakage, oil compression, cylinder and joint friction,
        end-stops, work on the soil or tip load, the machine's mechanical energy, and the
        residual that closes the balance), a list of them when batched; None otherwise."""
        return None if self._audit is None else self._audit(self)

    @functools.cached_property
    def energy(self) -> np.ndarray:
        """Kinetic plus potential energy [J], (N,) or (B, N); computed on first use. NaN at the
        samples of a blown-up run whose state is beyond what the dynamics accept."""
        if self.q is None or self.qd is None:
            raise InputError('the energy needs q and qd, which simulate(record=...) left out; '
                             'record them (record="all" or a list with "q" and "qd")')  # fmt: skip
        m = self._machine
        q, qd = np.asarray(self.q), np.asarray(self.qd)
        ok = np.all((np.abs(q) <= MAX_MAGNITUDE) & (np.abs(qd) <= MAX_MAGNITUDE), axis=-1)
        out = np.full(ok.shape, np.nan)
        with np.errstate(all="ignore"):
            for idx in np.ndindex(ok.shape[:-1]):  # one rollout at a time
                sel = ok[idx]
                if sel.any():
                    qq, vv = q[idx][sel], qd[idx][sel]
                    out[idx][sel] = dyn.kinetic_energy(
                        m, qq, vv, method="lagrange-euler"
                    ) + dyn.potential_energy(m, qq)
        return out

    @property
    def verdict(self) -> str:
        """One line: "ok" or "FAILED: " and what went wrong (the first rollout that failed)."""
        return verdict(self.outcomes, self.message)


def _first_true(mask, t):
    """(B,) the first time [s] where mask (B, N) holds, NaN where never."""
    i = np.argmax(mask, axis=1)
    return np.where(mask.any(axis=1), t[i] if t.size else np.nan, np.nan)


def _columns(x):
    """The last axis of x (B, N, k) as k (B, N) views: reductions over N and elementwise logic
    per column, since numpy's reductions over a short last axis cost ~10x more."""
    return [x[..., c] for c in range(x.shape[-1])]


def _any_of(masks):
    out = masks[0].copy()
    for m in masks[1:]:
        out |= m
    return out


def _column_stats(masks):
    """(share of the samples (B, k), any sample (B,)) of k (B, N) masks."""
    share = np.stack([m.mean(axis=1) for m in masks], axis=1)
    return share, (share > 0).any(axis=1)


def outcomes_of(rec, run, t, acted=None) -> Outcomes:
    """The checks of a recording (rollout-major arrays cut to its N samples). The energy is not
    among them: it is a function of q and qd, which are checked, and costs more than the run
    (it is computed on first use)."""
    if rec.stats is not None:
        return _assemble(run, *_checks_of_stats(rec, run, t))
    N, B = rec.N, run.B
    with np.errstate(all="ignore"):
        arrays = [rec.q, rec.qd, rec.qdd, rec.tau, rec.cmd, rec.F] + (
            [rec.f] if rec.f is not None else []
        )
        finite = np.stack([np.isfinite(a[:, :N].reshape(B, -1)).all(axis=1) for a in arrays])
        integration = rec.ok & finite.all(axis=0)
        q = _columns(rec.q[:, :N])
        err_max, exceeded, track = None, np.full(B, np.nan), None
        if run.ref is not None:
            err = [np.abs(r[None, :N] - qj) for r, qj in zip(_columns(run.ref.traj.q), q,
                                                               strict=True)]  # fmt: skip
            # NaN counts as beyond the tolerance, and nanmax skips it as before
            err_max = (
                np.stack([np.fmax.reduce(e, axis=1) for e in err], axis=1)
                if N
                else (np.zeros((B, run.n)))
            )
            bad = _any_of([~(e <= run.tracking_tolerance) for e in err])
            exceeded = _first_true(bad, t)
            track = ~bad.any(axis=1)
        share_f, force = None, None
        if rec.f is not None:
            k = run.n - 3
            if acted is not None:  # the hydraulic run: a relief passed flow
                acted = _columns(acted[:, :N])
            elif run.force_limits:
                cmd, tau = _columns(rec.cmd[:, :N, k:]), _columns(rec.tau[:, :N, k:])
                acted = [np.abs(a - c) > 1e-9 * (np.abs(c) + 1.0) for a, c in zip(tau, cmd,
                                                                                   strict=True)]  # fmt: skip
            else:
                f = _columns(rec.f[:, :N])
                acted = [(fc > p) | (fc < -m) for fc, p, m in zip(f, run.plant.push,
                                                                   run.plant.pull, strict=True)]  # fmt: skip
            share_f, any_f = _column_stats(acted) if N else (np.zeros((B, 3)), np.zeros(B, bool))
            force = ~any_f if run.force_limits else None
        past = [(qj > hi) | (qj < lo) for qj, hi, lo in zip(q, np.broadcast_to(run.plant.hi, run.n),
                                                          np.broadcast_to(run.plant.lo, run.n),
                                                          strict=True)]  # fmt: skip
        share_s, any_s = _column_stats(past) if N else (np.zeros((B, run.n)), np.zeros(B, bool))
        stops = ~any_s if run.end_stops else None
    return _assemble(run, integration, err_max, exceeded, track, share_f, force, share_s, stops)


def _checks_of_stats(rec, run, t):
    """The checks of outcomes_of from the compiled kernel's statistics (rec.stats, over each
    rollout's own rec.ran samples; the same numbers outcomes_of gets from the arrays)."""
    lay, st, ran = stats_layout(run.n), rec.stats, rec.ran
    with np.errstate(all="ignore"):
        per = np.maximum(ran, 1)[:, None].astype(float)
        integration = rec.ok & (st[:, lay["nonfinite"]] == 0)
        err_max = np.where((ran > 0)[:, None], st[:, lay["err_max"]], 0.0)
        first = st[:, lay["first"]].astype(np.int64)
        exceeded = np.where(first >= 0, t[np.maximum(first, 0)] if t.size else np.nan, np.nan)
        track = first < 0
        share_f = st[:, lay["forces"]] / per
        force = ~(share_f > 0).any(axis=1) if run.force_limits else None
        share_s = st[:, lay["stops"]] / per
        stops = ~(share_s > 0).any(axis=1) if run.end_stops else None
    return integration, err_max, exceeded, track, share_f, force, share_s, stops


def _assemble(run, integration, err_max, exceeded, track, share_f, force, share_s, stops):
    """Outcomes from the per-rollout checks ((B,) and (B, k) arrays)."""
    success = integration.copy()
    for check in (track, force, stops):
        if check is not None:
            success &= check

    def one(x):
        return None if x is None else (x[0] if run.single else x)

    return Outcomes(
        success=bool(success[0]) if run.single else success,
        integration_ok=bool(integration[0]) if run.single else integration,
        tracking_ok=None if track is None else (bool(track[0]) if run.single else track),
        force_limits_ok=None if force is None else (bool(force[0]) if run.single else force),
        end_stops_ok=None if stops is None else (bool(stops[0]) if run.single else stops),
        tracking_tolerance=run.tracking_tolerance if run.ref is not None else None,
        tracking_error_max=one(err_max),
        tracking_exceeded_at=float(exceeded[0]) if run.single else exceeded,
        force_limit_share=one(share_f),
        end_stop_share=one(share_s),
        joint_names=tuple(run.machine.joint_names),
    )


def _rollout(o: Outcomes, j):
    """The outcomes of rollout j of a batched Outcomes."""

    def pick(x):
        return x if x is None or np.ndim(x) == 0 else x[j]

    return Outcomes(**{k: (pick(v) if k not in ("tracking_tolerance", "joint_names") else v)
                       for k, v in vars(o).items()})  # fmt: skip


def verdict(o: Outcomes | None, message: str = "") -> str:
    """The verdict: ok, or FAILED: and what went wrong, in display units (degrees, %)."""
    if o is None:
        return "ok"
    if np.ndim(o.success):
        bad = np.flatnonzero(~np.asarray(o.success))
        if not bad.size:
            return "ok"
        j = int(bad[0])
        return (f"FAILED in {bad.size} of {np.size(o.success)} rollouts; rollout {j}: "
                + verdict(_rollout(o, j), message).removeprefix("FAILED: "))  # fmt: skip
    if o.success:
        return "ok"
    parts = []
    if not o.integration_ok:
        reached = not message or message == "ok" or message.startswith("The solver successfully")
        why = "some outputs are not finite" if reached else message
        parts.append(f"the integration failed ({why})")
    if o.tracking_ok is False:
        i = int(np.nanargmax(o.tracking_error_max))
        parts.append(
            f"{o.joint_names[i]} left its reference by {np.degrees(o.tracking_error_max[i]):.3g}"
            f" deg (tolerance {np.degrees(o.tracking_tolerance):.3g} deg), first beyond it at"
            f" t = {o.tracking_exceeded_at:.3f} s"
        )
    if o.force_limits_ok is False:
        share = o.force_limit_share.max() * 100
        which = [c for c, s in zip(CYLINDERS, o.force_limit_share, strict=True) if s > 0]
        parts.append(f"relief limits acted up to {share:.3g} % of the time on {', '.join(which)}")
    if o.end_stops_ok is False:
        which = [f"{j} ({s * 100:.3g} %)" for j, s in zip(o.joint_names, o.end_stop_share,
                                                         strict=True) if s > 0]  # fmt: skip
        parts.append(f"end-stops hit on {', '.join(which)} of the time")
    return "FAILED: " + "; ".join(parts)
