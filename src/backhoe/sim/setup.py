"""Everything a simulated run needs before it steps: checked arguments, the reference, the
rollouts, the plant, the controller in its loop, and which runner to use.

Limits on the size of a run (checked before anything is sampled or allocated):

* ``MAX_SAMPLES``: output samples times rollouts, and samples of the finer reference a
  continuous controller follows (``oversample`` per output step); about 4 GB of outputs for
  the 3-DOF machine, a sixth of this 24 GB machine, and room for a 1000-rollout Monte Carlo.
* ``MAX_ANGLE``, ``MAX_RATE``: |q0| and |qd0| beyond 1e3 rad and rad/s are refused as units
  errors (such a start only blows up).
* ``MAX_NUMPY_STEPS``: steps per rollout on the numpy path (about 2 ms each, so a few minutes);
  the compiled kernel takes up to ``MAX_SAMPLES``.
"""

from __future__ import annotations

import math
import numbers
import os
from dataclasses import dataclass

import numpy as np

from backhoe.batching import joint_batches
from backhoe.control import gain_batch, make_controller
from backhoe.cycles.sampling import trapezoid_timing
from backhoe.cycles.spec import load_cycle
from backhoe.errors import InputError
from backhoe.hydraulics.api import joint_limits
from backhoe.sim import kernel
from backhoe.sim.loop import Loop
from backhoe.sim.memo import by_identity
from backhoe.sim.plant import STOP_OMEGA, Plant
from backhoe.sim.reference import Reference, dump_fractions, segment_loads_act
from backhoe.soil import stack_soils
from backhoe.soil.ground import ground_of
from backhoe.soil.interaction import MOBILISATION_DISTANCE

__all__ = ["Run", "prepare", "INTEGRATORS", "MAX_SAMPLES", "MAX_NUMPY_STEPS",
           "TRACKING_TOLERANCE", "MAX_GAINS_BYTES", "cycle_duration_bound", "real", "time_grid",
           "check_size", "RECORDABLE", "recorded", "batch_threads"]  # fmt: skip

INTEGRATORS = ("rk4", "solve_ivp", "semi-implicit-euler")
#: the fixed-step integrators: the controller is digital, sampled once per step at 1/dt
FIXED_STEP = ("rk4", "semi-implicit-euler")
MAX_SAMPLES = 20_000_000  # a 1000-rollout Monte Carlo of paper-dig at 1 ms is 1.03e7
MAX_NUMPY_STEPS = 100_000
MAX_ANGLE = 1e3  # rad: |q0| beyond it is a units error
MAX_RATE = 1e3  # rad/s: |qd0| beyond it is a units error (hydraulic joints turn at ~1 rad/s)
MAX_GAINS_BYTES = 1_000_000  # a gains file is a few lines of TOML
TRACKING_TOLERANCE = math.radians(1.0)  # rad: default bound on max |q_ref - q|
#: the time series simulate(record=...) can keep (SimulationResult's field names)
RECORDABLE = ("q", "qd", "qdd", "tau", "tau_command", "cylinder_force", "soil_force",
              "payload_volume")  # fmt: skip


def recorded(record, *, names=RECORDABLE) -> tuple:
    """simulate's `record` ("all", "outcomes" or a list from `names`, RECORDABLE by default) as
    one bool per name of `names`."""
    what = f'`record` must be "all", "outcomes" or a list of names from {names}'
    if isinstance(record, str):
        if record not in ("all", "outcomes"):
            raise InputError(f"{what}; got {record!r}")
        return (record == "all",) * len(names)
    try:
        listed = list(record)
    except TypeError:
        raise InputError(f"{what}; got {record!r}") from None
    unknown = [x for x in listed if x not in names]
    if unknown:
        raise InputError(f"`record` names {unknown}, which are not among {names}")
    return tuple(x in listed for x in names)


def batch_threads(threads) -> int:
    """simulate's `threads`: None for one per core, else an integer >= 1."""
    if threads is None:
        return os.cpu_count() or 1
    return real("threads", threads, low=1, strict=False, integer=True)


