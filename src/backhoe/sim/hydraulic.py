"""Simulation with the hydraulic circuit: ``simulate(..., actuation="hydraulic")`` (issue 12).

The machine is driven by its ``[circuit]``: the spools meter the pump's oil into the cylinders'
chambers and the chamber pressures push the pistons (the coupled model of
:mod:`backhoe.sim.kernel.hydraulic`). The spools follow a controller: the valve servo on a cycle
(``"valve-servo"``), a spool log (:class:`backhoe.cycles.SpoolLog`, open loop), a callable
``(t, q, qd, ref) -> (B, 3)`` spool commands, or none (every spool held at zero).

Integrators: ``"ros2"`` (the default), the fixed-step Rosenbrock-W method on the compiled kernel
(the same code as plain Python without numba), and ``"solve_ivp"``, scipy's implicit Radau with
the kernel's finite-difference Jacobian, the controller evaluated continuously.
"""

from __future__ import annotations

import dataclasses
import math
from collections import namedtuple
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from backhoe.batching import joint_batches
from backhoe.control import CONTROLLERS as TORQUE_CONTROLLERS
from backhoe.cycles.joystick import SpoolLog, load_spool_log
from backhoe.dynamics import api as dyn
from backhoe.dynamics import lagrange
from backhoe.errors import InputError
from backhoe.sim import kernel, setup
from backhoe.sim.kernel import arms
from backhoe.sim.kernel import hydraulic as hk
from backhoe.sim.kernel import soil as kernel_soil
from backhoe.sim.plant import STOP_OMEGA, Plant, payload_unit
from backhoe.sim.recording import Recording
from backhoe.sim.reference import (
    Reference,
    dump_fractions,
    dump_intervals,
    plane_axes,
    segment_loads_act,
    stage_loads,
)
from backhoe.sim.result import SimulationResult, outcomes_of
from backhoe.soil.ground import ground_of
from backhoe.soil.interaction import MOBILISATION_DISTANCE

__all__ = [
    "HYDRAULIC_CONTROLLERS", "HYDRAULIC_INTEGRATORS", "SERVO_GAINS", "HydArgs", "HydOut",
    "pack", "holding_pressures", "HydraulicRecording", "run_hydraulic", "energy_audit", "entries",
    "ENERGY_TERMS", "HYDRAULIC_RECORDABLE", "recorded_hydraulic", "relief_acted",
]  # fmt: skip

HYDRAULIC_CONTROLLERS = ("valve-servo",)
HYDRAULIC_INTEGRATORS = ("ros2", "solve_ivp")
# valve servo defaults (docs/hydraulics.md): kp [1/s] of the position loop, below the oil
# spring's ~50 rad/s; kv [1/(m/s)] spool per velocity error (0: the compensated flow makes the
# feedforward load-independent, and velocity feedback through the lagged spool rang in tests);
# kx [-] on the measured spool position
SERVO_GAINS = {"kp": 10.0, "kv": 0.0, "kx": 0.0}
#: the hydraulic run's own time series simulate(record=...) can keep, besides
#: backhoe.sim.setup.RECORDABLE (SimulationResult's field names)
HYDRAULIC_RECORDABLE = ("pressure", "spool", "spool_command", "pump_pressure", "pump_flow",
                        "relief_flow", "power")  # fmt: skip
#: the kernel output (HydOut) each recordable series is read from
_SOURCE = dict(
    q="Y", qd="Y", qdd="QDD", tau="AUX", tau_command="AUX", cylinder_force="AUX",
    soil_force="AUX", payload_volume="Y", pressure="Y", spool="Y", spool_command="XC",
    pump_pressure="AUX", pump_flow="AUX", relief_flow="AUX", power="AUX",
)  # fmt: skip

HydArgs = namedtuple(
    "HydArgs",
    "G C TP TF TN off geo g la visc coul eps stops lo hi sk sc soil P px py capacity density DF"
    " loads FL T qref qdref ql qdl U mode hold cols y0 track tol SR",
)
#: the kernel's outputs: Y (N, NY), QDD (N, 3), XC (N, 3), AUX (N, NAUX), each with one row
#: when left out of the recording (written over), and ST (stats_layout(3)) the outcome
#: statistics it counts over the samples it runs
HydOut = namedtuple("HydOut", "Y QDD XC AUX ST")
Work = namedtuple(
    "Work",
    "M b Mu bu e k_in p_fed comp sd warm yp fp aux2 J W piv k1 k2 y1 f1 r y f0 aux xc xc2"
    " dumped fl Msave bsave keep reuse kS regime jrec fo",
)


def recorded_hydraulic(record) -> dict:
    """simulate's `record` for a hydraulic run ("all", "outcomes" or a list of names from
    RECORDABLE and HYDRAULIC_RECORDABLE) as {name: kept}."""
    names = setup.RECORDABLE + HYDRAULIC_RECORDABLE
    return dict(zip(names, setup.recorded(record, names=names), strict=True))


def work() -> Work:
    """Scratch arrays for one rollout."""
    z = np.zeros
    ny = hk.NY
    return Work(
        M=z((3, 3)), b=z(3), Mu=z((3, 3)), bu=z(3), e=z(3), k_in=z(3), p_fed=z(3), comp=z(3),
        sd=z(3), warm=np.full(1, np.nan), yp=z(ny), fp=z(ny), aux2=z(hk.NAUX), J=z((ny, ny)),
        W=z((hk.NS, hk.NS)), piv=np.zeros(hk.NS, dtype=np.int64), k1=z(ny), k2=z(ny),
        y1=z(ny), f1=z(ny), r=z(ny), y=z(ny), f0=z(ny), aux=z(hk.NAUX), xc=z(3), xc2=z(3),
        dumped=z(1), fl=z(2), Msave=z((3, 3)), bsave=z(3), keep=z(8), reuse=z(1), kS=z(hk.NS),
        regime=z(1), jrec=np.array([-1.0, 0.0, 0.0]), fo=z(3),
    )  # fmt: skip


