"""Inverse dynamics throughput: backhoe (batched NumPy) vs Pinocchio and MuJoCo.

Run by hand (no assertions on time; it is not a test)::

    python benchmarks/bench_inverse_dynamics.py [--states N] [--machine NAME] ...

Measured in one run, on the same random states of one machine:

* ``backhoe.inverse_dynamics`` over N states in one batched call, for method "newton-euler"
  and "lagrange-euler" (after a warm-up call; the Lagrange-Euler warm-up includes the symbolic
  derivation and code generation, whose time is printed separately);
* ``pin.rnea`` called from a Python loop (one call per state, over ``--loop-states`` states);
* ``pin.rneaInParallel`` over the N states (column-major (nq, N) arrays, a ``pin.ModelPool``),
  with 1 thread and with all CPUs, when this Pinocchio build has it;
* ``mujoco.mj_inverse`` called from a Python loop (over ``--loop-states`` states).

Each timing is the best of ``--repeats`` runs, reported per state. Every engine's torques are
compared with ``pin.rnea`` (max |difference|, over the states both computed) so that a fast
but wrong result cannot look good.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

import backhoe

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import reference_models as rm  # noqa: E402
from machine_info import cpu_model, usable_cpus  # noqa: E402


def best_time(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--states",
        type=int,
        default=1_000_000,
        help="states for the batched engines (default 1_000_000)",
    )
    ap.add_argument(
        "--loop-states",
        type=int,
        default=20_000,
        help="states for the Python-loop engines (default 20_000)",
    )
    ap.add_argument("--machine", default="mini-backhoe", help="preset name or machine file")
    ap.add_argument("--repeats", type=int, default=3, help="best of this many runs (default 3)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.states < 1 or args.loop_states < 1 or args.repeats < 1:
        ap.error("--states, --loop-states and --repeats must be positive")

    machine = backhoe.load_machine(args.machine)
    n, N = machine.n, args.states
    L = min(args.loop_states, N)
    ncpu = usable_cpus()
    rng = np.random.default_rng(args.seed)
    q, qd, qdd = rm.random_states(rng, n, N)
    qp = rm.engine_q(machine, q)  # engine joint coordinates: DH theta = q + theta_offset

    print("machine info")
    print(f"  cpu:      {cpu_model()}")
    print(f"  nproc:    {ncpu} usable (os.cpu_count() = {os.cpu_count()})")
    print(f"  platform: {platform.platform()}")
    print(
        f"  python {platform.python_version()}, numpy {np.__version__}, "
        f"pinocchio {pin.__version__}, mujoco {mujoco.__version__}, "
        f"backhoe {backhoe.__version__}"
    )
    print(f"  OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', '(unset)')}")
    print(
        f"problem: machine '{machine.name}' ({n} DOF), {N:,} random states "
        f"(Python loops: first {L:,}), best of {args.repeats}\n"
    )

    # reference: pin.rnea from a Python loop
    model, data, _ = rm.pinocchio_model(machine)
    ref = np.empty((L, n))

    def pin_loop():
        for k in range(L):
            ref[k] = pin.rnea(model, data, qp[k], qd[k], qdd[k])

    pin_loop()
    rows = []  # (label, states, seconds per state, max |diff| vs pin.rnea, note)
    t_pin = best_time(pin_loop, args.repeats) / L
    rows.append(("pin.rnea, Python loop", L, t_pin, 0.0, "reference"))

    for method in ("newton-euler", "lagrange-euler"):
        t0 = time.perf_counter()
        backhoe.inverse_dynamics(machine, q[:2], qd[:2], qdd[:2], method=method)  # warm-up
        warm = time.perf_counter() - t0
        out = {}

        def run(method=method, out=out):
            out["tau"] = backhoe.inverse_dynamics(machine, q, qd, qdd, method=method)

        t = best_time(run, args.repeats) / N
        diff = float(np.max(np.abs(out["tau"][:L] - ref)))
        rows.append((f"backhoe {method}, batched", N, t, diff, f"warm-up {warm:.2f} s"))
        if method == "newton-euler":
            tau_ne = out["tau"]

    if hasattr(pin, "rneaInParallel") and hasattr(pin, "ModelPool"):
        Q, V, A = (np.asfortranarray(x.T) for x in (qp, qd, qdd))  # (nq, N), column-major
        tau_par = np.zeros((n, N), order="F")
        pool = pin.ModelPool(model, ncpu)
        for threads in sorted({1, ncpu}):
            pin.rneaInParallel(threads, pool, Q, V, A, tau_par)  # warm-up

            def par(threads=threads):
                pin.rneaInParallel(threads, pool, Q, V, A, tau_par)

            t = best_time(par, args.repeats) / N
            diff = float(np.max(np.abs(tau_par.T[:L] - ref)))
            all_diff = float(np.max(np.abs(tau_par.T - tau_ne)))
            rows.append(
                (
                    f"pin.rneaInParallel, {threads} thread{'s' * (threads > 1)}",
                    N,
                    t,
                    diff,
                    f"vs backhoe NE on all N: {all_diff:.1e}",
                )
            )
    else:
        print("note: this Pinocchio build has no rneaInParallel/ModelPool; skipped\n")

    mj_model, mj_data = rm.mujoco_model(machine)
    mj_out = np.empty((L, n))

    def mj_loop():
        for k in range(L):
            mj_data.qpos[:] = qp[k]
            mj_data.qvel[:] = qd[k]
            mj_data.qacc[:] = qdd[k]
            mujoco.mj_inverse(mj_model, mj_data)
            mj_out[k] = mj_data.qfrc_inverse

    mj_loop()
    t = best_time(mj_loop, args.repeats) / L
    rows.append(("mujoco.mj_inverse, Python loop", L, t, float(np.max(np.abs(mj_out - ref))), ""))

    scale = float(np.max(np.abs(ref)))
    head = (
        f"{'engine':<34} {'states':>10} {'us/state':>10} {'x pin loop':>11} "
        f"{'max|dtau| vs pin.rnea':>22}  note"
    )
    print(head)
    print("-" * len(head))
    for label, states, sec, diff, note in rows:
        print(
            f"{label:<34} {states:>10,} {sec * 1e6:>10.4f} {sec / t_pin:>11.4f} "
            f"{diff:>17.2e} N m  {note}"
        )
    print("\n'x pin loop' = time per state / that of pin.rnea in a Python loop (< 1 is faster).")
    print(
        f"max |tau| over the compared states: {scale:.4g} N m; differences are absolute, on "
        f"the first {L:,} states."
    )
    worst = max(r[3] for r in rows)
    if worst > 1e-8 * scale:
        print(f"WARNING: an engine disagrees with pin.rnea by {worst:.3e} N m")
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
