"""Interleaving L rollouts in one thread ("lanes"): the experiment of issue 14's fourth round.

One rollout is a dependency chain (each Runge-Kutta stage needs the last one's qdd), so the
question is whether a core overlaps L independent chains when the kernel advances L rollouts in
the same loop iteration. The L-lane loop is made from the generated one-rollout loop
(codegen's ``run(a, out)``) by a transformation of its syntax tree: every statement that touches
a rollout's state is emitted once per lane with lane-suffixed names (``q0`` -> ``q0_l1``), one
after the other; a statement of the batch's shared inputs only (the step, a flag such as
``law``) once, and a branch on such a flag stays one branch around the interleaved lanes; a
branch on a rollout's state (limits, end-stops) is emitted whole per lane. ``--fuse`` also
interleaves the closed forms' own lines (one call of ``dyn_plant_cs_x{L}`` for all lanes).
The loop stops at the first sample where any lane's state is non-finite.

The script captures the kernel's inputs of B paper-dig rollouts from ``backhoe.simulate``,
checks each lane's outputs against the one-rollout kernel bit for bit, and prints kernel
thread-CPU ns per rollout-step (best of --repeats, in alternating rounds) and the compile
times. Run by hand: it is not a test and asserts nothing.

    python benchmarks/bench_lanes.py [--integrator rk4] [--record outcomes] [--lanes 2 4] [--fuse]
"""

from __future__ import annotations

import argparse
import ast
import copy
import os
import time
import types

import numpy as np

import backhoe
from backhoe.sim.kernel import codegen

#: the fields of the kernel's inputs (codegen.KernelArgs) that differ between the rollouts of a
#: batch; every other input is the batch's and is read from lane 0's record
PER_LANE = ("q_0", "qd_0", "kp", "kd")


def fused_source(function: str, lanes: int) -> str:
    """``{name}_x{lanes}`` from the source of a straight-line function ``name``: its lines once
    per lane (the arguments lane after lane), returning the tuple of the lanes' results."""
    fn = ast.parse(function).body[0]
    local = _locals(fn) | {x.arg for x in fn.args.args}
    em = _Emit(local, lanes, set())
    body = em.block(fn.body, top=True)
    fn.args.args = [ast.arg(arg=f"{x.arg}_l{j}") for j in range(lanes) for x in fn.args.args]
    fn.name, fn.body = f"{fn.name}_x{lanes}", body
    return ast.unparse(ast.fix_missing_locations(fn))


def lane_source(kernel: str, lanes: int, name: str = "run_lanes", fused=()) -> str:
    """The source of ``name(a, al_l0, .., out_l0, ..)`` -> (steps run per lane,) from the
    source of the one-rollout loop ``run(a, out)`` (codegen's kernel: a decorated function
    whose state lives in local scalars): `a` holds the batch's shared inputs, ``al_l{l}`` lane
    l's inputs (only the PER_LANE fields are read from it) and ``out_l{l}`` its outputs."""
    fn = ast.parse(kernel).body[0]
    if not isinstance(fn, ast.FunctionDef) or [x.arg for x in fn.args.args] != ["a", "out"]:
        raise ValueError("lane_source expects the kernel `run(a, out)`")
    _Split().visit(fn)
    local = _locals(fn)
    varying = _varying(fn.body, local)
    taken = {n.id for n in ast.walk(fn) if isinstance(n, ast.Name)}
    for x in varying:
        if any(f"{x}_l{j}" in taken for j in range(lanes)):
            raise ValueError(f"lane_source: the lane name of {x!r} is taken")
    body = _Emit(varying, lanes, set(fused)).block(fn.body, top=True)
    args = ["a"] + [f"al_l{j}" for j in range(lanes)] + [f"out_l{j}" for j in range(lanes)]
    fn.name, fn.body = name, body
    fn.args.args = [ast.arg(arg=x) for x in args]
    return ast.unparse(ast.fix_missing_locations(fn))


class _Split(ast.NodeTransformer):
    """a.<per-lane field> -> al.<field>, so that `al` (with `out`) seeds the lanes' names."""

    def visit_Attribute(self, node):
        self.generic_visit(node)
        if isinstance(node.value, ast.Name) and node.value.id == "a" and node.attr in PER_LANE:
            node.value = ast.Name(id="al", ctx=ast.Load())
        return node


def _locals(fn) -> set[str]:
    stored = {
        n.id for n in ast.walk(fn) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)
    }
    return stored | {"a", "al", "out"}


