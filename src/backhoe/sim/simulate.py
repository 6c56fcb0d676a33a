"""Forward simulation of the machine under control while it digs.

The plant is the rigid machine (Lagrange-Euler closed forms) driven by joint torques, with:

* actuator force limits: the commanded torque of each cylinder-driven joint is turned into a
  cylinder force and held within [-pull capacity, push capacity] at relief pressure (what a relief
  valve does; the swing is not limited);
* stroke end-stops: past the end of the joint range the strokes allow (backhoe.joint_limits,
  the file's limits for a machine without cylinders) a stiff spring-damper acts on the joint
  (critically damped at 200 rad/s on the joint's own inertia, :func:`end_stop_stiffness`); in
  joint space its stiffness does not fade where a cylinder's moment arm vanishes near its toggle; ``solve_ivp`` also reports each stroke end as an event;
* joint friction from the machine file (viscous and Coulomb, zero unless stated; Coulomb is
  smoothed as tanh(qd / 1e-3 rad/s));
* the soil force of :mod:`backhoe.soil` with the swept soil as payload (optional); without a soil
  model, each cycle segment's constant resistive force (its `load`).

With solve_ivp the controller (and any measurement noise) is evaluated at every right-hand-side
call, and the recorded ``tau_command`` is re-evaluated at the output times. A controller with a
state of its own (the cylinder PID's integral of the stroke error) keeps it itself when it is
digital (rk4, ``hold=True``: a running sum, one term per control step); when it is continuous
(solve_ivp, or rk4 with ``hold=False``) that state is integrated with the plant's.

Integrators: ``"rk4"`` (fixed step `dt`, the controller sampled at each step and held over it,
i.e. a controller running at 1/dt) and ``"solve_ivp"`` (scipy's adaptive RK45/DOP853 with the
controller evaluated continuously, results sampled every `dt`). Many rollouts run at once: the
state is (B, 2n) and every quantity is batched along B.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from backhoe.batching import joint_batches
from backhoe.dynamics import api as dyn
from backhoe.dynamics import lagrange
from backhoe.errors import InputError
from backhoe.model.constants import STANDARD_GRAVITY

__all__ = ["SimulationResult", "simulate", "INTEGRATORS", "end_stop_stiffness", "STOP_OMEGA"]

INTEGRATORS = ("rk4", "solve_ivp")
STOP_OMEGA = 200.0  # rad/s: natural frequency of an end-stop on its joint's own inertia


def end_stop_stiffness(machine, omega: float = STOP_OMEGA) -> tuple[np.ndarray, np.ndarray]:
    """(k, c) per joint [N m/rad, N m s/rad] of the end-stops: critically damped springs at
    `omega` [rad/s] on the diagonal of M at the middle of the joint ranges. simulate() uses
    STOP_OMEGA = 200 rad/s, lowered to 0.5 / dt for rk4 steps above 2.5 ms so that the explicit
    integrator stays stable (RK4's limit is omega dt = 2.8)."""
    from backhoe.control import mid_range_inertia

    inertia = mid_range_inertia(machine)
    return inertia * omega**2, 2 * inertia * omega


COULOMB_EPS = 1e-3  # rad/s


@dataclass(frozen=True)
class SimulationResult:
    """A simulated run; arrays time-major, (N,) or (N, n) [, B rollouts as a leading axis when
    batched: (B, N, n)].

    t [s]; q, qd, qdd [rad, rad/s, rad/s^2]; tau: the torque applied by the actuators after the
    force limits [N m]; tau_command: what the controller asked [N m]; q_ref, qd_ref (None when
    passive); cylinder_force [N] (None without hydraulics); soil_force (N, 3) [N];
    payload_volume [m^3]; energy: kinetic plus potential [J]; end_stop_events: (time [s],
    cylinder name, "min"/"max") from solve_ivp; success and message as scipy's solve_ivp.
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

    @functools.cached_property
    def energy(self) -> np.ndarray:
        """Kinetic plus potential energy [J], (N,) or (B, N); computed on first use."""
        m = self._machine
        if self.q.ndim == 2:
            return dyn.kinetic_energy(
                m, self.q, self.qd, method="lagrange-euler"
            ) + dyn.potential_energy(m, self.q)
        return np.stack(
            [
                dyn.kinetic_energy(m, q, v, method="lagrange-euler") + dyn.potential_energy(m, q)
                for q, v in zip(self.q, self.qd, strict=True)
            ]
        )


class _Plant:
    """Right-hand side of the closed loop for a batch of rollouts."""

    def __init__(self, machine, soil, soil_model, terrain, force_limits, end_stops, stop_omega):
        self.m = machine
        self.cm = lagrange.compiled_model(machine)
        self.k = machine.n - 3
        self.hyd = machine.hydraulics
        self.force_limits = force_limits and self.hyd is not None
        self.end_stops = end_stops
        self.soil, self.soil_model, self.terrain = soil, soil_model, terrain
        self.visc = machine.friction_viscous
        self.coul = machine.friction_coulomb
        if self.hyd is not None:
            self.push = np.array([c.push_capacity for c in self.hyd.cylinders])
            self.pull = np.array([c.pull_capacity for c in self.hyd.cylinders])
            self.smin = np.array([c.length_min for c in self.hyd.cylinders])
            self.smax = np.array([c.length_max for c in self.hyd.cylinders])
        self.g = machine.gravity
        self.conv = dyn.get_conventions("physical")
        from backhoe.hydraulics.api import joint_limits

        self.lo, self.hi = joint_limits(machine).T
        self.stop_k, self.stop_c = end_stop_stiffness(machine, stop_omega)
        if soil is not None:
            import dataclasses

            n = machine.n
            com = np.zeros((n, 3))
            com[-1, :2] = machine.bucket.payload_com
            self.unit = dataclasses.replace(
                machine, mass=np.r_[np.zeros(n - 1), 1.0], com=com, inertia=np.zeros((n, 3, 3))
            )
            self.density = soil.gamma / STANDARD_GRAVITY if hasattr(soil, "gamma") else 0.0
            self.capacity = machine.bucket.heaped_capacity

    @functools.cached_property
    def unit_model(self):
        """The compiled M, C, G of a unit point mass at the payload's centre of mass; built on
        first use (the compiled kernel never needs it)."""
        return lagrange.compiled_model(self.unit)

    def actuator(self, q, tau_cmd):
        """(applied torque, cylinder forces or None) after the relief-pressure force limits."""
        if self.hyd is None:
            return tau_cmd, None
        from backhoe.hydraulics.geometry import cylinder_kinematics

        _, ds, _ = cylinder_kinematics(self.m, q)
        f = tau_cmd[:, self.k :] / ds
        if self.force_limits:
            f = np.clip(f, -self.pull, self.push)
        tau = tau_cmd.copy()
        tau[:, self.k :] = f * ds
        return tau, f

    def accel(self, q, qd, tau, payload, load=None):
        """qdd (B, n), soil force (B, 3) and sweep rate (B,) for applied torques tau; `load` is
        the cycle segment's constant ResistiveForce (used when no soil model is given)."""
        th = q + self.m.theta_offset
        M = self.cm.mass(th)
        bias = self.cm.tau(th, qd, np.zeros_like(q), self.g)
        ext = tau - self.visc * qd - self.coul * np.tanh(qd / COULOMB_EPS)
        if self.end_stops:
            ext = ext + self._stops(q, qd)
        F = np.zeros((q.shape[0], 3))
        rate = np.zeros(q.shape[0])
        if load is not None and self.soil is None:
            from backhoe.kinematics.chain import frames

            ext = ext - dyn.load_torque_batch(self.m, q, load, self.conv)
            F = frames(self.m, q)[:, self.k, :3, :2] @ load.soil_force_in_plane()
        if self.soil is not None:
            from backhoe.soil.interaction import soil_state

            F, rate = soil_state(self.m, q, qd, self.soil, self.soil_model, self.terrain, payload)
            ext = ext - dyn.load_torque_batch(self.m, q, F, self.conv)
            mass = self.density * payload
            if np.any(mass > 0):  # the payload: a point mass, M and C qd + G per kilogram
                M = M + mass[:, None, None] * self.unit_model.mass(th)
                bias = bias + mass[:, None] * self.unit_model.tau(th, qd, np.zeros_like(q), self.g)
            rate = np.where(payload >= self.capacity, 0.0, rate)
        qdd = np.linalg.solve(M, (ext - bias)[..., None])[..., 0]
        return qdd, F, rate

    def _stops(self, q, qd):
        """Spring-dampers past the ends of the joint ranges the strokes allow (the cylinder ends
        mapped to joint angles, backhoe.joint_limits), acting in joint space so that their
        stiffness does not fade where a cylinder's moment arm vanishes near its toggle."""
        over = np.clip(q - self.hi, 0, None)
        under = np.clip(self.lo - q, 0, None)
        return (
            -self.stop_k * over
            + self.stop_k * under
            - self.stop_c * qd * ((over > 0) | (under > 0))
        )


def _soils(soil):
    """(the soil for the plant, or None; the number of rollouts a list of soils is for, or None).

    A list or tuple of soils (objects or preset names) gives one soil per rollout, stacked into
    one Soil with (B,) parameter arrays so that the soil models run once for the whole batch."""
    from backhoe.soil import load_soil

    if soil is None:
        return None, None
    if isinstance(soil, list | tuple):
        if not soil:
            raise InputError("`soil` is an empty list; give one soil per rollout, or one soil")
        from backhoe.soil import stack_soils

        return stack_soils([load_soil(x) if isinstance(x, str) else x for x in soil]), len(soil)
    return (load_soil(soil) if isinstance(soil, str) else soil), None


def _plane_axes(machine, q) -> np.ndarray:
    """(N, 3, 2): the digging plane's x and y axes in the base frame (frame {k}, k = n - 3, is
    the base for 3 joints and turns with the swing for 4)."""
    from backhoe.kinematics import dh_transform

    k = machine.n - 3
    R = np.broadcast_to(np.eye(3), (q.shape[0], 3, 3))
    for j in range(k):
        T = dh_transform(
            q[:, j : j + 1] + machine.theta_offset[j],
            machine.d[j : j + 1], machine.a[j : j + 1], machine.alpha[j : j + 1],
        )  # fmt: skip
        R = R @ T[:, 0, :3, :3]
    return R[:, :, :2]


def _dump_fractions(ref) -> np.ndarray:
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


def _stage_loads(ref) -> np.ndarray:
    """(N, 3, 2): each cycle segment's constant tip force in the digging plane [N] at every step's
    start, middle and end, the segment found as the numpy path's load_at finds it."""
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


def _reference(machine, cycle, dt):
    from backhoe.cycles.sampling import sample_cycle

    return sample_cycle(machine, cycle, dt=dt)


def simulate(
    machine,
    cycle=None,
    controller="computed-torque",
    soil=None,
    dt: float = 1e-3,
    integrator: str = "rk4",
    *,
    gains: dict | None = None,
    model=None,
    noise: float = 0.0,
    seed: int = 0,
    soil_model: str = "mckyes",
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
) -> SimulationResult:
    """Simulate the machine following a cycle under a controller, or passively.

    Parameters
    ----------
    machine : Machine
        The plant.
    cycle : str, path or Cycle, or None
        The reference motion (sampled at `dt`); None for a passive run from (q0, qd0) over
        `duration` with zero actuator torque.
    controller : {"computed-torque", "pd-gravity", "cylinder-pid"}, a callable, or None
        None (or a passive run) applies no actuator torque. A callable gets (t, q, qd, ref) with
        (B, n) arrays and returns (B, n) torques.
    soil : Soil, preset name, a list of them, or None
        With `terrain`: the soil force along the path and the payload it leaves in the bucket.
        A list gives one soil per rollout (a Monte Carlo over soils; its length sets B).
    dt : float
        Control and output step [s].
    integrator : {"rk4", "solve_ivp"}
    gains : dict, optional
        Controller gains (see :mod:`backhoe.control`): one value, one per joint, or a (B, n)
        array of one row per rollout (a Monte Carlo over gains; B must agree with q0's and the
        soils').
    model : Machine, optional
        The machine the controller believes in (model mismatch); default the plant.
    noise : float
        Standard deviation of measurement noise on q [rad] and qd [rad/s] seen by the controller.
    q0, qd0 : array_like (n,) or (B, n)
        Initial state (default: the cycle's start at rest), shared by every rollout when (n,).
    force_limits, end_stops : bool
        Switch the relief-pressure limits and the stroke end-stops.
    fast : bool or None
        Use the compiled kernel (numba, ``pip install backhoe[fast]``) for rk4 with
        ``hold=True``, a named computed-torque or PD-gravity controller and no noise, with or
        without soil (any model) or cycle loads (a batch's rollouts on one thread per core):
        the same numbers (to ~1e-12 rad; with McKyes soil to the sensitivity of the cut's
        on/off switching, ~1e-8 rad), hundreds to thousands of times faster. None uses it when those
        conditions hold and numba is installed; False never; True requires it.
    cycle_loads : bool
        Apply each cycle segment's constant resistive force (`load` in the cycle file) when no soil
        model is given; False simulates the motion without any tip load.
    hold : bool
        rk4 only: True holds the controller's torque over each step (a digital controller at
        1/dt); False evaluates it at every Runge-Kutta stage against the interpolated reference
        (a continuous controller, as with solve_ivp).
    oversample : int
        A continuous controller follows the reference sampled `oversample` times finer than `dt`
        and interpolated (cubic Hermite), which resolves the acceleration jumps at the ends of
        cubic and trapezoid profiles.
    rtol, atol : float
        solve_ivp tolerances.

    Returns
    -------
    SimulationResult
        A numerical failure (non-finite state, solver failure) is reported with success False and
        the message; it does not raise.
    """
    from backhoe.control import gain_batch, make_controller

    if integrator not in INTEGRATORS:
        raise InputError(f"`integrator` must be one of {INTEGRATORS}; got {integrator!r}")
    if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
        raise InputError(f"`dt` must be a positive number of seconds; got {dt!r}")
    if noise < 0 or not math.isfinite(noise):
        raise InputError(f"`noise` must be >= 0; got {noise}")
    n = machine.n
    ref = None
    if cycle is not None:
        ref = _reference(machine, cycle, dt)
        t_grid = ref.t
    else:
        if duration is None or not (duration > 0):
            raise InputError("a passive run needs `duration` [s] > 0 (and `q0`)")
        if controller not in (None, "passive"):
            raise InputError("a run without a `cycle` is passive: set controller=None")
        steps = int(math.ceil(duration / dt - 1e-9))
        t_grid = np.linspace(0.0, steps * dt, steps + 1)
    if q0 is None:
        if ref is None:
            raise InputError("a passive run needs `q0` [rad]")
        q0 = ref.q[0]
    if qd0 is None:
        qd0 = np.zeros(n) if ref is None else ref.qd[0]
    b, single, B = joint_batches(machine, q0=q0, qd0=qd0)
    q, qd = b["q0"].copy(), b["qd0"].copy()
    terrain_obj = None
    soil_obj, soil_batch = _soils(soil)
    if soil is not None:
        from backhoe.soil.interaction import Terrain, parse_terrain

        if terrain is None:
            raise InputError("`terrain` is required with `soil` (e.g. 'flat:-0.6')")
        terrain_obj = terrain if isinstance(terrain, Terrain) else parse_terrain(terrain)
        machine.require_bucket()
    stop_omega = min(STOP_OMEGA, 0.5 / dt) if integrator == "rk4" else STOP_OMEGA
    plant = _Plant(machine, soil_obj, soil_model, terrain_obj, force_limits, end_stops, stop_omega)
    if controller in (None, "passive") or ref is None:
        ctrl = None
    elif callable(controller):
        ctrl = controller
    else:
        ctrl = make_controller(controller, model if model is not None else machine, gains)
    # the rollouts: one per row of q0 / qd0, of per-rollout gains, of a list of soils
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
    B = q.shape[0]
    rng = np.random.default_rng(seed)

    def load_at(t):
        if ref is None or soil_obj is not None or not cycle_loads:
            return None
        i = min(max(int(np.searchsorted(ref.t, t, side="left")), 0), ref.t.size - 1)
        return ref.loads[int(ref.segment[i])]

    def ref_at(i):
        if ref is None:
            return None
        return (
            np.broadcast_to(ref.q[i], (B, n)),
            np.broadcast_to(ref.qd[i], (B, n)),
            np.broadcast_to(ref.qdd[i], (B, n)),
        )

    fine = None
    if ref is not None and (integrator == "solve_ivp" or not hold) and ctrl is not None:
        # a continuous controller needs the reference between the output samples: sample it finer,
        # so that its acceleration jumps (cubic and trapezoid ends) are resolved
        fine = _reference(machine, cycle, dt / oversample)

    def ref_interp(t):
        """The reference between samples of the fine grid: cubic Hermite in q from (q, qd) at
        both ends, its derivative for qd, and qdd linear."""
        r = fine
        i = min(max(int(np.searchsorted(r.t, t, side="right")) - 1, 0), r.t.size - 2)
        t0, t1 = r.t[i], r.t[i + 1]
        h = t1 - t0
        u = (t - t0) / h
        h00, h10, h01, h11 = (
            2 * u**3 - 3 * u**2 + 1,
            u**3 - 2 * u**2 + u,
            -2 * u**3 + 3 * u**2,
            u**3 - u**2,
        )
        d00, d10, d01, d11 = (
            6 * u**2 - 6 * u,
            3 * u**2 - 4 * u + 1,
            -6 * u**2 + 6 * u,
            3 * u**2 - 2 * u,
        )
        q0_, q1_, v0, v1 = r.q[i], r.q[i + 1], r.qd[i], r.qd[i + 1]
        qr = h00 * q0_ + h10 * h * v0 + h01 * q1_ + h11 * h * v1
        vr = (d00 * q0_ + d10 * h * v0 + d01 * q1_ + d11 * h * v1) / h
        ar = (1 - u) * r.qdd[i] + u * r.qdd[i + 1]
        return tuple(np.broadcast_to(x, (B, n)) for x in (qr, vr, ar))

    # a continuous controller with a state of its own (the cylinder PID's integral) has that
    # state integrated with the plant's; a digital one (rk4, hold) keeps it itself
    stateful = ctrl is not None and hasattr(ctrl, "law") and (integrator == "solve_ivp" or not hold)
    nz = ctrl.state_size if stateful else 0

    def command_at(t, q, qd, z):
        return command(t, None, q, qd, z)

    def command(t, i, q, qd, z):
        """(torque command (B, n) [N m], rate of the controller's state (B, nz))."""
        if ctrl is None:
            return np.zeros((B, n)), np.zeros((B, 0))
        qm, qdm = q, qd
        if noise > 0:
            qm = q + rng.normal(scale=noise, size=q.shape)
            qdm = qd + rng.normal(scale=noise, size=qd.shape)
        r = ref_at(i) if i is not None else ref_interp(t)
        if stateful:
            return np.asarray(ctrl.law(t, qm, qdm, r, z), dtype=float), ctrl.error(qm, r)
        return np.asarray(ctrl(t, qm, qdm, r), dtype=float), np.zeros((B, 0))

    N = t_grid.size
    out = {k: np.zeros((N, B, n)) for k in ("q", "qd", "qdd", "tau", "cmd")}
    F_out = np.zeros((N, B, 3))
    V_out = np.zeros((N, B))
    f_out = np.zeros((N, B, 3)) if machine.hydraulics is not None else None
    payload = np.zeros(B)
    dump = _dump_fractions(ref) if soil_obj is not None else None
    events: list = []
    success, message = True, "ok"
    use_fast = False
    if fast is not False:
        from backhoe.sim.kernel import codegen as _fast

        loads_active = (
            cycle_loads and ref is not None and soil_obj is None
            and any(x is not None for x in ref.loads)
        )  # fmt: skip
        k = n - 3
        planar = bool(np.all(machine.d[k:] == 0) and np.all(machine.alpha[k:] == 0))
        eligible = (
            integrator == "rk4" and hold and ref is not None and noise == 0
            and machine.hydraulics is not None and controller in ("computed-torque", "pd-gravity")
            and (planar or (soil_obj is None and not loads_active))
            and (not loads_active or all(x is None or x.form in (None, "jacobian") for x in ref.loads))
        )  # fmt: skip
        if fast and not (eligible and _fast.available()):
            raise InputError(
                "`fast=True` needs numba and: rk4 with hold=True, a computed-torque or pd-gravity "
                "controller, no noise, a machine with cylinders (and, with soil or cycle loads, "
                "a planar boom-arm-bucket chain: DH d = alpha = 0)"
            )
        use_fast = eligible and _fast.available()

    def record(i, q_, qd_, qdd_, tau_, cmd_, F_, payload_, f_):
        out["q"][i], out["qd"][i], out["qdd"][i] = q_, qd_, qdd_
        out["tau"][i], out["cmd"][i] = tau_, cmd_
        F_out[i], V_out[i] = F_, payload_
        if f_out is not None:
            f_out[i] = f_

    if use_fast:
        loads_arr = _stage_loads(ref) if loads_active else None
        if soil_obj is not None:
            from backhoe.sim.kernel import soil as _fast_soil
            from backhoe.soil.interaction import MIN_RAKE, soil_state

            # the numpy soil model once at the start: the same checks and errors for the soil
            soil_state(machine, q, qd, soil_obj, soil_model, terrain_obj, payload)
            hyd = machine.hydraulics
            r_lip = machine.a[-1] - hyd.tooth_length
            pts = terrain_obj.points

        # rollout-major outputs, so that each rollout fills one contiguous block (as (N, B, ...)
        # views for the code below)
        blocks = {k: np.zeros((B, N, n)) for k in out}
        out = {k: np.swapaxes(v, 0, 1) for k, v in blocks.items()}
        f_blocks, F_blocks, V_blocks = np.zeros((B, N, 3)), np.zeros((B, N, 3)), np.zeros((B, N))
        f_out, F_out, V_out = np.swapaxes(f_blocks, 0, 1), np.swapaxes(F_blocks, 0, 1), V_blocks.T

        def rollout(j):  # one rollout on the kernel, written into block j of the outputs
            soil_j = None
            if soil_obj is not None:
                soil_j = dict(
                    P=_fast_soil.soil_parameters(soil_model, soil_obj, j, machine.bucket, r_lip, MIN_RAKE),
                    px=np.ascontiguousarray(pts[:, 0]), py=np.ascontiguousarray(pts[:, 1]),
                    capacity=machine.bucket.heaped_capacity,
                    density=float(np.ravel(plant.density)[j] if np.ndim(plant.density) else plant.density),
                    unit=plant.unit, dump=dump,
                )  # fmt: skip
            mine = (*(blocks[k][j] for k in ("q", "qd", "qdd", "tau", "cmd")), f_blocks[j],
                    np.zeros((N, 2)), V_blocks[j])  # fmt: skip
            ran, Qf, *_, FSf, _ = _fast.run_fast(
                machine, model if model is not None else machine, ref, q[j], qd[j], controller,
                ctrl.kp[j] if ctrl.kp.ndim == 2 else ctrl.kp,
                ctrl.kd[j] if ctrl.kd.ndim == 2 else ctrl.kd, force_limits, end_stops,
                plant.stop_k, plant.stop_c, plant.lo, plant.hi, loads=loads_arr, soil=soil_j,
                out=mine,
            )  # fmt: skip
            if loads_arr is not None or soil_j is not None:  # the tip force in the base frame
                F_blocks[j] = np.einsum("nij,nj->ni", _plane_axes(machine, Qf), FSf)
            return ran

        # rollout 0 first (it compiles the kernel on a first call), then the rest on one thread
        # per core: the compiled kernel releases the GIL, and the rollouts are independent
        ran = [rollout(0)]
        if B > 1:
            import os
            from concurrent.futures import ThreadPoolExecutor

            with ThreadPoolExecutor(max_workers=min(B - 1, os.cpu_count() or 1)) as pool:
                ran += list(pool.map(rollout, range(1, B)))
        shortest = min(ran)
        if shortest < N:
            success, message = False, f"the state became non-finite at t = {t_grid[shortest]:.4f} s"
            N = shortest
    elif integrator == "rk4":
        z = np.zeros((B, nz))
        for i in range(N):
            t = t_grid[i]
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
                success, message = False, f"the state became non-finite at t = {t:.4f} s"
                N = i
                break
            cmd, zrate = command(t, i, q, qd, z)
            tau, f = plant.actuator(q, cmd)
            qdd, F, rate = plant.accel(q, qd, tau, payload, load_at(t))
            record(i, q, qd, qdd, tau, cmd, F, payload, f)
            if i == N - 1:
                break
            h = t_grid[i + 1] - t

            def deriv(qq, vv, pp, zz, tt, cmd=cmd):
                zr = np.zeros((B, nz))
                if not hold and ctrl is not None:
                    cmd, zr = command_at(tt, qq, vv, zz)
                tq, _ = plant.actuator(qq, cmd)
                a, _, r = plant.accel(qq, vv, tq, pp, load_at(tt))
                return vv, a, r, zr

            x0 = (q, qd, payload, z)
            k1 = (qd, qdd, rate, zrate)
            k2 = deriv(*(x + 0.5 * h * d for x, d in zip(x0, k1, strict=True)), t + 0.5 * h)
            k3 = deriv(*(x + 0.5 * h * d for x, d in zip(x0, k2, strict=True)), t + 0.5 * h)
            k4 = deriv(*(x + h * d for x, d in zip(x0, k3, strict=True)), t + h)
            q, qd, payload, z = (
                x + h / 6 * (d1 + 2 * d2 + 2 * d3 + d4)
                for x, d1, d2, d3, d4 in zip(x0, k1, k2, k3, k4, strict=True)
            )
            if soil_obj is not None:
                payload = np.minimum(payload, machine.bucket.heaped_capacity)
                if np.isfinite(dump[i + 1]):  # a dump segment empties the bucket linearly
                    if not np.isfinite(dump[i]):
                        dumped = x0[2].copy()  # the payload as the segment starts
                    payload = dumped * dump[i + 1]
    else:
        from scipy.integrate import solve_ivp

        def unpack(y):
            Y = y.reshape(B, 2 * n + 1 + nz)
            return Y[:, :n], Y[:, n : 2 * n], Y[:, 2 * n], Y[:, 2 * n + 1 :]

        def rhs(t, y):
            qq, vv, pp, zz = unpack(y)
            cmd, zr = command_at(t, qq, vv, zz)
            tq, _ = plant.actuator(qq, cmd)
            a, _, r = plant.accel(qq, vv, tq, pp, load_at(t))
            return np.concatenate([vv, a, r[:, None], zr], axis=1).ravel()

        ev = []
        if machine.hydraulics is not None and B == 1:
            from backhoe.hydraulics.geometry import cylinder_kinematics

            for c, cyl in enumerate(machine.hydraulics.cylinders):
                for end, bound in (("min", cyl.length_min), ("max", cyl.length_max)):

                    def e(t, y, c=c, bound=bound):
                        s, _, _ = cylinder_kinematics(machine, unpack(y)[0])
                        return s[0, c] - bound

                    e.terminal = False
                    e.name = (cyl.name, end)
                    ev.append(e)
        y0 = np.concatenate([q, qd, payload[:, None], np.zeros((B, nz))], axis=1).ravel()
        sol = solve_ivp(
            rhs,
            (t_grid[0], t_grid[-1]),
            y0,
            method="DOP853",
            t_eval=t_grid,
            rtol=rtol,
            atol=atol,
            events=ev or None,
        )
        success, message = bool(sol.success), str(sol.message)
        if sol.t_events is not None:
            for e, te in zip(ev, sol.t_events, strict=True):
                events += [(float(x), *e.name) for x in te]
            events.sort()
        M = sol.y.shape[1]
        for i in range(M):
            qq, vv, pp, zz = unpack(sol.y[:, i])
            cmd, _ = command(t_grid[i], i, qq, vv, zz)
            tq, f = plant.actuator(qq, cmd)
            a, F, _ = plant.accel(qq, vv, tq, pp, load_at(t_grid[i]))
            record(i, qq, vv, a, tq, cmd, F, pp, f)
        N = M

    def shape(x):
        if x is None:
            return None
        x = x[:N]
        return x[:, 0] if single else np.swapaxes(x, 0, 1)

    return SimulationResult(
        t=t_grid[:N],
        q=shape(out["q"]),
        qd=shape(out["qd"]),
        qdd=shape(out["qdd"]),
        tau=shape(out["tau"]),
        tau_command=shape(out["cmd"]),
        q_ref=None
        if ref is None
        else (ref.q[:N] if single else np.broadcast_to(ref.q[:N], (B, N, n))),
        qd_ref=None
        if ref is None
        else (ref.qd[:N] if single else np.broadcast_to(ref.qd[:N], (B, N, n))),
        cylinder_force=shape(f_out),
        soil_force=shape(F_out),
        payload_volume=V_out[:N, 0] if single else V_out[:N].T,
        _machine=machine,
        end_stop_events=events,
        success=success,
        message=message,
    )
