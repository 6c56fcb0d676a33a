"""A compiled closed-loop kernel for the common case of :func:`backhoe.simulate`: fixed-step RK4
with the controller held over each step, computed torque or PD with gravity compensation,
relief-pressure force limits, joint-space end-stops and friction, no noise; cycle loads or soil.

Everything in the loop is generated as straight-line code on scalars for the machine at hand
and compiled with numba: the closed forms (M and C qd + G from the Lagrange-Euler derivation,
with the numbers substituted and common subexpressions eliminated, printed by
:func:`backhoe.dynamics.lagrange.function_source`), the solve for qdd (the adjugate for 3 joints,
else Gaussian elimination), and the
RK4 stages, unrolled over the joints. Scalars stay in registers, which is what makes a step cost
well under a microsecond; the same loop over small arrays ran 2-3 times slower. The moment arms
(:mod:`.arms`) and the soil (:mod:`.soil`) are numba ``register_jitable`` functions the
generated module imports. numba is optional: without it simulate() takes its numpy path, which
gives the same numbers, only slower.

The generated module is written to the disk cache (:mod:`backhoe.dynamics.cache`, folder
``kernel``) under a hash of everything it depends on (the machines' numbers, this package's
sources, the backhoe, numba, sympy and numpy versions) and compiled with numba's ``cache=True``,
so a later process loads the machine code instead of compiling; with an unwritable cache folder
it is compiled in memory.
"""

from __future__ import annotations

import functools
from collections import namedtuple
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from backhoe.dynamics import cache, lagrange, newton_euler, point_mass, swing, tracing
from backhoe.model import constants
from backhoe.sim.kernel import arms, hydraulic
from backhoe.sim.kernel import soil as kernel_soil
from backhoe.sim.memo import by_identity
from backhoe.sim.recording import stats_layout
from backhoe.soil import interaction as soil_interaction
from backhoe.soil import models as soil_models

try:  # optional speed-up
    import numba
except ImportError:  # pragma: no cover - exercised only without numba
    numba = None

__all__ = [
    "available",
    "run_fast",
    "build",
    "build_hydraulic",
    "Build",
    "KernelArgs",
    "kernel_args",
    "KernelOut",
    "RECORDED",
]

#: the jitted entry's inputs (one record instead of ~45 positional arguments)
KernelArgs = namedtuple(
    "KernelArgs",
    "same euler q_0 qd_0 T qref qdref qddref kp kd law off g geo arm_min arm_slope push pull limits"
    " stops lo hi"
    " sk sc visc coul eps la loads FL P px py capacity density pay_0 DF tol keep late CS",
)
#: its outputs, filled in place; an output left out of the recording (``keep`` 0) is one row,
#: written over at every sample. ST holds the outcome statistics (see stats_layout)
KernelOut = namedtuple("KernelOut", "Q QD QDD TAU CMD F FS PV ST")
#: the recorded outputs, in the order of ``KernelArgs.keep``
RECORDED = KernelOut._fields[:8]


_HERE = Path(__file__).parent
# what the generated module depends on besides the machines' numbers: numba's cache freezes the
# module-level constants the kernel reads (RAKE_MIN, RAKE_MAX, STANDARD_GRAVITY, ...), so the
# files defining them are hashed too: a stale kernel once kept RAKE_MAX = 110 deg after it changed
_DEPENDS = (
    cache.file_hash(
        __file__,
        _HERE / "soil.py",
        _HERE / "arms.py",
        _HERE / "hydraulic.py",
        lagrange.__file__,
        tracing.__file__,
        point_mass.__file__,
        swing.__file__,
        newton_euler.__file__,
        soil_models.__file__,
        soil_interaction.__file__,
        constants.__file__,
    ),  # fmt: skip
    cache.versions("backhoe", "numba", "sympy", "numpy"),
)


def available() -> bool:
    return numba is not None


# --------------------------------------------------------------------------------------------
# the machine's closed forms as scalar functions
# --------------------------------------------------------------------------------------------


#: the closed forms' source per number of joints (True: the traced Newton-Euler recursion,
#: straight-line code with the machine's numbers folded in; False: SymPy's Lagrange-Euler
#: expressions). benchmarks/bench_closed_forms.py, M and C qd + G of one state in a compiled
#: loop, throughput / latency [ns/state] (2026-12-17, load 3.1): 4-DOF traced 91 / 94, SymPy
#: 143 / 147; 3-DOF traced 39 / 43, SymPy 16 / 38. So SymPy for 3 joints, traced beyond.
TRACED = {3: False}
#: beyond 3 joints, a swing decoupled in M (dynamics.swing) takes the sub-chain's forms and the
#: swing's terms (True) instead of the traced recursion. bench_closed_forms.py: see
#: benchmarks/SIMULATE.md (2026-12-17, rigid4)
SWING = {}


def _closed_forms(
    machine,
    dynamics: str,
    gravity: str | None,
    traced: bool | None = None,
    point: bool = False,
    decoupled: bool | None = None,
) -> list[str]:
    """Sources of ``dynamics(q0.., d0.., gx, gy, gz)`` -> the tuple (M row-major, C qd + G) and,
    if named, ``gravity(q0.., gx, gy, gz)`` -> the tuple G, for this machine's numbers [SI,
    rad], each decorated ``@_jit``; and of ``{name}_cs`` taking the cosines and sines of the DH
    angles (offsets added), ``c0, s0, c1, s1, ..``, in place of q0.. (the loop computes them
    once per stage and shares them with the moment arms). `traced` (default: TRACED by n,
    else True) picks the traced recursion over SymPy's closed forms; `point`, for a point mass
    on the last link (the unit payload, no `gravity`), J^T J and J^T (Jdot qd - g) from the
    point's Jacobian (dynamics.point_mass); `decoupled` (default: SWING by n, else True), for
    a traced or point-mass machine of more than 3 joints whose swing is decoupled in M, the
    sub-chain's forms (SymPy's, or the point mass's) and the swing's terms (dynamics.swing)."""
    n = machine.n
    traced = TRACED.get(n, True) if traced is None else traced
    qs = ", ".join(f"q{i}" for i in range(n))
    ds = ", ".join(f"d{i}" for i in range(n))
    trig = []
    for i in range(n):
        off = float(machine.theta_offset[i])
        trig += [f"cos(q{i} + {off!r})", f"sin(q{i} + {off!r})"]

    def wrap(name, rates, body):
        wrapper = (f"def {name}({qs}{rates}, gx, gy, gz):\n"
                   f"    return {name}_cs({', '.join(trig)}{rates}, gx, gy, gz)")  # fmt: skip
        return ["@_jit\n" + body, "@_jit\n" + wrapper]

    sources = _point_sources if point else _traced_sources if traced else _sympy_sources
    decoupled = SWING.get(n, True) if decoupled is None else decoupled
    if n > 3 and (traced or point) and decoupled and swing.decoupled(machine):
        sources = functools.partial(_swing_sources, point=point)
    out = []
    for name, rates, body in sources(machine, dynamics, gravity, ds):
        out += wrap(name, rates, body)
    return out