def real(name, value, *, low=None, strict=True, integer=False):
    """`value` as a float (int with `integer`), refusing bools, complex numbers, NaN, infinity
    and values below `low` (or at it when `strict`)."""
    kind = numbers.Integral if integer else numbers.Real
    what = "an integer" if integer else "a real number"
    if isinstance(value, bool | np.bool_) or not isinstance(value, kind):
        raise InputError(f"`{name}` must be {what}; got {value!r} ({type(value).__name__})")
    x = int(value) if integer else float(value)
    if not math.isfinite(x):
        raise InputError(f"`{name}` must be finite; got {value!r}")
    if low is not None and (x <= low if strict else x < low):
        raise InputError(f"`{name}` must be {'>' if strict else '>='} {low:g}; got {value!r}")
    return x


def cycle_duration_bound(machine, cycle) -> float:
    """An upper bound of the cycle's duration [s] without sampling it: the stated durations, and
    for rate-limited segments the trapezoid over the longest travel they can ask."""
    cyc = load_cycle(cycle)
    if not cyc.start.flags.writeable:  # a built-in cycle: immutable, so known by identity
        return by_identity(_BOUNDS, (machine, cyc), None, lambda: _duration_bound(machine, cyc))
    return _duration_bound(machine, cyc)


_BOUNDS: dict = {}


def _duration_bound(machine, cyc) -> float:
    lo, hi = joint_limits(machine).T
    prev = np.array(cyc.start, dtype=float) if len(cyc.start) == machine.n else None
    total = 0.0
    for seg in cyc.segments:
        end = None
        if seg.kind == "joint" and len(seg.target_deg) == machine.n:
            end = np.radians(seg.target_deg)
        if seg.duration is not None:
            total += float(np.max(seg.duration))
        elif seg.kind == "fourier":
            total += seg.periods / seg.base_frequency_hz
        elif seg.kind == "joint" and end is not None:
            travel = np.abs(end - prev) if prev is not None else np.maximum(end - lo, hi - end)
            rate, acc = math.radians(seg.rate_limit_deg_s), math.radians(seg.accel_limit_deg_s2)
            total += max(trapezoid_timing(abs(d), rate, acc)[0] for d in travel)
        elif seg.kind == "cylinder" and machine.hydraulics is not None:
            cyl = machine.hydraulics.cylinders
            travel = [max(abs(L - c.length_min), abs(L - c.length_max))
                      for L, c in zip(seg.target_length, cyl, strict=False)]  # fmt: skip
            total += max(
                trapezoid_timing(d, seg.rate_limit_m_s, seg.accel_limit_m_s2)[0] for d in travel
            )
        prev = end
    return total


def check_size(what, samples, limit, fix):
    if samples > limit:
        raise InputError(f"{what} asks for {samples:.3g} samples; the limit is {limit:.3g}: {fix}")


@dataclass
class Run:
    """A prepared run: the arguments checked and everything built."""

    machine: object
    model: object
    controller: object
    ref: Reference | None
    t_grid: np.ndarray
    q0: np.ndarray  # (B, n) [rad]
    qd0: np.ndarray  # (B, n) [rad/s]
    single: bool
    plant: Plant
    loop: Loop
    soil: object
    soil_model: str
    terrain: object
    dump: np.ndarray | None  # (N,) fraction of the payload left over a dump segment, NaN elsewhere
    integrator: str
    hold: bool
    cycle_loads: bool
    force_limits: bool
    end_stops: bool
    rtol: float
    atol: float
    tracking_tolerance: float | None
    use_fast: bool = False
    threads: int = 1  # a batch's threads (simulate's `threads`)
    record: tuple = (True,) * len(RECORDABLE)  # the kept time series, one bool per RECORDABLE

    @property
    def B(self) -> int:
        return self.q0.shape[0]

    @property
    def n(self) -> int:
        return self.machine.n

    @property
    def loads_active(self) -> bool:
        """The cycle's constant segment loads act (a cycle with loads, no soil model)."""
        return segment_loads_act(self.ref, self.soil, self.cycle_loads)

    def load_at(self, t):
        """The constant tip load acting at time t [s], or None."""
        return self.ref.load_at(t) if self.loads_active else None


