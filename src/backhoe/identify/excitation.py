"""Optimal excitation: a periodic joint trajectory that makes the base regressor well conditioned.

Each joint follows a finite Fourier series (Swevers, Ganseman, Tukel, De Schutter and Van
Brussel, "Optimal robot excitation and identification", IEEE T-RA 13(5), 1997; the cycle
segment ``kind = "fourier"``, :func:`backhoe.cycles.sampling.fourier_series`):
qd_j(t) = sum_k a_jk cos(w k t) + b_jk sin(w k t), k = 1..H, w = 2 pi f. Starting and ending at
rest at the start pose is linear in the coefficients (sum_k a_jk = 0, sum_k k b_jk = 0), so the
coefficients are a null-space basis times free variables z, and q, qd, qdd are linear in
x = (start pose, z). Every position, rate and acceleration limit sampled along a period is then a
linear inequality G x <= h, known exactly with its gradient.

The objective is log10 cond(Y_b), Y_b the base regressor (:func:`backhoe.identify.base`) stacked
at `samples` instants of one period (periodic: the other periods repeat it). It is smooth almost
everywhere but not convex, so SLSQP (linear constraints, exact) is run from a multi-sine start
and several seeded, feasible random starts and the best result is kept: a gradient method over tens of variables
needs far fewer regressor evaluations than a global penalty method (differential evolution needs
thousands per generation), and the multi-start covers the local minima.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import tomli_w

from backhoe.cycles.analysis import analyze_cycle
from backhoe.cycles.pump import pump_demand
from backhoe.cycles.sampling import fourier_series, sample_cycle
from backhoe.cycles.spec import Cycle, cycle_from_dict
from backhoe.errors import InputError
from backhoe.hydraulics.api import cylinder_jacobian, joint_limits
from backhoe.identify.base import base_parameters
from backhoe.identify.regressor import regressor

__all__ = [
    "ExcitationLimits",
    "Excitation",
    "excitation_limits",
    "design_excitation",
    "RAMP_TIME",
    "PUMP_SHARE",
]

#: [s] default time a joint takes from rest to its rate limit (acceleration = rate / RAMP_TIME):
#: a mini excavator's function reaches full speed in about half a second (0.05 s spool lag plus
#: the pressure build-up in the lines); a pick, checked afterwards against the relief pressures
RAMP_TIME = 0.5
#: default share of the pump's flow each of the boom, arm and bucket cylinders may take: a third
#: each, so all three at full speed at once stay within the pump's flow
PUMP_SHARE = 1.0 / 3.0
#: the sampled rate and acceleration limits are tightened by this share so that the peaks
#: between the constraint samples stay within the limits
_BACKOFF = 0.01
#: constraint samples per period and harmonic (a harmonic's peak between two samples is at most
#: (pi / 64)^2 / 2 = 0.12 % above the samples)
_GRID_PER_HARMONIC = 64


@dataclass(frozen=True)
class ExcitationLimits:
    """The limits a designed excitation keeps.

    Attributes
    ----------
    lower, upper : ndarray, shape (n,)
        Joint range used [rad]: :func:`backhoe.joint_limits` narrowed by `margin`.
    rate : ndarray, shape (n,)
        Largest |qd| [rad/s].
    acceleration : ndarray, shape (n,)
        Largest |qdd| [rad/s^2].
    margin : float
        [rad] kept from each end of the stroke-derived joint range.
    sources : tuple of str, shape (n,)
        Where each joint's rate and acceleration limits come from.
    """

    lower: np.ndarray
    upper: np.ndarray
    rate: np.ndarray
    acceleration: np.ndarray
    margin: float
    sources: tuple[str, ...]


@dataclass(frozen=True)
class Excitation:
    """A designed excitation and how well it conditions the base regressor.

    Attributes
    ----------
    start : ndarray, shape (n,)
        Start (and end) pose, at rest [rad].
    a, b : ndarray, shape (n, H)
        Fourier coefficients of the joint rates [rad/s].
    base_frequency_hz, periods : float, int
        f [Hz] and the whole periods the cycle plays.
    condition : float
        cond(Y_b) at the optimiser's samples [-].
    condition_start : float
        cond(Y_b) of the start guess the best result came from (the multi-sine or a random
        start) [-].
    condition_naive : float
        cond(Y_b) of a naive multi-sine (Schroeder phases, every harmonic equal, joints shifted
        in phase) with the same start pose and joint excursions [-].
    naive_limit_ratio : float
        The naive multi-sine's largest |qd| / rate limit or |qdd| / acceleration limit over the
        joints [-]: above 1, it breaks a limit the design keeps.
    condition_multisine : float
        cond(Y_b) of the same multi-sine about the middle of the range, scaled per joint into
        the limits (the first start) [-].
    condition_dense : float
        cond(Y_b) over the whole cycle sampled at `dense_dt` [-].
    limits : ExcitationLimits
    ranges : ndarray, shape (n, 2)
        Joint angles reached at the dense sampling, (min, max) [rad].
    peak_rate, peak_acceleration : ndarray, shape (n,)
        Largest |qd| [rad/s] and |qdd| [rad/s^2] at the dense sampling.
    within_limits : bool
        Whether the dense sampling keeps the stroke-derived joint range, the rates and the
        accelerations.
    pressure_ratio : float or None
        Highest cylinder pressure / relief pressure along the cycle without external load
        (:func:`backhoe.analyze_cycle`); None without hydraulics.
    pump_flow_share : float or None
        Peak pump flow needed / the pump's flow (:func:`backhoe.pump_demand`); None without a
        circuit.
    converged : bool
        Whether SLSQP reported success for the best start.
    success : bool
        converged, within_limits, pressure_ratio <= 1 and the pump can deliver the cycle
        (flow and power), where the machine gives them.
    iterations : int
        SLSQP iterations summed over the starts.
    evaluations : int
        Objective evaluations summed over the starts.
    seconds : float
        Wall time of the optimisation [s].
    message : str
        SLSQP's message for the best start.
    """

    start: np.ndarray
    a: np.ndarray
    b: np.ndarray
    base_frequency_hz: float
    periods: int
    condition: float
    condition_start: float
    condition_naive: float
    naive_limit_ratio: float
    condition_multisine: float
    condition_dense: float
    limits: ExcitationLimits
    ranges: np.ndarray
    peak_rate: np.ndarray
    peak_acceleration: np.ndarray
    within_limits: bool
    pressure_ratio: float | None
    pump_flow_share: float | None
    converged: bool
    success: bool
    iterations: int
    evaluations: int
    seconds: float
    message: str
    friction: str | None = None

    def cycle_dict(self, name: str = "excitation") -> dict:
        """The cycle file's table (degrees, deg/s), one ``fourier`` segment."""
        return {
            "name": name,
            "description": (
                f"Optimal excitation: {self.a.shape[1]} harmonics of {self.base_frequency_hz} Hz, "
                f"{self.periods} periods; cond(Y_b) = {self.condition:.4g}"
            ),
            "source": "backhoe excite (Swevers et al., IEEE T-RA 13(5), 1997)",
            "machine_dof": int(self.start.size),
            "start_deg": [float(v) for v in np.degrees(self.start)],
            "segments": [
                {
                    "name": "excite",
                    "kind": "fourier",
                    "base_frequency_hz": float(self.base_frequency_hz),
                    "periods": int(self.periods),
                    "fourier_a_deg_s": np.degrees(self.a).tolist(),
                    "fourier_b_deg_s": np.degrees(self.b).tolist(),
                }
            ],
        }

    def cycle_toml(self, name: str = "excitation", *, joint_names=None, header: str = "") -> str:
        """The cycle file's text: :meth:`cycle_dict` with one line per joint's coefficients,
        named in a comment (floats as repr: the file reads back to the same doubles)."""
        d = self.cycle_dict(name)
        seg = d.pop("segments")[0]
        names = joint_names or [f"joint {j}" for j in range(self.start.size)]
        text = "".join(f"# {line}\n" for line in header.splitlines())
        text += "".join(f"{k} = {_toml_value(v)}\n" for k, v in d.items()) + "\n[[segments]]\n"
        text += (
            "# joint rates qd_j(t) = sum_k a_jk cos(2 pi f k t) + b_jk sin(2 pi f k t), k = 1..H, "
            "[deg/s]\n"
        )
        for key, v in seg.items():
            if key.startswith("fourier_"):
                rows = zip(v, names, strict=True)
                v = "[\n" + "".join(f"    {_toml_value(r)},  # {nm}\n" for r, nm in rows) + "]"
            else:
                v = _toml_value(v)
            text += f"{key} = {v}\n"
        return text

    def cycle(self, name: str = "excitation") -> Cycle:
        """The excitation as a :class:`backhoe.cycles.Cycle`."""
        return cycle_from_dict(self.cycle_dict(name), source="excitation")