def _traced_sources(machine, dynamics, gravity, ds):
    """(name, rates, source of name_cs) from backhoe.dynamics.tracing's recursion."""
    out = [(dynamics, f", {ds}", tracing.closed_form_lines(machine, f"{dynamics}_cs", "dynamics"))]
    if gravity is not None:
        out.append((gravity, "", tracing.closed_form_lines(machine, f"{gravity}_cs", "gravity")))
    return [(name, rates, "\n".join(lines)) for name, rates, lines in out]


def _swing_sources(machine, dynamics, gravity, ds, point=False):
    """(name, rates, source of name_cs) of a machine whose swing is decoupled in M
    (dynamics.swing): the sub-chain's forms ``{dynamics}_sub`` (SymPy's for 3 joints, the
    point mass's with `point`) and the swing's terms around them; G alone stays traced."""
    sub = swing.sub_chain(machine)
    inner = _closed_forms(sub, f"{dynamics}_sub", None, point=point)[
        0
    ]  # "@_jit\n" + {dynamics}_sub_cs
    lines = swing.swing_lines(machine, f"{dynamics}_cs", f"{dynamics}_sub_cs")
    out = [(dynamics, f", {ds}", inner[len("@_jit\n") :] + "\n\n\n@_jit\n" + "\n".join(lines))]
    if gravity is not None:
        out.append(
            (gravity, "", "\n".join(tracing.closed_form_lines(machine, f"{gravity}_cs", "gravity")))
        )
    return out


def _point_sources(machine, dynamics, gravity, ds):
    """(name, rates, source of name_cs) of a point mass's dynamics from its Jacobian."""
    if gravity is not None:
        raise ValueError("the point-mass closed forms have no gravity-only function")
    lines = point_mass.point_mass_lines(machine, f"{dynamics}_cs")
    return [(dynamics, f", {ds}", "\n".join(lines))]


#: the unit payload's closed forms per number of joints: from the point's Jacobian (True) or
#: as the plant's (False). benchmarks/bench_closed_forms.py, unit payload of
#: mini-backhoe-swing in a compiled loop: see benchmarks/SIMULATE.md (2026-12-17, pointmass).
#: 3 joints keep SymPy's forms, so the 3-DOF soil runs stay bit for bit as they were
POINT_UNIT = {3: False}


#: the unit payload's point-mass forms with a decoupled swing split as the plant's (True) or
#: whole (False). In the compiled loop alone the split is faster (bench_closed_forms.py, 4-DOF
#: 16 against 23 ns/state thread CPU), in the kernel slower: the 4-DOF loam run fell from
#: 1115-1147x to 987-1031x real time (thread CPU, alternating, load 4.5-5, 2026-12-17)
SWING_UNIT = {}


def _unit_forms(unit) -> list[str]:
    """The unit payload's closed forms dyn_unit / dyn_unit_cs (see POINT_UNIT, SWING_UNIT)."""
    point = POINT_UNIT.get(unit.n, True)
    return _closed_forms(unit, "dyn_unit", None, point=point,
                         decoupled=SWING_UNIT.get(unit.n, False))  # fmt: skip


def _sympy_sources(machine, dynamics, gravity, ds):
    """(name, rates, source of name_cs) from SymPy's Lagrange-Euler derivation, the machine's
    numbers substituted and common subexpressions eliminated."""
    import sympy as sp  # only when the generated module is not in the cache

    sm = lagrange.symbolic_model(machine)
    vals = {sym: float(lagrange.link_values(machine, i)[key]) for i, key, sym in sm.params}
    n = machine.n
    sub = {}
    for i in range(n):
        sub[sm.trig.c[i]] = sp.Symbol(f"c{i}")
        sub[sm.trig.s[i]] = sp.Symbol(f"s{i}")
        sub[sm.thetad[i]] = sp.Symbol(f"d{i}")
    sub.update(zip(sm.gravity, sp.symbols("gx gy gz"), strict=True))
    cs = ", ".join(f"c{i}, s{i}" for i in range(n))

    def function(name, rates, exprs):
        exprs = [e.xreplace(vals).xreplace(sub) for e in exprs]
        return (
            name,
            rates,
            lagrange.function_source(f"def {name}_cs({cs}{rates}, gx, gy, gz):", exprs),
        )

    bias = sm.C * sp.Matrix(sm.thetad) + sm.G
    out = [function(dynamics, f", {ds}", [*sm.M, *bias])]
    if gravity is not None:
        out.append(function(gravity, "", list(sm.G)))
    return out


# --------------------------------------------------------------------------------------------
# the closed loop, unrolled over the n joints
# --------------------------------------------------------------------------------------------