def _soils(soil):
    """(the soil for the plant, or None; the number of rollouts a list of soils is for, or None)."""
    if soil is None:
        return None, None
    if isinstance(soil, list):
        return stack_soils(soil), len(soil)
    return soil, None


def _state(name, value, bound, unit):
    """The initial state checked for what as_batch lets through: complex numbers, an empty
    batch, magnitudes beyond `bound` [unit] (a units error, and a run that only blows up)."""
    if value is None:
        return None
    if not isinstance(value, str) and np.iscomplexobj(np.asarray(value)):
        raise InputError(f"`{name}` must be real [{unit}]; got complex values")
    if np.ndim(value) == 2 and np.shape(value)[0] == 0:
        raise InputError(f"`{name}` is an empty batch (shape {np.shape(value)}); give >= 1 row")
    try:
        big = np.abs(np.asarray(value, dtype=float)) > bound
    except (TypeError, ValueError):
        return value  # as_batch names the problem
    if np.any(big):
        raise InputError(f"`{name}` must be within +-{bound:g} {unit}; got {value!r}")
    return value


def time_grid(machine, cycle, controller, dt, duration, integrator, hold, oversample):
    """(Reference or None, t_grid); the sample counts checked before sampling."""
    continuous = integrator == "solve_ivp" or (integrator == "rk4" and not hold)
    if cycle is None:
        if duration is None:
            raise InputError("a passive run needs `duration` [s] > 0 (and `q0`)")
        duration = real("duration", duration, low=0.0)
        if controller not in (None, "passive"):
            raise InputError("a run without a `cycle` is passive: set controller=None")
        steps = duration / dt
        check_size(f"`duration` {duration:g} s at `dt` {dt:g} s", steps, MAX_NUMPY_STEPS,
                    "shorten the run or raise `dt`")  # fmt: skip
        steps = int(math.ceil(steps - 1e-9))
        return None, np.linspace(0.0, steps * dt, steps + 1)
    T = cycle_duration_bound(machine, cycle)
    check_size(f"the cycle ({T:.4g} s at most) at `dt` {dt:g} s", T / dt, MAX_SAMPLES,
                "raise `dt` or shorten the cycle's segments")  # fmt: skip
    fine = None
    if continuous and controller not in (None, "passive"):
        check_size(f"the finer reference (`oversample` {oversample} per `dt`)",
                    T / dt * oversample, MAX_SAMPLES, "raise `dt` or lower `oversample`")  # fmt: skip
        fine = dt / oversample
    ref = Reference(machine, cycle, dt, fine_dt=fine)
    return ref, ref.traj.t


def _start(machine, ref, q0, qd0):
    """joint_batches of the initial state (q0, qd0), the reference's start where None: its
    check for a start from a built-in cycle's (read-only) reference is the one made before."""
    if q0 is None and qd0 is None and ref is not None and not ref.traj.q.flags.writeable:
        b, single = by_identity(_STARTS, (machine, ref.traj), None,
                                lambda: _start(machine, None, ref.traj.q[0], ref.traj.qd[0]))  # fmt: skip
        return dict(b), single  # its arrays are copied by the caller
    if q0 is None:
        if ref is None:
            raise InputError("a passive run needs `q0` [rad]")
        q0 = ref.traj.q[0]
    if qd0 is None:
        qd0 = np.zeros(machine.n) if ref is None else ref.traj.qd[0]
    b, single, _ = joint_batches(
        machine, q0=_state("q0", q0, MAX_ANGLE, "rad"), qd0=_state("qd0", qd0, MAX_RATE, "rad/s")
    )
    return b, single


_STARTS: dict = {}