def _toml_value(v) -> str:
    """One TOML value on one line (tomli_w writes a float as its repr)."""
    if isinstance(v, list):
        return "[" + ", ".join(map(_toml_value, v)) + "]"
    return tomli_w.dumps({"v": v}).removeprefix("v = ").strip()


def _per_joint(name, value, n, joint_names) -> np.ndarray | None:
    if value is None:
        return None
    v = np.broadcast_to(np.asarray(value, dtype=float), (n,)) if np.ndim(value) == 0 else None
    if v is None:
        v = np.asarray(value, dtype=float)
        if v.shape != (n,):
            raise InputError(
                f"`{name}` needs 1 or {n} values ({', '.join(joint_names)}); got {v.size}"
            )
    if not np.all(np.isfinite(v) & (v > 0)):
        raise InputError(f"`{name}` must be positive and finite; got {v.tolist()}")
    return v.copy()


def _pump_rates(machine, lower, upper) -> np.ndarray:
    """Per joint [rad/s]: the rate at which its cylinder, fed PUMP_SHARE of the pump's flow into
    the cap side, extends at its largest lever |ds/dq| over the range; NaN without a cylinder."""
    n, k = machine.n, machine.n - 3
    out = np.full(n, np.nan)
    if machine.circuit is None or machine.hydraulics is None:
        return out
    grid = np.linspace(lower, upper, 201)  # each cylinder's length depends on its own joint only
    J = np.abs(cylinder_jacobian(machine, grid))  # (201, 3, n)
    for c, cyl in enumerate(machine.hydraulics.cylinders):
        speed = PUMP_SHARE * machine.circuit.pump.max_flow / (cyl.count * cyl.cap_area)
        out[k + c] = speed / J[:, c, k + c].max()
    return out


