"""Forward simulation of the machine under control while it digs: :func:`simulate`.

The plant (:mod:`.plant`) is the rigid machine (Lagrange-Euler closed forms) driven by joint
torques, with relief-pressure force limits, stroke end-stops, joint friction and the tip force
of the soil (with the swept soil as payload) or of each cycle segment's constant load. The
reference (:mod:`.reference`) is the cycle sampled at `dt`; a continuous controller follows it
sampled finer and interpolated. :mod:`.setup` checks the arguments and builds the run; one runner
per integrator steps it (:mod:`.rk4`, :mod:`.ivp`, :mod:`.compiled` on the numba kernel); and
:mod:`.result` makes the :class:`SimulationResult` with its named outcomes (``success`` means
the run integrated, tracked within its tolerance and kept off the relief limits and end-stops).

Many rollouts run at once: the state is (B, 2n) and every quantity is batched along B.
"""

from __future__ import annotations

import numpy as np

from backhoe.errors import InputError
from backhoe.model.machine import Machine
from backhoe.sim import hydraulic as hyd
from backhoe.sim.ivp import run_ivp
from backhoe.sim.plant import COULOMB_EPS, STOP_OMEGA, end_stop_stiffness
from backhoe.sim.result import Outcomes, SimulationResult, outcomes_of
from backhoe.sim.rk4 import run_rk4
from backhoe.sim.setup import (
    INTEGRATORS,
    RECORDABLE,
    TRACKING_TOLERANCE,
    batch_threads,
    prepare,
    recorded,
)

ACTUATIONS = ("torque", "hydraulic")

__all__ = ["SimulationResult", "Outcomes", "simulate", "INTEGRATORS", "ACTUATIONS", "end_stop_stiffness",
           "STOP_OMEGA", "COULOMB_EPS", "TRACKING_TOLERANCE", "RECORDABLE"]  # fmt: skip


