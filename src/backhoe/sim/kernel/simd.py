"""A batched kernel for the rigid path: LANES rollouts advanced together through SIMD lanes.

The one-rollout kernel (:mod:`.codegen`) is a chain of dependent scalar operations with calls
and data-dependent branches; here the same step is written for LANES rollouts as loops
``for l in range(LANES):`` whose bodies are the whole stage in scalars with every helper inlined
(the closed forms, the moment arms, the fdlibm sincos, the turn of the angles) and every limit,
end-stop and count written as a branch-free select, so that LLVM's loop vectorizer widens the
loop to vector registers (4 float64 lanes with AVX2). A lane's state lives in one flat work
array ``W[slot * LANES + l]``: constant offsets, so the vectorizer needs no aliasing checks.

Scope: 3 joints, no cycle loads, no soil, no Coulomb friction, computed torque or PD with gravity
compensation, RK4 or semi-implicit Euler, outcomes only (the recorded outputs are the last
sample's). A lane whose state turns non-finite, whose angle leaves the sincos range
(|q + offset| <= 1e5 rad) or whose turn in a stage exceeds the Taylor range (|h qd| < 0.05 rad)
is flagged ``bad`` and rerun by the caller on the one-rollout kernel. Numbers: the same
operations as the one-rollout kernel but compiled without reassociation and in vector order, so
they agree to rounding (tests/sim/test_simd.py states the tolerance).
"""

from __future__ import annotations

import ast
import functools
import inspect

import numpy as np

from backhoe.dynamics import cache, tracing
from backhoe.sim.kernel import arms, codegen

__all__ = ["LANES", "SLOTS", "eligible", "build", "source"]

#: rollouts per vector loop (one ymm register of float64 with AVX2; 8 ran as fast and compiled
#: 15 % slower)
LANES = 4

# the work array's slots per lane (n = 3)
_J = range(3)
SLOTS = (
    [f"q{j}" for j in _J] + [f"v{j}" for j in _J] + [f"kp{j}" for j in _J] + [f"kd{j}" for j in _J]
    + [f"ad{c}" for c in _J] + [f"qa{c}" for c in _J] + [f"f{c}" for c in _J]
    + [f"em{j}" for j in _J] + [f"ns{j}" for j in _J] + [f"nf{c}" for c in _J]
    + ["first", "nonfin", "bad"]
    + [f"a1_{j}" for j in _J] + [f"u{j}" for j in _J] + [f"t{j}" for j in _J]
    + [f"cu{c}" for c in _J] + [f"K{j}" for j in _J] + [f"Z{j}" for j in _J]
)  # fmt: skip
_SLOT = {name: i for i, name in enumerate(SLOTS)}


def eligible(machine, soil, loads, keep) -> bool:
    """Whether a batch may run on this kernel (see the module's scope)."""
    return (
        codegen.available()
        and machine.n == 3
        and soil is None
        and loads is None
        and not any(keep)
        and not np.any(np.asarray(machine.friction_coulomb, float) != 0.0)
    )


# --------------------------------------------------------------------------------------------
# inlining straight-line functions into the lane loop
# --------------------------------------------------------------------------------------------


class _Rename(ast.NodeTransformer):
    def __init__(self, local, params, pfx):
        self.local, self.params, self.pfx = local, params, pfx

    def visit_Name(self, node):
        if node.id in self.params:
            return ast.copy_location(ast.parse(self.params[node.id], mode="eval").body, node)
        if node.id in self.local:
            node.id = self.pfx + node.id
        return node

    def visit_Subscript(self, node):  # geo[r, c] -> geo_r_c (hoisted out of the loop)
        if isinstance(node.value, ast.Name) and node.value.id == "geo":
            r, c = (e.value for e in node.slice.elts)
            return ast.Name(f"geo_{r}_{c}", ast.Load())
        return self.generic_visit(node)


