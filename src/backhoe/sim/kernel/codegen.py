"""A compiled closed-loop kernel for the common case of :func:`backhoe.simulate`: fixed-step RK4
with the controller held over each step, computed torque or PD with gravity compensation,
relief-pressure force limits, joint-space end-stops and friction, no soil, no noise.

Everything in the loop is generated as straight-line code on scalars for the machine at hand
and compiled with numba: the closed forms (M and C qd + G from the Lagrange-Euler derivation,
with the numbers substituted and common subexpressions eliminated), the Gaussian elimination
for qdd, and the RK4 stages, unrolled over the joints. Scalars stay in registers, which is what
makes a step cost well under a microsecond; the same loop over small arrays ran 2-3 times
slower. numba is optional: without it simulate() takes its numpy path, which gives the same
numbers, only slower.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import sympy as sp
from sympy.printing.pycode import pycode

from backhoe.dynamics import lagrange

try:  # optional speed-up
    import numba
except ImportError:  # pragma: no cover - exercised only without numba
    numba = None

__all__ = ["available", "run_fast"]


def available() -> bool:
    return numba is not None


# --------------------------------------------------------------------------------------------
# the machine's closed forms as scalar functions
# --------------------------------------------------------------------------------------------

_SOURCES: dict = {}


def _dynamics_source(machine) -> str:
    """Source of ``dynamics(q0.., d0.., gx, gy, gz)`` -> the tuple (M row-major, C qd + G) and
    ``gravity(q0.., gx, gy, gz)`` -> the tuple G, for this machine's numbers [SI, rad]."""
    key = machine.parameter_key()
    if key not in _SOURCES:
        _SOURCES[key] = _generate(machine)
    return _SOURCES[key]


def _generate(machine) -> str:
    sm = lagrange.symbolic_model(machine)
    vals = {sym: float(lagrange.link_values(machine, i)[key]) for i, key, sym in sm.params}
    n = machine.n
    sub = {}
    head = []
    for i in range(n):
        off = float(machine.theta_offset[i])
        head.append(f"    c{i} = cos(q{i} + {off!r})")
        head.append(f"    s{i} = sin(q{i} + {off!r})")
        sub[sm.trig.c[i]] = sp.Symbol(f"c{i}")
        sub[sm.trig.s[i]] = sp.Symbol(f"s{i}")
        sub[sm.thetad[i]] = sp.Symbol(f"d{i}")
    for gs, nm in zip(sm.gravity, ("gx", "gy", "gz"), strict=True):
        sub[gs] = sp.Symbol(nm)
    qs = ", ".join(f"q{i}" for i in range(n))
    ds = ", ".join(f"d{i}" for i in range(n))

    def function(signature, exprs):
        reps, reduced = sp.cse([e.xreplace(vals).xreplace(sub) for e in exprs])
        body = [f"    {a} = {pycode(b)}" for a, b in reps]
        ret = "    return (" + ", ".join(pycode(e) for e in reduced) + ",)"
        return "\n".join([signature, *head, *body, ret])

    M = sm.M
    bias = sm.C * sp.Matrix(sm.thetad) + sm.G
    src = [
        function(f"def dynamics({qs}, {ds}, gx, gy, gz):", [*M, *bias]),
        function(f"def gravity({qs}, gx, gy, gz):", list(sm.G)),
    ]
    return "\n\n\n".join(src).replace("math.", "")


# --------------------------------------------------------------------------------------------
# moment arms of the three cylinders (boom and arm direct, bucket through the four-bar)
# --------------------------------------------------------------------------------------------