def simulate(
    machine,
    cycle,
    *,
    controller="computed-torque",
    soil=None,
    dt: float = 1e-3,
    integrator: str | None = None,
    gains: dict | None = None,
    model=None,
    noise: float = 0.0,
    seed: int = 0,
    soil_model: str | None = None,
    terrain=None,
    q0=None,
    qd0=None,
    duration: float | None = None,
    force_limits: bool = True,
    end_stops: bool = True,
    hold: bool = True,
    cycle_loads: bool = True,
    fast: bool | None = None,
    oversample: int = 100,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    tracking_tolerance: float = TRACKING_TOLERANCE,
    actuation: str = "torque",
    pressure0=None,
    record="all",
    threads: int | None = None,
) -> SimulationResult:
    """Simulate the machine following a cycle under a controller, or passively.

    Parameters
    ----------
    machine : Machine
        The plant.
    cycle : str, path, Cycle or None
        The reference motion (sampled at `dt`); None for a passive run from (q0, qd0) over
        `duration` with zero actuator torque.
    controller : {"computed-torque", "pd-gravity", "cylinder-pid"}, a callable, or None
        None (or a passive run) applies no actuator torque. A callable gets (t, q, qd, ref) with
        (B, n) arrays and returns (B, n) torques [N m].
    soil : Ground, Soil, preset name, a list of soils, or None
        The ground dug in (:class:`backhoe.soil.Ground`: soil, terrain and model in one value),
        or a soil with `terrain` (and `soil_model`) beside it: the soil force along the path and
        the payload it leaves in the bucket. A list gives one soil per rollout (a Monte Carlo
        over soils; its length sets B).
    dt : float
        Control and output step [s].
    integrator : {"rk4", "semi-implicit-euler", "solve_ivp"}, "ros2" or None
        Fixed-step RK4 with the controller held per step; fixed-step semi-implicit Euler (qd
        first, then q with the new qd: one plant evaluation per step, about 4 times faster than
        RK4 and first-order accurate, see benchmarks/SIMULATE.md); or scipy's adaptive DOP853; with
        actuation="hydraulic", "ros2" (the fixed-step Rosenbrock-W method, compiled when numba is
        installed) or "solve_ivp" (scipy's implicit Radau). None: "rk4", or "ros2" when hydraulic.
    gains : dict or None
        Controller gains (see :mod:`backhoe.control`): one value, one per joint, or a (B, n)
        array of one row per rollout (a Monte Carlo over gains; B must agree with q0's and the
        soils'); None derives them from the machine's inertia (docs/simulation.md).
    model : Machine or None
        The machine the controller believes in (model mismatch); None is the plant.
    noise : float
        Standard deviation of measurement noise on q [rad] and qd [rad/s] seen by the
        controller.
    seed : int
        Seed of the noise generator, >= 0.
    soil_model : {"mckyes", "balovnev", "zelenin", "constant"} or None
        Beside a bare soil: the soil-force model; None is "mckyes". Refused with a Ground.
    terrain : Terrain, str or None
        Beside a bare soil: the ground surface, ``'flat:H'`` or ``'profile:x0,y0,...'`` in the
        digging plane [m]. Refused with a Ground.
    q0 : array_like, shape (n,) or (B, n)
        Initial joint angles [rad] (default: the cycle's start), shared by every rollout when
        (n,).
    qd0 : array_like, shape (n,) or (B, n)
        Initial joint rates [rad/s] (default: rest).
    duration : float or None
        Length of a passive run [s]; a controlled run lasts its cycle.
    force_limits : bool
        Hold each cylinder's force within its capacities at relief pressure.
    end_stops : bool
        Spring-dampers past the ends of the stroke-limited joint ranges.
    hold : bool
        rk4 only: True holds the controller's torque over each step (a digital controller at
        1/dt); False evaluates it at every Runge-Kutta stage against the interpolated reference
        (a continuous controller, as with solve_ivp).
    cycle_loads : bool
        Apply each cycle segment's constant resistive force (`load` in the cycle file) when no
        soil is given; False simulates the motion without any tip load.
    fast : bool or None
        Use the compiled kernel (numba, ``pip install backhoe[fast]``) for rk4 with
        ``hold=True`` or semi-implicit Euler, a named computed-torque or PD-gravity controller and no noise, with or
        without soil (any model) or cycle loads (a batch's rollouts on one thread per core):
        the same numbers (to ~1e-12 rad, with soil too). None uses it when those conditions hold and numba is
        installed; False never; True requires it.
    oversample : int
        A continuous controller follows the reference sampled `oversample` times finer than `dt`
        and interpolated (cubic Hermite), which resolves the acceleration jumps at the ends of
        cubic and trapezoid profiles.
    rtol : float
        solve_ivp's relative tolerance [-], > 0.
    atol : float
        solve_ivp's absolute tolerance [rad, rad/s], > 0.
    tracking_tolerance : float
        The largest |q_ref - q| (any joint, any time) a controlled run may show and still
        succeed [rad]; default TRACKING_TOLERANCE = 1 deg.
    actuation : {"torque", "hydraulic"}
        "torque": ideal joint torques clipped at the relief-pressure forces (the controllers
        above). "hydraulic": the machine's [circuit] drives the cylinders (backhoe.sim.hydraulic);
        `controller` is then "valve-servo" (with `gains` kp [1/s], kv [1/(m/s)]), a spool log
        (a SpoolLog or a .toml/.csv path), a callable (t, q, qd, ref) -> (B, 3) spool positions
        in [-1, 1], or None (every spool held at zero); `fast` does not apply.
    pressure0 : {"static", "tank"}, array_like of shape (3, 2), or None
        actuation="hydraulic": the chamber pressures at the start [Pa gauge], cap then rod per
        cylinder; "static" (None) holds the start pose against gravity, "tank" is zero gauge.
    record : "all", "outcomes" or a list of names
        The time series the result keeps: "all" (default) every one; "outcomes" none (only
        ``t``, ``q_ref``, ``qd_ref``, ``success`` and ``outcomes``, e.g. for a Monte Carlo that
        wants the metrics); or some of RECORDABLE (q, qd, qdd, tau, tau_command,
        cylinder_force, soil_force, payload_volume). The others are None in the result. The
        outcomes are the same either way: the compiled kernel computes them over every sample
        as it runs (so a lean run writes no large arrays), the numpy path from its full
        recording. With actuation="hydraulic" also the names of
        backhoe.sim.hydraulic.HYDRAULIC_RECORDABLE (pressure, spool, spool_command,
        pump_pressure, pump_flow, relief_flow, power); the energy audit needs q, qd,
        payload_volume and power.

    threads : int or None
        Threads a batch of rollouts runs on: None for one per core (``os.cpu_count()``), or
        an int >= 1, e.g. a Dask worker's own thread count so that workers on one node do
        not each start a thread per core. One rollout always runs on the calling thread.

    Returns
    -------
    SimulationResult
        ``success`` is True only when every check of ``result.outcomes`` holds (see
        :mod:`backhoe.sim.result`): integrated to the end with finite values, tracked within
        `tracking_tolerance` (controlled runs), the relief limits never acted (with
        `force_limits`), no joint past its stroke range (with `end_stops`). A numerical failure
        (non-finite state, solver failure, blow-up) is reported there; it does not raise. Bad
        arguments raise :class:`~backhoe.errors.InputError`, also when the run would exceed
        ``backhoe.sim.setup.MAX_SAMPLES`` (or ``MAX_NUMPY_STEPS`` off the compiled kernel).
    """
    if actuation not in ACTUATIONS:
        raise InputError(f"`actuation` must be one of {ACTUATIONS}; got {actuation!r}")
    threads = batch_threads(threads)
    if isinstance(machine, Machine):
        machine.require_mass_properties("simulate")
    if actuation == "hydraulic":
        return _hydraulic(machine, cycle, controller, soil, dt, integrator, gains=gains,
                          soil_model=soil_model, terrain=terrain, q0=q0, qd0=qd0,
                          duration=duration, end_stops=end_stops, hold=hold,
                          cycle_loads=cycle_loads, oversample=oversample, rtol=rtol, atol=atol,
                          tracking_tolerance=tracking_tolerance, pressure0=pressure0,
                          force_limits=force_limits, model=model, noise=noise, fast=fast,
                          record=record, threads=threads)  # fmt: skip
    if pressure0 is not None:
        raise InputError('`pressure0` is for actuation="hydraulic"')
    keep = recorded(record)
    integrator = "rk4" if integrator is None else integrator
    run = prepare(
        machine, cycle, controller, soil, dt, integrator, gains=gains, model=model, noise=noise,
        seed=seed, soil_model=soil_model, terrain=terrain, q0=q0, qd0=qd0, duration=duration,
        force_limits=force_limits, end_stops=end_stops, hold=hold, cycle_loads=cycle_loads,
        fast=fast, oversample=oversample, rtol=rtol, atol=atol,
        tracking_tolerance=tracking_tolerance, record=keep,
    )  # fmt: skip
    run.threads = threads
    if run.use_fast:
        from backhoe.sim.compiled import run_compiled  # imports numba (0.8 s): only when used

        runner = run_compiled
    else:
        runner = run_ivp if integrator == "solve_ivp" else run_rk4
    with np.errstate(all="ignore"):  # a blow-up is reported in the outcomes, not as warnings
        rec = runner(run)
    return _result(run, rec)