def excitation_limits(
    machine, *, margin_deg: float = 3.0, rate_limit=None, acceleration_limit=None
) -> ExcitationLimits:
    """The limits an excitation keeps, with their defaults.

    Parameters
    ----------
    machine : Machine
    margin_deg : float
        Kept from each end of :func:`backhoe.joint_limits` [deg], >= 0.
    rate_limit : float or array_like, shape (n,), optional
        Largest |qd| [rad/s]. Default, for a joint driven by a cylinder of a machine with a
        ``[circuit]``: the cylinder fed a third of the pump's flow (:data:`PUMP_SHARE`) at its
        largest lever over the range. A joint without one (a swing) needs it given.
    acceleration_limit : float or array_like, shape (n,), optional
        Largest |qdd| [rad/s^2]. Default: rate limit / :data:`RAMP_TIME`.
    """
    n, names = machine.n, machine.joint_names
    if not (math.isfinite(margin_deg) and margin_deg >= 0):
        raise InputError(f"`margin_deg` must be >= 0 deg; got {margin_deg}")
    lim = joint_limits(machine)
    margin = math.radians(margin_deg)
    lower, upper = lim[:, 0] + margin, lim[:, 1] - margin
    if np.any(lower >= upper):
        j = int(np.flatnonzero(lower >= upper)[0])
        raise InputError(
            f"`margin_deg` = {margin_deg} leaves no range for joint '{names[j]}' "
            f"({np.degrees(lim[j]).round(3).tolist()} deg)"
        )
    rate = _per_joint("rate_limit", rate_limit, n, names)
    if rate is None:
        rate = _pump_rates(machine, lower, upper)
        missing = [names[j] for j in range(n) if not np.isfinite(rate[j])]
        if missing:
            raise InputError(
                f"`rate_limit` is needed for joint(s) {', '.join(missing)}: machine "
                f"'{machine.name}' gives no pump flow and cylinder to derive it from"
            )
        sources = [f"{PUMP_SHARE:.3g} of the pump flow into the cap side"] * n
    else:
        sources = ["given"] * n
    acc = _per_joint("acceleration_limit", acceleration_limit, n, names)
    if acc is None:
        acc = rate / RAMP_TIME
        sources = [f"rate: {s}; acceleration: rate / {RAMP_TIME} s" for s in sources]
    else:
        sources = [f"rate: {s}; acceleration: given" for s in sources]
    return ExcitationLimits(lower, upper, rate, acc, margin, tuple(sources))


