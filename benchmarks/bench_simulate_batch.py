"""Batched rollouts: rollout-steps per second of one ``backhoe.simulate`` call over B gain sets
on the compiled kernel (one thread per core), with every time series recorded and with
``record="outcomes"`` (the metrics only, which the kernel counts as it runs), for RK4 and
semi-implicit Euler. Best of --repeats; the load average is printed before and after. Run by
hand: it is not a test and asserts nothing.

    python benchmarks/bench_simulate_batch.py [--batches 1 10 100 1000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numba
import numpy as np
from machine_info import cpu_model, usable_cpus

import backhoe


def gains(B, n, seed=0):
    """kp = omega^2, kd = 2 zeta omega with omega ~ U(5, 15) rad/s, zeta ~ U(0.7, 1.2)."""
    rng = np.random.default_rng(seed)
    w, z = rng.uniform(5, 15, (B, n)), rng.uniform(0.7, 1.2, (B, n))
    return {"kp": w**2, "kd": 2 * z * w}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--machine", default="mini-backhoe")
    ap.add_argument("--cycle", default="paper-dig")
    ap.add_argument("--dt", type=float, default=1e-3)
    ap.add_argument("--batches", type=int, nargs="+", default=[1, 10, 100, 1000])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    m = backhoe.load_machine(args.machine)
    print(f"{cpu_model()}, {usable_cpus()} usable CPUs, Python {platform.python_version()}, "
          f"NumPy {np.__version__}, numba {numba.__version__}; best of {args.repeats}; "
          f"load average before {os.getloadavg()[0]:.2f}\n")  # fmt: skip
    print("| integrator | record | B | seconds | rollout-steps/s | success |")
    print("|---|---|---:|---:|---:|---:|")
    for integrator in ("rk4", "semi-implicit-euler"):
        for record in ("all", "outcomes"):
            for B in args.batches:
                kw = dict(dt=args.dt, integrator=integrator, cycle_loads=False, fast=True,
                          gains=gains(B, m.n), record=record)  # fmt: skip
                backhoe.simulate(m, args.cycle, **{**kw, "gains": gains(1, m.n)})  # warm
                best = np.inf
                for _ in range(args.repeats):
                    t0 = time.perf_counter()
                    r = backhoe.simulate(m, args.cycle, **kw)
                    best = min(best, time.perf_counter() - t0)
                steps = B * (r.t.size - 1)
                print(f"| {integrator} | {record} | {B} | {best:.3f} | {steps / best:.3g} | "
                      f"{int(np.sum(r.outcomes.success))}/{B} |")  # fmt: skip
                del r
    print(f"\nload average after {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