def _result(run, rec) -> SimulationResult:
    N, B, n = rec.N, run.B, run.n

    def shape(x):
        if x is None:
            return None
        x = x[:, :N]
        return x[0] if run.single else x

    ref = run.ref.traj if run.ref is not None else None

    def reference(x):
        return None if ref is None else (x[:N] if run.single else np.broadcast_to(x[:N], (B, N, n)))

    t = run.t_grid[:N]
    out = outcomes_of(rec, run, t)
    series = dict(
        q=shape(rec.q), qd=shape(rec.qd), qdd=shape(rec.qdd), tau=shape(rec.tau),
        tau_command=shape(rec.cmd), cylinder_force=shape(rec.f), soil_force=shape(rec.F),
        payload_volume=None if rec.V is None else (rec.V[0, :N] if run.single else rec.V[:, :N]),
    )  # fmt: skip
    for name, kept in zip(RECORDABLE, run.record, strict=True):
        if not kept:
            series[name] = None
    return SimulationResult(
        t=t, q_ref=reference(None if ref is None else ref.q),
        qd_ref=reference(None if ref is None else ref.qd), **series,
        _machine=run.machine, end_stop_events=rec.events, success=bool(np.all(out.success)),
        message=rec.message, outcomes=out,
    )  # fmt: skip


def _hydraulic(machine, cycle, controller, soil, dt, integrator, *, model, noise, fast, record,
               threads, **kw):  # fmt: skip
    """simulate(actuation="hydraulic"): the circuit drives the cylinders."""
    if model is not None:
        raise InputError("`model` is for the torque controllers; the valve servo uses none")
    if noise:
        raise InputError('`noise` is not modelled with actuation="hydraulic"')
    if fast:
        raise InputError('`fast` is for actuation="torque" (the hydraulic run picks its kernel)')
    run = hyd.prepare_hydraulic(machine, cycle, controller, soil, dt, integrator, record=record,
                                **kw)  # fmt: skip
    run.threads = threads
    with np.errstate(all="ignore"):
        rec = hyd.run_hydraulic(run)
    return hyd.hydraulic_result(run, rec)