class _Series:
    """q, qd, qdd at fixed times as linear maps of x = (start (n), z (n, 2(H - 1)))."""

    def __init__(self, n, H, f, t):
        self.n, self.H, self.f = n, H, f
        k = np.arange(1, H + 1)
        self.Na = scipy.linalg.null_space(np.ones((1, H)))  # (H, H-1): sum a = 0
        self.Nb = scipy.linalg.null_space(k[None, :].astype(float))  # (H, H-1): sum k b = 0
        self.size = n + 2 * n * (H - 1)
        # one joint's q, qd, qdd per unit start and per unit z: (3, N, 1 + 2 (H - 1))
        eye = np.eye(H)
        cols = [fourier_series([0.0], eye[None, i], np.zeros((1, H)), f, t) for i in range(H)]
        cols_b = [fourier_series([0.0], np.zeros((1, H)), eye[None, i], f, t) for i in range(H)]
        A = np.stack([np.concatenate(c, 1) for c in cols], -1)  # (N, 3, H): q, qd, qdd per a_i
        B = np.stack([np.concatenate(c, 1) for c in cols_b], -1)
        one = np.zeros((t.size, 3, 1))
        one[:, 0] = 1.0
        self.M = np.concatenate([one, A @ self.Na, B @ self.Nb], -1).transpose(1, 0, 2)

    def split(self, x):
        n, h = self.n, self.H - 1
        z = x[n:].reshape(n, 2, h)
        return x[:n], z[:, 0] @ self.Na.T, z[:, 1] @ self.Nb.T  # start, a (n, H), b (n, H)

    def pack(self, start, a, b):
        za, zb = a @ self.Na, b @ self.Nb  # orthonormal bases: the projections
        return np.concatenate([start, np.stack([za, zb], 1).ravel()])

    def joint_rows(self, j):
        """Columns of x that joint j's series uses."""
        h = 2 * (self.H - 1)
        return np.r_[j, self.n + j * h + np.arange(h)]

    def states(self, x):
        """q, qd, qdd (N, n) at the times."""
        out = np.empty((3, self.M.shape[1], self.n))
        for j in range(self.n):
            out[..., j] = self.M @ x[self.joint_rows(j)]
        return out

    def inequalities(self, lim: ExcitationLimits):
        """G x <= h for the sampled position, rate and acceleration limits."""
        N = self.M.shape[1]
        rows, rhs = [], []
        scale = 1.0 - _BACKOFF
        for j in range(self.n):
            for d, lo, hi in (
                (0, lim.lower[j], lim.upper[j]),
                (1, -scale * lim.rate[j], scale * lim.rate[j]),
                (2, -scale * lim.acceleration[j], scale * lim.acceleration[j]),
            ):
                G = np.zeros((N, self.size))
                G[:, self.joint_rows(j)] = self.M[d]
                rows += [G, -G]
                rhs += [np.full(N, hi), np.full(N, -lo)]
        return np.vstack(rows), np.concatenate(rhs)


def _check_design_args(harmonics, base_frequency_hz, periods, samples, starts, max_iterations):
    for name, v, lo in (
        ("harmonics", harmonics, 2),
        ("periods", periods, 1),
        ("starts", starts, 0),
        ("max_iterations", max_iterations, 1),
    ):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < lo:
            raise InputError(f"`{name}` must be an integer >= {lo}; got {v!r}")
    if isinstance(base_frequency_hz, bool) or not (
        isinstance(base_frequency_hz, int | float | np.floating)
        and 0 < base_frequency_hz < math.inf
    ):
        raise InputError(
            f"`base_frequency_hz` must be a positive number [Hz]; got {base_frequency_hz!r}"
        )


def _naive(series: _Series, start, amplitude):
    """Schroeder-phased multi-sine, every harmonic equal, joint j shifted by 2 pi j / n; scaled
    per joint to the excursion `amplitude` (n,) [rad] about `start`."""
    n, H = series.n, series.H
    k = np.arange(1, H + 1)
    phase = -np.pi * k * (k - 1) / H + 2 * np.pi * np.arange(n)[:, None] * k / (n * H)
    x = series.pack(start, np.cos(phase), np.sin(phase))
    q = series.states(x)[0]
    span = q.max(0) - q.min(0)
    for j in range(n):
        x[series.joint_rows(j)[1:]] *= amplitude[j] / span[j]
    return x


def _limit_ratio(series: _Series, x, lim: ExcitationLimits) -> float:
    """Largest |qd| / rate limit or |qdd| / acceleration limit at the series' times."""
    _, qd, qdd = series.states(x)
    return float(max((np.abs(qd) / lim.rate).max(), (np.abs(qdd) / lim.acceleration).max()))


