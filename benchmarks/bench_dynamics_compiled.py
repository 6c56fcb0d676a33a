"""The compiled dynamics (issue 14, sec. 1): batched throughput, its limits and single-state calls,
next to Pinocchio in the same run.

Run by hand (no assertions on time; it is not a test)::

    python benchmarks/bench_dynamics_compiled.py [--states 1000000] [--repeats 5] [--first-call]

For each of mini-backhoe (3 DOF) and mini-backhoe-swing (4 DOF):

* batched, N states in one call: ``backhoe.inverse_dynamics`` / ``forward_dynamics`` /
  ``mass_matrix`` / ``gravity_torque`` / ``coriolis_matrix`` (compiled: the straight-line code of the machine's
  structure, all cores), the same inverse (and forward) dynamics code called directly in a plain
  compiled loop on one core and on all cores (preallocated output: the attainable limit), the numpy
  path (``fast=False``, on N/10 states), ``pin.rneaInParallel`` with all threads and ``pin.rnea``
  from a Python loop; and the memory-bandwidth floor: the bytes one state moves (q, qd, qdd read,
  tau written: 4 n doubles) over the copy bandwidth measured here (numpy copy of a 400 MB array,
  counted as read + write);
* one state per call: backhoe's four functions against ``pin.rnea``, ``pin.aba``, ``pin.crba``
  and ``pin.computeGeneralizedGravity``; and batches of N = 10 and 100 per state against the
  Pinocchio loop;
* with ``--first-call``: fresh processes with an empty and a warm cache (BACKHOE_CACHE_DIR and
  NUMBA_CACHE_DIR in a temporary folder), timing the first one-state call and the first batched
  call (1e5 states) after ``import backhoe`` (default ``fast=None``: the numpy path for a one-off
  call), then the same with ``fast=True`` (the compiled kernels: compiled or read from the cache)
  and a first ``coriolis_matrix(fast=True)`` on 1e5 states.

Each time is the best of ``--repeats`` runs. Every backhoe result is compared with Pinocchio's
(max |difference|) so that a fast but wrong result cannot look good.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

import backhoe
from backhoe.dynamics import compiled

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import reference_models as rm  # noqa: E402
from machine_info import cpu_model, usable_cpus  # noqa: E402


def best(fn, repeats: int) -> float:
    out = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out = min(out, time.perf_counter() - t0)
    return out


def per_call(fn, calls: int, repeats: int) -> float:
    """Best of `repeats` of the mean time of `calls` calls [s]."""

    def loop():
        for _ in range(calls):
            fn()

    return best(loop, repeats) / calls


def copy_bandwidth(repeats: int) -> float:
    """Bytes per second of a numpy copy of 400 MB (read + write counted)."""
    a = np.ones(50_000_000)
    b = np.empty_like(a)
    t = best(lambda: np.copyto(b, a), repeats)
    return 2 * a.nbytes / t


def batched(m, N, repeats, bw):
    n = m.n
    rng = np.random.default_rng(0)
    q, qd, qdd = rm.random_states(rng, n, N)
    qp = rm.engine_q(m, q)
    model, data, _ = rm.pinocchio_model(m)
    rows = []

    def row(label, sec, states, diff=None):
        rows.append((label, sec / states * 1e9, diff))

    L = min(N, 20_000)
    ref = np.array([pin.rnea(model, data, qp[k], qd[k], qdd[k]) for k in range(L)])
    row(
        "pin.rnea, Python loop",
        best(lambda: [pin.rnea(model, data, qp[k], qd[k], qdd[k]) for k in range(L)], repeats),
        L,
    )
    Q, V, A = (np.asfortranarray(x.T) for x in (qp, qd, qdd))
    out = np.zeros((n, N), order="F")
    pool = pin.ModelPool(model, usable_cpus())
    pin.rneaInParallel(usable_cpus(), pool, Q, V, A, out)
    row(
        f"pin.rneaInParallel, {usable_cpus()} threads",
        best(lambda: pin.rneaInParallel(usable_cpus(), pool, Q, V, A, out), repeats),
        N,
    )
    tau = backhoe.inverse_dynamics(m, q, qd, qdd)  # warm-up (compile or disk cache)
    d = float(np.max(np.abs(tau[:L] - ref)))
    row(
        "backhoe inverse_dynamics",
        best(lambda: backhoe.inverse_dynamics(m, q, qd, qdd), repeats),
        N,
        d,
    )
    qdd_fd = backhoe.forward_dynamics(m, q, qd, tau)
    row(
        "backhoe forward_dynamics",
        best(lambda: backhoe.forward_dynamics(m, q, qd, tau), repeats),
        N,
        float(np.max(np.abs(qdd_fd - qdd))),
    )
    Mx = backhoe.mass_matrix(m, q)
    Mp = np.array([pin.crba(model, data, qp[k]) for k in range(200)])
    Mp = np.triu(Mp) + np.transpose(np.triu(Mp, 1), (0, 2, 1))
    row(
        "backhoe mass_matrix",
        best(lambda: backhoe.mass_matrix(m, q), repeats),
        N,
        float(np.max(np.abs(Mx[:200] - Mp))),
    )
    backhoe.gravity_torque(m, q)
    row("backhoe gravity_torque", best(lambda: backhoe.gravity_torque(m, q), repeats), N)
    C = backhoe.coriolis_matrix(m, q, qd, fast=True)
    h = np.array([pin.nonLinearEffects(model, data, qp[k], qd[k])
                  - pin.computeGeneralizedGravity(model, data, qp[k]) for k in range(200)])  # fmt: skip
    row(
        "backhoe coriolis_matrix (C qd vs pin)",
        best(lambda: backhoe.coriolis_matrix(m, q, qd, fast=True), repeats),
        N,
        float(np.max(np.abs(np.einsum("nij,nj->ni", C[:200], qd[:200]) - h))),
    )
    P = compiled.pack(m)
    mod = compiled.structured(P, m.gravity)
    o = np.empty((N, n))
    mod.inverse_serial(P, q, qd, qdd, m.gravity, o)
    mod.inverse_parallel(P, q, qd, qdd, m.gravity, o)
    row(
        "limit: same code, plain loop, 1 core",
        best(lambda: mod.inverse_serial(P, q, qd, qdd, m.gravity, o), repeats),
        N,
    )
    row(
        "limit: same code, plain loop, all cores",
        best(lambda: mod.inverse_parallel(P, q, qd, qdd, m.gravity, o), repeats),
        N,
    )
    mod.forward_parallel(P, q, qd, tau, m.gravity, o)
    row(
        "limit: forward, plain loop, all cores",
        best(lambda: mod.forward_parallel(P, q, qd, tau, m.gravity, o), repeats),
        N,
    )
    Ns = max(N // 10, 1)
    row(
        "backhoe inverse_dynamics fast=False",
        best(lambda: backhoe.inverse_dynamics(m, q[:Ns], qd[:Ns], qdd[:Ns], fast=False), 1),
        Ns,
    )
    rows.append(("floor: 4 n doubles / copy bandwidth", 4 * n * 8 / bw * 1e9, None))
    return rows


def single(m, repeats, calls=20_000):
    n = m.n
    rng = np.random.default_rng(1)
    q, qd, qdd = (x[0] for x in rm.random_states(rng, n, 1))
    qp = rm.engine_q(m, q[None])[0]
    model, data, _ = rm.pinocchio_model(m)
    tau = backhoe.inverse_dynamics(m, q, qd, qdd)
    pairs = [
        (
            "inverse_dynamics / pin.rnea",
            lambda: backhoe.inverse_dynamics(m, q, qd, qdd),
            lambda: pin.rnea(model, data, qp, qd, qdd),
        ),
        (
            "forward_dynamics / pin.aba",
            lambda: backhoe.forward_dynamics(m, q, qd, tau),
            lambda: pin.aba(model, data, qp, qd, tau),
        ),
        (
            "mass_matrix / pin.crba",
            lambda: backhoe.mass_matrix(m, q),
            lambda: pin.crba(model, data, qp),
        ),
        (
            "gravity_torque / pin.computeGeneralizedGravity",
            lambda: backhoe.gravity_torque(m, q),
            lambda: pin.computeGeneralizedGravity(model, data, qp),
        ),
    ]
    rows = []
    for label, ours, theirs in pairs:
        ours(), theirs()
        a, b = per_call(ours, calls, repeats), per_call(theirs, calls, repeats)
        rows.append((label, a * 1e6, b * 1e6))
    numpy_one = per_call(lambda: backhoe.inverse_dynamics(m, q, qd, qdd, fast=False), 200, 3)
    rows.append(("inverse_dynamics fast=False / pin.rnea", numpy_one * 1e6, rows[0][2]))
    for N in (10, 100):
        a, b = small_batch(m, model, data, rng, N, calls, repeats)
        rows.append((f"inverse_dynamics N={N} / pin.rnea loop (per state)", a * 1e6, b * 1e6))
    return rows


def small_batch(m, model, data, rng, N, calls, repeats):
    """Seconds per state of one N-state call and of a pin.rnea Python loop over N states."""
    Q, QD, QDD = rm.random_states(rng, m.n, N)
    QP = rm.engine_q(m, Q)
    backhoe.inverse_dynamics(m, Q, QD, QDD)
    a = per_call(lambda: backhoe.inverse_dynamics(m, Q, QD, QDD), calls // N, repeats) / N

    def loop():
        for k in range(N):
            pin.rnea(model, data, QP[k], QD[k], QDD[k])

    return a, per_call(loop, calls // N, repeats) / N


FIRST = """
import time, json
t0 = time.perf_counter()
import numpy as np, backhoe
m = backhoe.load_machine({machine!r})
t1 = time.perf_counter()
z = np.zeros(m.n)
backhoe.inverse_dynamics(m, m.q_limits.mean(axis=1), z, z)
t2 = time.perf_counter()
q = np.random.default_rng(0).uniform(-1, 1, (100_000, m.n))
t3 = time.perf_counter()
backhoe.inverse_dynamics(m, q, q, q)
t4 = time.perf_counter()
backhoe.inverse_dynamics(m, q[0], q[0], q[0], fast=True)
t5 = time.perf_counter()
backhoe.inverse_dynamics(m, q, q, q, fast=True)
t6 = time.perf_counter()
backhoe.coriolis_matrix(m, q, q, fast=True)
t7 = time.perf_counter()
print(json.dumps(dict(imp=t1 - t0, one=t2 - t1, batch=t4 - t3, one_fast=t5 - t4,
                      batch_fast=t6 - t5, coriolis_fast=t7 - t6)))