def _moment_arms(qa, qb, qc, geo):
    """ds/dtheta [m/rad] of (boom, arm, bucket) at the DH angles (qa, qb, qc) with the offsets
    already added; geo packs the cylinder and four-bar constants (see _geometry)."""
    c, s = math.cos(qa), math.sin(qa)
    px = c * geo[0, 0] - s * geo[0, 1]
    py = s * geo[0, 0] + c * geo[0, 1]
    rx, ry = px - geo[0, 2], py - geo[0, 3]
    da = (rx * (-py) + ry * px) / math.sqrt(rx * rx + ry * ry)
    c, s = math.cos(qb), math.sin(qb)
    px = c * geo[1, 0] - s * geo[1, 1]
    py = s * geo[1, 0] + c * geo[1, 1]
    rx, ry = px - geo[1, 2], py - geo[1, 3]
    db = (rx * (-py) + ry * px) / math.sqrt(rx * rx + ry * ry)
    c, s = math.cos(qc), math.sin(qc)
    cx = c * geo[2, 0] - s * geo[2, 1]
    cy = s * geo[2, 0] + c * geo[2, 1]
    ax, ay, ls, lc = geo[3, 0], geo[3, 1], geo[3, 2], geo[3, 3]
    sign, dx, dy = geo[2, 2], geo[2, 3], geo[4, 0]
    ux, uy = cx - ax, cy - ay
    d = math.sqrt(ux * ux + uy * uy)
    a = (ls * ls - lc * lc + d * d) / (2 * d)
    h = math.sqrt(max(ls * ls - a * a, 0.0))
    ux, uy = ux / d, uy / d
    kx = ax + a * ux - sign * h * uy
    ky = ay + a * uy + sign * h * ux
    r1x, r1y = kx - ax, ky - ay
    r2x, r2y = kx - cx, ky - cy
    det = r1x * r2y - r1y * r2x
    rhs2 = r2x * (-cy) + r2y * cx
    kdx, kdy = -r1y * rhs2 / det, r1x * rhs2 / det
    ex, ey = kx - dx, ky - dy
    dc = (ex * kdx + ey * kdy) / math.sqrt(ex * ex + ey * ey)
    return da, db, dc


def _geometry(machine) -> np.ndarray:
    hyd = machine.hydraulics
    k = machine.n - 3
    geo = np.zeros((5, 4))
    for j, (parent, child) in enumerate((("base", "boom"), ("boom", "arm"))):
        cyl = hyd.cylinders[j]
        ends = {cyl.cap_body: cyl.cap_point, cyl.rod_body: cyl.rod_point}
        geo[j, :2] = np.asarray(ends[child]) + [machine.a[k + j], 0.0]
        geo[j, 2:] = ends[parent]
    fb = hyd.linkage
    cyl = hyd.cylinders[2]
    fixed = cyl.cap_point if cyl.cap_body == "arm" else cyl.rod_point
    geo[2, :2] = np.asarray(fb.bucket_pin) + [machine.a[-1], 0.0]
    geo[2, 2], geo[2, 3], geo[4, 0] = fb.assembly, fixed[0], fixed[1]
    geo[3] = [fb.side_pivot[0], fb.side_pivot[1], fb.side_length, fb.connecting_length]
    return geo


# --------------------------------------------------------------------------------------------
# the closed loop, unrolled over the n joints
# --------------------------------------------------------------------------------------------