def _scaled_inside(x, d, G, h, series: _Series):
    """x + 0.9 s_j d_j per joint j, s_j the step to joint j's nearest constraint (each row of
    G x <= h holds one joint only, so the joints scale independently)."""
    out = x.copy()
    for j in range(series.n):
        rows = series.joint_rows(j)[1:]
        dj = np.zeros_like(d)
        dj[rows] = d[rows]
        slack, Gd = h - G @ x, G @ dj
        out[rows] += 0.9 * np.min(slack[Gd > 0] / Gd[Gd > 0]) * d[rows]
    return out


def _starts(rng, series: _Series, G, h, lim: ExcitationLimits, count: int):
    """The multi-sine of :func:`_naive` about the middle of the range, then `count` random
    points (a start pose in the middle half of the range, a random direction of z), each scaled
    per joint to 0.9 of the way to its nearest constraint."""
    mid, half = (lim.lower + lim.upper) / 2, (lim.upper - lim.lower) / 2
    naive = _naive(series, mid, half)
    naive[: series.n] = 0.0
    yield _scaled_inside(np.r_[mid, np.zeros(series.size - series.n)], naive, G, h, series)
    for _ in range(count):
        x0 = np.zeros(series.size)
        x0[: series.n] = mid + rng.uniform(-0.5, 0.5, series.n) * half
        d = np.zeros(series.size)
        d[series.n :] = rng.standard_normal(series.size - series.n)
        yield _scaled_inside(x0, d, G, h, series)


def _multistart(cond, G, h, rng, series, lim, starts, max_iterations) -> dict:
    """SLSQP on log10 cond from the multi-sine and `starts` random feasible starts. SLSQP's iterates may leave
    G x <= h on the way, so the result is the best *feasible* point it evaluated (the start is
    one), with the start and the run it came from."""
    from scipy.optimize import minimize

    best = {"value": math.inf, "iterations": 0}
    run = {}

    def objective(x):
        c = cond(x)
        value = math.log10(c) if math.isfinite(c) else 300.0
        if value < best["value"] and np.all(G @ x <= h + 1e-12):
            best.update(value=value, x=x.copy(), x0=run["x0"], run=run["index"])
        return value

    constraint = {"type": "ineq", "fun": lambda x: h - G @ x, "jac": lambda x: -G}
    results = []
    for index, x0 in enumerate(_starts(rng, series, G, h, lim, starts)):
        run.update(x0=x0, index=index)
        res = minimize(
            objective, run["x0"], method="SLSQP", constraints=[constraint],
            options={"maxiter": max_iterations, "ftol": 1e-6},
        )  # fmt: skip
        objective(res.x)  # SLSQP's last point, in case it was not the last one evaluated
        results.append(res)
        best["iterations"] += int(res.nit)
    best["res"] = results[best["run"]]
    return best