def inline(function: str, args: list[str], pfx: str) -> tuple[list[str], list[str]]:
    """The lines of a straight-line function's body with its locals prefixed by `pfx` and its
    parameters replaced by the expressions `args`, and the names holding its returned tuple."""
    fn = ast.parse(function).body[0]
    params = dict(zip((a.arg for a in fn.args.args), args, strict=True))
    local = {n.id for n in ast.walk(fn) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}
    body, ret = fn.body[:-1], fn.body[-1]
    if not isinstance(ret, ast.Return):
        raise ValueError(f"inline: {fn.name} does not end in a return")
    ren = _Rename(local, params, pfx)
    lines = [ast.unparse(ren.visit(s)) for s in body if not isinstance(s, ast.Expr)]
    elts = ret.value.elts if isinstance(ret.value, ast.Tuple) else [ret.value]
    outs = [f"{pfx}o{k}" for k in range(len(elts))]
    lines += [f"{o} = {ast.unparse(ren.visit(e))}" for o, e in zip(outs, elts, strict=True)]
    return lines, outs


def _sincos_lines(x: str, S: str, C: str, pfx: str) -> list[str]:
    """S, C = sin x, cos x by tracing's fdlibm kernels, branch-free: k by the round-to-nearest
    shifter (ties to even, as round()) and the quadrant by selects; bad when |x| > 1e5."""
    fn = ast.parse(tracing.sincos_source()).body[0]
    keep = [
        s
        for s in fn.body
        if isinstance(s, ast.Assign) and s.targets[0].id in {"r", "z", "s", "hz", "w", "c"}
    ]
    ren = _Rename({"r", "z", "s", "hz", "w", "c", "k", "x"}, {}, pfx)
    lines = [
        f"{pfx}x = {x}",
        f"bad = bad | (not (abs({pfx}x) <= 1e5))",
        f"{pfx}k = ({pfx}x * 6.36619772367581382433e-01 + 6755399441055744.0) - 6755399441055744.0",
    ]
    lines += [ast.unparse(ren.visit(s)) for s in keep]
    p = pfx
    lines += [
        f"{p}i = {p}k - 4.0 * floor({p}k * 0.25)",
        f"{S} = {p}s if {p}i == 0.0 else ({p}c if {p}i == 1.0 else (-{p}s if {p}i == 2.0 else -{p}c))",
        f"{C} = {p}c if {p}i == 0.0 else (-{p}s if {p}i == 1.0 else (-{p}c if {p}i == 2.0 else {p}s))",
    ]  # fmt: skip
    return lines


def _turned_lines(c, s, d, C, S, pfx) -> list[str]:
    """C, S = cos, sin of (a + d) from c, s = cos a, sin a: codegen's turned, the two Taylor
    series chosen by a select; bad beyond |d| < 0.05 (where turned calls sincos)."""
    p = pfx
    return [
        f"{p}d = {d}",
        f"{p}d2 = {p}d * {p}d",
        f"bad = bad | (not (abs({p}d) < 0.05))",
        f"{p}sa = {p}d * (1.0 - {p}d2 / 6.0 * (1.0 - {p}d2 / 20.0))",
        f"{p}ca = 1.0 - {p}d2 / 2.0 * (1.0 - {p}d2 / 12.0 * (1.0 - {p}d2 / 30.0))",
        f"{p}sb = {p}d * (1.0 - {p}d2 / 6.0 * (1.0 - {p}d2 / 20.0 * (1.0 - {p}d2 / 42.0 * (1.0 - {p}d2 / 72.0))))",
        f"{p}cb = 1.0 - {p}d2 / 2.0 * (1.0 - {p}d2 / 12.0 * (1.0 - {p}d2 / 30.0 * (1.0 - {p}d2 / 56.0 * (1.0 - {p}d2 / 90.0))))",
        f"{p}sd = {p}sa if {p}d2 < 6e-5 else {p}sb",
        f"{p}cd = {p}ca if {p}d2 < 6e-5 else {p}cb",
        f"{C} = {c} * {p}cd - {s} * {p}sd",
        f"{S} = {s} * {p}cd + {c} * {p}sd",
    ]  # fmt: skip