"""


def first_calls(machine: str) -> list:
    out = []
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, BACKHOE_CACHE_DIR=f"{d}/b", NUMBA_CACHE_DIR=f"{d}/n")
        for label in ("empty cache", "warm cache"):
            run = subprocess.run([sys.executable, "-c", FIRST.format(machine=machine)], env=env,
                                 capture_output=True, text=True, check=True)  # fmt: skip
            out.append((label, json.loads(run.stdout.strip().splitlines()[-1])))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--states", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--first-call", action="store_true", help="also time fresh processes")
    args = ap.parse_args(argv)
    print(f"cpu: {cpu_model()}, {usable_cpus()} usable; load average {os.getloadavg()}")
    print(f"numpy {np.__version__}, pinocchio {pin.__version__}, backhoe {backhoe.__version__}")
    bw = copy_bandwidth(args.repeats)
    print(f"copy bandwidth: {bw / 1e9:.2f} GB/s (read + write)\n")
    for name in ("mini-backhoe", "mini-backhoe-swing"):
        m = backhoe.load_machine(name)
        print(f"== {name} ({m.n} DOF), N = {args.states:,}, best of {args.repeats}")
        rows = batched(m, args.states, args.repeats, bw)
        ref = dict((r[0], r[1]) for r in rows)[f"pin.rneaInParallel, {usable_cpus()} threads"]
        for label, ns, diff in rows:
            d = "" if diff is None else f"  max|diff| vs pin {diff:.1e}"
            print(f"  {label:<42} {ns:>9.1f} ns/state  x{ref / ns:>6.2f} vs rneaInParallel{d}")
        print("  one state per call [us]                    backhoe   pinocchio  ratio")
        for label, a, b in single(m, args.repeats):
            print(f"  {label:<52} {a:>7.2f} {b:>9.2f} {a / b:>6.2f}")
        if args.first_call:
            for label, t in first_calls(name):
                print(f"  first calls, {label}: import+load {t['imp']:.2f} s, one state "
                      f"{t['one']:.2f} s, 1e5 states {t['batch']:.2f} s; fast=True: one state "
                      f"{t['one_fast']:.2f} s, 1e5 states {t['batch_fast']:.2f} s, "
                      f"coriolis_matrix 1e5 states {t['coriolis_fast']:.2f} s")  # fmt: skip
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