def _servo_gains(gains, n_cyl=3):
    gains = dict(gains or {})
    unknown = sorted(set(gains) - set(SERVO_GAINS))
    if unknown:
        raise InputError(
            f"valve-servo gain {unknown[0]!r} is unknown; expected {sorted(SERVO_GAINS)}"
        )
    out = {}
    for name, default in SERVO_GAINS.items():
        arr = np.asarray(gains.get(name, default), dtype=float)
        if arr.ndim > 1 or arr.size not in (1, n_cyl):
            raise InputError(
                f"valve-servo gain `{name}` must be one value or {n_cyl} (boom, arm, bucket); "
                f"got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise InputError(f"valve-servo gain `{name}` must be finite and >= 0; got {arr}")
        out[name] = np.broadcast_to(arr, (n_cyl,)).copy()
    return out


def pack(machine, gains=None, dt: float = 1e-3):
    """(G (GLOBAL size,), C (3, CYL size), TP, TF (3, k), TN (3,)): the machine's circuit and
    cylinders as the kernel reads them (SI), with the valve servo's gains; every linear spool
    law becomes the table (0, 0), (overlap, 0), (1, 1)."""
    circ, hyd = machine.circuit, machine.hydraulics
    pump, rel, fluid = circ.pump, circ.reliefs, circ.fluid
    G = np.zeros(hk.G_SIZE)
    G[hk.G_BETA], G[hk.G_RHO] = fluid.bulk_modulus, fluid.density
    G[hk.G_DPLIN], G[hk.G_PT], G[hk.G_PVAP] = hk.ORIFICE_DP_LIN, 0.0, hk.VAPOUR_PRESSURE
    G[hk.G_MARGIN] = pump.ls_margin
    G[hk.G_QMAX], G[hk.G_VAR] = pump.max_flow, 1.0 if pump.kind == "variable" else 0.0
    G[hk.G_PMAX] = pump.max_pressure if pump.max_pressure is not None else np.inf
    G[hk.G_BAND] = pump.compensator_band if pump.compensator_band is not None else 1.0
    G[hk.G_PLIM] = pump.power_limit if pump.power_limit is not None else np.inf
    G[hk.G_ETAV], G[hk.G_ETAM] = pump.volumetric_efficiency, pump.mechanical_efficiency
    G[hk.G_MAIN], G[hk.G_OVR] = rel.main, rel.override
    G[hk.G_CRACK], G[hk.G_CGRAD] = rel.check_cracking, rel.check_gradient
    G[hk.G_FEPS] = hk.FRICTION_EPS
    g = _servo_gains(gains)
    k = max(len(v.table_position) if v.table_position is not None else 3 for v in circ.valves)
    C = np.zeros((3, hk.C_SIZE))
    TP, TF, TN = np.zeros((3, k)), np.zeros((3, k)), np.zeros(3, dtype=np.int64)
    for c, (cyl, valve, ch) in enumerate(zip(hyd.cylinders, circ.valves, circ.chambers,
                                             strict=True)):  # fmt: skip
        row = C[c]
        row[hk.C_AC], row[hk.C_AR] = cyl.count * cyl.cap_area, cyl.count * cyl.rod_area
        row[hk.C_SMIN], row[hk.C_SMAX] = cyl.length_min, cyl.length_max
        row[hk.C_V0C], row[hk.C_V0R] = ch.dead_volume + ch.line_volume
        row[hk.C_PORTC], row[hk.C_PORTR] = rel.ports[c]
        row[hk.C_FS], row[hk.C_FC] = ch.breakaway, ch.coulomb
        row[hk.C_CV], row[hk.C_VS] = ch.viscous, ch.stribeck_velocity
        row[hk.C_KI], row[hk.C_KE] = ch.internal_leakage, ch.external_leakage
        row[hk.C_APA : hk.C_AAT + 1] = valve.max_area
        row[hk.C_CD], row[hk.C_TAU] = valve.discharge_coefficient, valve.time_constant
        row[hk.C_COMP] = 1.0 if valve.pressure_compensator else 0.0
        row[hk.C_KP], row[hk.C_KV], row[hk.C_KX] = g["kp"][c], g["kv"][c], g["kx"][c]
        row[hk.C_LEAD] = round(valve.time_constant / dt)
        if valve.table_position is not None:
            pos, frac = valve.table_position, valve.table_fraction
        else:
            pos, frac = np.array([0.0, valve.overlap, 1.0]), np.array([0.0, 0.0, 1.0])
        TN[c] = pos.size
        TP[c, : pos.size], TF[c, : pos.size] = pos, frac
        TP[c, pos.size :], TF[c, pos.size :] = 1.0, 1.0
    return G, C, TP, TF, TN


def holding_pressures(machine, q, load_torque=None) -> np.ndarray:
    """(B, 3, 2) chamber pressures [Pa] (cap, rod) that hold the machine at rest at q (B, 3)
    [rad] against gravity (and `load_torque` (B, 3) [N m], the tip load's generalised force):
    the side that carries the cylinder's static force at f / A, the other at tank pressure."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    G = dyn.gravity_torque(machine, q, method="lagrange-euler")
    if load_torque is not None:
        G = G + load_torque
    out = np.zeros((q.shape[0], 3, 2))
    geo = arms.geometry(machine)
    for b in range(q.shape[0]):
        th = q[b] + machine.theta_offset
        state = arms.cylinder_state(th[0], th[1], th[2], geo)
        for c, cyl in enumerate(machine.hydraulics.cylinders):
            f = G[b, c] / state[3 + c]
            if f >= 0:
                out[b, c, 0] = f / (cyl.count * cyl.cap_area)
            else:
                out[b, c, 1] = -f / (cyl.count * cyl.rod_area)
    return out


# --------------------------------------------------------------------------------------------
# the energy audit
# --------------------------------------------------------------------------------------------

#: the audit's terms [J]; pump_shaft = the sum of the others after it (closure: `residual`)
ENERGY_TERMS = (
    "pump_shaft", "pump_loss", "throttling", "relief", "make_up", "leakage", "compression",
    "cylinder_friction", "joint_friction", "end_stops", "soil", "mechanical", "residual",
    "actuator_work",
)  # fmt: skip


def _integral(t, p):
    """Trapezoid integral over the last axis (samples) of p (..., N) [W] -> [J]."""
    if p.shape[-1] < 2:
        return np.zeros(p.shape[:-1])
    return np.sum(0.5 * (p[..., 1:] + p[..., :-1]) * np.diff(t), axis=-1)


def energy_audit(machine, t, q, qd, payload, density, power) -> dict:
    """The energy audit of one rollout [J]: every term of ENERGY_TERMS.

    t (N,) [s]; q, qd (N, 3) [rad, rad/s]; payload (N,) [m^3] at `density` [kg/m^3]; power
    (N, 12) the recorded power flows [W] (backhoe.sim.kernel.hydraulic.POWER_NAMES). The power
    terms are integrated by the trapezoid rule over the samples; "mechanical" is the change of
    the machine's kinetic and potential energy with its payload (a point mass at the payload's
    centre of mass) less the energy the swept soil brings in as it joins the bucket at the
    bucket's motion; "actuator_work" is the pistons' pressure work (pump side of the balance
    minus its losses, reported beside the sum, not in it)."""
    E = {name: float(v) for name, v in zip(hk.POWER_NAMES, _integral(t, power.T), strict=True)}
    e_mach = dyn.kinetic_energy(machine, q, qd, method="lagrange-euler") + dyn.potential_energy(
        machine, q
    )
    mech = float(e_mach[-1] - e_mach[0])
    if density > 0 and np.any(payload > 0):
        unit = payload_unit(machine)
        e_unit = dyn.kinetic_energy(unit, q, qd, method="lagrange-euler") + dyn.potential_energy(
            unit, q
        )
        mass = density * payload
        carried = mass * e_unit
        brought = np.sum(np.diff(mass) * 0.5 * (e_unit[1:] + e_unit[:-1]))
        mech += float(carried[-1] - carried[0] - brought)
    out = {
        "pump_shaft": E["pump_shaft"],
        "pump_loss": E["pump_shaft"] - E["pump_hydraulic"],
        "throttling": E["throttling"],
        "relief": E["relief"],
        "make_up": E["make_up"],
        "leakage": E["leakage"],
        "compression": E["compression"],
        "cylinder_friction": E["cylinder_friction"],
        "joint_friction": E["joint_friction"],
        "end_stops": E["end_stops"],
        "soil": E["soil"],
        "mechanical": mech,
    }
    out["residual"] = out["pump_shaft"] - sum(v for k, v in out.items() if k != "pump_shaft")
    out["actuator_work"] = E["actuator"]
    return out


# --------------------------------------------------------------------------------------------
# running it
# --------------------------------------------------------------------------------------------


@dataclass
class HydraulicRecording:
    """Rollout-major outputs of a hydraulic run (B rollouts, N samples): Y (B, N, NY) the state,
    QDD (B, N, 3), XC (B, N, 3) spool commands, AUX (B, N, NAUX) (backhoe.sim.kernel.hydraulic),
    F (B, N, 3) tip force in the base frame [N], each with one row when left out of the
    recording; ``N`` samples were run; ``ok`` (B,); ST (B, stats_layout(3)) the kernel's
    outcome statistics over each rollout's ``ran`` (B,) samples, or None (then the outcomes
    come from the arrays)."""

    Y: np.ndarray
    QDD: np.ndarray
    XC: np.ndarray
    AUX: np.ndarray
    F: np.ndarray
    N: int
    ok: np.ndarray
    message: str = "ok"
    ST: np.ndarray | None = None
    ran: np.ndarray | None = None


def _rigid_numpy(machine):
    """rigid(q, v, g, M, b) for the kernel's functions without numba (lagrange closed forms)."""
    cm = lagrange.compiled_model(machine)
    off = machine.theta_offset

    def rigid(q, v, g, M, b):
        th = (np.asarray(q) + off)[None]
        M[:] = cm.mass(th)[0]
        b[:] = cm.tau(th, np.asarray(v)[None], np.zeros((1, 3)), np.asarray(g))[0]

    return rigid


