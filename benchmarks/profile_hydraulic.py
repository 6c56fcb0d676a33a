"""Where one step of the hydraulic kernel goes: each stage of backhoe.sim.kernel.hydraulic timed
in a compiled loop over the states of a recorded run (issue 14 §2). Run by hand (it asserts
nothing); the loops compile in memory (about a minute)::

    python benchmarks/profile_hydraulic.py [--cycle paper-dig] [--repeats 5]

Each stage is called once per recorded sample, on that sample's state, in a numba loop
(thread CPU time, best of --repeats); the stages are the generated module's own functions
(backhoe.sim.kernel.codegen.build_hydraulic), so the numbers are those of the kernel. The
Jacobian's share per step is its cost times the share of steps that refresh W (counted by
stepping the run one sample at a time).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from numba import njit

import backhoe
from backhoe.sim import hydraulic as hyd
from backhoe.sim.kernel import codegen
from backhoe.sim.kernel import hydraulic as hk

F = {}  # the generated module's functions, set before the loops compile


def _stage_source() -> str:
    """The profiling loops: stage k of the kernel over every state of Y (K, NY)."""
    return """
def stage(k, Y, XC, KIN, PFED, PLS, a, ws, out):
    acc = 0.0
    M, b, dy, aux, Jm, W, piv = ws.M, ws.b, ws.f1, ws.aux2, ws.J, ws.W, ws.piv
    for i in range(Y.shape[0]):
        y = Y[i]
        if k == 0:  # the moment arms and strokes (three four-bar/triangle solves)
            r = cylinder_state(y[0] + a.off[0], y[1] + a.off[1], y[2] + a.off[2], a.geo)
            acc += r[3] + r[4] + r[5]
        elif k == 1:  # the three spool openings from their tables
            for c in range(3):
                acc += spool_opening(abs(y[IX + c]), a.TP, a.TF, a.TN, c)
        elif k == 2:  # the load-sensing balance (demand against supply)
            acc += load_sensing(KIN[i], PFED[i], a.C[:, C_COMP], PLS[i], a.G)
        elif k == 3:  # the rigid machine's M and C qd + G (closed forms)
            rigid_plant(y[IQ : IQ + 3], y[IV : IV + 3], a.g, M, b)
            acc += b[0] + M[0, 0]
        elif k == 4:  # the whole right-hand side
            ws.reuse[0] = 0.0
            hydraulic_rhs(y, XC[i], dy, aux, a, ws)
            acc += dy[IV]
        elif k == 5:  # the right-hand side with the rigid part reused (a pressure column)
            ws.reuse[0] = 0.0
            hydraulic_rhs(y, XC[i], dy, aux, a, ws)
            ws.reuse[0] = 1.0
            for _ in range(4):
                hydraulic_rhs(y, XC[i], dy, aux, a, ws)
            ws.reuse[0] = 0.0
            acc += dy[IV]
        elif k == 6:  # f0 and the finite-difference Jacobian (9 columns)
            hydraulic_rhs(y, XC[i], ws.f0, aux, a, ws)
            jacobian(y, XC[i], ws.f0, Jm, a.cols, a, ws)
            acc += Jm[IV, IV]
        elif k == 7:  # W = I - gamma h J_SS and its LU (9 x 9)
            for r in range(NS):
                for c in range(NS):
                    W[r, c] = -GAMMA * 1e-3 * Jm[IV + r, IV + c] + (1.0 if r == c else 0.0)
            lu_factor(W, piv)
            acc += W[0, 0]
        elif k == 8:  # one block solve with the factored W (a stage)
            block_solve(W, piv, Jm, GAMMA * 1e-3, Y[i], ws.k1, ws.kS)
            acc += ws.k1[IV]
        elif k == 9:  # the valve servo's command (the state's cylinder state, the law)
            st = cylinder_state(y[0] + a.off[0], y[1] + a.off[1], y[2] + a.off[2], a.geo)
            command(i, y, st, ws.xc2, a)
            acc += ws.xc2[0]
        elif k == 10:  # the cycle segment's tip load as joint torques
            t = tip_force_torques(y[0] + a.off[0], y[1] + a.off[1], y[2] + a.off[2], a.la[0],
                                  a.la[1], a.la[2], 1000.0, -500.0)
            acc += t[0]
        elif k == 11:  # the outcome statistics of one sample
            count(i, y, dy, aux, a, out.ST)
            acc += out.ST[0]
    return acc