def _names(node) -> set[str]:
    return {n.id for n in ast.walk(node) if isinstance(n, ast.Name)}


def _stored(node) -> set[str]:
    return {
        n.id for n in ast.walk(node) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)
    }


def _varying(body, local) -> set[str]:
    """The local names whose value differs between lanes: those stored by a statement that reads
    a varying name or runs under a branch on one, to a fixed point (the loop carries state)."""
    varying = {"al", "out"}

    def walk(stmts, under):
        grew = False
        for s in stmts:
            if isinstance(s, ast.If | ast.While):
                inner = under or bool(_names(s.test) & varying)
                grew |= walk(s.body, inner) | walk(s.orelse, inner)
            elif isinstance(s, ast.For):
                inner = under or bool(_names(s.iter) & varying)
                new = _stored(s.target) - varying if inner else set()
                varying.update(new)
                grew |= bool(new) | walk(s.body, inner)
            elif under or _names(s) & varying:
                new = (_stored(s) & local) - varying
                varying.update(new)
                grew |= bool(new)
        return grew

    while walk(body, False):
        pass
    return varying


class _Lane(ast.NodeTransformer):
    """Lane l's copy of a statement: the varying names suffixed, `break` -> lanes_stop = True."""

    def __init__(self, varying, lane):
        self.varying, self.lane = varying, lane

    def visit_Name(self, node):
        if node.id in self.varying:
            node.id = f"{node.id}_l{self.lane}"
        return node

    def visit_Break(self, node):
        return ast.parse("lanes_stop = True").body[0]

    def visit_Continue(self, node):
        raise ValueError("lane_source: `continue` under a branch on a rollout's state")

    def visit_Return(self, node):
        raise ValueError("lane_source: `return` under a branch on a rollout's state")


class _Emit:
    def __init__(self, varying, lanes, fused):
        self.varying, self.lanes, self.fused = varying, lanes, fused

    def fuse(self, s):
        """One call of the lanes' fused function for `t = f(..)` with f fused, else None."""
        if not (
            isinstance(s, ast.Assign)
            and isinstance(s.value, ast.Call)
            and isinstance(s.value.func, ast.Name)
            and s.value.func.id in self.fused
        ):
            return None
        copies = self.per_lane(s)
        call = ast.Call(
            ast.Name(f"{s.value.func.id}_x{self.lanes}", ast.Load()),
            [a for c in copies for a in c.value.args],
            [],
        )
        targets = ast.Tuple([c.targets[0] for c in copies], ast.Store())
        return ast.Assign([targets], call)

    def per_lane(self, s):
        return [_Lane(self.varying, j).visit(copy.deepcopy(s)) for j in range(self.lanes)]

    def block(self, stmts, top=False):
        out = []
        for s in stmts:
            if isinstance(s, ast.Return) and top:
                value = ast.Tuple([_Lane(self.varying, j).visit(copy.deepcopy(s.value))
                                   for j in range(self.lanes)], ast.Load())  # fmt: skip
                out.append(ast.Return(value))
            elif isinstance(s, ast.If) and not (_names(s.test) & self.varying):
                out.append(ast.If(s.test, self.block(s.body), self.block(s.orelse) or []))
            elif isinstance(s, ast.For) and not (_names(s.iter) & self.varying):
                stop = ast.parse("lanes_stop = False").body[0]
                out += [stop, ast.For(s.target, s.iter, self.block(s.body), s.orelse)]
            elif not (_names(s) & self.varying):
                out.append(s)
            elif (f := self.fuse(s)) is not None:
                out.append(f)
            else:
                out += self.per_lane(s)
                if any(isinstance(x, ast.Break) for x in ast.walk(s)):
                    out.append(ast.parse("if lanes_stop:\n    break").body[0])
        return out


# --------------------------------------------------------------------------------------------
# the measurement
# --------------------------------------------------------------------------------------------


def _capture(machine, B, integrator, record):
    """The kernel inputs and outputs (a, out) of B paper-dig rollouts with random gains."""
    rng = np.random.default_rng(0)
    w, z = rng.uniform(5, 15, (B, machine.n)), rng.uniform(0.7, 1.2, (B, machine.n))
    got, real = [], codegen.build

    def build(*x):
        b = real(*x)
        return types.SimpleNamespace(kernel=lambda a, out: got.append((a, out)) or b.kernel(a, out))

    codegen.build = build
    try:
        backhoe.simulate(machine, "paper-dig", dt=1e-3, integrator=integrator, cycle_loads=False,
                         fast=True, gains={"kp": w**2, "kd": 2 * z * w}, record=record)  # fmt: skip
    finally:
        codegen.build = real
    return got