Entries = namedtuple("Entries", "run evaluate")


def entries(machine, unit=None, compiled=None) -> Entries:
    """The kernel's entry points for `machine` (and, with soil, its unit payload machine):
    run(a, out, ws, i0, i1) steps samples i0..i1-1 and returns where it stopped;
    evaluate(y, xc, dy, aux, Jm, cols, jac, a, ws) is the right-hand side (and with `jac` its
    Jacobian). Compiled when numba is installed, else the same body executed as plain Python on
    the numpy closed forms (the same numbers, about 15 ms per step); `compiled` False takes
    that path with numba installed too."""
    if kernel.available() if compiled is None else compiled:
        from backhoe.sim.kernel import codegen  # imports numba: only when used

        mod = codegen.build_hydraulic(machine, unit)
        return Entries(mod.run_hyd, mod.evaluate_hyd)
    ns = {name: getattr(hk, name) for name in hk.constant_names()}
    rigid = _rigid_numpy(machine)
    ns.update(math=math, np=np, jitable=lambda f: f, cylinder_state=arms.cylinder_state,
              soil_on_tip=kernel_soil.soil_on_tip, tip_force_torques=kernel_soil.tip_force_torques,
              rigid_plant=rigid, rigid_unit=_rigid_numpy(unit) if unit is not None else rigid)  # fmt: skip
    exec(compile(hk.body_source(), "<backhoe hydraulic kernel body>", "exec"), ns)  # noqa: S102
    return Entries(ns["hydraulic_loop"], ns["evaluate"])