def _kernel_source(n: int, soil: bool) -> str:
    """The RK4 loop for n joints, the last three driven by cylinders (see run_fast); with `soil`,
    the soil force and the payload it leaves in the bucket, else the cycle's constant loads."""
    k = n - 3
    J, C3 = range(n), range(3)
    L: list[str] = []

    def emit(ind, *lines):
        L.extend("    " * ind + s for s in lines)

    def names(fmt, rng=J):
        return ", ".join(fmt.format(j=j) for j in rng)

    def applied(ind, p, record):
        """t{j} from the command u{j} after the relief-pressure limits, at the angles p{j}. The
        moment arms are computed only when recording or when a limit may act: below capacity *
        (the smallest |ds/dq| over the stroke range) no cylinder can saturate."""
        emit(ind, *(f"t{j} = u{j}" for j in J))
        if record:
            emit(ind, "if True:")
        else:
            may = " or ".join(f"u{k + c} > pu{c} * am{c} or -u{k + c} > pl{c} * am{c}" for c in C3)
            emit(ind, f"if limits and ({may}):")
        angles = ", ".join(f"{p.format(j=k + c)} + off{k + c}" for c in C3)
        emit(ind + 1, f"ds0, ds1, ds2 = arms({angles}, geo)")
        for c in C3:
            emit(ind + 1, f"w{c} = u{k + c} / ds{c}")
            emit(ind + 1, "if limits:", f"    w{c} = min(max(w{c}, -pl{c}), pu{c})")
            emit(ind + 1, f"t{k + c} = w{c} * ds{c}")
            if record:
                emit(ind + 1, f"f{c} = w{c}")

    def accel(ind, p, v, a, s):
        """a{j} = qdd at the state (p{j}, v{j}) under the torques t{j} in Runge-Kutta stage s
        (1..4); o holds the plant's M, C qd + G there. With soil, also the stage's soil force
        (sfx, sfy), sweep rate rt{s} for the payload pay{s}; else the cycle's load."""
        angles = ", ".join(f"{p.format(j=k + c)} + off{k + c}" for c in C3)
        rates = names(v, range(k, n))
        if soil:
            emit(
                ind,
                f"tg0, tg1, tg2, sfx, sfy, rt{s}, bt = soil_on_tip({angles}, {rates}, pay{s}, "
                "la0, la1, la2, P, px, py, warm)",
                "if isfinite(bt):",
                "    warm = bt",
                f"if pay{s} >= capacity:",
                f"    rt{s} = 0.0",
                f"mass = density * pay{s}",
                "if mass > 0.0:  # the payload: a point mass, M and C qd + G per kilogram",
                f"    ou = dyn_unit({names(p)}, {names(v)}, gx, gy, gz)",
                *(f"    A{r}{c} = o[{r * n + c}] + mass * ou[{r * n + c}]" for r in J for c in J),
                *(f"    b{j} = o[{n * n + j}] + mass * ou[{n * n + j}]" for j in J),
                "else:",
                *(f"    A{r}{c} = o[{r * n + c}]" for r in J for c in J),
                *(f"    b{j} = o[{n * n + j}]" for j in J),
            )
        else:
            row = "0" if s == 1 else ("1" if s < 4 else "2")
            emit(
                ind,
                f"sfx, sfy = FL[i, {row}, 0], FL[i, {row}, 1]",
                "if loads:",
                f"    tg0, tg1, tg2 = tip_force_torques({angles}, la0, la1, la2, sfx, sfy)",
                "else:",
                "    tg0 = tg1 = tg2 = 0.0",
                *(f"A{r}{c} = o[{r * n + c}]" for r in J for c in J),
                *(f"b{j} = o[{n * n + j}]" for j in J),
            )
        for j in J:
            pj, vj = p.format(j=j), v.format(j=j)
            emit(
                ind,
                f"e{j} = t{j} - visc{j} * {vj}",
                f"if coul{j} != 0.0:",
                f"    e{j} -= coul{j} * tanh({vj} / eps)",
                "if stops:",
                f"    if {pj} > hi{j}:",
                f"        e{j} -= sk{j} * ({pj} - hi{j}) + sc{j} * {vj}",
                f"    elif {pj} < lo{j}:",
                f"        e{j} += sk{j} * (lo{j} - {pj}) - sc{j} * {vj}",
            )
            if j >= k:
                emit(ind, f"e{j} += tg{j - k}")
            emit(ind, f"e{j} -= b{j}")
        # Gaussian elimination on the symmetric positive definite M, no pivoting
        for r in J:
            for j in range(r + 1, n):
                emit(ind, f"fac = A{j}{r} / A{r}{r}")
                emit(ind, *(f"A{j}{c} -= fac * A{r}{c}" for c in range(r + 1, n)))
                emit(ind, f"e{j} -= fac * e{r}")
        for r in reversed(J):
            terms = "".join(f" - A{r}{c} * {a.format(j=c)}" for c in range(r + 1, n))
            emit(ind, f"{a.format(j=r)} = (e{r}{terms}) / A{r}{r}")

    emit(
        0,
        "def _kernel(same, q_0, qd_0, T, qref, qdref, qddref, kp, kd, law, off, g, geo, arm_min,"
        " push, pull, limits, stops, lo, hi, sk, sc, visc, coul, eps, la, loads, FL,"
        " P, px, py, capacity, density, pay_0, DF, Q, QD, QDD, TAU, CMD, F, FS, PV):",
    )
    emit(1, "N = qref.shape[0]", "gx, gy, gz = g[0], g[1], g[2]")
    for name, arr in (("kp", "kp"), ("kd", "kd"), ("off", "off"), ("lo", "lo"), ("hi", "hi"),
                      ("sk", "sk"), ("sc", "sc"), ("visc", "visc"), ("coul", "coul"),
                      ("q", "q_0"), ("v", "qd_0")):  # fmt: skip
        emit(1, f"{names(name + '{j}')} = {names(arr + '[{j}]')}")
    for name, arr in (("pu", "push"), ("pl", "pull"), ("am", "arm_min"), ("la", "la")):
        emit(1, f"{names(name + '{j}', C3)} = {names(arr + '[{j}]', C3)}")
    emit(1, "f0 = f1 = f2 = 0.0", "pay = pay_0", "warm = np.nan", "dumped = 0.0")
    emit(1, "for i in range(N):")
    finite = " and ".join(f"isfinite(q{j}) and isfinite(v{j})" for j in J)
    emit(2, f"if not ({finite} and isfinite(pay)):", "    return i")
    state = names("q{j}") + ", " + names("v{j}")
    # the controller, from its own model, held over the step
    emit(2, "if law == 0:  # computed torque: M (qdd_ref + kd e' + kp e) + C qd + G")
    emit(3, f"o = dyn_model({state}, gx, gy, gz)")
    for j in J:
        emit(
            3,
            f"r{j} = qddref[i, {j}] + kd{j} * (qdref[i, {j}] - v{j}) + kp{j} * (qref[i, {j}] - q{j})",
        )
    for r in J:
        emit(3, f"u{r} = o[{n * n + r}]" + "".join(f" + o[{r * n + c}] * r{c}" for c in J))
    emit(2, "else:  # PD with gravity compensation")
    emit(3, f"gm = grav_model({names('q{j}')}, gx, gy, gz)")
    for j in J:
        emit(3, f"u{j} = kp{j} * (qref[i, {j}] - q{j}) + kd{j} * (qdref[i, {j}] - v{j}) + gm[{j}]")
    applied(2, "q{j}", record=True)
    emit(2, "if not (same and law == 0):  # else the plant's M, C qd + G at (q, qd) are in o")
    emit(3, f"o = dyn_plant({state}, gx, gy, gz)")
    emit(2, "pay1 = pay")
    accel(2, "q{j}", "v{j}", "a1_{j}", 1)
    for j in J:
        emit(2, f"Q[i, {j}], QD[i, {j}], QDD[i, {j}] = q{j}, v{j}, a1_{j}")
        emit(2, f"TAU[i, {j}], CMD[i, {j}] = t{j}, u{j}")
    emit(2, "F[i, 0], F[i, 1], F[i, 2] = f0, f1, f2", "FS[i, 0], FS[i, 1], PV[i] = sfx, sfy, pay")
    emit(2, "if i == N - 1:", "    return N")
    emit(2, "h = T[i + 1] - T[i]  # the sample grid shortens steps to fit segment durations")
    # the Runge-Kutta stages s = 2, 3, 4 with the command held
    for s, step, vel in ((2, "0.5 * h", "v{j}"), (3, "0.5 * h", "y2_{j}"), (4, "h", "y3_{j}")):
        for j in J:
            emit(2, f"x{j} = q{j} + {step} * {vel.format(j=j)}")
            emit(2, f"y{s}_{j} = v{j} + {step} * a{s - 1}_{j}")
        emit(2, f"pay{s} = pay + {step} * rt{s - 1}" if soil else f"pay{s} = pay")
        applied(2, "x{j}", record=False)
        emit(2, f"o = dyn_plant({names('x{j}')}, {names(f'y{s}_{{j}}')}, gx, gy, gz)")
        accel(2, "x{j}", f"y{s}_{{j}}", f"a{s}_{{j}}", s)
    for j in J:
        emit(2, f"q{j} += h / 6 * (v{j} + 2 * y2_{j} + 2 * y3_{j} + y4_{j})")
        emit(2, f"v{j} += h / 6 * (a1_{j} + 2 * a2_{j} + 2 * a3_{j} + a4_{j})")
    if soil:
        emit(
            2,
            "new = min(pay + h / 6 * (rt1 + 2 * rt2 + 2 * rt3 + rt4), capacity)",
            "if isfinite(DF[i + 1]):  # a dump segment empties the bucket linearly",
            "    if not isfinite(DF[i]):",
            "        dumped = pay  # the payload as the segment starts",
            "    new = dumped * DF[i + 1]",
            "pay = new",
        )
    emit(1, "return N")
    return "\n".join(L)


