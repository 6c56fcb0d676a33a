"""Speed of the hydraulic simulation (issue 12 §6): work-cycle driven by its circuit.

Run by hand (no assertions on time; it is not a test)::

    python benchmarks/bench_hydraulic.py [--cycle work-cycle] [--repeats 5] [--batches 1 8 32]
        [--steps 0.002 0.001 0.0005 0.00025] [--radau]

Measured in one run, on the compiled kernel (numba), one core unless batched:

1. ``simulate(m, cycle, actuation="hydraulic", controller="valve-servo")`` at dt = 1 ms, end to
   end: the first call (loads or compiles the kernel, samples the cycle) and the best of
   ``--repeats`` later calls (the sampled cycle is kept between calls), with every series
   recorded and with ``record="outcomes"`` (the kernel counts the outcomes); the kernel alone
   (``backhoe.sim.hydraulic.run_hydraulic`` on a prepared run); next to it the same cycle with
   ``actuation="torque"`` (computed torque on the torque kernel), as a cost ratio.
2. The step the stiffness needs: the valve-servo run at each ``--steps`` dt with the controller
   evaluated at both Runge-Kutta stages (``hold=False``): tracking error, peak chamber pressure
   and, with ``--radau``, the largest joint-angle difference from scipy's Radau (rtol 1e-6) on
   the same cycle without its constant segment loads (those load steps open the port reliefs).
3. Batched rollouts: B valve-servo gain sets in one call (one thread per core), rollouts/s.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

import backhoe
from backhoe.sim import hydraulic as hyd


def best(fn, repeats):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def prepared(m, cycle, dt):
    return hyd.prepare_hydraulic(
        m, cycle, "valve-servo", None, dt, None, gains=None, soil_model=None, terrain=None,
        q0=None, qd0=None, duration=None, end_stops=True, hold=True, cycle_loads=True,
        oversample=100, rtol=1e-8, atol=1e-10, tracking_tolerance=np.radians(1.0),
        pressure0=None, force_limits=True,
    )  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--machine", default="mini-backhoe")
    ap.add_argument("--cycle", default="work-cycle")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--batches", type=int, nargs="+", default=[1, 8, 32])
    ap.add_argument("--steps", type=float, nargs="+", default=[0.002, 0.001, 0.0005, 0.00025])
    ap.add_argument("--radau", action="store_true", help="also compare each step with Radau")
    args = ap.parse_args()
    m = backhoe.load_machine(args.machine)
    kw = dict(actuation="hydraulic", controller="valve-servo")
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"backhoe {backhoe.__version__}")  # fmt: skip

    t = time.perf_counter()
    r = backhoe.simulate(m, args.cycle, **kw)
    first = time.perf_counter() - t
    T = float(r.t[-1])
    e2e, r = best(lambda: backhoe.simulate(m, args.cycle, **kw), args.repeats)
    lean, rl = best(lambda: backhoe.simulate(m, args.cycle, record="outcomes", **kw), args.repeats)
    assert rl.success == r.success
    run = prepared(m, args.cycle, 1e-3)
    kern, _ = best(lambda: hyd.run_hydraulic(run), args.repeats)
    backhoe.simulate(m, args.cycle, controller="computed-torque")
    torque, _ = best(lambda: backhoe.simulate(m, args.cycle, controller="computed-torque"),
                     args.repeats)  # fmt: skip
    N = r.t.size
    print("\n## 1. one run at 1 kHz")
    print("| run | time [ms] | real time x | per step [us] |\n|---|---|---|---|")
    print(
        f"| hydraulic, first call | {first * 1e3:.1f} | {T / first:.0f} | {first / N * 1e6:.2f} |"
    )
    print(f"| hydraulic, end to end (best of {args.repeats}) | {e2e * 1e3:.1f} | {T / e2e:.0f} |"
          f" {e2e / N * 1e6:.2f} |")  # fmt: skip
    print(f'| hydraulic, end to end, record="outcomes" (best of {args.repeats}) | '
          f"{lean * 1e3:.1f} | {T / lean:.0f} | {lean / N * 1e6:.2f} |")  # fmt: skip
    print(f"| hydraulic, kernel only | {kern * 1e3:.1f} | {T / kern:.0f} | {kern / N * 1e6:.2f} |")
    print(f"| torque (computed torque), end to end | {torque * 1e3:.1f} | {T / torque:.0f} |"
          f" {torque / N * 1e6:.2f} |")  # fmt: skip
    print(f"\nhydraulic / torque cost: {e2e / torque:.2f}; verdict: {r.verdict}")

    print("\n## 2. the step")
    ref = None
    if args.radau:
        t = time.perf_counter()
        ref = backhoe.simulate(m, args.cycle, integrator="solve_ivp", rtol=1e-6, atol=1e-10,
                               cycle_loads=False, **kw)  # fmt: skip
        print(f"Radau (rtol 1e-6, no segment loads): {time.perf_counter() - t:.1f} s, "
              f"{ref.verdict}")  # fmt: skip
    print("| dt [ms] | time [ms] | worst tracking error [deg] | peak chamber pressure [MPa] |"
          " max abs(q - q_Radau) [rad] |\n|---|---|---|---|---|")  # fmt: skip
    for dt in args.steps:
        t = time.perf_counter()
        c = backhoe.simulate(m, args.cycle, dt=dt, hold=False, **kw)
        el = time.perf_counter() - t
        diff = ""
        if ref is not None:
            c2 = backhoe.simulate(m, args.cycle, dt=dt, hold=False, cycle_loads=False, **kw)
            qi = np.stack([np.interp(ref.t, c2.t, c2.q[:, j]) for j in range(3)], axis=1)
            diff = f"{np.abs(qi - ref.q).max():.2e}"
        err = np.degrees(np.max(c.outcomes.tracking_error_max))
        print(f"| {dt * 1e3:g} | {el * 1e3:.0f} | {err:.3f} | {c.pressure.max() / 1e6:.2f} |"
              f" {diff} |")  # fmt: skip

    print("\n## 3. batched rollouts (valve-servo gain sets, kp 5-15 1/s)")
    print("| B | time [s] | rollouts/s | steps/s |\n|---|---|---|---|")
    for B in args.batches:
        gains = {"kp": np.linspace(5.0, 15.0, B)[:, None] * np.ones(3)}
        el, g = best(lambda gains=gains: backhoe.simulate(m, args.cycle, gains=gains, **kw), 1)
        print(f"| {B} | {el:.2f} | {B / el:.1f} | {B * N / el:.3g} |")


if __name__ == "__main__":
    main()
