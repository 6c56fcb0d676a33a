"""Where the time of one backhoe.simulate call goes: per call (setup and reference sampling, the
kernel, building the result) and per step (the kernel's parts, timed in compiled loops).

Run by hand (it is not a test and asserts nothing)::

    python benchmarks/bench_simulate_profile.py [--machine mini-backhoe] [--cycle paper-dig]
        [--dt 0.001] [--repeats 20]

Per call: each stage of ``simulate(machine, cycle, dt=dt, cycle_loads=False, fast=True)`` called
on its own, best of --repeats (CPU time of this thread, ``time.thread_time``, which leaves out
the time other jobs on the shared machine hold the core). Per step: the generated module's
closed forms (``dyn_plant_cs``: M and C qd + G from the cosines and sines), the moment arms
(``arms_cs``), a libm sin and cos against the kernel's ``sincos``, the angle-sum turn of the later Runge-Kutta stages
(``turned``), each in a compiled loop of 1e6 calls, times how often a step calls it.
"""

from __future__ import annotations

import argparse
import importlib
import platform
import sys
import time

import numba
import numpy as np
from machine_info import cpu_model, usable_cpus

import backhoe
from backhoe.sim import setup
from backhoe.sim.compiled import run_compiled
from backhoe.sim.kernel import codegen
from backhoe.sim.reference import Reference

simulate_module = importlib.import_module("backhoe.sim.simulate")


def best(fn, repeats):
    out = np.inf
    for _ in range(repeats):
        t0 = time.thread_time()
        fn()
        out = min(out, time.thread_time() - t0)
    return out


def prepared(machine, cycle, dt, integrator):
    return setup.prepare(
        machine, cycle, "computed-torque", None, dt, integrator, gains=None, model=None,
        noise=0.0, seed=0, soil_model=None, terrain=None, q0=None, qd0=None, duration=None,
        force_limits=True, end_stops=True, hold=True, cycle_loads=False, fast=True,
        oversample=100, rtol=1e-8, atol=1e-10, tracking_tolerance=setup.TRACKING_TOLERANCE,
    )  # fmt: skip


def per_call(machine, cycle, dt, integrator, repeats):
    """Rows (stage, ms) of one simulate() call."""
    run = prepared(machine, cycle, dt, integrator)
    rec = run_compiled(run)
    rows = [
        ("reference sampling (sim.reference.Reference)",
         best(lambda: Reference(machine, cycle, dt), repeats)),
        ("setup and validation, sampling included (sim.setup.prepare)",
         best(lambda: prepared(machine, cycle, dt, integrator), repeats)),
        ("the kernel with its output arrays (sim.compiled.run_compiled)",
         best(lambda: run_compiled(run), repeats)),
        ("the result and its outcomes (sim.simulate._result)",
         best(lambda: simulate_module._result(run, rec), repeats)),
        ("end to end (backhoe.simulate)",
         best(lambda: backhoe.simulate(machine, cycle, dt=dt, integrator=integrator,
                                       cycle_loads=False, fast=True), repeats)),
    ]  # fmt: skip
    return run.t_grid.size, [(k, v * 1e3) for k, v in rows]


def per_step(machine, repeats):
    """Rows (part, ns per call) of the kernel's parts in compiled loops of 1e6 calls."""
    mod = sys.modules[codegen.build(machine).kernel.py_func.__module__]
    dyn, arms, turned, sincos = mod.dyn_plant_cs, mod.arms_cs, mod.turned, mod.sincos
    geo = codegen.arms.geometry(machine)
    jit = numba.njit(nogil=True, error_model="numpy")

    @jit
    def loop_dyn(n):
        acc = 0.0
        for i in range(n):
            x = 0.1 + i * 1e-7
            o = dyn(np.cos(x), np.sin(x), 0.8, 0.6, 0.6, -0.8, x, 0.2, 0.3, 0.0, -9.81, 0.0)
            acc += o[0] + o[11]
        return acc

    @jit
    def loop_trig(n):
        acc = 0.0
        for i in range(n):
            x = 0.1 + i * 1e-7
            acc += np.cos(x) + np.sin(x)
        return acc

    @jit
    def loop_sincos(n):
        acc = 0.0
        for i in range(n):
            s, c = sincos(0.1 + i * 1e-7)
            acc += c + s
        return acc

    @jit
    def loop_turned(n):
        acc = 0.0
        for i in range(n):
            d = i * 1e-10
            c, s = turned(0.8, 0.6, d, 0.6435 + d)
            acc += c + s
        return acc

    @jit
    def loop_arms(n, geo):
        acc = 0.0
        for i in range(n):
            x = i * 1e-7
            a, b, c = arms(0.8 - x, 0.6 + x, 0.6, -0.8, -0.5, 0.866, geo)
            acc += a + b + c
        return acc

    n = 1_000_000
    rows = []
    for label, f, args in (
        ("libm cos + sin of one angle (before; for comparison)", loop_trig, ()),
        ("sincos of one angle (one range reduction, the kernel's)", loop_sincos, ()),
        ("closed forms M, C qd + G from cos/sin (dyn_plant_cs)", loop_dyn, ()),
        ("the angle-sum turn of one angle (turned)", loop_turned, ()),
        ("moment arms of the three cylinders (arms_cs)", loop_arms, (geo,)),
    ):
        f(10, *args)
        rows.append((label, best(lambda f=f, args=args: f(n, *args), repeats) / n * 1e9))
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--machine", default="mini-backhoe")
    ap.add_argument("--cycle", default="paper-dig")
    ap.add_argument("--dt", type=float, default=1e-3)
    ap.add_argument("--repeats", type=int, default=20)
    args = ap.parse_args(argv)
    m = backhoe.load_machine(args.machine)
    print(f"{cpu_model()}, {usable_cpus()} usable CPUs, Python {platform.python_version()}, "
          f"NumPy {np.__version__}, numba {numba.__version__}; best of {args.repeats} "
          "(thread CPU time)\n")  # fmt: skip
    for integrator in ("rk4", "semi-implicit-euler"):
        backhoe.simulate(
            m, args.cycle, dt=args.dt, integrator=integrator, cycle_loads=False, fast=True
        )  # fmt: skip  (compiles, or loads from the cache)
        N, rows = per_call(m, args.cycle, args.dt, integrator, args.repeats)
        T = (N - 1) * args.dt
        print(f"per call, {integrator}, {args.cycle} at {args.dt * 1e3:g} ms ({N - 1} steps)")
        print("| stage | ms | us/step | share |\n|---|---:|---:|---:|")
        total = rows[-1][1]
        for label, ms in rows:
            print(f"| {label} | {ms:.2f} | {ms / (N - 1) * 1e3:.3f} | {ms / total:.0%} |")
        print(f"end to end: {T / (total / 1e3):.0f}x real time\n")
    print("per step, the kernel's parts (compiled loops of 1e6 calls)")
    print("| part | ns/call | calls per RK4 step | calls per Euler step |\n|---|---:|---:|---:|")
    counts = {"libm": ("0", "0"), "sincos": ("n", "n"), "closed": ("4", "1"), "turn": ("3 n", "0"),
              "moment": ("1", "1")}  # fmt: skip
    for label, ns in per_step(m, max(3, args.repeats // 4)):
        rk4, euler = next(v for k, v in counts.items() if label.startswith(k) or k in label)
        print(f"| {label} | {ns:.1f} | {rk4} | {euler} |")
    print(
        f"\n(n = {m.n} joints; the arms at stage 1 when the cylinder forces are recorded, "
        "else only when a force limit may act)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