def args_for(hrun, j: int) -> HydArgs:
    """The kernel's arguments for rollout j of a prepared hydraulic run."""
    m = hrun.machine
    plant = hrun.plant
    N = hrun.t_grid.size
    G, C, TP, TF, TN = pack(m, hrun.gains_for(j), hrun.dt)
    soil = hrun.soil is not None
    if soil:
        pts = hrun.terrain.points
        P = kernel_soil.soil_parameters(hrun.soil_model, hrun.soil, j, m.bucket,
                                        m.a[-1] - m.hydraulics.tooth_length,
                                        plant.mobilisation_distance)  # fmt: skip
        px, py = np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1])
        density = float(np.ravel(plant.density)[j] if np.ndim(plant.density) else plant.density)
    else:
        P, px, py, density = np.zeros(kernel_soil._SIZE), np.zeros(1), np.zeros(1), 0.0
    ref = hrun.ref.traj if hrun.ref is not None else None
    loads = stage_loads(ref) if hrun.loads_active else None
    cols = np.zeros(hk.NY)
    cols[hk.IV : hk.IX] = 1.0  # the stiff columns: rates and pressures
    y0 = np.zeros(hk.NY)
    y0[hk.IQ : hk.IQ + 3], y0[hk.IV : hk.IV + 3] = hrun.q0[j], hrun.qd0[j]
    y0[hk.IPC : hk.IPC + 3], y0[hk.IPR : hk.IPR + 3] = hrun.p0[j, :, 0], hrun.p0[j, :, 1]
    y0[hk.IX : hk.IX + 3] = hrun.x0[j]
    f = np.ascontiguousarray
    return HydArgs(
        G=G, C=C, TP=TP, TF=TF, TN=TN, off=f(m.theta_offset, float), geo=arms.geometry(m),
        g=f(m.gravity, float), la=f(m.a[-3:], float), visc=f(m.friction_viscous, float),
        coul=f(m.friction_coulomb, float), eps=1e-3, stops=bool(hrun.end_stops),
        lo=f(plant.lo, float), hi=f(plant.hi, float), sk=f(plant.stop_k, float),
        sc=f(plant.stop_c, float), soil=soil, P=P, px=px, py=py,
        capacity=float(m.bucket.heaped_capacity) if soil else 0.0, density=density,
        DF=f(hrun.dump if hrun.dump is not None else np.full(N, np.nan), float),
        loads=loads is not None, FL=np.zeros((N, 3, 2)) if loads is None else f(loads, float),
        T=f(hrun.t_grid, float), qref=f(ref.q if ref is not None else np.zeros((N, 3)), float),
        qdref=f(ref.qd if ref is not None else np.zeros((N, 3)), float), ql=np.zeros(3),
        qdl=np.zeros(3), U=f(hrun.spool_table(j), float), mode=hrun.mode, hold=bool(hrun.hold),
        cols=cols, y0=y0, track=hrun.tracking_tolerance is not None,
        tol=math.inf if hrun.tracking_tolerance is None else float(hrun.tracking_tolerance),
        SR=np.zeros((N if hrun.mode == MODES["valve-servo"] else 1, 6)),
    )  # fmt: skip


def run_hydraulic(hrun) -> HydraulicRecording:
    """Run every rollout of a prepared hydraulic run with its integrator."""
    B, N = hrun.B, hrun.t_grid.size
    keep = hrun.record
    radau = hrun.integrator == "solve_ivp"  # writes every row from Python and counts nothing

    def rows(source):
        return N if radau or any(keep[k] for k, s in _SOURCE.items() if s == source) else 1

    ST = np.zeros((B, hk.S_SIZE))
    ST[:, hk.S_ERR : hk.S_ERR + 3], ST[:, hk.S_FIRST] = np.nan, -1.0  # np.fmax's start; none
    rec = HydraulicRecording(
        Y=np.zeros((B, rows("Y"), hk.NY)), QDD=np.zeros((B, rows("QDD"), 3)),
        XC=np.zeros((B, rows("XC"), 3)), AUX=np.zeros((B, rows("AUX"), hk.NAUX)),
        F=np.zeros((B, N if keep["soil_force"] else 1, 3)), N=N, ok=np.ones(B, dtype=bool),
        ST=ST, ran=np.zeros(B, dtype=np.int64),
    )  # fmt: skip
    unit = hrun.plant.unit if hrun.soil is not None else None
    run, evaluate = entries(hrun.machine, unit)

    def rollout(j):
        a = args_for(hrun, j)
        out = HydOut(rec.Y[j], rec.QDD[j], rec.XC[j], rec.AUX[j], rec.ST[j])
        if hrun.integrator == "solve_ivp":
            return _run_radau(hrun, j, a, out, evaluate)
        if hrun.mode == 3:
            return _run_python_controller(hrun, j, a, out, run), None
        ws = work()
        ws.y[:] = a.y0
        return run(a, out, ws, 0, N), None

    # rollout 0 first (a first call compiles), then the rest on one thread per core: the
    # compiled kernel releases the GIL and the rollouts are independent
    results = [rollout(0)]
    if B > 1:
        workers = 1 if hrun.mode == 3 or not kernel.available() else hrun.threads
        with ThreadPoolExecutor(max_workers=min(B - 1, workers)) as pool:
            results += list(pool.map(rollout, range(1, B)))
    ran = np.array([r for r, _ in results])
    messages = [m for _, m in results]
    shortest = int(ran.min())
    rec.ok[:] = ran >= N
    rec.ran[:] = ran
    msg = next((m for m in messages if m), None)
    if shortest < N:
        rec.N = shortest
        rec.message = msg or f"the state became non-finite at t = {hrun.t_grid[shortest]:.4f} s"
    if radau or (shortest < N and all(keep.values())):  # the outcomes of the arrays cut at N
        rec.ST = None
    if keep["soil_force"]:
        fs = rec.AUX[:, :, hk.A_SFX : hk.A_SFY + 1]
        axes = plane_axes(hrun.machine, np.zeros((N, 3)))  # the base's: a 3-joint machine
        for j in range(B):
            rec.F[j] = np.einsum("nij,nj->ni", axes, fs[j])
    return rec