def _kernel_source(
    n: int, soil: bool, model_cs: bool = True, unit_cs: bool = True, zeros=frozenset()
) -> str:
    """The RK4 (or semi-implicit Euler) loop for n joints, the last three driven by cylinders
    (see run_fast); with `soil`, the soil force and the payload it leaves in the bucket, else the
    cycle's constant loads. The cosines and sines of the DH angles (C{j}, S{j}) are computed
    once per stage and shared by the closed forms and the moment arms; `model_cs` / `unit_cs`:
    the controller's model / the unit payload has the plant's angle offsets, so shares them too.
    `zeros`: the (row, column) entries of M that are exact zeros of the closed forms (the
    plant's and the unit payload's), which the solve for more than 3 joints leaves out."""
    k = n - 3
    J, C3 = range(n), range(3)
    # the entries of M the solve reads (all for 3 joints: the adjugate)
    M = [(r, c) for r in J for c in J if n == 3 or (r, c) not in zeros]
    L: list[str] = []

    def emit(ind, *lines):
        L.extend("    " * ind + s for s in lines)

    def names(fmt, rng=J):
        return ", ".join(fmt.format(j=j) for j in rng)

    TRIG = names("C{j}, S{j}")
    PLANAR = names("C{j}, S{j}", range(k, n))

    def turn(ind, p, d):
        """C{j}, S{j} at the angles p{j} = q{j} + d{j} from those at q{j} (K{j}, Z{j})."""
        for j in J:
            emit(ind, f"C{j}, S{j} = turned(K{j}, Z{j}, {d.format(j=j)}, {p.format(j=j)} + off{j})")

    def trig(ind, p):
        """C{j}, S{j}: cos and sin of the DH angles p{j} + off{j}, from one range reduction."""
        for j in J:
            emit(ind, f"S{j}, C{j} = sincos({p.format(j=j)} + off{j})")

    def applied(ind, p, record):
        """t{j} from the command u{j} after the relief-pressure limits, at the angles p{j}. No
        cylinder saturates while |u| < min(push, pull) capacity * a lower bound of |ds/dq| at
        p{j}: the larger of am (over the whole stroke range) and the arms ad{c} last computed
        (at the angles qa{c}) less arm_slope * |p{j} - qa{c}|. The arms are computed where that
        bound does not hold and, at stage 1 (`record`, the step's angles), also whenever the
        cylinder forces f{c} are recorded or the limits are off (the outcomes count f{c}).
        t{j} = u{j} unless a force is clipped (the numpy path's u / ds * ds differs by rounding),
        so that whether the arms were computed does not move the numbers."""
        emit(ind, *(f"t{j} = u{j}" for j in J))
        if record:
            emit(ind, *(f"cu{c} = abs(u{k + c}) * icp{c}" for c in C3))
        may = " or ".join(f"cu{c} > max(am{c}, ad{c} - sl{c} * abs({p.format(j=k + c)} - qa{c}))"
                          for c in C3)  # fmt: skip
        emit(ind, f"if kFn or not limits or {may}:" if record else f"if limits and ({may}):")
        emit(ind + 1, f"ds0, ds1, ds2 = arms_cs({names('C{j}, S{j}', range(k, n))}, geo)")
        for c in C3:
            emit(ind + 1, f"w{c} = u{k + c} / ds{c}")
            emit(ind + 1, f"if limits and (w{c} > pu{c} or w{c} < -pl{c}):",
                 f"    w{c} = min(max(w{c}, -pl{c}), pu{c})", f"    t{k + c} = w{c} * ds{c}")  # fmt: skip
            if record:
                emit(ind + 1, f"f{c} = w{c}", f"ad{c} = abs(ds{c})", f"qa{c} = {p.format(j=k + c)}")

    def accel(ind, p, v, a, s):
        """a{j} = qdd at the state (p{j}, v{j}) under the torques t{j} in Runge-Kutta stage s
        (1..4); o holds the plant's M, C qd + G there. With soil, also the stage's soil force
        (sfx, sfy), sweep rate rt{s} for the payload pay{s} and mobilisation rate mr{s} for the
        soil's mobilisation mob{s}; else the cycle's load."""
        rates = names(v, range(k, n))
        if soil:
            emit(
                ind,
                f"tg0, tg1, tg2, sfx, sfy, rt{s}, mr{s}, bt, cbt, sbt = soil_on_tip_cs({PLANAR}, "
                f"{rates}, pay{s}, mob{s}, la0, la1, la2, P, px, py, warm, cwarm, swarm)",
                "if isfinite(bt):  # the failure angle and its cosine and sine",
                "    warm, cwarm, swarm = bt, cbt, sbt",
                f"if pay{s} >= capacity:",
                f"    rt{s} = 0.0",
                f"mass = density * pay{s}",
                "if mass > 0.0:  # the payload: a point mass, M and C qd + G per kilogram",
                (
                    f"    ou = dyn_unit_cs({TRIG}, {names(v)}, gx, gy, gz)"
                    if unit_cs
                    else f"    ou = dyn_unit({names(p)}, {names(v)}, gx, gy, gz)"
                ),
                *(f"    A{r}{c} = o[{r * n + c}] + mass * ou[{r * n + c}]" for r, c in M),
                *(f"    b{j} = o[{n * n + j}] + mass * ou[{n * n + j}]" for j in J),
                "else:",
                *(f"    A{r}{c} = o[{r * n + c}]" for r, c in M),
                *(f"    b{j} = o[{n * n + j}]" for j in J),
            )
        else:
            row = "0" if s == 1 else ("1" if s < 4 else "2")
            emit(
                ind,
                "if loads:",
                f"    sfx, sfy = FL[i, {row}, 0], FL[i, {row}, 1]",
                f"    tg0, tg1, tg2 = tip_force_torques_cs({PLANAR}, la0, la1, la2, sfx, sfy)",
                "else:",
                "    sfx = sfy = tg0 = tg1 = tg2 = 0.0",
                *(f"A{r}{c} = o[{r * n + c}]" for r, c in M),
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
        if n == 3:  # the adjugate over the determinant: one division, a shorter dependency chain
            emit(ind, *_CRAMER3.format(a0=a.format(j=0), a1=a.format(j=1),
                                       a2=a.format(j=2)).strip().splitlines())  # fmt: skip
            return
        _eliminate(emit, ind, a, J, zeros)

    outs = ", ".join(KernelOut._fields)
    emit(0, "@_jit", "def run(a, out):")
    emit(1, f"ran = loop(a, {names('out.{j}', KernelOut._fields)}, a.q_0, a.qd_0, a.q_0, "
         "out.ST, 0, a.qref.shape[0], False)")  # fmt: skip
    emit(
        1,
        "if a.late and a.keep[5] != 0:",
        "    forces(a.CS, out.CMD, out.F, out.ST, a.geo, a.push, a.pull, a.limits, ran)",
        "return ran",
    )
    emit(0, "", "", *_FORCES.format(k=k, nonfinite=2 * n + 4).strip().splitlines())
    emit(0, "", "", *_RUN_ENVS.format(outs=outs, rows=names("{j}[b]", KernelOut._fields))
         .strip().splitlines(), "", "")  # fmt: skip
    # one rollout over samples i0..N-1 from (q_0, qd_0) and, with `resume`, from the payload,
    # mobilisation, soil warm start and dump start X (6,), written back as of sample N - 1
    emit(0, "@_jit", f"def loop(a, {outs}, q_0, qd_0, U, X, i0, N, resume):")
    emit(1, *(f"{name} = a.{name}" for name in KernelArgs._fields if name not in ("q_0", "qd_0")))
    emit(1, "gx, gy, gz = g[0], g[1], g[2]")
    for name, arr in (("kp", "kp"), ("kd", "kd"), ("off", "off"), ("lo", "lo"), ("hi", "hi"),
                      ("sk", "sk"), ("sc", "sc"), ("visc", "visc"), ("coul", "coul"),
                      ("q", "q_0"), ("v", "qd_0")):  # fmt: skip
        emit(1, f"{names(name + '{j}')} = {names(arr + '[{j}]')}")
    for name, arr in (("pu", "push"), ("pl", "pull"), ("am", "arm_min"), ("sl", "arm_slope"),
                      ("la", "la")):  # fmt: skip
        emit(1, f"{names(name + '{j}', C3)} = {names(arr + '[{j}]', C3)}")
    emit(1, *(f"icp{c} = 1.0 / min(pu{c}, pl{c})" for c in C3))
    emit(1, *(f"ad{c}, qa{c} = 0.0, q{k + c}" for c in C3))  # no arm computed yet
    emit(
        1,
        "f0 = f1 = f2 = 0.0",
        "pay = pay_0",
        "mob = 0.0",
        "warm = cwarm = swarm = np.nan",
        "dumped = 0.0",
        "if resume:",
        "    pay, mob, warm, cwarm, swarm, dumped = X[0], X[1], X[2], X[3], X[4], X[5]",
        *(f"u{j} = 0.0" for j in J),
    )
    emit(1, *(f"k{x} = keep[{c}]" for c, x in enumerate(RECORDED)))
    # the cylinder forces recorded in the loop (the arms at every sample, 14 divisions and
    # square roots beside the step's own on one divider: 50 ns a step), or with `late` after
    # it by `forces` from the stage-1 cosines and sines kept in CS (the same numbers)
    emit(1, "kFn = kF != 0 and not late", "kCS = kF != 0 and late")
    # the outcome statistics, accumulated over the samples (stats_layout)
    emit(1, names("em{j}") + " = " + names("np.nan"), names("ns{j}") + " = " + names("0"),
         "nf0 = nf1 = nf2 = 0", "first = -1", "nonfin = 0", "ran = N")  # fmt: skip
    emit(1, "for i in range(i0, N):")
    finite = " and ".join(f"isfinite(q{j}) and isfinite(v{j})" for j in J)
    emit(2, f"if not ({finite} and isfinite(pay)):", "    ran = i", "    break")
    emit(2, "row = i - i0", "if resume and i == N - 1:  # the state the next call starts from",
         "    X[0], X[1], X[2], X[3], X[4], X[5] = pay, mob, warm, cwarm, swarm, dumped")  # fmt: skip
    state = names("q{j}") + ", " + names("v{j}")
    # the controller, from its own model, held over the step
    trig(2, "q{j}")
    emit(2, *(f"K{j}, Z{j} = C{j}, S{j}" for j in J))
    emit(
        2,
        "if kCS:",
        "    " + ", ".join(f"CS[{2 * c}, row], CS[{2 * c + 1}, row]" for c in C3) + f" = {PLANAR}",
    )
    emit(2, "if law == 0:  # computed torque: M (qdd_ref + kd e' + kp e) + C qd + G")
    if model_cs:
        emit(3, f"o = dyn_model_cs({TRIG}, {names('v{j}')}, gx, gy, gz)")
    else:
        emit(3, f"o = dyn_model({state}, gx, gy, gz)")
    for j in J:
        emit(
            3,
            f"r{j} = qddref[i, {j}] + kd{j} * (qdref[i, {j}] - v{j}) + kp{j} * (qref[i, {j}] - q{j})",
        )
    for r in J:
        emit(3, f"u{r} = o[{n * n + r}]" + "".join(f" + o[{r * n + c}] * r{c}" for c in J))
    emit(2, "elif law == 1:  # PD with gravity compensation")
    emit(
        3,
        f"gm = grav_model_cs({TRIG}, gx, gy, gz)"
        if model_cs
        else f"gm = grav_model({names('q{j}')}, gx, gy, gz)",
    )
    for j in J:
        emit(3, f"u{j} = kp{j} * (qref[i, {j}] - q{j}) + kd{j} * (qdref[i, {j}] - v{j}) + gm[{j}]")
    # an agent's command U held over the call: torques (2), or the swing's torques and the
    # cylinders' forces through the arms at each sample's angles (3), the last sample keeping
    # the step's torques (what the numpy environment applies and observes)
    emit(2, "elif law == 2:", *(f"    u{j} = U[{j}]" for j in J))
    emit(2, "elif i == i0 or i < N - 1:", *(f"    u{j} = U[{j}]" for j in range(k)))
    emit(
        3,
        f"ds0, ds1, ds2 = arms_cs({PLANAR}, geo)",
        *(f"u{k + c} = ds{c} * U[{k + c}]" for c in C3),
    )
    applied(2, "q{j}", record=True)
    emit(2, "if not (same and law == 0):  # else the plant's M, C qd + G at (q, qd) are in o")
    emit(3, f"o = dyn_plant_cs({TRIG}, {names('v{j}')}, gx, gy, gz)")
    emit(2, "pay1 = pay", "mob1 = mob")
    accel(2, "q{j}", "v{j}", "a1_{j}", 1)
    for j in J:
        emit(2, f"Q[row * kQ, {j}], QD[row * kQD, {j}], QDD[row * kQDD, {j}] = q{j}, v{j}, a1_{j}")
        emit(2, f"TAU[row * kTAU, {j}], CMD[row * kCMD, {j}] = t{j}, u{j}")
    emit(2, "F[row * kF, 0], F[row * kF, 1], F[row * kF, 2] = f0, f1, f2",
         "FS[row * kFS, 0], FS[row * kFS, 1], PV[row * kPV] = sfx, sfy, pay")  # fmt: skip
    L.extend(_stats_lines(2, n))
    emit(2, "if i == N - 1:", "    break")
    emit(2, "h = T[i + 1] - T[i]  # the sample grid shortens steps to fit segment durations")
    emit(2, "if euler:  # semi-implicit Euler: the rates first, the angles with the new rates")
    for j in J:
        emit(3, f"v{j} += h * a1_{j}", f"q{j} += h * v{j}")
    if soil:
        L.extend(_payload_lines(3, "pay + h * rt1", "mob += h * mr1"))
    emit(3, "continue")
    # the Runge-Kutta stages s = 2, 3, 4 with the command held
    for s, step, vel in ((2, "0.5 * h", "v{j}"), (3, "0.5 * h", "y2_{j}"), (4, "h", "y3_{j}")):
        for j in J:
            emit(2, f"x{j} = q{j} + {step} * {vel.format(j=j)}")
            emit(2, f"y{s}_{j} = v{j} + {step} * a{s - 1}_{j}")
        emit(2, f"pay{s} = pay + {step} * rt{s - 1}" if soil else f"pay{s} = pay")
        emit(2, f"mob{s} = mob + {step} * mr{s - 1}" if soil else f"mob{s} = mob")
        turn(2, "x{j}", f"{step} * {vel}")
        applied(2, "x{j}", record=False)
        emit(2, f"o = dyn_plant_cs({TRIG}, {names(f'y{s}_{{j}}')}, gx, gy, gz)")
        accel(2, "x{j}", f"y{s}_{{j}}", f"a{s}_{{j}}", s)
    for j in J:
        emit(2, f"q{j} += h / 6 * (v{j} + 2 * y2_{j} + 2 * y3_{j} + y4_{j})")
        emit(2, f"v{j} += h / 6 * (a1_{j} + 2 * a2_{j} + 2 * a3_{j} + a4_{j})")
    if soil:
        L.extend(_payload_lines(2, "pay + h / 6 * (rt1 + 2 * rt2 + 2 * rt3 + rt4)",
                                "mob += h / 6 * (mr1 + 2 * mr2 + 2 * mr3 + mr4)"))  # fmt: skip
    emit(1, *(f"ST[{j}], ST[{n + j}] = em{j}, ns{j}" for j in J))
    emit(1, *(f"ST[{2 * n + c}] = nf{c}" for c in C3))
    emit(1, f"ST[{2 * n + 3}], ST[{2 * n + 4}] = first, nonfin", "return ran")
    return "\n".join(L)


def _eliminate(emit, ind: int, a: str, J: range, zeros) -> None:
    """a{j} for j in J: Gaussian elimination on the rows and columns J of the symmetric
    positive definite M, no pivoting; the exact zeros (and what they would add: exact zeros)
    left out, fill-in tracked."""
    zero = set(zeros)
    for r in J:
        for j in range(r + 1, J.stop):
            if (j, r) in zero:
                continue
            emit(ind, f"fac = A{j}{r} / A{r}{r}")
            for c in (c for c in range(r + 1, J.stop) if (r, c) not in zero):
                emit(ind, f"A{j}{c} = -fac * A{r}{c}" if (j, c) in zero
                     else f"A{j}{c} -= fac * A{r}{c}")  # fmt: skip
                zero.discard((j, c))
            emit(ind, f"e{j} -= fac * e{r}")
    for r in reversed(J):
        terms = "".join(f" - A{r}{c} * {a.format(j=c)}" for c in range(r + 1, J.stop)
                        if (r, c) not in zero)  # fmt: skip
        emit(ind, f"{a.format(j=r)} = (e{r}{terms}) / A{r}{r}")


def _stats_lines(ind: int, n: int) -> list[str]:
    """Sample i's part of the outcome statistics (as backhoe.sim.result.outcomes_of computes
    them from the recorded arrays): tracking error, end-stop and force-limit samples, and
    whether every output is finite."""
    k, J = n - 3, range(n)
    outs = [f"a1_{j}" for j in J] + [f"t{j}" for j in J] + [f"u{j}" for j in J]
    outs += ["sfx", "sfy"]
    # with the forces after the loop: the sample's other outputs here (CS[6] says which were
    # finite) and its forces there, so that each sample counts once, as in the loop
    lines = [
        f"fin = {' and '.join(f'isfinite({x})' for x in outs)}",
        "if kCS:",
        "    CS[6, row] = 1.0 if fin else 0.0",
        "elif fin:",
        "    fin = isfinite(f0) and isfinite(f1) and isfinite(f2)",
        "if not fin:",
        "    nonfin += 1",
    ]
    lines.append("bad = False")
    for j in J:
        lines += [
            f"e = abs(qref[i, {j}] - q{j})",
            f"if e > em{j} or em{j} != em{j}:  # np.fmax: NaN only if every sample is",
            f"    em{j} = e",
            "if not (e <= tol):",
            "    bad = True",
            f"if q{j} > hi{j} or q{j} < lo{j}:",
            f"    ns{j} += 1",
        ]
    lines += ["if bad and first < 0:", "    first = i"]
    for c in range(3):
        t, u = f"t{k + c}", f"u{k + c}"
        lines += [
            "if limits:",
            f"    if abs({t} - {u}) > 1e-9 * (abs({u}) + 1.0):",
            f"        nf{c} += 1",
            f"elif f{c} > pu{c} or f{c} < -pl{c}:",
            f"    nf{c} += 1",
        ]
    return ["    " * ind + s for s in lines]


# B rollouts b0..b1-1 of one call each (the environments' step, backhoe.env): rollout b from
# the angles Q0[b], rates QD0[b] and resume state X[b] at sample I0[b], k steps under U[b] held;
# RAN[b] the sample it stopped before (I0[b] + k + 1 when it ran through)
_RUN_ENVS = """
@_jit
def run_envs(a, {outs}, Q0, QD0, U, X, I0, RAN, b0, b1, k):
    for b in range(b0, b1):
        RAN[b] = loop(a, {rows}, Q0[b], QD0[b], U[b], X[b], I0[b], I0[b] + k + 1, True)
    return b1 - b0
"""


# the cylinder forces of samples 0..ran-1 after the loop, as the loop computes them at stage 1:
# w = u / ds at the kept cosines and sines CS[:6], clipped at the relief capacities; a sample
# with a non-finite force and every other output finite (CS[6]) counts as non-finite
_FORCES = """
@_jit
def forces(CS, CMD, F, ST, geo, push, pull, limits, ran):
    pu0, pu1, pu2 = push[0], push[1], push[2]
    pl0, pl1, pl2 = pull[0], pull[1], pull[2]
    more = 0
    for i in range(ran):
        ds0, ds1, ds2 = arms_cs(CS[0, i], CS[1, i], CS[2, i], CS[3, i], CS[4, i], CS[5, i], geo)
        w0 = CMD[i, {k}] / ds0
        w1 = CMD[i, {k} + 1] / ds1
        w2 = CMD[i, {k} + 2] / ds2
        if limits and (w0 > pu0 or w0 < -pl0):
            w0 = min(max(w0, -pl0), pu0)
        if limits and (w1 > pu1 or w1 < -pl1):
            w1 = min(max(w1, -pl1), pu1)
        if limits and (w2 > pu2 or w2 < -pl2):
            w2 = min(max(w2, -pl2), pu2)
        F[i, 0], F[i, 1], F[i, 2] = w0, w1, w2
        if CS[6, i] != 0.0 and not (isfinite(w0) and isfinite(w1) and isfinite(w2)):
            more += 1
    ST[{nonfinite}] += more
"""


# qdd = M^-1 e for 3 joints: the cofactors c_ij of A (= M), (M^-1)_ij = c_ji / det
_CRAMER3 = """
c00 = A11 * A22 - A12 * A21
c01 = A12 * A20 - A10 * A22
c02 = A10 * A21 - A11 * A20
c10 = A02 * A21 - A01 * A22
c11 = A00 * A22 - A02 * A20
c12 = A01 * A20 - A00 * A21
c20 = A01 * A12 - A02 * A11
c21 = A02 * A10 - A00 * A12
c22 = A00 * A11 - A01 * A10
idet = 1.0 / (A00 * c00 + A01 * c01 + A02 * c02)
{a0} = (c00 * e0 + c10 * e1 + c20 * e2) * idet
{a1} = (c01 * e0 + c11 * e1 + c21 * e2) * idet
{a2} = (c02 * e0 + c12 * e1 + c22 * e2) * idet
"""


def _payload_lines(ind: int, grown: str, mobilised: str) -> list[str]:
    """The payload's update at the end of a step (capped at the capacity, emptied linearly over
    a dump segment) and the mobilisation's."""
    lines = [
        f"new = min({grown}, capacity)",
        "if isfinite(DF[i + 1]):  # a dump segment empties the bucket linearly",
        "    if not isfinite(DF[i]):",
        "        dumped = pay  # the payload as the segment starts",
        "    new = dumped * DF[i + 1]",
        "pay = new",
        mobilised,
    ]
    return ["    " * ind + s for s in lines]


def _module_source(plant, model, unit, on_disk: bool) -> str:
    """The generated module: closed forms of the plant (dyn_plant), of the controller's model
    (dyn_model, grav_model; the plant's when `model` is None) and, with soil, of the unit
    payload (dyn_unit), and the loop ``run(a: KernelArgs, out: KernelOut) -> steps run`` (law 0
    computed torque, 1 PD with gravity compensation), with ``run_envs`` stepping many rollouts
    a few samples each under held commands (law 2 torques, 3 cylinder forces), resumable."""
    parts = [
        '"""Generated by backhoe.sim.kernel.codegen for one machine; do not edit."""',
        "from math import cos, isfinite, pi, sin, sqrt, tanh\n\n"
        "import numpy as np\n"
        "from numba import njit\n\n"
        "from backhoe.sim.kernel.arms import moment_arms_cs as arms_cs\n"
        "from backhoe.sim.kernel.soil import soil_on_tip_cs, tip_force_torques_cs\n\n"
        # fastmath without its no-NaN/no-Inf assumptions: the loop tests isfinite
        f"_jit = njit(cache={on_disk}, error_model='numpy', nogil=True, fastmath={_flags(_FASTMATH)}, _nrt=False)\n"
        # sincos never with reassoc, which would fold its two-term pi/2 (its flags survive inlining)
        f"_sjit = njit(cache={on_disk}, error_model='numpy', nogil=True, "
        f"fastmath={_flags(tracing.FASTMATH)}, _nrt=False)",
    ]
    if model is None:
        parts += _closed_forms(plant, "dyn_plant", "grav_model")
        parts.append("dyn_model = dyn_plant\ndyn_model_cs = dyn_plant_cs")
    else:
        parts += _closed_forms(plant, "dyn_plant", None)
        parts += _closed_forms(model, "dyn_model", "grav_model")
    if unit is not None:
        parts += _unit_forms(unit)
    same_offsets = [np.array_equal(m.theta_offset, plant.theta_offset) for m in (model, unit)
                    if m is not None]  # fmt: skip
    model_cs = model is None or same_offsets[0]
    unit_cs = unit is None or same_offsets[-1]
    parts.append(tracing.sincos_source("_sjit").strip())
    parts.append(_TURNED.strip())
    zeros = frozenset()  # the exact zeros of M shared by the plant and the unit payload
    if plant.n > 3 and TRACED.get(plant.n, True):
        src = {name: next(p for p in parts if f"def {name}_cs(" in p)
               for name in ("dyn_plant", "dyn_unit") if name == "dyn_plant" or unit is not None}  # fmt: skip
        zeros = frozenset.intersection(*(_zeros_of(x, plant.n) for x in src.values()))
    parts.append(_kernel_source(plant.n, unit is not None, model_cs, unit_cs, zeros))
    return "\n\n\n".join(parts) + "\n"


def zero_entries(machine) -> frozenset:
    """The (row, column) entries of M that the kernel's closed forms for `machine` return as
    the literal 0.0 (the traced recursion, used beyond 3 joints, prunes exact zeros: the 4-DOF
    presets' swing row and column); none for 3 joints (the adjugate reads them all)."""
    n = machine.n
    if n == 3 or not TRACED.get(n, True):
        return frozenset()
    return _zeros_of("\n".join(tracing.closed_form_lines(machine, "m_cs", "dynamics")), n)


def _zeros_of(src: str, n: int) -> frozenset:
    """zero_entries from the source of a closed-form function (its last line returns the tuple
    M row-major, C qd + G); none if that line is not one tuple."""
    ret = src.rstrip().splitlines()[-1].strip() if src else ""
    if not (ret.startswith("return (") and ret.endswith(")")):
        return frozenset()
    items = [x.strip() for x in ret[len("return (") : -1].split(",")]
    return frozenset((i // n, i % n) for i in range(n * n) if i < len(items) and items[i] == "0.0")


#: LLVM's fast-math flags the torque kernel is compiled with: contraction into fused
#: multiply-adds, reassociation, reciprocals, no signed zeros (about 15 % faster; results move
#: by rounding, 1e-16 rad over a cycle). Reassociation costs reproducibility: numba links a
#: copy of every callee (dyn_*_cs, turned, loop, the soil) into each caller's module and
#: optimises it again there, the process runs whichever copy it loaded first (the callees' own
#: after a fresh compile, the entry's after a cache load), and reassociation is not idempotent,
#: so a kernel compiled in the process gives other numbers (1e-16, amplified by chaotic runs)
#: than the same kernel loaded from numba's cache. Without "reassoc" the two agree bit for bit
#: (tests/sim/test_kernel.py), but the kernel is 10-15 % slower, soil runs about 30 %
#: (benchmarks/SIMULATE.md, 2026-12-18, determinism)
_FASTMATH = {"contract", "reassoc", "arcp", "nsz"}


def _flags(flags) -> str:
    """A set literal of fast-math flags in sorted order (the generated source is the same in
    every process, whatever PYTHONHASHSEED)."""
    return "{" + ", ".join(repr(f) for f in sorted(flags)) + "}"


# (cos, sin) of a + d from c = cos a, s = sin a and d: two terms of the angle sum with the
# Taylor series of cos d and sin d (truncation below 1e-21 for |d| < 0.05 rad), about a third of
# a libm sin and cos; sincos of the angle a + d itself for larger d. The stages of a step turn the angles
# by h/2 qd or h qd, which is small at the usual steps.
_TURNED = """
@_jit
def turned(c, s, d, x):
    d2 = d * d
    if d2 < 6e-5:  # |d| < 0.0077 rad: fewer terms, truncation below 2e-17 of sin d, 4e-22 of cos d
        sd = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0))
        cd = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0))
        return c * cd - s * sd, s * cd + c * sd
    if abs(d) < 0.05:
        sd = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0 * (1.0 - d2 / 72.0))))
        cd = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0 * (1.0 - d2 / 56.0 * (
            1.0 - d2 / 90.0))))
        return c * cd - s * sd, s * cd + c * sd
    s, c = sincos(x)
    return c, s
"""


@dataclass(frozen=True)
class Build:
    """A compiled kernel and where it came from: `source_hit` is true when the generated module
    was read from the disk cache (no symbolic work); after a first call, `compiled_hit` is true
    when numba loaded the machine code from its cache instead of compiling."""

    kernel: object
    key: str
    source_hit: bool
    path: str | None
    envs: object = None  # run_envs: B rollouts of a few samples each (backhoe.env's step)

    @property
    def compiled_hit(self) -> bool:
        return sum(self.kernel.stats.cache_hits.values()) > 0

    @property
    def compiled(self) -> bool:
        return sum(self.kernel.stats.cache_misses.values()) > 0

    def compiled_on_disk(self) -> bool:
        """Whether numba's cache holds this kernel (its index file next to the module, or below
        NUMBA_CACHE_DIR when that is set: numba then writes there)."""
        if self.path is None:
            return False
        p = Path(self.path)
        index = f"{p.stem}.run-*.nbi"
        if any((p.parent / "__pycache__").glob(index)):
            return True
        moved = numba.config.CACHE_DIR if numba is not None else ""
        return bool(moved) and any(Path(moved).rglob(index))


def build(machine, model=None, unit=None) -> Build:
    """The kernel for the plant `machine`, the controller's `model` (None: the plant itself) and,
    with soil, the plant with a unit point mass at the payload's centre (`unit`). The last few
    (machine, model, unit) objects are remembered by identity (their numbers are read-only):
    hashing their parameters costs about 0.5 ms a call."""
    ids = (id(machine), id(model), id(unit))
    hit = _RECENT.get(ids)
    if hit is not None:
        return hit[1]
    b = _build(machine, model, unit)
    _RECENT[ids] = ((machine, model, unit), b)  # the objects kept alive: their ids stay theirs
    while len(_RECENT) > 16:
        del _RECENT[next(iter(_RECENT))]
    return b


_RECENT: dict = {}


def _build(machine, model, unit) -> Build:
    parts = [machine.n, unit is not None, machine.parameter_key()]
    parts += [b"" if model is None else model.parameter_key()]
    parts += [b"" if unit is None else unit.parameter_key()]
    key = cache.key("kernel", *parts, *_DEPENDS)
    if key not in _BUILDS:
        mod, hit = cache.load_module(
            "kernel",
            f"k_{key}",
            functools.partial(_module_source, machine, model, unit),
            ("run", "run_envs"),
        )
        b = Build(kernel=mod.run, key=key, source_hit=hit, path=getattr(mod, "__file__", None),
                  envs=mod.run_envs)  # fmt: skip
        if b.path is None:
            cache.notice("compiling the simulation kernel in memory (the cache folder "
                         f"{cache.cache_dir()} is not writable)")  # fmt: skip
        elif not b.compiled_on_disk():
            cache.notice(f"compiling the simulation kernel for this {machine.n}-DOF machine "
                         "(first run; later runs load it from the cache)")  # fmt: skip
        _BUILDS[key] = b
    return _BUILDS[key]


_BUILDS: dict[str, Build] = {}


def run_fast(machine, model, ref, q0, qd0, law, kp, kd, force_limits, end_stops, stop_k, stop_c, lo, hi, loads=None, soil=None, out=None, euler=False, tol=np.inf, keep=None, cs=None):  # fmt: skip
    """The compiled RK4 loop (semi-implicit Euler with `euler`) for one rollout.

    loads : (N, 3, 2) or None
        The cycle's constant tip force [N] in the digging plane at each step's start, middle and
        end (Runge-Kutta stages 1, 2-3, 4).
    soil : dict or None
        P (soil_parameters), px, py (the terrain's polyline [m]), capacity [m^3], density
        [kg/m^3], unit (the machine with a unit point mass at the payload's centre of mass),
        dump (N,) (the payload's fraction left at the samples of a dump segment, NaN elsewhere).

    out : tuple of arrays or None
        (Q, QD, QDD, TAU, CMD, F, FS, PV, ST) to fill (C-contiguous, the shapes below; an
        output not kept has one row); default new.
    tol : float
        The tracking tolerance [rad] of the outcome statistics ST.
    keep : (8,) ints or None
        1 to record each of RECORDED at every sample, 0 to write it over in its one row;
        None keeps all.
    cs : (7, N) array or None
        With the cylinder forces and the commands kept: room for the cosines and sines of the
        three cylinder joints' angles at each sample (and whether its other outputs are
        finite), from which the forces are computed after the loop (bit for bit the loop's,
        about 0.2 ms less per paper-dig run); None computes them in it.

    Returns (N run, Q, QD, QDD, TAU, CMD, F (N, 3) cylinder forces, FS (N, 2) tip force in the
    digging plane, PV (N,) payload volume, ST (stats_layout) outcome statistics).
    """
    same = model is machine or model.parameter_key() == machine.parameter_key()
    kernel = build(machine, None if same else model, None if soil is None else soil["unit"]).kernel
    N, n = ref.q.shape
    if out is None:
        out = (
            *(np.zeros((N, n)) for _ in range(5)),
            np.zeros((N, 3)),
            np.zeros((N, 2)),
            np.zeros(N),
            np.zeros(stats_layout(n)["size"]),
        )
    out = KernelOut(*out)
    args = kernel_args(machine, same, ref, q0, qd0, law, kp, kd, force_limits, end_stops, stop_k,
                       stop_c, lo, hi, loads, soil, euler, tol, keep, cs)  # fmt: skip
    ran = kernel(args, out)
    return (ran, *out)


def kernel_args(machine, same, ref, q0, qd0, law, kp, kd, force_limits, end_stops, stop_k, stop_c, lo, hi, loads=None, soil=None, euler=False, tol=np.inf, keep=None, cs=None):  # fmt: skip
    """The kernel's inputs (KernelArgs) of one rollout: run_fast's arguments, `same` whether
    the controller's model is the plant."""
    hyd = machine.hydraulics
    n = ref.q.shape[1]
    keep = np.ones(len(RECORDED), np.int64) if keep is None else np.asarray(keep, np.int64)
    if soil is None:
        soil = dict(P=np.zeros(kernel_soil._SIZE), px=np.zeros(1), py=np.zeros(1),
                    capacity=0.0, density=0.0)  # fmt: skip
    f = np.asarray
    geo, arm_min, arm_slope, push, pull = by_identity(_CYLINDERS, (machine,), None, lambda: (
        arms.geometry(machine), arms.arm_min(machine), arms.arm_slope(machine),
        np.array([c.push_capacity for c in hyd.cylinders]),
        np.array([c.pull_capacity for c in hyd.cylinders])))  # fmt: skip
    args = KernelArgs(
        same=same, euler=bool(euler), q_0=np.array(q0, float), qd_0=np.array(qd0, float), T=ref.t, qref=ref.q,
        qdref=ref.qd, qddref=ref.qdd, kp=f(kp, float), kd=f(kd, float),
        law=0 if law == "computed-torque" else 1, off=f(machine.theta_offset, float),
        g=f(machine.gravity, float), geo=geo, arm_min=arm_min,
        arm_slope=arm_slope, push=push, pull=pull,
        limits=bool(force_limits), stops=bool(end_stops), lo=f(lo, float), hi=f(hi, float),
        sk=f(stop_k, float), sc=f(stop_c, float), visc=f(machine.friction_viscous, float),
        coul=f(machine.friction_coulomb, float), eps=1e-3, la=f(machine.a[n - 3:], float),
        loads=loads is not None,
        FL=np.zeros((1, 3, 2)) if loads is None else np.ascontiguousarray(loads, dtype=float),
        P=soil["P"], px=soil["px"], py=soil["py"], capacity=float(soil["capacity"]),
        density=float(soil["density"]), pay_0=0.0,
        DF=np.ascontiguousarray(soil.get("dump", np.full(1, np.nan)), dtype=float),
        tol=float(tol), keep=keep, late=cs is not None, CS=_NO_CS if cs is None else cs,
    )  # fmt: skip
    return args


_CYLINDERS: dict = {}  # the kernel's cylinder numbers by machine
_NO_CS = np.zeros((7, 1))  # CS without late forces (never written)


# --------------------------------------------------------------------------------------------
# the hydraulic kernel (backhoe.sim.kernel.hydraulic) with the machine's closed forms
# --------------------------------------------------------------------------------------------

# rigid_{name}(q, v, g, M, b): M and C qd + G of the closed forms dyn_{name} into arrays
_HYD_RIGID = """
@_jit
def rigid_{name}(q, v, g, M, b):
    o = dyn_{name}(q[0], q[1], q[2], v[0], v[1], v[2], g[0], g[1], g[2])
    for r in range(3):
        b[r] = o[9 + r]
        for c in range(3):
            M[r, c] = o[3 * r + c]
"""

_HYD_CALLS = """
@_jit
def run_hyd(a, out, ws, i0, i1):
    return hydraulic_loop(a, out, ws, i0, i1)


@_jit
def evaluate_hyd(y, xc, dy, aux, Jm, cols, jac, a, ws):
    evaluate(y, xc, dy, aux, Jm, cols, jac, a, ws)
"""


def _hydraulic_source(plant, unit, on_disk: bool) -> str:
    """The generated hydraulic module: the plant's (and the unit payload's) closed forms as
    rigid_plant and rigid_unit, the body of backhoe.sim.kernel.hydraulic, and its entries."""
    consts = ", ".join(hydraulic.constant_names())
    parts = [
        '"""Generated by backhoe.sim.kernel.codegen for one machine (hydraulic); do not edit."""',
        "import math\nfrom math import cos, sin\n\n"
        "import numpy as np\n"
        "from numba import njit\n"
        "from numba.extending import register_jitable as jitable\n\n"
        "from backhoe.sim.kernel.arms import cylinder_state\n"
        "from backhoe.sim.kernel.hydraulic import (" + consts + ")\n"
        "from backhoe.sim.kernel.soil import soil_on_tip, tip_force_torques\n\n"
        # no reference counting: the kernel allocates nothing, and counting every array it
        # reads from its records cost more than the physics (3 us per right-hand side)
        f"_jit = njit(cache={on_disk}, error_model='numpy', nogil=True, _nrt=False)",
    ]
    parts += _closed_forms(plant, "dyn_plant", None)
    parts += _closed_forms(unit if unit is not None else plant, "dyn_unit", None)
    parts += [_HYD_RIGID.format(name="plant"), _HYD_RIGID.format(name="unit")]
    parts += [hydraulic.body_source(), _HYD_CALLS]
    return "\n\n\n".join(parts) + "\n"


def build_hydraulic(machine, unit=None):
    """The generated module with the hydraulic kernel's two entry points (run_hyd: samples of
    the fixed-step loop; evaluate_hyd: the right-hand side and its Jacobian, for Radau) for the
    3-joint plant `machine` and, with soil, its unit payload `unit`: each entry is compiled on
    its own (about 15 s), so there are no more than needed."""
    parts = [machine.n, unit is not None, machine.parameter_key()]
    parts += [b"" if unit is None else unit.parameter_key()]
    key = cache.key("hydkernel", *parts, *_DEPENDS)
    if key not in _HYD_BUILDS:
        mod, hit = cache.load_module(
            "kernel", f"h_{key}", functools.partial(_hydraulic_source, machine, unit),
            ("run_hyd", "evaluate_hyd"),
        )  # fmt: skip
        if not hit:
            cache.notice("compiling the hydraulic simulation kernel (first run; later runs "
                         "load it from the cache)")  # fmt: skip
        _HYD_BUILDS[key] = mod
    return _HYD_BUILDS[key]


_HYD_BUILDS: dict[str, object] = {}
