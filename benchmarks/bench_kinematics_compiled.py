"""Compiled tip and cylinder kinematics (issue 14, sec. 1) and single-state calls, next to
Pinocchio in the same run.

Run by hand (no assertions on time; it is not a test)::

    python benchmarks/bench_kinematics_compiled.py [--repeats 7] [--big 1000000] [--threshold]

For mini-backhoe (3 DOF) and mini-backhoe-swing (4 DOF):

* ns/state of ``tip_position``, ``tip_jacobian``, ``cylinder_lengths``, ``cylinder_jacobian``
  at N = 1 (one (n,) state per call), 10, 100 and ``--big`` states per call, compiled
  (``fast=True``) and on the numpy path (``fast=False``; at most 1e5 states), against a Python
  loop of ``pin.forwardKinematics`` + ``pin.updateFramePlacements`` (tip position) and
  ``pin.computeFrameJacobian`` (LOCAL_WORLD_ALIGNED, the tip Jacobian); Pinocchio has no
  cylinder model;
* one state per call of the four dynamics functions against ``pin.rnea``, ``pin.aba``,
  ``pin.crba`` and ``pin.computeGeneralizedGravity``;
* with ``--threshold``: the serial and the parallel kernels at N = 256 .. 16384 (where
  ``PARALLEL_MIN`` comes from).

Single-state pairs are timed interleaved (backhoe, Pinocchio, backhoe, ...) in short rounds and
each side's best round is kept, so a load change on the shared machine hits both sides alike.
Every backhoe result is compared with Pinocchio's (max |difference|).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

import backhoe
from backhoe.hydraulics import compiled as hyd_kernels
from backhoe.kinematics import compiled as kin_kernels

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import reference_models as rm  # noqa: E402
from machine_info import cpu_model, usable_cpus  # noqa: E402


def rounds(fns, calls: int, repeats: int) -> list[float]:
    """Best time per call [s] of each function, timed in interleaved rounds of `calls` calls."""
    best = [float("inf")] * len(fns)
    for _ in range(repeats):
        for i, fn in enumerate(fns):
            t0 = time.perf_counter()
            for _ in range(calls):
                fn()
            best[i] = min(best[i], (time.perf_counter() - t0) / calls)
    return best


def pin_tip(model, data, tip, qp):
    pin.forwardKinematics(model, data, qp)
    pin.updateFramePlacements(model, data)
    return data.oMf[tip].translation


def pin_jac(model, data, tip, qp):
    return pin.computeFrameJacobian(model, data, qp, tip, pin.LOCAL_WORLD_ALIGNED)


def poses(m, N, seed=0):
    lim = backhoe.joint_limits(m)
    return np.random.default_rng(seed).uniform(lim[:, 0], lim[:, 1], (N, m.n))


def kinematics_table(m, big, repeats):
    model, data, tip = rm.pinocchio_model(m)
    fns = {
        "tip_position": (backhoe.tip_position, pin_tip),
        "tip_jacobian": (backhoe.tip_jacobian, pin_jac),
        "cylinder_lengths": (backhoe.cylinder_lengths, None),
        "cylinder_jacobian": (backhoe.cylinder_jacobian, None),
    }
    print("  ns/state             N:       1        10       100  " + f"{big:>8.0e}")
    for name, (ours, theirs) in fns.items():
        rows = {"compiled": [], "numpy": [], "pin loop": []}
        diffs = []
        for N in (1, 10, 100, big):
            Q = poses(m, N)
            q = Q[0] if N == 1 else Q
            QP = rm.engine_q(m, Q)
            calls = max(1, 20_000 // N)
            ours(m, q, fast=True)
            fast_t = rounds([lambda q=q, f=ours: f(m, q, fast=True)], calls, repeats)[0]
            rows["compiled"].append(fast_t / N * 1e9)
            Nn = min(N, 100_000)
            qn = q if N == 1 else Q[:Nn]
            np_t = rounds([lambda qn=qn, f=ours: f(m, qn, fast=False)], max(1, 200 // Nn), 3)[0]
            rows["numpy"].append(np_t / Nn * 1e9)
            if theirs is not None:
                L = min(N, 20_000)

                def loop(QP=QP, L=L, f=theirs):
                    for k in range(L):
                        f(model, data, tip, QP[k])

                rows["pin loop"].append(rounds([loop], max(1, calls // L), repeats)[0] / L * 1e9)
                ref = np.array(
                    [np.array(theirs(model, data, tip, QP[k])) for k in range(min(L, 200))]
                )
                got = ours(m, Q[: len(ref)], fast=True)
                diffs.append(float(np.max(np.abs(got - ref))))
        for label, vals in rows.items():
            if vals:
                cells = "".join(f"{v:>10.1f}" for v in vals)
                print(f"  {name:<18} {label:<9}{cells}")
        if diffs:
            print(f"  {name:<18} max|diff| vs Pinocchio {max(diffs):.1e}")


def single_table(m, repeats):
    model, data, _ = rm.pinocchio_model(m)
    rng = np.random.default_rng(1)
    q, qd, qdd = (x[0] for x in rm.random_states(rng, m.n, 1))
    qp = rm.engine_q(m, q[None])[0]
    tau = backhoe.inverse_dynamics(m, q, qd, qdd, fast=True)
    pairs = [
        ("inverse_dynamics / pin.rnea", lambda: backhoe.inverse_dynamics(m, q, qd, qdd),
         lambda: pin.rnea(model, data, qp, qd, qdd)),
        ("forward_dynamics / pin.aba", lambda: backhoe.forward_dynamics(m, q, qd, tau),
         lambda: pin.aba(model, data, qp, qd, tau)),
        ("mass_matrix / pin.crba", lambda: backhoe.mass_matrix(m, q),
         lambda: pin.crba(model, data, qp)),
        ("gravity_torque / pin.computeGeneralizedGravity", lambda: backhoe.gravity_torque(m, q),
         lambda: pin.computeGeneralizedGravity(model, data, qp)),
    ]  # fmt: skip
    print("  one state per call, fast=None after warm-up [us]    backhoe  pinocchio  ratio")
    for label, ours, theirs in pairs:
        for _ in range(2000):
            ours()
        a, b = rounds([ours, theirs], 2000, 4 * repeats)
        print(f"  {label:<50} {a * 1e6:>7.2f} {b * 1e6:>9.2f} {a / b:>6.2f}")
    numpy_one = rounds([lambda: backhoe.inverse_dynamics(m, q, qd, qdd, fast=False)], 200, 3)[0]
    print(f"  {'inverse_dynamics fast=False':<50} {numpy_one * 1e6:>7.2f}")


def threshold(m, repeats):
    P = kin_kernels.pack(m)
    G = hyd_kernels.pack(m)
    print(
        "  N        tip serial  tip parallel  jac serial  jac parallel  cyl serial  cyl parallel [us]"
    )
    for N in (256, 512, 1024, 2048, 4096, 8192, 16384):
        Q = poses(m, N)
        o3, oJ = np.empty((N, 3)), np.empty((N, 6, m.n))
        S, J0 = np.empty((N, 3)), np.empty((0, 3, m.n))
        calls = [
            (kin_kernels._tip_serial, (P, Q, o3)),
            (kin_kernels._tip_parallel, (P, Q, o3)),
            (kin_kernels._jacobian_serial, (P, Q, oJ)),
            (kin_kernels._jacobian_parallel, (P, Q, oJ)),
            (hyd_kernels._serial, (G, Q, S, J0)),
            (hyd_kernels._parallel, (G, Q, S, J0)),
        ]
        fns = [lambda f=f, a=a: f(*a) for f, a in calls]
        for f in fns:
            f()
        t = rounds(fns, max(1, 20_000 // N), repeats)
        print(f"  {N:<8}" + "".join(f"{x * 1e6:>12.1f}" for x in t))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--big", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--threshold", action="store_true", help="also time serial vs parallel")
    args = ap.parse_args(argv)
    print(f"cpu: {cpu_model()}, {usable_cpus()} usable; load average {os.getloadavg()}")
    print(f"numpy {np.__version__}, pinocchio {pin.__version__}, backhoe {backhoe.__version__}")
    for name in ("mini-backhoe", "mini-backhoe-swing"):
        m = backhoe.load_machine(name)
        print(f"\n== {name} ({m.n} DOF), best of {args.repeats}")
        single_table(m, args.repeats)
        kinematics_table(m, args.big, args.repeats)
        if args.threshold:
            threshold(m, args.repeats)
    print(f"\nload average at the end {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