# --------------------------------------------------------------------------------------------
# the stages
# --------------------------------------------------------------------------------------------


def _arms(pfx) -> list[str]:
    lines, outs = inline(_ARMS, ["C0", "S0", "C1", "S1", "C2", "S2", "geo"], pfx)
    return lines + [f"ds{c} = {outs[3 + c]}" for c in _J]


def _applied(p: str, first: bool, pfx: str) -> list[str]:
    """t{j} from u{j} after the relief limits at the angles p{j}, as codegen's `applied`: the
    arms always computed, the clip applied where the one-rollout kernel would test it (`may`)."""
    L = [f"t{j} = u{j}" for j in _J]
    if first:
        L += [f"cu{c} = abs(u{c}) * icp{c}" for c in _J]
    may = " | ".join(f"(cu{c} > max(am{c}, ad{c} - sl{c} * abs({p.format(j=c)} - qa{c})))"
                     for c in _J)  # fmt: skip
    L.append(f"may = kF | (not limits) | {may}" if first else f"may = limits & ({may})")
    L += _arms(pfx)
    for c in _J:
        L += [
            f"w{c} = u{c} / ds{c}",
            f"clip{c} = may & limits & ((w{c} > pu{c}) | (w{c} < -pl{c}))",
            f"wc{c} = min(max(w{c}, -pl{c}), pu{c})",
            f"t{c} = wc{c} * ds{c} if clip{c} else u{c}",
        ]
        if first:
            L += [
                f"f{c} = (wc{c} if clip{c} else w{c}) if may else f{c}",
                f"ad{c} = abs(ds{c}) if may else ad{c}",
                f"qa{c} = {p.format(j=c)} if may else qa{c}",
            ]
    return L


def _accel(p: str, v: str, a: str, o: list[str]) -> list[str]:
    """a{j} = qdd at (p{j}, v{j}) under t{j}, from the plant's M, C qd + G in o (codegen's
    accel without loads, soil or Coulomb friction; the end-stops by selects)."""
    L = [f"A{r}{c} = {o[3 * r + c]}" for r in _J for c in _J]
    for j in _J:
        pj, vj = p.format(j=j), v.format(j=j)
        L += [
            f"e{j} = t{j} - visc{j} * {vj}",
            f"e{j} = e{j} - (sk{j} * ({pj} - hi{j}) + sc{j} * {vj}) if stops & ({pj} > hi{j}) else e{j}",
            f"e{j} = e{j} + (sk{j} * (lo{j} - {pj}) - sc{j} * {vj}) if stops & ({pj} < lo{j}) & ({pj} <= hi{j}) else e{j}",
            f"e{j} = e{j} - {o[9 + j]}",
        ]  # fmt: skip
    L += codegen._CRAMER3.format(a0=a.format(j=0), a1=a.format(j=1), a2=a.format(j=2)).split("\n")
    return [x for x in L if x.strip()]


def _stats() -> list[str]:
    """codegen's outcome statistics of the sample, branch-free (the counts as floats)."""
    outs = [f"a1_{j}" for j in _J] + [f"t{j}" for j in _J] + [f"u{j}" for j in _J]
    outs += ["f0", "f1", "f2"]
    fin = " & ".join(f"isfinite({x})" for x in outs)
    L = [f"nonfin = nonfin + (0.0 if ({fin}) else 1.0)", "off_ref = False"]
    for j in _J:
        L += [
            f"e = abs(rq{j} - q{j})",
            f"em{j} = e if (e > em{j}) | (em{j} != em{j}) else em{j}",
            "off_ref = off_ref | (not (e <= tol))",
            f"ns{j} = ns{j} + (1.0 if (q{j} > hi{j}) | (q{j} < lo{j}) else 0.0)",
        ]
    L.append("first = fi if off_ref & (first < 0.0) else first")
    for c in _J:
        L += [
            f"lim{c} = (abs(t{c} - u{c}) > 1e-9 * (abs(u{c}) + 1.0)) if limits else "
            f"((f{c} > pu{c}) | (f{c} < -pl{c}))",
            f"nf{c} = nf{c} + (1.0 if lim{c} else 0.0)",
        ]
    return L