def _function(src, name):
    i = src.index(f"def {name}(")
    return src[i : src.index("\n\n\n", i)]


def _module(machine, lanes, fuse, inline):
    """The generated module (in memory, not cached) with run_l{L} for each L in `lanes`; with
    `inline`, turned and sincos are inlined by numba (inline="always") in every loop."""
    src = codegen._module_source(machine, None, None, False)
    if inline:
        for deco, name in (("_jit", "turned"), ("_sjit", "sincos")):
            line = next(x for x in src.splitlines() if x.startswith(f"{deco} = njit("))
            src = src.replace(
                line,
                line + "\n" + line.replace(f"{deco} = njit(", f"{deco}_i = njit(inline='always', "),
            )
            src = src.replace(f"@{deco}\ndef {name}(", f"@{deco}_i\ndef {name}(")
    kernel = src[src.index("@_jit\ndef run(a, out):") + len("@_jit\n") :]
    fused = [x for x in ("dyn_plant_cs", "grav_model_cs") if fuse and f"def {x}(" in src]
    extra = []
    for L in lanes:
        extra += ["@_jit\n" + fused_source(_function(src, x), L) for x in fused]
        if fused and "dyn_model_cs = dyn_plant_cs" in src:
            extra.append(f"dyn_model_cs_x{L} = dyn_plant_cs_x{L}")
            fused_here = [*fused, "dyn_model_cs"]
        else:
            fused_here = fused
        extra.append("@_jit\n" + lane_source(kernel, L, f"run_l{L}", fused=fused_here))
    mod = types.ModuleType("backhoe_lanes_experiment")
    exec(compile(src + "\n\n\n" + "\n\n\n".join(extra) + "\n", "<lanes>", "exec"), mod.__dict__)
    return mod


def _fresh(out):
    return codegen.KernelOut(*(x.copy() for x in out))


def _best(fn, repeats):
    best = np.inf
    for _ in range(repeats):
        t0 = time.thread_time()
        fn()
        best = min(best, time.thread_time() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--machine", default="mini-backhoe")
    ap.add_argument("--integrator", default="rk4")
    ap.add_argument("--record", default="outcomes")
    ap.add_argument("--lanes", type=int, nargs="+", default=[2, 4])
    ap.add_argument("--rollouts", type=int, default=8, help="B (a multiple of every L)")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--fuse", action="store_true", help="interleave the closed forms too")
    ap.add_argument("--inline", action="store_true", help="numba inlines turned and sincos")
    args = ap.parse_args()
    m = backhoe.load_machine(args.machine)
    cap = _capture(m, args.rollouts, args.integrator, args.record)
    mod = _module(m, args.lanes, args.fuse, args.inline)
    ref = [(a, _fresh(out)) for a, out in cap]
    N = ref[0][0].qref.shape[0]
    t0 = time.perf_counter()
    for a, out in ref:
        mod.run(a, out)
    print(f"{args.integrator}, record={args.record}, B={len(ref)}, N={N}; compile: one rollout "
          f"{time.perf_counter() - t0:.1f} s", end="")  # fmt: skip
    runs = {1: lambda: [mod.run(a, out) for a, out in ref]}
    for L in args.lanes:
        f = getattr(mod, f"run_l{L}")
        outs = [_fresh(out) for _, out in ref[:L]]
        t0 = time.perf_counter()
        ran = f(ref[0][0], *(a for a, _ in ref[:L]), *outs)
        equal = all(np.array_equal(x, y, equal_nan=True)
                    for o, (_, r) in zip(outs, ref, strict=False) for x, y in zip(o, r, strict=True))  # fmt: skip
        print(f", L={L} {time.perf_counter() - t0:.1f} s (ran {ran}, bit-equal {equal})", end="")
        groups = [ref[g : g + L] for g in range(0, len(ref), L)]
        runs[L] = lambda f=f, groups=groups: [
            f(gr[0][0], *(a for a, _ in gr), *(o for _, o in gr)) for gr in groups
        ]
    print()
    for _ in range(args.rounds):
        for L, fn in runs.items():
            t = _best(fn, args.repeats)
            print(f"  load {os.getloadavg()[0]:.2f}  L={L}: {t / (len(ref) * N) * 1e9:.1f} "
                  "ns per rollout-step (kernel thread CPU)")  # fmt: skip


if __name__ == "__main__":
    main()
