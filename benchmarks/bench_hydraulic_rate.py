"""The hydraulic circuit's rate on the compiled kernel (issue 14 §2): ``simulate(m, cycle,
actuation="hydraulic", controller="valve-servo")`` at 1 kHz end to end, with every series
recorded and with ``record="outcomes"`` (the kernel counts the outcomes as it runs), best of
--repeats by this thread's CPU time and by wall time, the load average beside each row. Run by
hand (it asserts nothing); for before/after, run it alternately with PYTHONPATH at each tree::

    python benchmarks/bench_hydraulic_rate.py [--repeats 9]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import backhoe
from backhoe.errors import InputError

CASES = (("paper-dig", dict(cycle_loads=False)), ("work-cycle", {}))


def best_of(k, fn):
    wall, cpu = np.inf, np.inf
    for _ in range(k):
        t0, c0 = time.perf_counter(), time.thread_time()
        fn()
        wall, cpu = min(wall, time.perf_counter() - t0), min(cpu, time.thread_time() - c0)
    return wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=9)
    args = ap.parse_args()
    m = backhoe.load_machine("mini-backhoe")
    print(f"backhoe at {os.path.dirname(backhoe.__file__)}")
    print("| cycle | record | steps | wall [ms] | CPU [ms] | x real time (CPU) | us/step (CPU) "
          "| load |\n|---|---|---:|---:|---:|---:|---:|---:|")  # fmt: skip
    for cycle, kw in CASES:
        for record in ("all", "outcomes"):

            def run(cycle=cycle, kw=kw, record=record):
                more = {} if record == "all" else {"record": record}
                return backhoe.simulate(m, cycle, actuation="hydraulic",
                                        controller="valve-servo", **kw, **more)  # fmt: skip

            try:
                r = run()
            except InputError:  # a tree without the lean hydraulic recording
                print(f"| {cycle} | {record} | | (not available) | | | | |")
                continue
            N, T = r.t.size, float(r.t[-1])
            wall, cpu = best_of(args.repeats, run)
            print(f"| {cycle} | {record} | {N} | {wall * 1e3:.1f} | {cpu * 1e3:.1f} | "
                  f"{T / cpu:.0f} | {cpu / N * 1e6:.2f} | {os.getloadavg()[0]:.2f} |")  # fmt: skip


if __name__ == "__main__":
    main()