def _controller(controller, model, gains, dt, integrator):
    if controller in (None, "passive"):
        return None
    if callable(controller):
        return controller
    # a digital controller (rk4) runs at 1/dt: make_controller keeps the default bandwidth
    # within what a loop at that rate holds (backhoe.control)
    return make_controller(controller, model, gains, dt=dt if integrator in FIXED_STEP else None)


def _rollouts(q, qd, single, ctrl, controller, soil_batch):
    """(q0, qd0, single) with one row per rollout, the rollout counts checked to agree."""
    batches = {"q0/qd0": None if single else q.shape[0], "soil": soil_batch}
    batches["gains"] = gain_batch(ctrl) if ctrl is not None and not callable(controller) else None
    sizes = {v for v in batches.values() if v is not None}
    if len(sizes) > 1:
        raise InputError(
            "the rollouts disagree on their number: "
            + ", ".join(f"{k} gives {v}" for k, v in batches.items() if v is not None)
        )
    if sizes:
        B = sizes.pop()
        single = False
        if q.shape[0] != B:  # one initial state for every rollout
            q, qd = np.repeat(q, B, axis=0), np.repeat(qd, B, axis=0)
    return q, qd, single


_PLANAR: dict = {}


def _planar(m) -> bool:
    """The boom-arm-bucket chain lies in one plane (DH d = alpha = 0 of its last three links)."""
    k = m.n - 3
    return bool(np.all(m.d[k:] == 0) and np.all(m.alpha[k:] == 0))


def _plant(machine, soil, soil_model, terrain, force_limits, end_stops, stop_omega, x_m):
    """The Plant; without soil (whose objects may change) the one built before for the same
    machine and settings: the machine is frozen and the runners only read the plant's arrays."""
    if soil is not None or terrain is not None:
        return Plant(machine, soil, soil_model, terrain, force_limits, end_stops, stop_omega, x_m)
    return by_identity(_PLANTS, (machine,), (force_limits, end_stops, stop_omega, x_m), lambda: (
        Plant(machine, None, soil_model, None, force_limits, end_stops, stop_omega, x_m)))  # fmt: skip


_PLANTS: dict = {}


def _compiled(run: Run, noise: float, fast) -> bool:
    """Whether the compiled kernel runs this (``fast``: None if eligible, True required)."""
    if fast is False:
        return False
    m = run.machine
    planar = by_identity(_PLANAR, (m,), None, lambda: _planar(m))
    loads = run.loads_active
    eligible = (
        run.integrator in FIXED_STEP and run.hold and run.ref is not None and noise == 0
        and m.hydraulics is not None and run.controller in ("computed-torque", "pd-gravity")
        and (planar or (run.soil is None and not loads))
        and (not loads or all(x is None or x.form in (None, "jacobian") for x in run.ref.traj.loads))
    )  # fmt: skip
    if fast and not (eligible and kernel.available()):
        raise InputError(
            "`fast=True` needs numba and: rk4 with hold=True or semi-implicit Euler, a computed-torque or pd-gravity "
            "controller, no noise, a machine with cylinders (and, with soil or cycle loads, "
            "a planar boom-arm-bucket chain: DH d = alpha = 0)"
        )
    return eligible and kernel.available()