def _run_python_controller(hrun, j, a, out, run):
    """The fixed-step loop with a Python controller called once per step (held)."""
    ws = work()
    ws.y[:] = a.y0
    N = a.T.shape[0]
    for i in range(N):
        y = ws.y
        q, qd = y[None, hk.IQ : hk.IQ + 3].copy(), y[None, hk.IV : hk.IV + 3].copy()
        ws.xc[:] = hrun.python_command(j, a.T[i], i, q, qd)
        if run(a, out, ws, i, i + 1) <= i:
            return i
    return N


def _run_radau(hrun, j, a, out, evaluate):
    """scipy's Radau over the run's grid for rollout j, the controller evaluated continuously."""
    from scipy.integrate import solve_ivp  # deferred: 0.7 s import

    ws = work()
    dy, aux = np.zeros(hk.NY), np.zeros(hk.NAUX)
    Jm = np.zeros((hk.NY, hk.NY))
    cols = np.ones(hk.NY)
    T = a.T
    budget = [200 * T.size + 10_000]

    class _Abort(Exception):
        pass

    def xc_at(t, y):
        if hrun.loads_active:
            load = hrun.ref.load_at(t)
            ws.fl[:] = np.zeros(2) if load is None else load.soil_force_in_plane(1.0)
        return hrun.continuous_command(j, t, y, a)

    dumps = dump_intervals(hrun.t_grid, hrun.dump)

    def f(t, y):
        budget[0] -= 1
        if budget[0] < 0:
            raise _Abort(f"stopped at t = {t:.4f} s after too many right-hand sides")
        evaluate(y, xc_at(t, y), dy, aux, Jm, cols, False, a, ws)
        for t0, t1 in dumps:  # a dump empties the bucket linearly: V' = -V / (t_end - t)
            if t0 <= t < t1:
                dy[hk.IPAY] = -y[hk.IPAY] / max(t1 - t, 1e-9)
        return dy.copy()

    def J(t, y):
        xc = xc_at(t, y)
        evaluate(y, xc, np.zeros(hk.NY), aux, Jm, cols, True, a, ws)
        return Jm.copy()

    try:
        sol = solve_ivp(f, (T[0], T[-1]), a.y0.copy(), method="Radau", t_eval=T, jac=J,
                        rtol=hrun.rtol, atol=_atol(hrun.atol))  # fmt: skip
        ys, message, ok = sol.y, sol.message, sol.status == 0
    except _Abort as stop:
        ys, message, ok = a.y0[:, None], str(stop), False
    M = ys.shape[1]
    for i in range(M):
        y = np.ascontiguousarray(ys[:, i])
        xc = xc_at(T[i], y)
        evaluate(y, xc, dy, aux, Jm, cols, False, a, ws)
        out.Y[i], out.QDD[i], out.XC[i], out.AUX[i] = y, dy[hk.IV : hk.IV + 3], xc, aux
    return (M if ok and M == T.size else min(M, T.size - 1)), (None if ok else str(message))


def _atol(atol):
    """Absolute tolerances per state: `atol` for angles and rates, pressures in Pa 1e9 times it
    (1e-10 rad -> 0.1 Pa), spools, payload and mobilisation as angles."""
    out = np.full(hk.NY, atol)
    out[hk.IPC : hk.IX] = atol * 1e9
    return out


def spool_log_table(log, t_grid) -> np.ndarray:
    """(N, 3) a spool log fitted to the machine (SpoolLog.for_machine) sampled on the run's
    grid (held at its ends)."""
    return np.ascontiguousarray(log(np.asarray(t_grid, dtype=float)), dtype=float)


def lead_time(machine) -> np.ndarray:
    """(3,) the valve servo's look-ahead [s]: each spool's time constant."""
    return np.array([v.time_constant for v in machine.circuit.valves])


def servo_command_numpy(a, y, qr, qdr, ql, qdl) -> np.ndarray:
    """The valve servo's commands (3,) through the kernel's law (plain Python)."""
    out = np.zeros(3)
    hk.servo_law(y, qr, qdr, ql, qdl, out, a)
    return out


def check_hydraulic_machine(machine) -> None:
    """InputError unless the machine can run with actuation="hydraulic"."""
    if machine.hydraulics is None or machine.circuit is None:
        raise InputError(
            'actuation="hydraulic" needs a machine with [hydraulics] and [circuit] sections '
            "(the cylinders and the oil that drives them); this one has "
            + ("no [hydraulics]" if machine.hydraulics is None else "no [circuit]")
        )
    if machine.n != 3:
        raise InputError(
            f'actuation="hydraulic" drives the boom, arm and bucket cylinders of a 3-joint '
            f"machine; this one has {machine.n} joints (the swing motor is not modelled)"
        )
    pump = machine.circuit.pump
    if pump.control != "load-sensing":
        raise InputError(
            f"circuit.pump.control = {pump.control!r}: the simulation models the load-sensing "
            "circuit; an open-centre valve's centre bypass is not in the [circuit] schema"
        )
    if not math.isfinite(pump.ls_margin) or pump.ls_margin <= 0:
        raise InputError(f"circuit.pump.ls_margin_mpa = {pump.ls_margin}: expected > 0")


