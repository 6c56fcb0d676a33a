"""Closed-loop simulation speed: backhoe.simulate vs MuJoCo and Pinocchio, and Monte Carlo batches.

Run by hand (no assertions on time; it is not a test)::

    python benchmarks/bench_simulate.py [--dt 0.001] [--gain-batches 1 10 100 1000]
        [--soil-batches 1 5 50 200] [--soil-dt 0.001] [--soil-until all] [--soil-numpy] [--repeats 3]

Three parts, measured in one run (see benchmarks/SIMULATE.md for what each row and column is):

1. Single run. The cycle (default ``paper-dig``, without its constant tip load) at 1/dt (1 kHz)
   under the computed-torque law ``tau = M(q) (qdd_ref + kd (qd_ref - qd) + kp (q_ref - q)) +
   h(q, qd)`` with the gains kp = 100 1/s^2, kd = 20 1/s (passed to backhoe explicitly), the torque computed
   once per step from the state at its start and held over it (a digital controller at 1/dt):

   * ``backhoe.simulate(machine, cycle, controller="computed-torque", dt=dt, hold=True,
     cycle_loads=False, fast=True, gains={"kp": 100, "kd": 20})`` (the compiled numba kernel; force limits and end-stops on,
     and the run checks that neither acts, so the plant is the bare rigid body the other engines
     simulate), timed end to end, best of ``--repeats``; the first call, which compiles the
     kernel, is timed and printed separately;
   * MuJoCo from a Python loop: M from ``mj_fullM`` and h from ``qfrc_bias`` after
     ``mj_fwdPosition``/``mj_fwdVelocity`` (RK4) or ``mj_step1`` (Euler), the torque put into
     ``qfrc_applied``, then ``mj_step`` (RK4) or ``mj_step2`` (semi-implicit Euler) at dt;
   * Pinocchio from a Python loop: M from ``pin.crba``, h from ``pin.nonLinearEffects``, and
     ``pin.aba`` in a classical RK4 step or a semi-implicit Euler step at dt.

   Each engine's own model of the machine (tests/reference_models.py) computes its control law.

2. Monte Carlo over gains: B rollouts of the same cycle (no tip load) in one ``simulate`` call
   with ``gains={"kp": (B, n), "kd": (B, n)}``, kp = omega^2 and kd = 2 zeta omega drawn per
   rollout and joint, omega ~ U(``--omega``) rad/s, zeta ~ U(``--zeta``), rollout 0 with the
   defaults (omega = 10, zeta = 1); on the compiled kernel (``fast=True``).

3. Monte Carlo over soils: B rollouts of ``--soil-cycle`` (default ``work-cycle``) cut after the
   segment ``--soil-until`` (default ``all``: the whole cycle), ``terrain=--terrain``, computed torque,
   ``soil=[...]`` of B soils: the presets, then presets with cohesion c and friction angle phi
   each scaled by a seeded U(1 - s, 1 + s), s = ``--soil-spread``; on the compiled kernel
   (``--soil-numpy``: the numpy path, milliseconds per step) at ``--soil-dt`` (default 1 ms).

The batches are nested (batch B's rollouts are the first B of the largest batch), so the first
rollouts of every batch are compared with the same rollouts of the smaller batches.
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import sys
import time
from pathlib import Path

import mujoco
import numba
import numpy as np
import pinocchio as pin

import backhoe
from backhoe.cycles.spec import Cycle, load_cycle
from backhoe.hydraulics.geometry import cylinder_kinematics
from backhoe.soil import load_soil, soil_names

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import reference_models as rm  # noqa: E402
from machine_info import cpu_model, usable_cpus  # noqa: E402

KP, KD = 100.0, 20.0  # the engines' law; backhoe is given the same gains explicitly
LIMIT_TOL = 1e-6  # N m: |tau - tau_command| above this counts as a force limit acting


def best_of(fn, repeats: int, cheap: float = 1.0):
    """(fn's last result, the best wall time, the number of runs): reruns fn up to `repeats`
    times as long as a run takes under `cheap` seconds."""
    t0 = time.perf_counter()
    out = fn()
    best, runs = time.perf_counter() - t0, 1
    while runs < repeats and best < cheap:
        del out
        t0 = time.perf_counter()
        out = fn()
        best, runs = min(best, time.perf_counter() - t0), runs + 1
    return out, best, runs


def spread(x, fmt: str) -> str:
    """'min / median / max' of x."""
    x = np.asarray(x, dtype=float)
    return " / ".join(format(v, fmt) for v in (x.min(), np.median(x), x.max()))


def scaled_cycle(cycle, s: float) -> Cycle:
    """The joint-segment cycle with every duration and every joint's travel scaled by s."""
    cyc = load_cycle(cycle)
    if s == 1.0:
        return cyc
    start = np.degrees(cyc.start)
    segs, pose = [], start
    for seg in cyc.segments:
        if seg.kind != "joint" or seg.duration is None:
            raise SystemExit(f"--gain-scale needs joint segments with durations; '{seg.name}'")
        target = np.asarray(seg.target_deg)
        new_target = pose + s * (target - pose)
        dur = seg.duration if isinstance(seg.duration, list) else [seg.duration]
        segs.append(
            seg.model_copy(
                update={"duration": [s * d for d in dur], "target_deg": new_target.tolist()}
            )
        )
        pose = new_target
    return Cycle(
        name=f"{cyc.name} x{s:g}",
        start=cyc.start,
        segments=tuple(segs),
        machine_dof=cyc.machine_dof,
        description=f"{cyc.name} scaled by {s:g} in duration and travel",
    )


def cut_cycle(cycle, until: str) -> Cycle:
    """The cycle's segments up to and including the one named `until` ('all': the whole cycle)."""
    cyc = load_cycle(cycle)
    if until == "all":
        return cyc
    names = [seg.name for seg in cyc.segments]
    if until not in names:
        raise SystemExit(f"--soil-until: cycle '{cyc.name}' has segments {names}; got '{until}'")
    k = names.index(until) + 1
    if k == len(names):
        return cyc
    return dataclasses.replace(
        cyc,
        name=f"{cyc.name} [{names[0]}..{until}]",
        segments=tuple(cyc.segments[:k]),
        description=f"{cyc.name} up to the end of '{until}'",
    )


def stroke_margin(machine, q) -> np.ndarray:
    """The smallest distance [m] of any cylinder from its end-stops over each rollout: q (B, N, n)
    -> (B,); negative where an end-stop was entered."""
    cyl = machine.hydraulics.cylinders if machine.hydraulics is not None else []
    if not cyl:
        return np.full(q.shape[0], np.nan)
    B, N, n = q.shape
    s, _, _ = cylinder_kinematics(machine, q.reshape(B * N, n))
    s = s.reshape(B, N, -1)
    lo = np.array([c.length_min for c in cyl])
    hi = np.array([c.length_max for c in cyl])
    return np.minimum(s - lo, hi - s).min(axis=(1, 2))


def mujoco_run(machine, ref, dt, integrator):
    """Computed torque on MuJoCo; returns q (N, n) in backhoe coordinates and the seconds."""
    model, data = rm.mujoco_model(machine)
    model.opt.timestep = dt
    model.opt.integrator = {
        "rk4": mujoco.mjtIntegrator.mjINT_RK4,
        "euler": mujoco.mjtIntegrator.mjINT_EULER,
    }[integrator]
    off = machine.theta_offset
    qr, vr, ar = ref.q + off, ref.qd, ref.qdd
    N, n = qr.shape
    out = np.empty((N, n))
    M = np.zeros((n, n))
    data.qpos[:] = qr[0]
    data.qvel[:] = vr[0]
    t0 = time.perf_counter()
    for i in range(N):
        q, v = data.qpos, data.qvel
        out[i] = q
        if i == N - 1:
            break
        if integrator == "rk4":
            mujoco.mj_fwdPosition(model, data)
            mujoco.mj_fwdVelocity(model, data)
        else:
            mujoco.mj_step1(model, data)
        mujoco.mj_fullM(model, data, M)  # MuJoCo >= 3.3 signature (m, d, dst)
        a = ar[i] + KD * (vr[i] - v) + KP * (qr[i] - q)
        data.qfrc_applied[:] = M @ a + data.qfrc_bias
        if integrator == "rk4":
            mujoco.mj_step(model, data)
        else:
            mujoco.mj_step2(model, data)
    sec = time.perf_counter() - t0
    return out - off, sec


def pinocchio_run(machine, ref, dt, integrator):
    """Computed torque on Pinocchio (aba); returns q (N, n) in backhoe coordinates and seconds."""
    model, data, _ = rm.pinocchio_model(machine)
    off = machine.theta_offset
    qr, vr, ar = ref.q + off, ref.qd, ref.qdd
    N, n = qr.shape
    out = np.empty((N, n))
    q, v = qr[0].copy(), vr[0].copy()
    h = dt
    t0 = time.perf_counter()
    for i in range(N):
        out[i] = q
        if i == N - 1:
            break
        M = rm.pin_mass_matrix(model, data, q)
        a = ar[i] + KD * (vr[i] - v) + KP * (qr[i] - q)
        tau = M @ a + pin.nonLinearEffects(model, data, q, v)
        if integrator == "rk4":
            a1 = pin.aba(model, data, q, v, tau)
            v2 = v + 0.5 * h * a1
            a2 = pin.aba(model, data, q + 0.5 * h * v, v2, tau)
            v3 = v + 0.5 * h * a2
            a3 = pin.aba(model, data, q + 0.5 * h * v2, v3, tau)
            v4 = v + h * a3
            a4 = pin.aba(model, data, q + h * v3, v4, tau)
            q = q + h / 6 * (v + 2 * v2 + 2 * v3 + v4)
            v = v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        else:
            v = v + h * pin.aba(model, data, q, v, tau)
            q = q + h * v
    sec = time.perf_counter() - t0
    return out - off, sec


def best_engine(run, repeats):
    """The engine loop's q and its best time over `repeats` runs (each run times itself)."""
    best, q = np.inf, None
    for _ in range(repeats):
        q, sec = run()
        best = min(best, sec)
    return q, best


class Nested:
    """Keeps the first `keep` rollouts' q of each batch and compares a batch's first rollouts
    with the same rollouts of the batches before it (the batches are nested)."""

    def __init__(self, keep: int = 10):
        self.keep, self.q = keep, None

    def compare(self, q) -> str:
        k = min(q.shape[0], self.keep)
        head = np.array(q[:k])
        if self.q is None:
            self.q = head
            return "-"
        m = min(k, self.q.shape[0])
        diff = float(np.max(np.abs(head[:m] - self.q[:m])))
        if k > self.q.shape[0]:
            self.q = head
        return f"{diff:.1e} rad"


def single_run(args, machine, dt, t_first):
    ref = backhoe.sample_cycle(machine, args.cycle, dt=dt)
    T = float(ref.t[-1] - ref.t[0])
    N = ref.t.size
    print(
        f"\n1. single run: cycle '{args.cycle}' without its tip load ({T:.2f} s, {N - 1:,} steps "
        f"of {dt * 1e3:g} ms), computed torque kp = {KP:g} 1/s^2, kd = {KD:g} 1/s, torque held "
        f"over each step; seconds: best of {args.repeats}\n"
    )

    def run(integrator="rk4"):
        return backhoe.simulate(
            machine, args.cycle, controller="computed-torque", dt=dt, integrator=integrator,
            hold=True, cycle_loads=False, fast=True, gains={"kp": KP, "kd": KD},
        )  # fmt: skip

    res, t_bh, runs = best_of(run, args.repeats, cheap=np.inf)
    res_e, t_e, _ = best_of(lambda: run("semi-implicit-euler"), args.repeats, cheap=np.inf)
    limit = float(np.max(np.abs(res.tau - res.tau_command)))
    margin = float(stroke_margin(machine, res.q[None])[0])
    print(
        f"backhoe first simulate() call (numba compiles the kernel, then runs): {t_first:.2f} s; "
        f"later calls {t_bh:.4f} s (best of {runs}), so about {t_first - t_bh:.2f} s of compiling"
    )
    print(
        f"backhoe plant check: max |tau - tau_command| = {limit:.2e} N m (force limits idle), "
        f"smallest stroke margin {margin * 1e3:.1f} mm (end-stops idle), success {res.success}\n"
    )
    rows = [("backhoe.simulate, RK4, hold=True (kernel)", t_bh, res.q),
            ("backhoe.simulate, semi-implicit Euler (kernel)", t_e, res_e.q)]  # fmt: skip
    for integ in ("rk4", "euler"):
        q, sec = best_engine(lambda integ=integ: mujoco_run(machine, ref, dt, integ), args.repeats)
        rows.append((f"MuJoCo mj_step, {'RK4' if integ == 'rk4' else 'Euler'}", sec, q))
    for integ in ("rk4", "euler"):
        q, sec = best_engine(
            lambda integ=integ: pinocchio_run(machine, ref, dt, integ), args.repeats
        )
        label = "RK4" if integ == "rk4" else "semi-implicit Euler"
        rows.append((f"Pinocchio aba, {label}", sec, q))
    head = (
        f"{'engine':<42} {'seconds':>8} {'x real time':>12} {'x backhoe':>10} "
        f"{'max|dq| vs backhoe':>19} {'max|q_ref - q|':>15}"
    )
    print(head)
    print("-" * len(head))
    for label, sec, q in rows:
        dq = float(np.max(np.abs(q - res.q)))
        err = float(np.max(np.abs(ref.q - q)))
        print(
            f"{label:<42} {sec:>8.4f} {T / sec:>12.1f} {t_bh / sec:>10.3f} "
            f"{dq:>15.2e} rad {err:>11.2e} rad"
        )
    print(
        "\n'x real time' = cycle duration / wall time; 'x backhoe' = backhoe's time / this "
        "engine's time (> 1: faster than backhoe)."
    )
    return res


def gains_mc(args, machine, dt, res_single):
    n = machine.n
    cyc = scaled_cycle(args.cycle, args.gain_scale)
    ref = backhoe.sample_cycle(machine, cyc, dt=dt)
    T = float(ref.t[-1] - ref.t[0])
    N = ref.t.size
    rng = np.random.default_rng(args.seed)
    Bmax = max(args.gain_batches)
    omega = rng.uniform(*args.omega, size=(Bmax, n))
    zeta = rng.uniform(*args.zeta, size=(Bmax, n))
    omega[0], zeta[0] = np.sqrt(KP), KD / (2 * np.sqrt(KP))  # rollout 0: the defaults
    kp_all, kd_all = omega**2, 2 * zeta * omega
    print(
        f"\n2. Monte Carlo over gains ({args.gain_integrator}): cycle '{cyc.name}' without its "
        f"tip load ({T:.2f} s, "
        f"{N - 1:,} steps of {dt * 1e3:g} ms), computed torque, kp = omega^2, kd = 2 zeta omega "
        f"per rollout and joint, omega ~ U({args.omega[0]:g}, {args.omega[1]:g}) rad/s, "
        f"zeta ~ U({args.zeta[0]:g}, {args.zeta[1]:g}), seed {args.seed}; rollout 0 the defaults; "
        f"compiled kernel (fast=True); seconds: best of up to {args.repeats} for runs under 1 s\n"
    )
    head = (
        f"{'B':>5} {'seconds':>8} {'ms/rollout':>10} {'rollouts/s':>10} {'steps/s':>8} "
        f"{'x RT each':>9} "
        f"{'x RT summed':>11} {'max|q_ref - q| [rad] min / median / max':>40} {'limited':>7} "
        f"{'stops':>5} {'vs smaller B':>12}"
    )
    print(head)
    print("-" * len(head))
    nested = Nested()
    checks = []
    r = None
    for B in args.gain_batches:
        gains = {"kp": kp_all[:B], "kd": kd_all[:B]}
        del r

        def run(gains=gains):
            return backhoe.simulate(
                machine, cyc, controller="computed-torque", dt=dt, integrator=args.gain_integrator,
                hold=True, cycle_loads=False, gains=gains, fast=True,
            )  # fmt: skip

        r, sec, _ = best_of(run, args.repeats)
        err = np.max(np.abs(r.q_ref - r.q), axis=(1, 2))
        limited = int(np.sum(np.max(np.abs(r.tau - r.tau_command), axis=(1, 2)) > LIMIT_TOL))
        stops = int(np.sum(stroke_margin(machine, r.q) < 0))
        diff = nested.compare(r.q)
        ok = "" if np.all(r.outcomes.integration_ok) else f"  INTEGRATION FAILED: {r.message}"
        print(
            f"{B:>5} {sec:>8.3f} {sec / B * 1e3:>10.2f} {B / sec:>10.1f} {B * (N - 1) / sec:>8.2g} "
            f"{T / sec:>9.1f} "
            f"{B * T / sec:>11.0f} {spread(err, '.2e'):>40} {limited:>7} {stops:>5} "
            f"{diff:>12}{ok}"
        )
        if B == Bmax:
            checks = list(dict.fromkeys([0, int(np.argmin(err)), int(np.argmax(err))]))
    # consistency: the batch's rollouts against single runs with the same gains
    print()
    if res_single is not None and args.gain_scale == 1.0 and args.gain_integrator == "rk4":
        d0 = float(np.max(np.abs(r.q[0] - res_single.q)))
        print(
            f"rollout 0 (kp = 100, kd = 20) of B = {Bmax} vs the single run: max|dq| = {d0:.1e} rad"
        )
    for j in checks[1:]:
        s = backhoe.simulate(
            machine, cyc, controller="computed-torque", dt=dt, cycle_loads=False, fast=True,
            gains={"kp": kp_all[j], "kd": kd_all[j]}, integrator=args.gain_integrator,
        )  # fmt: skip
        print(
            f"rollout {j} of B = {Bmax} (max|q_ref - q| {np.max(np.abs(r.q_ref[j] - r.q[j])):.2e} "
            f"rad) vs a single run with its gains: max|dq| = {np.max(np.abs(r.q[j] - s.q)):.1e} rad"
        )
    # the kernel against the numpy path on a few rollouts at a coarse step
    k = min(3, Bmax)
    g = {
        "kp": kp_all[checks] if checks else kp_all[:k],
        "kd": kd_all[checks] if checks else kd_all[:k],
    }
    rs = [
        backhoe.simulate(
            machine,
            cyc,
            controller="computed-torque",
            dt=args.check_dt,
            cycle_loads=False,
            gains=g,
            fast=fast,
            integrator=args.gain_integrator,
        )  # fmt: skip
        for fast in (True, False)
    ]
    print(
        f"kernel vs numpy path (fast=False), rollouts {checks or list(range(k))} at dt = "
        f"{args.check_dt * 1e3:g} ms: max|dq| = {np.max(np.abs(rs[0].q - rs[1].q)):.1e} rad, "
        f"max|dtau| = {np.max(np.abs(rs[0].tau - rs[1].tau)):.1e} N m"
    )
    print(
        "\n'x RT each' = cycle duration / batch wall time (each rollout's real-time factor); "
        "'x RT summed' = B x that; 'limited' = rollouts in which a force limit acted "
        f"(|tau - tau_command| > {LIMIT_TOL:g} N m); 'stops' = rollouts that entered an end-stop; "
        "'vs smaller B' = max|dq| of the first rollouts against the same rollouts of the smaller "
        "batches."
    )


def soil_mc(args, machine):
    dt = args.soil_dt
    cyc = cut_cycle(args.soil_cycle, args.soil_until)
    ref = backhoe.sample_cycle(machine, cyc, dt=dt)
    T = float(ref.t[-1] - ref.t[0])
    N = ref.t.size
    full = backhoe.sample_cycle(machine, args.soil_cycle, dt=dt)
    presets = [load_soil(name) for name in soil_names()]
    Bmax = max(args.soil_batches)
    rng = np.random.default_rng(args.seed + 1)
    s = args.soil_spread
    fc = rng.uniform(1 - s, 1 + s, size=Bmax)
    fphi = rng.uniform(1 - s, 1 + s, size=Bmax)
    soils = []
    for i in range(Bmax):
        base = presets[i % len(presets)]
        if i < len(presets):
            soils.append(base)
        else:
            soils.append(
                dataclasses.replace(
                    base, c=base.c * fc[i], phi=base.phi * fphi[i], name=f"{base.name}~{i}"
                )
            )
    cap = machine.bucket.heaped_capacity
    fast = False if args.soil_numpy else True
    # warm-up: the soil path's first call (payload dynamics code, soil model set-up)
    t0 = time.perf_counter()
    backhoe.simulate(
        machine, cyc, controller="computed-torque", soil=soils[:1], dt=0.05, terrain=args.terrain,
        fast=fast,
    )  # fmt: skip
    t_warm = time.perf_counter() - t0
    print(
        f"\n3. Monte Carlo over soils: cycle '{cyc.name}' ({T:.2f} s of the whole cycle's "
        f"{float(full.t[-1] - full.t[0]):.2f} s, {N - 1:,} steps of {dt * 1e3:g} ms), terrain "
        f"{args.terrain}, computed torque (default gains), soil model mckyes; rollouts 0-"
        f"{len(presets) - 1} the presets {', '.join(soil_names())}, then presets in turn with c "
        f"and phi each x U({1 - s:g}, {1 + s:g}), seed {args.seed + 1}; fast={fast} "
        f"({'compiled kernel' if fast else 'numpy path'}); heaped capacity "
        f"{cap * 1e3:g} L; each batch run once, after a warm-up run at 50 ms ({t_warm:.2f} s)\n"
    )
    head = (
        f"{'B':>4} {'seconds':>8} {'ms/step':>8} {'rollouts/s':>10} {'x RT each':>9} "
        f"{'x RT summed':>11} {'peak |F| [kN] min / median / max':>33} "
        f"{'payload [L] min / median / max':>31} {'full':>4} {'max|q_ref - q| [rad]':>22} "
        f"{'vs smaller B':>12} {'success':>9}"
    )
    print(head)
    print("-" * len(head))
    nested = Nested()
    for B in args.soil_batches:
        t0 = time.perf_counter()
        r = backhoe.simulate(
            machine, cyc, controller="computed-torque", soil=soils[:B], dt=dt, integrator="rk4",
            terrain=args.terrain, fast=fast,
        )  # fmt: skip
        sec = time.perf_counter() - t0
        F = np.max(np.linalg.norm(r.soil_force, axis=-1), axis=1)
        V = r.payload_volume.max(axis=1)  # the most the bucket held (dump segments empty it)
        full_n = int(np.sum(V >= cap * (1 - 1e-9)))
        err = np.max(np.abs(r.q_ref - r.q), axis=(1, 2))
        diff = nested.compare(r.q)
        ok = (
            "" if np.all(r.outcomes.integration_ok) else f"  INTEGRATION FAILED: {r.message}"
        )  # soil runs leave the path (no soil model in the controller)
        print(
            f"{B:>4} {sec:>8.2f} {sec / (N - 1) * 1e3:>8.2f} {B / sec:>10.3f} {T / sec:>9.3f} "
            f"{B * T / sec:>11.2f} {spread(F / 1e3, '.2f'):>33} {spread(V * 1e3, '.1f'):>31} "
            f"{full_n:>4} {spread(err, '.2f'):>22} {diff:>12} "
            f"{f'{int(np.sum(r.outcomes.success))}/{B}':>9}{ok}"
        )
        del r
    print(
        "\n'ms/step' = batch wall time / steps (the whole batch); 'peak |F|' = the largest soil "
        "force on the tip over each rollout; 'payload' = the most the bucket held; 'full' = "
        "rollouts that filled it to the heaped capacity; 'max|q_ref - q|' min / median / max (computed "
        "torque does not model the soil); 'success' = rollouts that kept their reference and "
        "limits."
    )
    if args.soil_dt_check:
        soil_dt_check(args, machine, cyc, presets, fast)


def soil_dt_check(args, machine, cyc, presets, fast):
    """The presets (one batch of five) at each step of --soil-dt-check: how far the soil results
    at the Monte Carlo's step are from converged."""
    names = [p.name for p in presets]
    print(
        f"\nstep check: the {len(presets)} presets on '{cyc.name}' at each dt; per preset "
        "peak |F| [kN] / largest payload [L] / max|q_ref - q| [rad]\n"
    )
    head = f"{'dt [ms]':>7} {'seconds':>8} " + " ".join(f"{x:>19}" for x in names)
    print(head)
    print("-" * len(head))
    for dt in args.soil_dt_check:
        t0 = time.perf_counter()
        r = backhoe.simulate(
            machine, cyc, controller="computed-torque", soil=presets, dt=dt, integrator="rk4",
            terrain=args.terrain, fast=fast,
        )  # fmt: skip
        sec = time.perf_counter() - t0
        F = np.max(np.linalg.norm(r.soil_force, axis=-1), axis=1) / 1e3
        V = r.payload_volume.max(axis=1) * 1e3
        err = np.max(np.abs(r.q_ref - r.q), axis=(1, 2))
        cells = " ".join(
            f"{f'{f:.2f} / {v:.1f} / {e:.2f}':>19}" for f, v, e in zip(F, V, err, strict=True)
        )
        print(f"{dt * 1e3:>7g} {sec:>8.2f} {cells}", flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--machine", default="mini-backhoe", help="preset name or machine file")
    ap.add_argument("--cycle", default="paper-dig", help="cycle of parts 1 and 2")
    ap.add_argument("--dt", type=float, default=1e-3, help="step of parts 1 and 2 [s]")
    ap.add_argument("--repeats", type=int, default=3, help="best of this many for cheap timings")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--skip-single", action="store_true", help="leave out part 1")
    ap.add_argument("--skip-gains", action="store_true", help="leave out part 2")
    ap.add_argument("--skip-soils", action="store_true", help="leave out part 3")
    g = ap.add_argument_group("part 2, Monte Carlo over gains")
    g.add_argument("--gain-batches", type=int, nargs="+", default=[1, 10, 100, 1000])
    g.add_argument(
        "--gain-scale",
        type=float,
        default=1.0,
        help="scale the cycle's durations and travel (joint cycles only; default 1)",
    )
    g.add_argument("--gain-integrator", default="rk4", choices=["rk4", "semi-implicit-euler"])
    g.add_argument("--omega", type=float, nargs=2, default=[5.0, 15.0], metavar=("LO", "HI"))
    g.add_argument("--zeta", type=float, nargs=2, default=[0.7, 1.2], metavar=("LO", "HI"))
    g.add_argument(
        "--check-dt",
        type=float,
        default=1e-2,
        help="step of the kernel vs numpy cross-check on 3 rollouts [s] (default 0.01)",
    )
    s = ap.add_argument_group("part 3, Monte Carlo over soils")
    s.add_argument("--soil-batches", type=int, nargs="+", default=[1, 5, 50, 200])
    s.add_argument("--soil-cycle", default="work-cycle")
    s.add_argument(
        "--soil-until",
        default="all",
        help="cut the soil cycle after this segment ('all': the whole cycle, the default)",
    )
    s.add_argument("--soil-dt", type=float, default=1e-3, help="step of part 3 [s]")
    s.add_argument("--soil-spread", type=float, default=0.2, help="relative spread of c and phi")
    s.add_argument("--terrain", default="flat:-0.6")
    s.add_argument(
        "--soil-numpy",
        action="store_true",
        help="run the soil batches on the numpy path (fast=False) instead of the compiled kernel",
    )
    s.add_argument(
        "--soil-dt-check",
        type=float,
        nargs="+",
        default=[],
        metavar="DT",
        help="also run the presets at these steps [s] to see the soil results' step dependence "
        "(off by default; 0.001 takes about 75 s)",
    )
    args = ap.parse_args(argv)
    t_start = time.perf_counter()

    machine = backhoe.load_machine(args.machine)
    dt = args.dt
    print("machine info")
    print(f"  cpu:      {cpu_model()} ({usable_cpus()} usable CPUs)")
    print(f"  platform: {platform.platform()}")
    print(
        f"  python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}, "
        f"pinocchio {pin.__version__}, mujoco {mujoco.__version__}, backhoe {backhoe.__version__}"
    )
    print(f"  machine:  {args.machine} (n = {machine.n})")
    # warm-up: the Lagrange-Euler code generation (numpy path), then the kernel's compilation
    t0 = time.perf_counter()
    backhoe.simulate(machine, args.cycle, dt=0.05, cycle_loads=False, fast=False)
    print(
        f"  warm-up: Lagrange-Euler code generation and a coarse numpy run "
        f"{time.perf_counter() - t0:.2f} s"
    )
    t0 = time.perf_counter()
    backhoe.simulate(machine, args.cycle, dt=dt, cycle_loads=False, fast=True)
    t_first = time.perf_counter() - t0
    print(f"  warm-up: first simulate() call on the kernel (compiles it) {t_first:.2f} s")

    res = None if args.skip_single else single_run(args, machine, dt, t_first)
    if not args.skip_gains:
        gains_mc(args, machine, dt, res)
    if not args.skip_soils:
        soil_mc(args, machine)
    print(f"\nwhole script: {time.perf_counter() - t_start:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
