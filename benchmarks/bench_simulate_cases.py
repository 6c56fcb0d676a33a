"""Wall time of backhoe.simulate end to end (sampling the cycle included) for the cases the
compiled kernel covers, at 1 kHz under computed torque unless stated; best of --repeat runs
after one warm-up run (which compiles), with every time series recorded and with
``record="outcomes"`` (only the outcomes, which the kernel counts as it runs). The hydraulic rows
drive the machine's [circuit] under the valve servo on the ROS2 kernel (``actuation=
"hydraulic"``), which records everything. The load average is printed before and after.
The soil cases cut at the depth where the run succeeds (work-cycle was drawn for the ground at
-0.8 m, docs/simulation.md; Balovnev's larger force needs -0.85 m to stay within 1 deg): at -0.6 m
the cut stalls against the relief pressures and the end-stops, which times a failed run. The
``success`` column says whether each timed run kept its reference and limits.
Run by hand: it is not a test and asserts nothing.

    .venv/bin/python benchmarks/bench_simulate_cases.py [--dt 0.001] [--repeat 5] [--only loam 4-DOF]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
from machine_info import cpu_model, usable_cpus

import backhoe

CASES = [
    ("paper-dig, no load", "mini-backhoe", "paper-dig", dict(cycle_loads=False)),
    ("paper-dig, no load, PD with gravity compensation", "mini-backhoe", "paper-dig",
     dict(cycle_loads=False, controller="pd-gravity")),
    ("paper-dig, no load, semi-implicit Euler", "mini-backhoe", "paper-dig",
     dict(cycle_loads=False, integrator="semi-implicit-euler")),
    ("paper-dig with its constant load", "mini-backhoe", "paper-dig", {}),
    ("work-cycle, no load", "mini-backhoe", "work-cycle", dict(cycle_loads=False)),
    ("work-cycle with its constant loads", "mini-backhoe", "work-cycle", {}),
    ("work-cycle in loam (McKyes), terrain flat:-0.8", "mini-backhoe", "work-cycle",
     dict(soil="loam", terrain="flat:-0.8")),
    ("work-cycle in loam (Balovnev), terrain flat:-0.85", "mini-backhoe", "work-cycle",
     dict(soil="loam", soil_model="balovnev", terrain="flat:-0.85")),
    ("work-cycle-swing (4-DOF), no load", "mini-backhoe-swing", "work-cycle-swing",
     dict(cycle_loads=False)),
    ("work-cycle-swing (4-DOF) in loam (McKyes), terrain flat:-0.8", "mini-backhoe-swing",
     "work-cycle-swing", dict(soil="loam", terrain="flat:-0.8")),
    ("paper-dig, hydraulic circuit (valve servo, ROS2)", "mini-backhoe", "paper-dig",
     dict(actuation="hydraulic", controller="valve-servo", cycle_loads=False)),
    ("work-cycle, hydraulic circuit (valve servo, ROS2)", "mini-backhoe", "work-cycle",
     dict(actuation="hydraulic", controller="valve-servo")),
]  # fmt: skip


def best_of(k, fn):
    """(best wall time [s], best CPU time of this thread [s], the last result) of k calls. The
    CPU time leaves out the time other jobs on a shared machine hold the core."""
    best, cpu = np.inf, np.inf
    for _ in range(k):
        t0, c0 = time.perf_counter(), time.thread_time()
        r = fn()
        best, cpu = min(best, time.perf_counter() - t0), min(cpu, time.thread_time() - c0)
    return best, cpu, r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dt", type=float, default=1e-3)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--only", nargs="*", default=None,
                    help="run only the cases whose label contains one of these strings")  # fmt: skip
    args = ap.parse_args()
    import numba

    print(f"{cpu_model()}, {usable_cpus()} usable CPUs, Python "
          f"{platform.python_version()}, NumPy {np.__version__}, numba {numba.__version__}")  # fmt: skip
    print(f"dt = {args.dt} s, best of {args.repeat} after a warm-up run\n")
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    print("| run | steps | first call [s] | wall time [ms] | us/step | x real time "
          "| x real time (CPU) | outcomes only [ms] | x real time | x real time (CPU) | success |")  # fmt: skip
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    for label, machine_name, cycle, kw in CASES:
        if args.only is not None and not any(x in label for x in args.only):
            continue
        m = backhoe.load_machine(machine_name)
        fast = {} if kw.get("actuation") == "hydraulic" else {"fast": True}
        t0 = time.perf_counter()
        backhoe.simulate(m, cycle, dt=args.dt, **fast, **kw)
        first = time.perf_counter() - t0

        def run(record="all", m=m, cycle=cycle, fast=fast, kw=kw):
            more = {} if record == "all" else {"record": record}
            return backhoe.simulate(m, cycle, dt=args.dt, **fast, **kw, **more)

        best, cpu, r = best_of(args.repeat, run)
        assert np.all(r.outcomes.integration_ok), r.message  # paper-dig with its load fails checks
        lean = "-", "-", "-"
        if fast:
            b, bc, rl = best_of(args.repeat, lambda: run("outcomes"))
            assert rl.success == r.success
            lean = f"{b * 1e3:.1f}", f"{r.t[-1] / b:.0f}", f"{r.t[-1] / bc:.0f}"
        print(f"| {label} | {r.t.size} | {first:.1f} | {best * 1e3:.1f} | "
              f"{best / r.t.size * 1e6:.2f} | {r.t[-1] / best:.0f} | {r.t[-1] / cpu:.0f} | "
              f"{lean[0]} | {lean[1]} | {lean[2]} | {'yes' if r.success else 'no'} |")  # fmt: skip
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