def design_excitation(
    machine,
    *,
    harmonics: int = 5,
    base_frequency_hz: float = 0.1,
    periods: int = 2,
    samples: int = 100,
    seed: int = 0,
    starts: int = 3,
    max_iterations: int = 200,
    margin_deg: float = 3.0,
    rate_limit=None,
    acceleration_limit=None,
    friction: str | None = None,
    dense_dt: float = 0.01,
) -> Excitation:
    """A Fourier-series excitation that minimises cond(Y_b) within the joint and stroke limits.

    Parameters
    ----------
    machine : Machine
    harmonics : int
        H, harmonics per joint, >= 2 (the rest-to-rest constraints take two of them).
    base_frequency_hz : float
        f [Hz]; one period lasts 1 / f.
    periods : int
        Whole periods the cycle plays, >= 1 (the optimisation sees one: the rest repeat it).
    samples : int
        Instants per period at which Y_b is stacked, >= the base parameters / joints.
    seed : int
        Seeds the random starts: the result is the same for the same seed.
    starts : int
        Random feasible starts, beside the multi-sine one: starts + 1 SLSQP runs; the best
        result is kept.
    max_iterations : int
        SLSQP iterations per start.
    margin_deg, rate_limit, acceleration_limit
        See :func:`excitation_limits`.
    friction : {None, "joint", "cylinder"}
        The regressor's friction columns (:func:`backhoe.identify.regressor.regressor`).
    dense_dt : float
        Step [s] of the sampling that checks the limits and cond(Y_b) over the whole cycle.

    Returns
    -------
    Excitation
    """
    _check_design_args(harmonics, base_frequency_hz, periods, samples, starts, max_iterations)
    machine.require_mass_properties("an excitation design")
    lim = excitation_limits(
        machine, margin_deg=margin_deg, rate_limit=rate_limit, acceleration_limit=acceleration_limit
    )
    cols = base_parameters(machine, friction=friction).columns
    if isinstance(samples, bool) or not isinstance(samples, int) or samples * machine.n < cols.size:
        raise InputError(
            f"`samples` must be an integer with samples x {machine.n} joints >= the "
            f"{cols.size} base parameters; got {samples!r}"
        )
    f = float(base_frequency_hz)
    obj_series = _Series(machine.n, harmonics, f, np.arange(samples) / (samples * f))
    grid = _GRID_PER_HARMONIC * harmonics
    con_series = _Series(machine.n, harmonics, f, np.arange(grid) / (grid * f))
    G, h = con_series.inequalities(lim)
    count = [0]

    def cond(x):
        count[0] += 1
        q, qd, qdd = obj_series.states(x)
        Y = regressor(machine, q, qd, qdd, friction=friction)[..., cols]
        return float(np.linalg.cond(Y.reshape(-1, cols.size)))

    t0 = time.perf_counter()
    best = _multistart(
        cond, G, h, np.random.default_rng(seed), con_series, lim, starts, max_iterations
    )
    seconds = time.perf_counter() - t0
    x, x0, res, iterations = best["x"], best["x0"], best["res"], best["iterations"]
    start, a, b = obj_series.split(x)
    q_span = obj_series.states(x)[0]
    x_naive = _naive(obj_series, start, q_span.max(0) - q_span.min(0))
    evaluations = count[0]
    exc = Excitation(
        start=start, a=a, b=b, base_frequency_hz=f, periods=periods,
        condition=cond(x), condition_start=cond(x0), condition_naive=cond(x_naive),
        naive_limit_ratio=_limit_ratio(con_series, x_naive, lim),
        condition_multisine=cond(next(_starts(None, con_series, G, h, lim, 0))),
        condition_dense=math.nan, limits=lim, ranges=np.zeros((machine.n, 2)),
        peak_rate=np.zeros(machine.n), peak_acceleration=np.zeros(machine.n),
        within_limits=False, pressure_ratio=None, pump_flow_share=None,
        converged=bool(res.success), success=False, iterations=iterations,
        evaluations=evaluations, seconds=seconds, message=str(res.message), friction=friction,
    )  # fmt: skip
    return _dense_check(machine, exc, cols, dense_dt)


def _dense_check(machine, exc: Excitation, cols, dt: float) -> Excitation:
    """The whole cycle sampled at dt: ranges, peaks, limits, pressures, pump and cond(Y_b)."""
    try:
        tr = sample_cycle(machine, exc.cycle(), dt=dt)  # raises outside the stroke-derived range
    except InputError:
        tr = None
    if tr is None:
        t = np.arange(0.0, exc.periods / exc.base_frequency_hz + dt / 2, dt)
        q, qd, qdd = fourier_series(exc.start, exc.a, exc.b, exc.base_frequency_hz, t)
    else:
        q, qd, qdd = tr.q, tr.qd, tr.qdd
    lim = exc.limits
    peak_rate, peak_acc = np.abs(qd).max(0), np.abs(qdd).max(0)
    within = bool(
        tr is not None and np.all(peak_rate <= lim.rate) and np.all(peak_acc <= lim.acceleration)
    )
    ratio = flow_share = None
    deliverable = True
    if tr is not None and machine.hydraulics is not None:
        result = analyze_cycle(machine, tr)
        ratio = max(r.ratio for r in result.relief)
        if machine.circuit is not None:
            pump = pump_demand(machine, result)
            flow_share, deliverable = pump.peak_flow / pump.flow_available, pump.deliverable
    Y = regressor(machine, q, qd, qdd, friction=exc.friction)[..., cols]
    return dataclasses.replace(
        exc,
        ranges=np.column_stack([q.min(0), q.max(0)]),
        peak_rate=peak_rate,
        peak_acceleration=peak_acc,
        within_limits=within,
        pressure_ratio=ratio,
        pump_flow_share=flow_share,
        success=bool(within and exc.converged and (ratio is None or ratio <= 1.0) and deliverable),
        condition_dense=float(np.linalg.cond(Y.reshape(-1, cols.size))),
    )