def _load(names) -> list[str]:
    return [f"{x} = W[{_SLOT[x] * LANES} + l]" + (" != 0.0" if x == "bad" else "") for x in names]


def _store(names) -> list[str]:
    return [
        f"W[{_SLOT[x] * LANES} + l] = " + ("1.0 if bad else 0.0" if x == "bad" else x)
        for x in names
    ]


_STAGE1_IN = [*(f"{x}{j}" for x in ("q", "v", "kp", "kd", "ad", "qa", "f", "em", "ns", "nf")
                for j in _J), "first", "nonfin", "bad"]  # fmt: skip


def _stage1(law: str, same: bool, model_forms: dict, plant_cs: str) -> list[str]:
    """The body of stage 1 for lane l: the controller (`law` "ct" or "pd"), the applied torques,
    the plant's qdd, the outcome statistics; the step's trig (K, Z) kept for the later stages."""
    L = _load(_STAGE1_IN)
    fin = " & ".join(f"isfinite({x}{j})" for x in "qv" for j in _J)
    L.append(f"bad = bad | (not ({fin}))")
    for j in _J:
        L += _sincos_lines(f"q{j} + off{j}", f"S{j}", f"C{j}", f"sc{j}_")
    L += [f"K{j}, Z{j} = C{j}, S{j}" for j in _J]
    trig = ["C0", "S0", "C1", "S1", "C2", "S2"]
    rates = ["v0", "v1", "v2", "gx", "gy", "gz"]
    if law == "ct":
        lines, o = inline(model_forms["dyn_model_cs"], trig + rates, "m_")
        L += lines
        L += [f"r{j} = rqdd{j} + kd{j} * (rqd{j} - v{j}) + kp{j} * (rq{j} - q{j})" for j in _J]
        L += [f"u{r} = {o[9 + r]}" + "".join(f" + {o[3 * r + c]} * r{c}" for c in _J) for r in _J]
    else:
        lines, gm = inline(model_forms["grav_model_cs"], trig + ["gx", "gy", "gz"], "g_")
        L += lines
        L += [f"u{j} = kp{j} * (rq{j} - q{j}) + kd{j} * (rqd{j} - v{j}) + {gm[j]}" for j in _J]
    L += _applied("q{j}", True, "ar_")
    if not (same and law == "ct"):
        lines, o = inline(plant_cs, trig + rates, "p_")
        L += lines
    L += _accel("q{j}", "v{j}", "a1_{j}", o)
    L += _stats()
    return L + _store([x for x in SLOTS if x not in ("q0", "q1", "q2", "v0", "v1", "v2")
                       and not x.startswith(("kp", "kd"))])  # fmt: skip


def _rk4(plant_cs: str) -> list[str]:
    """Stages 2-4 and the update of lane l (the command held over the step)."""
    names = [f"{x}{j}" for x in ("q", "v", "a1_", "u", "cu", "K", "Z", "ad", "qa") for j in _J]
    L = _load([*names, "bad"])
    for s, step, vel in ((2, "hh", "v{j}"), (3, "hh", "y2_{j}"), (4, "h", "y3_{j}")):
        for j in _J:
            L += [f"x{j} = q{j} + {step} * {vel.format(j=j)}",
                  f"y{s}_{j} = v{j} + {step} * a{s - 1}_{j}"]  # fmt: skip
        for j in _J:
            L += _turned_lines(f"K{j}", f"Z{j}", f"{step} * {vel.format(j=j)}", f"C{j}", f"S{j}",
                               f"tn{s}{j}_")  # fmt: skip
        L += _applied("x{j}", False, f"ar{s}_")
        lines, o = inline(plant_cs, ["C0", "S0", "C1", "S1", "C2", "S2",
                                     f"y{s}_0", f"y{s}_1", f"y{s}_2", "gx", "gy", "gz"], f"p{s}_")  # fmt: skip
        L += lines
        L += _accel("x{j}", f"y{s}_{{j}}", f"a{s}_{{j}}", o)
    for j in _J:
        L += [f"q{j} = q{j} + h / 6 * (v{j} + 2 * y2_{j} + 2 * y3_{j} + y4_{j})",
              f"v{j} = v{j} + h / 6 * (a1_{j} + 2 * a2_{j} + 2 * a3_{j} + a4_{j})"]  # fmt: skip
    return L + _store(["q0", "q1", "q2", "v0", "v1", "v2", "bad"])