def prepare(machine, cycle, controller, soil, dt, integrator, *, gains, model, noise, seed,
            soil_model, terrain, q0, qd0, duration, force_limits, end_stops, hold, cycle_loads,
            fast, oversample, rtol, atol, tracking_tolerance, record=None) -> Run:  # fmt: skip
    """Check the arguments of :func:`backhoe.simulate` and build the run (see there)."""
    if integrator not in INTEGRATORS:
        raise InputError(f"`integrator` must be one of {INTEGRATORS}; got {integrator!r}")
    if not (isinstance(dt, numbers.Real) and not isinstance(dt, bool | np.bool_)) or not (
        math.isfinite(dt) and dt > 0
    ):
        raise InputError(f"`dt` must be a positive number of seconds; got {dt!r}")
    dt = float(dt)
    if isinstance(noise, numbers.Real) and not isinstance(noise, bool) and noise < 0:
        raise InputError(f"`noise` must be >= 0 (a standard deviation); got {noise}")
    noise = real("noise", noise, low=0.0, strict=False)
    seed = real("seed", seed, low=0, strict=False, integer=True)
    oversample = real("oversample", oversample, low=1, strict=False, integer=True)
    rtol, atol = real("rtol", rtol, low=0.0), real("atol", atol, low=0.0)
    if tracking_tolerance is not None:
        tracking_tolerance = real("tracking_tolerance", tracking_tolerance, low=0.0)
    for name, flag in (("force_limits", force_limits), ("end_stops", end_stops),
                       ("hold", hold), ("cycle_loads", cycle_loads)):  # fmt: skip
        if not isinstance(flag, bool | np.bool_):
            raise InputError(f"`{name}` must be True or False; got {flag!r}")
    if integrator == "semi-implicit-euler" and not hold:
        raise InputError("`hold=False` is for rk4: semi-implicit Euler evaluates the controller "
                         "once per step (hold=True)")  # fmt: skip
    if fast not in (None, True, False):
        raise InputError(f"`fast` must be None, True or False; got {fast!r}")
    ref, t_grid = time_grid(machine, cycle, controller, dt, duration, integrator, hold, oversample)
    n = machine.n
    b, single = _start(machine, ref, q0, qd0)
    ground = ground_of(soil, soil_model=soil_model, terrain=terrain)
    soil_obj, soil_batch = _soils(None if ground is None else ground.soil)
    terrain_obj = None if ground is None else ground.terrain
    soil_model = None if ground is None else ground.model
    if ground is not None:
        machine.require_bucket()
    model = model if model is not None else machine
    ctrl = _controller(controller if ref is not None else None, model, gains, dt, integrator)
    q, qd, single = _rollouts(b["q0"].copy(), b["qd0"].copy(), single, ctrl, controller, soil_batch)
    B = q.shape[0]
    if ref is not None:
        ref.B = B
        check_size(f"{B} rollouts of {t_grid.size} samples", t_grid.size * B, MAX_SAMPLES,
                    "run fewer rollouts or raise `dt`")  # fmt: skip
    stop_omega = min(STOP_OMEGA, 0.5 / dt) if integrator in FIXED_STEP else STOP_OMEGA
    x_m = MOBILISATION_DISTANCE if ground is None else ground.mobilisation_distance
    plant = _plant(machine, soil_obj, soil_model, terrain_obj, bool(force_limits),
                   bool(end_stops), stop_omega, x_m)  # fmt: skip
    stateful = (
        ctrl is not None
        and hasattr(ctrl, "law")
        and (integrator == "solve_ivp" or (integrator == "rk4" and not hold))
    )
    rng = np.random.default_rng(seed) if noise > 0 else None  # 13 us, and only noise draws
    loop = Loop(ctrl, ref, B, n, noise, rng, stateful)
    run = Run(
        machine=machine, model=model, controller=None if ctrl is None else controller, ref=ref,
        t_grid=t_grid, q0=q, qd0=qd, single=single, plant=plant, loop=loop, soil=soil_obj,
        soil_model=soil_model, terrain=terrain_obj,
        dump=dump_fractions(ref.traj) if soil_obj is not None and ref is not None else None,
        integrator=integrator, hold=bool(hold), cycle_loads=bool(cycle_loads),
        force_limits=bool(force_limits), end_stops=bool(end_stops), rtol=rtol, atol=atol,
        tracking_tolerance=None if ctrl is None else tracking_tolerance,
        record=(True,) * len(RECORDABLE) if record is None else tuple(record),
    )  # fmt: skip
    run.use_fast = _compiled(run, noise, fast)
    if not run.use_fast and ref is not None and t_grid.size > MAX_NUMPY_STEPS:
        check_size(f"the cycle at `dt` {dt:g} s on the numpy path", t_grid.size,
                    MAX_NUMPY_STEPS, "raise `dt` (the compiled kernel takes more)")  # fmt: skip
    return run