# --------------------------------------------------------------------------------------------
# preparing a run
# --------------------------------------------------------------------------------------------

MODES = {"none": 0, "valve-servo": 1, "log": 2, "python": 3}


@dataclass
class HydRun:
    """A prepared hydraulic run (see simulate)."""

    machine: object
    ref: object
    t_grid: np.ndarray
    q0: np.ndarray  # (B, 3) [rad]
    qd0: np.ndarray  # (B, 3) [rad/s]
    p0: np.ndarray  # (B, 3, 2) [Pa]
    x0: np.ndarray  # (B, 3) [-]
    single: bool
    plant: object
    soil: object
    soil_model: str | None
    terrain: object
    dump: np.ndarray | None
    integrator: str
    hold: bool
    end_stops: bool
    cycle_loads: bool
    rtol: float
    atol: float
    tracking_tolerance: float | None
    dt: float
    gains: list
    mode: int
    controller: object
    log: object = None
    force_limits: bool = True
    _table: np.ndarray | None = None
    record: dict = dataclasses.field(default_factory=lambda: recorded_hydraulic("all"))
    threads: int = 1  # a batch's threads (simulate's `threads`)

    @property
    def B(self) -> int:
        return self.q0.shape[0]

    @property
    def n(self) -> int:
        return 3

    @property
    def loads_active(self) -> bool:
        """The cycle's constant segment loads act (a cycle with loads, no soil model)."""
        return segment_loads_act(self.ref, self.soil, self.cycle_loads)

    def gains_for(self, j: int) -> dict:
        return self.gains[j if len(self.gains) > 1 else 0]

    def spool_table(self, j: int) -> np.ndarray:
        if self.mode == MODES["log"]:
            if self._table is None:  # the same for every rollout: sampled once
                self._table = spool_log_table(self.log, self.t_grid)
            return self._table
        return np.zeros((1, 3))

    def _ref(self, t=None, i=None):
        if self.ref is None:
            return None
        if i is not None:
            r = self.ref.traj
            return tuple(x[i][None] for x in (r.q, r.qd, r.qdd))
        return tuple(x[:1] for x in self.ref.between(t))

    def python_command(self, j, t, i, q, qd) -> np.ndarray:
        return self._spools(self.controller(t, q, qd, self._ref(i=i)))

    def _spools(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float).reshape(-1)
        if x.size != 3 or not np.all(np.abs(x) <= 1.0):
            raise InputError(
                f"the spool controller returned {x!r}: expected 3 spool positions in [-1, 1] "
                "(boom, arm, bucket)"
            )
        return x

    def continuous_command(self, j, t, y, a) -> np.ndarray:
        if self.mode == MODES["none"]:
            return np.zeros(3)
        if self.mode == MODES["log"]:
            return self._spools(self.log(float(t)))
        if self.mode == MODES["python"]:
            q, qd = y[None, :3], y[None, 3:6]
            return self._spools(self.controller(t, q, qd, self._ref(t=t)))
        times = np.minimum(t + np.r_[0.0, lead_time(self.machine)], self.t_grid[-1])
        q, qd = self.ref.spline_at(times)  # now and one spool time constant ahead, per cylinder
        c = np.arange(3)
        return servo_command_numpy(a, y, q[0], qd[0], q[1 + c, c], qd[1 + c, c])


