"""Cost of the simulation kernel's closed forms (M row-major and C qd + G of one state, from
the cosines and sines of the DH angles) in a compiled loop, for the two sources
:func:`backhoe.sim.kernel.codegen._closed_forms` can emit: the traced Newton-Euler recursion
(:func:`backhoe.dynamics.tracing.closed_form_lines`) and SymPy's Lagrange-Euler expressions, and
for the soil runs' unit payload (a 1 kg point mass in the bucket, sim.plant.payload_unit) also
the point mass's J^T J forms (:func:`backhoe.dynamics.point_mass.point_mass_lines`); beyond 3
joints also the sub-chain's forms with the swing's terms (:mod:`backhoe.dynamics.swing`).
Throughput: independent states; latency: each state's angles depend on the last result (as
the RK4 stages do). Best of --repeat, by the wall clock and by this thread's CPU time (which
leaves out the time other jobs hold the core); the load average is printed. Run by hand, asserts
nothing.

    python benchmarks/bench_closed_forms.py [--states 200000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from numba import njit

import backhoe
from backhoe.sim.kernel import codegen
from backhoe.sim.plant import payload_unit

_LOOPS = """
@_jit
def through(C, S, D, g):
    acc = 0.0
    for r in range(C.shape[0]):
        o = dyn_cs({cs}, {ds}, g[0], g[1], g[2])
        acc += o[0] + o[{last}]
    return acc


@_jit
def chain(C, S, D, g):
    acc = 0.0
    for r in range(C.shape[0]):
        e = 1e-30 * acc  # the next state waits for this one's result
        o = dyn_cs({cse}, {ds}, g[0], g[1], g[2])
        acc += o[0] + o[{last}]
    return acc
"""


def module(machine, traced: bool, point: bool = False, decoupled: bool = False):
    n = machine.n
    src = codegen._closed_forms(machine, "dyn", None, traced=traced, point=point,
                                decoupled=decoupled)  # fmt: skip
    cs = ", ".join(f"C[r, {j}], S[r, {j}]" for j in range(n))
    cse = ", ".join(f"C[r, {j}] + e, S[r, {j}]" for j in range(n))
    ds = ", ".join(f"D[r, {j}]" for j in range(n))
    loops = _LOOPS.format(cs=cs, cse=cse, ds=ds, last=n * n + n - 1)
    ns = {"njit": njit, "cos": np.cos, "sin": np.sin}
    head = "from math import cos, sin, sqrt\n"
    head += f"_jit = njit(error_model='numpy', nogil=True, fastmath={codegen._FASTMATH!r})\n"
    exec(head + "\n\n".join(src) + "\n" + loops, ns)  # noqa: S102 - our own generated source
    return ns


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    print("| machine | n | source | throughput [ns/state] | latency [ns/state] | throughput CPU "
          "[ns/state] | latency CPU [ns/state] | compile [s] |")  # fmt: skip
    print("|---|---:|---|---:|---:|---:|---:|---:|")
    rng = np.random.default_rng(0)
    labels = {"traced": "traced Newton-Euler", "sympy": "SymPy Lagrange-Euler",
              "point": "point mass J^T J", "swing": "sub-chain + swing terms",
              "point swing": "point mass sub-chain + swing terms"}  # fmt: skip
    rows = []
    for name in ("mini-backhoe", "mini-backhoe-swing"):
        m = backhoe.load_machine(name)
        rows += [(name, m, src) for src in ("traced", "sympy")]
        if m.n > 3:
            rows.append((name, m, "swing"))
        unit = payload_unit(m)  # the soil runs' payload: a 1 kg point mass in the bucket
        rows += [(f"{name} unit payload", unit, src) for src in ("traced", "sympy", "point")]
        if m.n > 3:
            rows.append((f"{name} unit payload", unit, "point swing"))
    for name, m, source in rows:
        th = rng.uniform(-np.pi, np.pi, (args.states, m.n))
        C, S, D = np.cos(th), np.sin(th), rng.normal(size=th.shape)
        t0 = time.perf_counter()
        ns = module(m, source in ("traced", "swing"), source.startswith("point"),
                    source.endswith("swing"))  # fmt: skip
        ns["through"](C[:2], S[:2], D[:2], m.gravity)
        ns["chain"](C[:2], S[:2], D[:2], m.gravity)
        comp = time.perf_counter() - t0
        best, cpu = {}, {}
        for loop in ("through", "chain"):
            ts, cs = [], []
            for _ in range(args.repeat):
                t0, c0 = time.perf_counter(), time.thread_time()
                ns[loop](C, S, D, m.gravity)
                ts.append(time.perf_counter() - t0)
                cs.append(time.thread_time() - c0)
            best[loop] = min(ts) / args.states * 1e9
            cpu[loop] = min(cs) / args.states * 1e9
        print(f"| {name} | {m.n} | {labels[source]} | {best['through']:.0f} | {best['chain']:.0f} "
              f"| {cpu['through']:.0f} | {cpu['chain']:.0f} | {comp:.1f} |")  # fmt: skip
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
