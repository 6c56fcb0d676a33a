"""The batched SIMD kernel (backhoe.sim.kernel.simd) against the one-rollout kernel on the same
inputs: kernel thread-CPU ns per rollout-step, best of --repeats in alternating rounds, and the
largest difference of the outcome statistics and final state over the batch. The inputs are
captured from ``backhoe.simulate`` (B paper-dig rollouts, random gains) as bench_lanes.py does.
Run by hand: it is not a test and asserts nothing.

    python benchmarks/bench_simd.py [--integrator rk4] [--law computed-torque] [--rollouts 64]
"""

from __future__ import annotations

import argparse
import os
import time
import types

import numpy as np

import backhoe
from backhoe.sim.kernel import codegen, simd


def capture(machine, B, integrator, law):
    """The one-rollout kernel's (a, out) of B paper-dig rollouts with random gains."""
    rng = np.random.default_rng(0)
    w, z = rng.uniform(5, 15, (B, machine.n)), rng.uniform(0.7, 1.2, (B, machine.n))
    got, real, simd_min = [], codegen.build, simd.MIN_BATCH
    simd.MIN_BATCH = 10**9

    def build(*x):
        b = real(*x)
        return types.SimpleNamespace(kernel=lambda a, out: got.append((a, out)) or b.kernel(a, out))

    codegen.build = build
    try:
        backhoe.simulate(machine, "paper-dig", dt=1e-3, integrator=integrator, cycle_loads=False,
                         fast=True, gains={"kp": w**2, "kd": 2 * z * w}, record="outcomes",
                         controller=law)  # fmt: skip
    finally:
        codegen.build, simd.MIN_BATCH = real, simd_min
    return got, real(machine).kernel


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--machine", default="mini-backhoe")
    ap.add_argument("--integrator", default="rk4")
    ap.add_argument("--law", default="computed-torque")
    ap.add_argument("--rollouts", type=int, default=64)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--lanes", type=int, help="another simd.LANES (compiled in memory)")
    args = ap.parse_args()
    m = backhoe.load_machine(args.machine)
    cap, kernel = capture(m, args.rollouts, args.integrator, args.law)
    a0 = cap[0][0]
    N = a0.qref.shape[0]
    lanes = [np.array([getattr(a, x) for a, _ in cap]) for x in ("q_0", "qd_0", "kp", "kd")]
    t0 = time.perf_counter()
    if args.lanes:
        simd.LANES = args.lanes
        mod = types.ModuleType("simd_lanes")
        exec(compile(simd.source(m, None, False), "<simd>", "exec"), mod.__dict__)
        run = mod.run_simd
    else:
        run = simd.build(m)
    W = simd.pack(*lanes)
    for w in W:
        run(a0, w, N)
    print(f"{args.integrator}, {args.law}, B={len(cap)}, N={N}; SIMD build/first call "
          f"{time.perf_counter() - t0:.1f} s")  # fmt: skip
    st, fin, bad = simd.unpack(W, len(cap))
    ref_st = np.array([out.ST for _, out in cap])
    ref_q = np.array([np.r_[out.Q[0], out.QD[0]] for _, out in cap])
    span = np.ptp(a0.qref, axis=0).max()
    n = m.n
    print(f"  bad lanes {int(bad.sum())}; max |d em| {np.abs(st[:, :n] - ref_st[:, :n]).max():.2e}"
          f" rad ({np.abs(st[:, :n] - ref_st[:, :n]).max() / span:.1e} of q's range), counts "
          f"equal {np.array_equal(st[:, n:], ref_st[:, n:])}, max |d q, qd| at the end "
          f"{np.abs(fin[:, :2 * n] - ref_q).max():.2e}")  # fmt: skip
    outs = [codegen.KernelOut(*(x.copy() for x in out)) for _, out in cap]
    fns = {
        "one-rollout": lambda: [kernel(a, o) for (a, _), o in zip(cap, outs, strict=True)],
        f"simd L={simd.LANES}": lambda: [run(a0, w, N) for w in simd.pack(*lanes)],
    }
    for _ in range(args.rounds):
        for name, fn in fns.items():
            best = np.inf
            for _ in range(args.repeats):
                t0 = time.thread_time()
                fn()
                best = min(best, time.thread_time() - t0)
            print(f"  load {os.getloadavg()[0]:.2f}  {name}: {best / (len(cap) * N) * 1e9:.1f} ns "
                  "per rollout-step (kernel thread CPU)")  # fmt: skip


if __name__ == "__main__":
    main()