def prepare_hydraulic(machine, cycle, controller, soil, dt, integrator, *, gains, soil_model,
                      terrain, q0, qd0, duration, end_stops, hold, cycle_loads, oversample,
                      rtol, atol, tracking_tolerance, pressure0, force_limits,
                      record="all") -> HydRun:  # fmt: skip
    """Check the arguments of simulate(actuation="hydraulic") and build the run."""
    check_hydraulic_machine(machine)
    keep = recorded_hydraulic(record)
    integrator = "ros2" if integrator is None else integrator
    if integrator not in HYDRAULIC_INTEGRATORS:
        raise InputError(
            f'`integrator` with actuation="hydraulic" must be one of {HYDRAULIC_INTEGRATORS}; '
            f"got {integrator!r}"
        )
    dt = setup.real("dt", dt, low=0.0)
    mode, log = _controller_mode(controller, cycle)
    if log is not None:  # one column per valve in the machine's order, omitted ones at zero
        log = log.for_machine(machine)
    if cycle is None:
        if duration is None and mode == MODES["log"]:
            duration = log.duration
        ref, t_grid = setup.time_grid(machine, None, None, dt, duration, integrator, hold,
                                      oversample)  # fmt: skip
    else:
        fine = None
        if integrator == "solve_ivp" and mode in (MODES["valve-servo"], MODES["python"]):
            fine = dt / oversample
        setup.check_size(f"the cycle at `dt` {dt:g} s", setup.cycle_duration_bound(machine, cycle) / dt,
                         setup.MAX_SAMPLES, "raise `dt`")  # fmt: skip
        ref = Reference(machine, cycle, dt, fine_dt=fine)
        t_grid = ref.traj.t
    if mode == MODES["valve-servo"] and ref is None:
        raise InputError('controller="valve-servo" follows a cycle: give `cycle`')
    if q0 is None:
        if ref is None:
            raise InputError("a run without a cycle needs `q0` [rad]")
        q0 = ref.traj.q[0]
    if qd0 is None:
        qd0 = np.zeros(3) if ref is None else ref.traj.qd[0]
    b, single, _ = joint_batches(machine, q0=q0, qd0=qd0)
    q, qd = b["q0"].copy(), b["qd0"].copy()
    ground = ground_of(soil, soil_model=soil_model, terrain=terrain)
    if ground is not None:
        machine.require_bucket()
        if isinstance(ground.soil, list):
            raise InputError('actuation="hydraulic" takes one soil (a list of soils: later)')
    gains_list = _gain_rows(gains)
    B = max(q.shape[0], len(gains_list))
    if q.shape[0] != B:
        q, qd = np.repeat(q, B, axis=0), np.repeat(qd, B, axis=0)
        single = False
    if len(gains_list) not in (1, B):
        raise InputError(f"{len(gains_list)} gain sets for {B} rollouts: expected 1 or {B}")
    if len(gains_list) > 1:
        single = False
    soil_obj = None if ground is None else ground.soil
    x_m = MOBILISATION_DISTANCE if ground is None else ground.mobilisation_distance
    plant = Plant(machine, soil_obj, None if ground is None else ground.model,
                  None if ground is None else ground.terrain, False, end_stops, STOP_OMEGA, x_m)  # fmt: skip
    _check_in_strokes(machine, q, plant.lo, plant.hi)
    p0 = _initial_pressures(machine, pressure0, q, B)
    hrun = HydRun(
        machine=machine, ref=ref, t_grid=t_grid, q0=q, qd0=qd, p0=p0, x0=np.zeros((B, 3)),
        single=single, plant=plant, soil=soil_obj,
        soil_model=None if ground is None else ground.model,
        terrain=None if ground is None else ground.terrain,
        dump=dump_fractions(ref.traj) if soil_obj is not None and ref is not None else None,
        integrator=integrator, hold=bool(hold), end_stops=bool(end_stops),
        cycle_loads=bool(cycle_loads), rtol=rtol, atol=atol,
        tracking_tolerance=tracking_tolerance if ref is not None and mode != 0 else None,
        dt=dt, gains=gains_list, mode=mode,
        controller=controller, log=log, force_limits=bool(force_limits), record=keep,
    )  # fmt: skip
    for g in gains_list:
        _servo_gains(g)
    return hrun


def _check_in_strokes(machine, q, lo, hi) -> None:
    """InputError if a start pose puts a cylinder outside its stroke (no oil volume there)."""
    bad = np.argwhere((q < lo - 1e-9) | (q > hi + 1e-9))
    if bad.size:
        b, j = bad[0]
        raise InputError(
            f"`q0` {machine.joint_names[j]} = {np.degrees(q[b, j]):.6g} deg is outside the "
            f"range its cylinder's stroke allows, [{np.degrees(lo[j]):.6g}, "
            f"{np.degrees(hi[j]):.6g}] deg (backhoe.joint_limits)"
        )


def _gain_rows(gains):
    """A list of gain dicts: one, or one per rollout when a gain is a (B, 3) array."""
    if gains is None:
        return [{}]
    if not isinstance(gains, dict):
        raise InputError(f"`gains` must be a dict (kp, kv); got {type(gains).__name__}")
    rows = {k: np.asarray(v, dtype=float) for k, v in gains.items()}
    sizes = {v.shape[0] for v in rows.values() if v.ndim == 2}
    if not sizes:
        return [dict(gains)]
    if len(sizes) > 1:
        raise InputError(f"per-rollout gains disagree on the number of rollouts: {sorted(sizes)}")
    B = sizes.pop()
    return [{k: (v[j] if v.ndim == 2 else v) for k, v in rows.items()} for j in range(B)]


def _controller_mode(controller, cycle):
    """(mode, spool log or None) of a hydraulic run's controller."""
    if controller is None or (isinstance(controller, str) and controller == "passive"):
        return MODES["none"], None
    if isinstance(controller, str) and controller in HYDRAULIC_CONTROLLERS:
        return MODES["valve-servo"], None
    if isinstance(controller, str) and controller in TORQUE_CONTROLLERS:
        raise InputError(
            f'`controller` = {controller!r} commands torques; with actuation="hydraulic" use '
            '"valve-servo", a spool log, a callable, or None (spools held at zero)'
        )
    if isinstance(controller, SpoolLog):
        return MODES["log"], controller
    if isinstance(controller, str | bytes) or hasattr(controller, "__fspath__"):
        if isinstance(controller, str) and not controller.lower().endswith((".toml", ".csv")):
            raise InputError(
                f'`controller` with actuation="hydraulic" must be "valve-servo", a spool log '
                f"(.toml or .csv, or a SpoolLog), a callable or None; got {controller!r}"
            )
        return MODES["log"], load_spool_log(controller)
    if callable(controller):
        return MODES["python"], None
    raise InputError(
        '`controller` with actuation="hydraulic" must be "valve-servo", a spool log, a callable '
        f"or None; got {controller!r}"
    )


def _initial_pressures(machine, pressure0, q, B) -> np.ndarray:
    """(B, 3, 2) [Pa]: "static" holds the start pose, "tank" is zero gauge, or given values."""
    if pressure0 is None or (isinstance(pressure0, str) and pressure0 == "static"):
        return holding_pressures(machine, q)
    if isinstance(pressure0, str):
        if pressure0 == "tank":
            return np.zeros((B, 3, 2))
        raise InputError(
            f'`pressure0` must be "static", "tank" or a (3, 2) array [Pa]; got {pressure0!r}'
        )
    p = np.asarray(pressure0, dtype=float)
    if p.shape not in ((3, 2), (B, 3, 2)) or not np.all(np.isfinite(p)):
        raise InputError(f"`pressure0` must be a finite (3, 2) array [Pa]; got shape {p.shape}")
    if np.any(p < hk.VAPOUR_PRESSURE):
        raise InputError(
            f"`pressure0` = {p.min():g} Pa: expected >= {hk.VAPOUR_PRESSURE:g} Pa (vapour)"
        )
    return np.broadcast_to(p, (B, 3, 2)).copy()


