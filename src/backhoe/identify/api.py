"""`identify`: a machine's base, and optionally physically consistent, parameters from a log.

The pipeline: read the log (:mod:`backhoe.identify.log`), filter angles and torques with the
same zero-phase filter and differentiate (:mod:`backhoe.identify.signals`), build the regressor
with friction (:mod:`backhoe.identify.regressor`), fit the base parameters by ordinary then
weighted least squares (:mod:`backhoe.identify.fit`), optionally the consistent standard
parameters by SDP (:mod:`backhoe.identify.consistent`), and form the identified machine.

Standard parameters of the plain least-squares fit: the base parameters fix only b combinations
of the p standard ones, so the identified machine takes the machine file's values moved by the
smallest change, in scaled units (:func:`~backhoe.identify.consistent.parameter_scales`), that
reproduces the fitted beta exactly (:func:`~backhoe.identify.consistent.standard_from_base`).
That machine may be non-physical; then it is not formed (``identified`` is None, the report says
why) and the consistent fit is the remedy.

``success`` is true when every base parameter was identified (full numerical rank), the
identified machine is physical and, for the consistent fit, the solver reports "optimal".
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass, field

import numpy as np

from backhoe.errors import BackhoeError, InputError
from backhoe.hydraulics.api import cylinder_rates
from backhoe.identify.base import BaseParameters, base_parameters
from backhoe.identify.consistent import (
    REGULARISATION,
    ConsistentFit,
    consistent_fit,
    parameter_scales,
    physical_violations,
    standard_from_base,
)
from backhoe.identify.fit import RANK_TOL, BaseFit, IdentificationWarning, fit_base
from backhoe.identify.log import MachineLog, read_log
from backhoe.identify.parameters import (
    machine_with_parameters,
    parameter_names,
    standard_parameters,
)
from backhoe.identify.regressor import regressor
from backhoe.identify.signals import filter_log
from backhoe.machines import load_machine
from backhoe.model.machine import Machine

__all__ = [
    "Identification",
    "identify",
    "identify_samples",
    "held_joints",
    "fit_rows",
    "HELD_RANGE",
]

# rad: a joint whose (filtered) angle spans less than this peak to peak did not move; what is
# left is sensor noise, whose rate and acceleration would feed noise (and the Coulomb sign of
# noise) into the regressor as if they were excitation. 1 mrad is 10 encoder-noise sigmas
# (1e-4 rad) before the filter and far below any motion a log is meant to excite.
HELD_RANGE = 1e-3


@dataclass(frozen=True, eq=False)
class Identification:
    """The result of :func:`identify`.

    Attributes
    ----------
    machine : Machine
        The prior machine (the machine file's parameters; its geometry is the model's).
    friction : {"joint", "cylinder"} or None
        The friction model fitted with the inertial parameters.
    base : BaseParameters
        The base parameters (names, expressions, beta = matrix @ pi).
    ols, wls : BaseFit
        The ordinary and the weighted least-squares fits.
    consistent : ConsistentFit or None
        The physically consistent fit (``consistent=True``).
    names : tuple of str, (p,)
        The standard parameters.
    prior, pi : ndarray, (p,)
        The machine file's standard parameters and the identified ones (SI).
    identified : Machine or None
        The machine with ``pi``; None when ``pi`` is not physical (``violations``).
    violations : tuple of str
        What is not physical in ``pi`` (empty when it is).
    t : ndarray, (N,)
        Sample times [s] of the samples fitted.
    tau : ndarray, (N, n)
        Measured (filtered) joint torques [N m].
    predicted : ndarray, (N, n)
        Torques of ``pi`` at the samples, ``Y pi`` [N m].
    messages : tuple of str
        Warnings raised on the way (also issued as :class:`IdentificationWarning`).
    settings : dict
        What the run used (cut-off, tolerance, regularisation, log name, samples).
    """

    machine: object
    friction: str | None
    base: BaseParameters
    ols: BaseFit
    wls: BaseFit
    consistent: ConsistentFit | None
    names: tuple[str, ...]
    prior: np.ndarray
    pi: np.ndarray
    identified: object | None
    violations: tuple[str, ...]
    t: np.ndarray
    tau: np.ndarray
    predicted: np.ndarray
    messages: tuple[str, ...] = ()
    settings: dict = field(default_factory=dict)

    @property
    def full_rank(self) -> bool:
        return self.wls.rank == len(self.base.names)

    @property
    def success(self) -> bool:
        """Full rank, a physical identified machine, and an optimal SDP when one was solved."""
        solved = self.consistent is None or self.consistent.solved
        return self.full_rank and not self.violations and solved

    @property
    def residual_rms(self) -> np.ndarray:
        """Per-joint RMS of tau - Y pi, (n,) [N m] (the identified parameters')."""
        return np.sqrt(np.mean((self.tau - self.predicted) ** 2, axis=0))

    def base_of(self, pi) -> np.ndarray:
        """beta = K pi, (b,), of standard parameters pi (p,)."""
        return self.base.matrix @ np.asarray(pi, dtype=float)

    def predict(self, q, qd, qdd) -> np.ndarray:
        """Joint torques (N, n) [N m] of the identified parameters at (q, qd, qdd) (N, n)
        [rad, rad/s, rad/s^2]: inverse dynamics plus the fitted friction."""
        return regressor(self.machine, q, qd, qdd, friction=self.friction) @ self.pi

    def consistency_sigma(self) -> float | None:
        """max_k |(K pi_consistent - beta_wls)_k| / std_k over the fitted base parameters:
        how far, in the weighted fit's standard deviations, the consistent fit's base
        parameters are from the weighted fit (None without a consistent fit)."""
        if self.consistent is None:
            return None
        f = self.wls.fitted
        d = np.abs(self.base_of(self.consistent.pi) - self.wls.beta)[f]
        return float(np.max(d / np.where(self.wls.std[f] > 0, self.wls.std[f], np.inf)))


def identify_samples(
    machine,
    q,
    qd,
    qdd,
    tau,
    *,
    t=None,
    consistent: bool = False,
    friction: str | None = "joint",
    tol: float = RANK_TOL,
    regularisation: float = REGULARISATION,
    settings: dict | None = None,
    Y=None,
    held_range: float = HELD_RANGE,
    min_speed: float | None = None,
) -> Identification:
    """Identify from prepared samples (filtered angles, their derivatives, filtered torques).

    Parameters
    ----------
    machine : Machine
        The prior machine (its geometry and the machine file's parameters).
    q, qd, qdd : array_like, (N, n)
        Joint angles [rad], rates [rad/s], accelerations [rad/s^2].
    tau : array_like, (N, n)
        Joint torques [N m] the actuators apply.
    t : array_like, (N,), or None
        Sample times [s] (for the report's figures; None: the sample index).
    consistent : bool
        Also solve the physically consistent SDP (needs the extra 'identify', cvxpy).
    friction : {"joint", "cylinder"} or None
        Friction model fitted with the inertial parameters.
    tol : float
        Relative pivot tolerance of the rank decision (:data:`backhoe.identify.fit.RANK_TOL`).
    regularisation : float
        Weight of the consistent fit's prior term (:mod:`backhoe.identify.consistent`).
    settings : dict or None
        Extra entries for the report's settings (the log, the filter).
    Y : array_like, (N, n, p), or None
        The regressor at the samples when the caller filtered it (:func:`identify`); None
        builds it from (q, qd, qdd).
    held_range : float
        Joints whose angle spans less than this [rad] are held (:func:`held_joints`).
    min_speed : float or None
        Leave out of the fits the equations of joint j at the samples where its friction's
        speed is below this: |qd_j| [rad/s] for joint friction, the rod speed |sd_j| [m/s] for
        cylinder friction (:func:`fit_rows`); None (or 0) uses every equation.

    Returns
    -------
    Identification
    """
    names = parameter_names(machine, friction=friction)
    prior = standard_parameters(machine, friction=friction)
    held = held_joints(q, held_range)
    spans = np.ptp(np.asarray(q, dtype=float), axis=0)  # as logged, before holding
    if Y is None:
        q, qd, qdd = _held_still(q, qd, qdd, held)
        Y = regressor(machine, q, qd, qdd, friction=friction)
    Y = np.asarray(Y, dtype=float)
    tau = np.asarray(tau, dtype=float)
    if Y.ndim != 3 or tau.shape != Y.shape[:2]:
        raise InputError(f"tau: expected shape {Y.shape[:2]} like q; got {tau.shape}")
    base = base_parameters(machine, friction=friction)
    Yb = Y[..., base.columns]
    rows = fit_rows(machine, q, qd, friction, min_speed)
    ols, wls = fit_base(
        Yb, tau, names=base.names, expressions=base.expressions, prior=base.matrix @ prior,
        tol=tol, warn=False, rows=rows,
    )  # fmt: skip
    messages = [
        f"joint {machine.joint_names[j]} spans {spans[j]:.3g} rad, less than {held_range:g} "
        "rad: treated as held still (rate and acceleration zero; the rest is sensor noise)"
        for j in held
    ]
    if wls.rank < len(base.names):
        messages.append(
            f"the log excites only {wls.rank} of {len(base.names)} base parameter combinations "
            f"(pivot tolerance {tol:g}); held at the machine file's values, not fitted: "
            + "; ".join(wls.unidentifiable)
        )
    scales = parameter_scales(machine, names, Y, tau)
    cfit = None
    if consistent:
        cfit = consistent_fit(
            Y * rows[..., None], np.where(rows, tau, 0.0), names=names, prior=prior,
            sigma=wls.joint_sigma, scales=scales, regularisation=regularisation,
        )  # fmt: skip
        res = np.where(rows, tau - Y @ cfit.pi, 0.0)  # over the equations the fit used
        cfit = dataclasses.replace(
            cfit, residual_rms=np.sqrt(np.sum(res**2, axis=0) / np.maximum(rows.sum(axis=0), 1))
        )
        pi = cfit.pi
        if not cfit.solved:
            messages.append(f"the consistent fit's solver ended with status '{cfit.status}'")
    else:
        pi = standard_from_base(base.matrix, wls.beta, prior, scales, names)
    violations = tuple(physical_violations(names, pi))
    identified = None
    if violations:
        messages.append(
            "the identified standard parameters are not physical ("
            + "; ".join(violations)
            + "): no machine file written; the consistent fit (consistent=True, --consistent) keeps them physical"
        )
    else:
        try:
            identified = machine_with_parameters(machine, pi, friction=friction)
        except BackhoeError as err:  # a check of the parameters' module beyond ours
            violations = (str(err),)
            messages.append(f"the identified parameters do not form a machine: {err}")
    for text in messages:
        warnings.warn(text, IdentificationWarning, stacklevel=2)
    N = tau.shape[0]
    return Identification(
        machine=machine,
        friction=friction,
        base=base,
        ols=ols,
        wls=wls,
        consistent=cfit,
        names=names,
        prior=prior,
        pi=pi,
        identified=identified,
        violations=violations,
        t=np.arange(N, dtype=float) if t is None else np.asarray(t, dtype=float),
        tau=tau,
        predicted=Y @ pi,
        messages=tuple(messages),
        settings={
            "friction": friction,
            "rank_tolerance": tol,
            "regularisation": regularisation if consistent else None,
            "samples": N,
            "min_speed": min_speed or None,
            "equations_used": int(rows.sum()),
            **(settings or {}),
        },
    )


def identify(
    machine,
    log,
    *,
    columns=None,
    consistent: bool = False,
    friction: str | None = "joint",
    cutoff_hz: float | None = None,
    decimate: int | None = None,
    tol: float = RANK_TOL,
    regularisation: float = REGULARISATION,
    min_speed: float | None = None,
) -> Identification:
    """Identify a machine's parameters from a log of its motion and actuator pressures.

    Parameters
    ----------
    machine : Machine or str
        The prior machine (a :class:`Machine`, a preset name or a machine file's path): its
        geometry, and the parameters the fit starts from and is regularised toward.
    log : str, Path or MachineLog
        A CSV or Parquet log (:func:`backhoe.identify.log.read_log`) or one already read.
    columns : ColumnMap, str, Path or None
        The log's column map (TOML); None for backhoe's own column names.
    consistent : bool
        Also fit physically consistent standard parameters by SDP (extra 'identify').
    friction : {"joint", "cylinder"} or None
        Friction fitted with the inertial parameters (viscous and smoothed Coulomb).
    cutoff_hz : float or None
        Low-pass cut-off [Hz] of angles and torques alike; None for the default rule
        (:mod:`backhoe.identify.signals`: 5 times the angles' bandwidth).
    decimate : int or None
        Keep every k-th filtered sample; None for the largest k the cut-off allows (about
        fs / (2 f_c), :func:`backhoe.identify.signals.filter_log`), so that the kept residuals
        are close to uncorrelated and the standard deviations honest (parallel decimation).
    tol : float
        Relative pivot tolerance of the rank decision.
    regularisation : float
        Weight of the consistent fit's prior term.
    min_speed : float or None
        Leave out the equations of joints whose friction speed is below this [rad/s for joint
        friction, m/s for cylinder friction] (:func:`fit_rows`); None uses every equation.

    Returns
    -------
    Identification
    """
    if not isinstance(machine, Machine):
        machine = load_machine(machine)
    machine.require_mass_properties("identification (the prior and the regulariser)")
    if not isinstance(log, MachineLog):
        log = read_log(log, machine, columns)
    first = filter_log(log, cutoff=cutoff_hz, decimate=decimate)  # the cut-off, held joints
    held = held_joints(first.q, HELD_RANGE)

    def Y_of(q, qd, qdd):
        return regressor(machine, *_held_still(q, qd, qdd, held), friction=friction)

    f = filter_log(log, cutoff=first.cutoff, decimate=first.decimate, regressor=Y_of)
    settings = {
        "log": log.name,
        "log_source": log.source,
        "cutoff_hz": f.cutoff,
        "bandwidth_hz": None if np.isnan(first.bandwidth) else first.bandwidth,
        "sample_rate_hz": f.fs,
        "decimate": f.decimate,
        "edge_samples": f.edge,
        "filter_order": f.order,
        "log_samples": int(log.t.size),
    }
    # the samples as filtered (the held test and the report see the logged motion); Y is held
    return identify_samples(
        machine, f.q, f.qd, f.qdd, f.tau, t=f.t, consistent=consistent, friction=friction,
        tol=tol, regularisation=regularisation, settings=settings, Y=f.Y, min_speed=min_speed,
    )  # fmt: skip


def fit_rows(machine, q, qd, friction, min_speed) -> np.ndarray:
    """(N, n) bool: the equations the fits use. With `min_speed`, joint j's equation at a
    sample is left out where its friction's speed (|qd_j| [rad/s] for joint friction, the rod
    speed |sd_j| [m/s] for cylinder friction) is below it: there the Coulomb term's smooth sign
    of the filtered motion differs from the filtered measurement's (a reversal the filter
    smears, a rod that stops and oscillates), which biases the friction and, through it, the
    inertial estimates (docs/identification.md, "Low speeds")."""
    q = np.asarray(q, dtype=float)
    rows = np.ones(q.shape, dtype=bool)
    if min_speed is None or min_speed == 0:
        return rows
    if isinstance(min_speed, bool) or not np.isfinite(min_speed) or min_speed < 0:
        raise InputError(f"`min_speed` must be a finite number >= 0; got {min_speed!r}")
    if friction is None:
        raise InputError("`min_speed` selects samples by the friction's speed: give `friction`")
    qd = np.asarray(qd, dtype=float)
    if friction == "joint":
        return np.abs(qd) >= min_speed
    speed = np.abs(cylinder_rates(machine, q, qd))  # (N, 3): boom, arm, bucket
    rows[:, -3:] = speed >= min_speed  # a swing joint has no cylinder: all its rows stay
    return rows


def held_joints(q, held_range: float = HELD_RANGE) -> tuple[int, ...]:
    """Indices of the joints whose angles q (N, n) [rad] span less than `held_range` [rad]."""
    q = np.asarray(q, dtype=float)
    return tuple(int(j) for j in np.flatnonzero(np.ptp(q, axis=0) < held_range))


def _held_still(q, qd, qdd, held):
    """Copies with each held joint at its mean angle and zero rate and acceleration."""
    q, qd, qdd = (np.array(x, dtype=float) for x in (q, qd, qdd))
    for j in held:
        q[:, j], qd[:, j], qdd[:, j] = q[:, j].mean(), 0.0, 0.0
    return q, qd, qdd
