"""Environment throughput: steps per second of backhoe.env.DiggingEnv (one episode) and of
DiggingVectorEnv at B = 1, 16, 256, 4096 (env-steps/s: B times the batch steps), numpy and
compiled rigid-body paths, beside the compiled rollout rate of backhoe.simulate (rollout-steps/s
of one call on the kernel) for scale. Random normalised actions; best of --repeats; the load
average is printed before and after. Run by hand: it is not a test and asserts nothing.

    python benchmarks/bench_env.py [--batches 1 16 256 4096] [--steps 20] [--soil loam]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
from machine_info import cpu_model, usable_cpus

import backhoe
from backhoe.env import DiggingEnv, DiggingVectorEnv


def rate(step, reset, steps, per_step, repeats):
    """Best env-steps/s over `repeats` runs of `steps` steps after a warm-up step."""
    best = 0.0
    for _ in range(repeats):
        reset()
        step()
        t = time.perf_counter()
        for _ in range(steps):
            step()
        best = max(best, steps * per_step / (time.perf_counter() - t))
    return best


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batches", type=int, nargs="+", default=[1, 16, 256, 4096])
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--dt", type=float, default=1e-2)
    ap.add_argument("--soil", default=None, help="soil preset (default: none, the cycle's loads)")
    args = ap.parse_args(argv)
    ground = dict(soil=args.soil, terrain="flat:-0.8" if args.soil else None)
    kw = dict(machine="mini-backhoe", cycle="work-cycle", dt=args.dt, terminate_full=False,
              **ground)  # fmt: skip
    print(f"{cpu_model()}, {usable_cpus()} usable CPUs, Python {platform.python_version()}, "
          f"load {os.getloadavg()[0]:.2f}; dt {args.dt:g} s, soil {args.soil}")  # fmt: skip
    rng = np.random.default_rng(0)
    env = DiggingEnv(**kw)
    a1 = rng.uniform(-0.05, 0.05, 3)
    r = rate(lambda: env.step(a1), lambda: env.reset(seed=0), args.steps, 1, args.repeats)
    print(f"| DiggingEnv | 1 | numpy | {r:,.0f} |")
    for B in args.batches:
        for fast in (False, True):
            vec = DiggingVectorEnv(B, fast=fast, **kw)
            a = rng.uniform(-0.05, 0.05, (B, 3))
            r = rate(lambda vec=vec, a=a: vec.step(a), lambda vec=vec: vec.reset(seed=0),
                     args.steps, B, args.repeats)  # fmt: skip
            print(f"| DiggingVectorEnv | {B} | {'compiled' if fast else 'numpy'} | {r:,.0f} |")
    m = backhoe.load_machine("mini-backhoe")
    backhoe.simulate(m, "work-cycle", dt=args.dt, fast=True, record="outcomes", **ground)
    best = 0.0
    for _ in range(args.repeats):
        t = time.perf_counter()
        res = backhoe.simulate(m, "work-cycle", dt=args.dt, fast=True, record="outcomes", **ground)
        best = max(best, (res.t.size - 1) / (time.perf_counter() - t))
    print(f"| simulate (compiled kernel, computed torque) | 1 rollout | compiled | {best:,.0f} |")
    print(f"load {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