# --------------------------------------------------------------------------------------------
# the result
# --------------------------------------------------------------------------------------------


def relief_acted(hrun, rec) -> np.ndarray:
    """(B, N, 3): a port relief passed flow, or the pump destroked at its pressure cut-off while
    this cylinder's fed chamber carried the highest load (the function stalled at relief). The
    kernel counts the same per sample (backhoe.sim.kernel.hydraulic.count)."""
    aux, Y = rec.AUX, rec.Y
    port = aux[:, :, hk.A_RELIEF : hk.A_RELIEF + 3] > 1e-9  # m^3/s
    pump = hrun.machine.circuit.pump
    x = Y[:, :, hk.IX : hk.IX + 3]
    p_fed = np.where(x > 0, Y[:, :, hk.IPC : hk.IPC + 3], Y[:, :, hk.IPR : hk.IPR + 3])
    fed = np.where(x != 0, p_fed, -np.inf)
    highest = fed >= np.max(fed, axis=2, keepdims=True) - 1.0
    cut = math.inf if pump.max_pressure is None else pump.max_pressure - pump.compensator_band
    stalled = (aux[:, :, hk.A_PP] > cut)[..., None] & highest & (x != 0)
    main = (aux[:, :, hk.A_MAIN] > 1e-9)[..., None] & highest & (x != 0)
    return port | stalled | main


def _outcomes(hrun, rec, like, t):
    """The outcomes: from the kernel's statistics when it counted them, else from the arrays;
    without a reference or a tracking tolerance (a passive run) tracking is not checked."""
    tracked = hrun.tracking_tolerance is not None
    if like.stats is not None:
        out = outcomes_of(like, hrun, t)
        if not tracked:
            out = dataclasses.replace(out, tracking_ok=None, tracking_error_max=None)
        return out
    run = hrun if tracked else dataclasses.replace(hrun, ref=None)
    return outcomes_of(like, run, t, acted=relief_acted(hrun, rec))


def hydraulic_result(hrun, rec):
    """The SimulationResult of a hydraulic run; the series left out of the recording
    (hrun.record) are None."""
    N, B = rec.N, hrun.B
    Y, AUX, QDD, XC, F = rec.Y[:, :N], rec.AUX[:, :N], rec.QDD[:, :N], rec.XC[:, :N], rec.F[:, :N]
    keep = hrun.record

    def shape(name, x):
        if not keep[name]:
            return None
        return x[0] if hrun.single else x

    q, qd = Y[..., hk.IQ : hk.IQ + 3], Y[..., hk.IV : hk.IV + 3]
    tau = AUX[..., hk.A_TAU : hk.A_TAU + 3]
    f = AUX[..., hk.A_F : hk.A_F + 3]
    like = Recording(q=q, qd=qd, qdd=QDD, tau=tau, cmd=tau, f=f, F=F, V=Y[..., hk.IPAY], N=N,
                     ok=rec.ok.copy(), message=rec.message, stats=rec.ST, ran=rec.ran)  # fmt: skip
    t = hrun.t_grid[:N]
    out = _outcomes(hrun, rec, like, t)
    ref = hrun.ref.traj if hrun.ref is not None else None

    def reference(x):
        if ref is None:
            return None
        return x[:N] if hrun.single else np.broadcast_to(x[:N], (B, N, 3))

    pressure = np.stack([Y[..., hk.IPC : hk.IPC + 3], Y[..., hk.IPR : hk.IPR + 3]], axis=-1)
    density = hrun.plant.density if hrun.soil is not None else 0.0
    power = AUX[..., hk.A_POW : hk.A_POW + len(hk.POWER_NAMES)]
    needs = [k for k in ("q", "qd", "payload_volume", "power") if not keep[k]]

    def audit(result):
        if needs:
            raise InputError(f"the energy audit needs {needs}, which simulate(record=...) left "
                             'out; record them (record="all" or a list with q, qd, '
                             "payload_volume and power)")  # fmt: skip
        rows = []
        for j in range(B):
            d = float(np.ravel(density)[j] if np.ndim(density) else density)
            rows.append(energy_audit(hrun.machine, t, q[j], qd[j], Y[j, :, hk.IPAY], d, power[j]))
        return rows[0] if hrun.single else rows

    return SimulationResult(
        t=t, q=shape("q", q), qd=shape("qd", qd), qdd=shape("qdd", QDD), tau=shape("tau", tau),
        tau_command=shape("tau_command", tau), q_ref=reference(None if ref is None else ref.q),
        qd_ref=reference(None if ref is None else ref.qd),
        cylinder_force=shape("cylinder_force", f), soil_force=shape("soil_force", F),
        payload_volume=shape("payload_volume", Y[..., hk.IPAY]), _machine=hrun.machine,
        end_stop_events=[], success=bool(np.all(out.success)), message=rec.message,
        outcomes=out, actuation="hydraulic", pressure=shape("pressure", pressure),
        spool=shape("spool", Y[..., hk.IX : hk.IX + 3]),
        spool_command=shape("spool_command", XC),
        pump_pressure=shape("pump_pressure", AUX[..., hk.A_PP]),
        pump_flow=shape("pump_flow", AUX[..., hk.A_QP]),
        relief_flow=shape("relief_flow", AUX[..., hk.A_RELIEF : hk.A_RELIEF + 3]),
        power=shape("power", power), _audit=audit,
    )  # fmt: skip