@functools.lru_cache(maxsize=8)
def _jitted(n: int, plant_source: str, model_source: str, unit_source: str | None):
    """The kernel for n joints compiled with the machine's closed forms as globals; with the
    payload's (`unit_source`, a unit point mass in the bucket) it is the soil kernel."""
    import inspect

    from backhoe.sim.kernel import soil as _fast_soil

    ns: dict = {}
    pre = "from math import cos, sin, sqrt, tanh, isfinite\n"
    exec(pre + plant_source.replace("def dynamics", "def dyn_plant"), ns)
    exec(pre + model_source.replace("def dynamics", "def dyn_model").replace(
        "def gravity", "def grav_model"), ns)  # fmt: skip
    if unit_source is not None:
        exec(pre + unit_source.replace("def dynamics", "def dyn_unit"), ns)
    exec("import math\n" + inspect.getsource(_moment_arms).replace("_moment_arms", "arms"), ns)
    exec("import numpy as np\n" + pre + _kernel_source(n, unit_source is not None), ns)
    jit = numba.njit(cache=False, error_model="numpy", nogil=True)
    helpers = ("planar_points", "generalised_force", "tip_force_torques", "terrain_height_and_slope", "fee_objective",
               "parabola_vertex", "fee_beta", "balovnev_coefficient", "cutting_force",
               "soil_on_tip")  # fmt: skip
    for name in helpers:  # compiled here so that they resolve each other as compiled functions
        exec(inspect.getsource(getattr(_fast_soil, name)), ns)
    # the helpers' module constants (model codes, parameter indices, grid), frozen at compile time
    consts = vars(_fast_soil).items()
    ns.update({k: v for k, v in consts if isinstance(v, int | float) and not isinstance(v, bool)})
    names = ["dyn_plant", "dyn_model", "grav_model", "arms", *helpers, "_kernel"]
    if unit_source is not None:
        names.insert(0, "dyn_unit")
    for name in names:
        if name == "dyn_model" and model_source == plant_source:
            ns[name] = ns["dyn_plant"]  # compiled once
        else:
            ns[name] = jit(ns[name])
    return ns["_kernel"]