def ls_inputs(Y, a, KIN, PFED, PLS):
    kroot = math.sqrt(2.0 / a.G[G_RHO])
    for i in range(Y.shape[0]):
        p_ls = 0.0
        for c in range(3):
            x = min(max(Y[i, IX + c], -1.0), 1.0)
            f = spool_opening(abs(x), a.TP, a.TF, a.TN, c)
            area = f * (a.C[c, C_APA] if x > 0 else a.C[c, C_APB])
            KIN[i, c] = a.C[c, C_CD] * area * kroot if x != 0.0 else 0.0
            PFED[i, c] = max(Y[i, IPC + c], a.G[G_PVAP]) if x > 0 else max(Y[i, IPR + c], a.G[G_PVAP])
            if KIN[i, c] > 0.0:
                p_ls = max(p_ls, PFED[i, c])
        PLS[i] = min(p_ls, min(a.G[G_PMAX], a.G[G_MAIN]) - a.G[G_MARGIN])
"""


STAGES = (
    "moment arms (cylinder_state)", "spool openings (3 tables)", "load sensing (orifice demand "
    "vs pump)", "rigid body M, C qd + G (rigid_plant)", "right-hand side, whole",
    "right-hand side, rigid part reused (x4)", "f0 + finite-difference Jacobian",
    "W and its 9x9 LU", "block solve (one stage)", "valve servo command (the law)", "tip load torques",
    "outcome count",
)  # fmt: skip


def build(mod):
    ns = {name: getattr(hk, name) for name in hk.constant_names()}
    ns["math"] = __import__("math")
    for name in ("cylinder_state", "spool_opening", "load_sensing", "rigid_plant",
                 "hydraulic_rhs", "jacobian", "lu_factor", "block_solve", "command",
                 "tip_force_torques", "count"):  # fmt: skip
        ns[name] = getattr(mod, name)
    exec(_stage_source(), ns)  # noqa: S102
    opts = dict(nogil=True, error_model="numpy", _nrt=False)  # as the kernel (codegen)
    return njit(**opts)(ns["stage"]), njit(**opts)(ns["ls_inputs"])


def refresh_share(hrun, run) -> float:
    """The share of steps that refresh the Jacobian and W (ws.jrec[1] restarts at 1)."""
    a = hyd.args_for(hrun, 0)
    N = a.T.size
    out = hyd.HydOut(np.zeros((N, hk.NY)), np.zeros((N, 3)), np.zeros((N, 3)),
                     np.zeros((N, hk.NAUX)), np.zeros(hk.S_SIZE))  # fmt: skip
    ws = hyd.work()
    ws.y[:] = a.y0
    fresh = 0
    for i in range(N - 1):
        run(a, out, ws, i, i + 1)
        fresh += ws.jrec[1] == 1.0
    return fresh / (N - 1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--machine", default="mini-backhoe")
    ap.add_argument("--cycle", default="paper-dig")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    m = backhoe.load_machine(args.machine)
    loads = args.cycle != "paper-dig"
    hrun = hyd.prepare_hydraulic(
        m, args.cycle, "valve-servo", None, 1e-3, None, gains=None, soil_model=None,
        terrain=None, q0=None, qd0=None, duration=None, end_stops=True, hold=True,
        cycle_loads=loads, oversample=100, rtol=1e-8, atol=1e-10,
        tracking_tolerance=np.radians(1.0), pressure0=None, force_limits=True,
    )  # fmt: skip
    rec = hyd.run_hydraulic(hrun)
    Y, XC = np.ascontiguousarray(rec.Y[0]), np.ascontiguousarray(rec.XC[0])
    K = Y.shape[0]
    mod = codegen.build_hydraulic(m)
    t0 = time.perf_counter()
    stage, ls_inputs = build(mod)
    a, ws = hyd.args_for(hrun, 0), hyd.work()
    out = hyd.HydOut(*(np.zeros((1, k)) for k in (hk.NY, 3, 3, hk.NAUX)), np.zeros(hk.S_SIZE))
    KIN, PFED, PLS = np.zeros((K, 3)), np.zeros((K, 3)), np.zeros(K)
    ls_inputs(Y, a, KIN, PFED, PLS)
    for k in range(len(STAGES)):
        stage(k, Y[:2], XC[:2], KIN, PFED, PLS, a, ws, out)
    print(f"compiled the loops in {time.perf_counter() - t0:.0f} s")
    share = refresh_share(hrun, mod.run_hyd)

    def kernel():
        w = hyd.work()
        w.y[:] = a.y0
        o = hyd.HydOut(*(np.zeros((K, k)) for k in (hk.NY, 3, 3, hk.NAUX)), np.zeros(hk.S_SIZE))
        c0 = time.thread_time()
        mod.run_hyd(a, o, w, 0, K)
        return time.thread_time() - c0

    per = {}
    load = os.getloadavg()[0]
    for k in range(len(STAGES)):
        best = np.inf
        for _ in range(args.repeats):
            stage(6, Y[:1], XC[:1], KIN, PFED, PLS, a, ws, out)  # a W to factor and solve
            stage(7, Y[:1], XC[:1], KIN, PFED, PLS, a, ws, out)
            c0 = time.thread_time()
            stage(k, Y, XC, KIN, PFED, PLS, a, ws, out)
            best = min(best, time.thread_time() - c0)
        per[k] = best / K * 1e9
    step = min(kernel() for _ in range(args.repeats)) / K * 1e9
    per[5] /= 4 + 1  # one whole and four reused calls per state
    per[5] = (per[5] * 5 - per[4]) / 4
    per[6] -= per[4]
    per[9] -= per[0]  # the state's cylinder state: the right-hand side's, shared
    print(f"\n{args.cycle} ({'with' if loads else 'without'} its segment loads), {K} samples, "
          f"load average {load:.2f} -> {os.getloadavg()[0]:.2f}; W refreshed at "
          f"{share * 100:.1f} % of the steps\n")  # fmt: skip
    print("| stage | ns per call | calls per step | ns per step |\n|---|---:|---:|---:|")
    # calls per step: two right-hand sides (f0 and the second stage), nine more per refresh
    # (six of them with the rigid part reused), two servo commands (sharing the state's arms)
    rhs = 2 + 9 * share
    calls = {0: rhs, 1: rhs, 2: rhs, 3: 2 + 3 * share, 4: 2, 5: 6 * share, 6: share,
             7: share, 8: 2, 9: 2, 10: (2 + 3 * share if loads else 0), 11: 1}  # fmt: skip
    inside = (0, 1, 2, 3, 5, 10)
    for k, label in enumerate(STAGES):
        n = calls[k]
        note = " (inside the above)" if k in inside else ""
        print(f"| {label}{note} | {per[k]:.0f} | {n:.2f} | {per[k] * n:.0f} |")
    budget = 2 * per[4] + share * (per[6] + per[7]) + 2 * per[8] + 2 * per[9] + per[11]
    print(f"| **sum: 2 rhs + refresh share x (Jacobian + LU) + 2 solves + 2 commands + count** "
          f"| | | **{budget:.0f}** |")  # fmt: skip
    print(f"| **the kernel's step (run_hyd over the run)** | | | **{step:.0f}** |")


if __name__ == "__main__":
    main()