def _euler() -> list[str]:
    L = _load([f"{x}{j}" for x in ("q", "v", "a1_") for j in _J])
    for j in _J:
        L += [f"v{j} = v{j} + h * a1_{j}", f"q{j} = q{j} + h * v{j}"]
    return L + _store(["q0", "q1", "q2", "v0", "v1", "v2"])


def _loop(body: list[str], ind: int) -> list[str]:
    pad = "    " * ind
    return [pad + f"for l in range({LANES}):", *(pad + "    " + x for x in body)]


_ARMS = inspect.getsource(arms.cylinder_state_cs).split("\n", 1)[1].replace("math.", "")


def source(plant, model, on_disk: bool) -> str:
    """The generated module: ``run_simd(a, W, N)`` for the plant `plant` and the controller's
    `model` (None: the plant), `a` a codegen.KernelArgs of the batch's shared inputs."""
    if plant.n != 3:
        raise ValueError("the SIMD kernel is for 3 joints")
    forms = _forms(plant, "dyn_plant", "grav_model" if model is None else None)
    plant_cs = forms["dyn_plant_cs"]
    if model is None:
        mforms = {"dyn_model_cs": plant_cs, "grav_model_cs": forms["grav_model_cs"]}
    else:
        m = _forms(model, "dyn_model", "grav_model")
        mforms = {k: m[k] for k in ("dyn_model_cs", "grav_model_cs")}
    fast = "{" + ", ".join(repr(f) for f in sorted(tracing.FASTMATH)) + "}"
    head = [
        '"""Generated by backhoe.sim.kernel.simd for one machine; do not edit."""',
        "from math import floor, isfinite, sqrt",
        "",
        "from numba import njit",
        "",
        "nan = float('nan')",
        # no reassociation: the sincos shifter and its two-term pi/2 must not be folded
        f"_vjit = njit(cache={on_disk}, error_model='numpy', nogil=True, boundscheck=False, "
        f"fastmath={fast}, _nrt=False)",
        "",
        "",
        "@_vjit",
        "def run_simd(a, W, N):",
    ]
    B = ["    " + x for x in _prologue()]
    B.append("    for i in range(N):")
    step = ["fi = float(i)", "last = i == N - 1", "h = 0.0 if last else T[i + 1] - T[i]"]
    step += ["hh = 0.5 * h"]
    step += [f"rq{j}, rqd{j}, rqdd{j} = qref[i, {j}], qdref[i, {j}], qddref[i, {j}]" for j in _J]
    B += ["        " + x for x in step]
    for k, (law, s) in enumerate((("ct", True), ("ct", False), ("pd", False))):
        test = {0: "if law == 0 and same:", 1: "elif law == 0:", 2: "else:"}[k]
        B.append("        " + test)
        B += _loop(_stage1(law, s, mforms, plant_cs), 3)
    B += ["        if last:", "            break", "        if euler:"]
    B += _loop(_euler(), 3)
    B += ["        else:"]
    B += _loop(_rk4(plant_cs), 3)
    B.append("    return 0")
    return "\n".join(head + B) + "\n"