@functools.lru_cache(maxsize=16)
def _arm_min_for(key, machine):
    from backhoe.hydraulics.api import cylinder_jacobian, joint_limits

    lim = joint_limits(machine)
    k = machine.n - 3
    out = np.empty(3)
    for c in range(3):
        Q = np.tile(lim.mean(axis=1), (4001, 1))
        Q[:, k + c] = np.linspace(lim[k + c, 0], lim[k + c, 1], 4001)
        out[c] = np.abs(cylinder_jacobian(machine, Q)[:, c, k + c]).min()
    # a margin for the moment arm between samples and for poses a little past the ends
    return 0.5 * out


def _arm_min(machine):
    return _arm_min_for(machine.parameter_key(), machine)


def run_fast(machine, model, ref, q0, qd0, law, kp, kd, force_limits, end_stops, stop_k, stop_c, lo, hi, loads=None, soil=None, out=None):  # fmt: skip
    """The compiled RK4 loop for one rollout.

    loads : (N, 3, 2) or None
        The cycle's constant tip force [N] in the digging plane at each step's start, middle and
        end (Runge-Kutta stages 1, 2-3, 4).
    soil : dict or None
        P (soil_parameters), px, py (the terrain's polyline [m]), capacity [m^3], density
        [kg/m^3], unit (the machine with a unit point mass at the payload's centre of mass),
        dump (N,) (the payload's fraction left at the samples of a dump segment, NaN elsewhere).

    out : tuple of arrays or None
        (Q, QD, QDD, TAU, CMD, F, FS, PV) to fill (C-contiguous, the shapes below); default new.

    Returns (N run, Q, QD, QDD, TAU, CMD, F (N, 3) cylinder forces, FS (N, 2) tip force in the
    digging plane, PV (N,) payload volume).
    """
    from backhoe.sim.kernel import soil as _fast_soil

    plant_src = _dynamics_source(machine)
    model_src = plant_src if model is machine else _dynamics_source(model)
    unit_src = None if soil is None else _dynamics_source(soil["unit"])
    kernel = _jitted(machine.n, plant_src, model_src, unit_src)
    hyd = machine.hydraulics
    N, n = ref.q.shape
    if out is None:
        out = (
            *(np.zeros((N, n)) for _ in range(5)),
            np.zeros((N, 3)),
            np.zeros((N, 2)),
            np.zeros(N),
        )
    Q, QD, QDD, TAU, CMD, F, FS, PV = out
    push = np.array([c.push_capacity for c in hyd.cylinders])
    pull = np.array([c.pull_capacity for c in hyd.cylinders])
    FL = np.zeros((N, 3, 2)) if loads is None else np.ascontiguousarray(loads, dtype=float)
    if soil is None:
        soil = dict(P=np.zeros(_fast_soil._SIZE), px=np.zeros(1), py=np.zeros(1), capacity=0.0,
                    density=0.0)  # fmt: skip
    ran = kernel(
        model_src == plant_src, np.array(q0, float), np.array(qd0, float), ref.t, ref.q, ref.qd, ref.qdd,
        np.asarray(kp, float), np.asarray(kd, float), 0 if law == "computed-torque" else 1,
        np.asarray(machine.theta_offset, float), np.asarray(machine.gravity, float),
        _geometry(machine), _arm_min(machine), push, pull, bool(force_limits), bool(end_stops),
        np.asarray(lo, float), np.asarray(hi, float), np.asarray(stop_k, float), np.asarray(stop_c, float),
        np.asarray(machine.friction_viscous, float), np.asarray(machine.friction_coulomb, float), 1e-3,
        np.asarray(machine.a[n - 3:], float), loads is not None, FL,
        soil["P"], soil["px"], soil["py"], float(soil["capacity"]), float(soil["density"]), 0.0,
        np.ascontiguousarray(soil.get("dump", np.full(N, np.nan)), dtype=float),
        Q, QD, QDD, TAU, CMD, F, FS, PV,
    )  # fmt: skip
    return ran, Q, QD, QDD, TAU, CMD, F, FS, PV