def _prologue() -> list[str]:
    L = [f"{x} = a.{x}" for x in ("same", "euler", "T", "qref", "qdref", "qddref", "law", "off",
                                  "g", "geo", "arm_min", "arm_slope", "push", "pull", "limits",
                                  "stops", "lo", "hi", "sk", "sc", "visc", "tol", "keep")]  # fmt: skip
    L += ["gx, gy, gz = g[0], g[1], g[2]", "kF = keep[5] != 0"]
    for name, arr in (("off", "off"), ("lo", "lo"), ("hi", "hi"), ("sk", "sk"), ("sc", "sc"),
                      ("visc", "visc"), ("pu", "push"), ("pl", "pull"), ("am", "arm_min"),
                      ("sl", "arm_slope")):  # fmt: skip
        L += [f"{name}{j} = {arr}[{j}]" for j in _J]
    L += [f"icp{c} = 1.0 / min(pu{c}, pl{c})" for c in _J]
    L += [f"geo_{r}_{c} = geo[{r}, {c}]" for r in range(5) for c in range(4)]
    return L


def _forms(machine, dynamics, gravity) -> dict[str, str]:
    """The closed forms' sources (codegen's) by function name."""
    return {
        ast.parse(src).body[0].name: src
        for src in codegen._closed_forms(machine, dynamics, gravity)
    }


_DEPENDS = (cache.file_hash(__file__, arms.__file__, tracing.__file__), *codegen._DEPENDS)


def build(plant, model=None):
    """run_simd for `plant` and the controller's `model` (None: the plant), from the disk cache
    (key: the machines' numbers and every source the module depends on) or compiled."""
    parts = [plant.parameter_key(), b"" if model is None else model.parameter_key()]
    key = cache.key("simd", *parts, *_DEPENDS)
    if key not in _BUILDS:
        mod, hit = cache.load_module(
            "kernel", f"s_{key}", functools.partial(source, plant, model), ("run_simd",)
        )
        if not hit:
            cache.notice("compiling the batched SIMD kernel for this machine (first run; later "
                         "runs load it from the cache)")  # fmt: skip
        _BUILDS[key] = mod.run_simd
    return _BUILDS[key]


_BUILDS: dict = {}


#: the smallest batch run on this kernel (below it, the one-rollout kernel per rollout)
MIN_BATCH = 16


def pack(q0, qd0, kp, kd) -> list[np.ndarray]:
    """The work arrays (len(SLOTS) * LANES,) of B rollouts from their initial angles q0 [rad],
    rates qd0 [rad/s] and gains kp, kd (each (B, 3)), LANES rollouts per array; a last array's
    spare lanes repeat rollout 0."""
    B = len(q0)
    pad = (-B) % LANES
    W = np.zeros((len(SLOTS), B + pad))
    for name, x in (("q", q0), ("v", qd0), ("kp", kp), ("kd", kd), ("qa", q0)):  # qa: ad = 0
        x = np.concatenate([np.asarray(x, float), np.repeat(np.asarray(x, float)[:1], pad, 0)])
        W[[_SLOT[f"{name}{j}"] for j in _J]] = x.T
    W[[_SLOT[f"em{j}"] for j in _J]] = np.nan
    W[_SLOT["first"]] = -1.0
    return [np.ascontiguousarray(W[:, g : g + LANES]).ravel() for g in range(0, B + pad, LANES)]


def unpack(Ws, B: int):
    """(stats (B, 11) as codegen's ST, last (B, 18) the last sample's q, qd, qdd, tau, cmd, f,
    bad (B,) the lanes to rerun on the one-rollout kernel) from the work arrays."""
    W = np.concatenate([w.reshape(len(SLOTS), LANES) for w in Ws], axis=1)[:, :B]
    names = [f"em{j}" for j in _J] + [f"ns{j}" for j in _J] + [f"nf{c}" for c in _J]
    stats = W[[_SLOT[x] for x in [*names, "first", "nonfin"]]].T
    last = W[[_SLOT[f"{x}{j}"] for x in ("q", "v", "a1_", "t", "u", "f") for j in _J]].T
    return stats, last, W[_SLOT["bad"]] != 0.0
