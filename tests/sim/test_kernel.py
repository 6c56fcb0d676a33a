"""The compiled kernel (backhoe.sim.kernel): against the numpy path of backhoe.simulate, its
moment arms against the one source of the cylinder geometry, and its on-disk cache.

References: the numpy path (simulate(fast=False)) integrates the same ODE with the same RK4
steps, so the two agree to rounding (soil runs too, since the cut is continuous in time); backhoe.hydraulics.api.cylinder_jacobian gives ds/dq from
hydraulics/geometry.py.

Tests that need numba fail without it, unless BACKHOE_ALLOW_NO_NUMBA=1 lets them skip.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from helpers import preset_data
from reference_models import random_machine

import backhoe
import backhoe.sim.setup
from backhoe.dynamics import cache, lagrange, symbolic, tracing
from backhoe.dynamics.point_mass import point_mass_lines
from backhoe.hydraulics.api import cylinder_jacobian
from backhoe.kinematics.chain import frames
from backhoe.sim import result as result_module
from backhoe.sim.kernel import arms, codegen  # numba itself is imported there, optionally
from backhoe.sim.kernel import soil as kernel_soil
from backhoe.sim.recording import Recording
from backhoe.sim.reference import plane_axes

SRC = str(Path(backhoe.__file__).parents[1])


# --------------------------------------------------------------------------------------------
# the kernel against the numpy path: one table
# --------------------------------------------------------------------------------------------

EXACT = dict(q=1e-12, tau=(1e-10, 1e-7), cylinder_force=(1e-10, 1e-6), energy=(1e-12, 1e-9))
LOADED = dict(q=1e-12, tau=(1e-10, 1e-7), soil_force=(0, 1e-9))
SOIL = dict(q=1e-7, payload_volume=(0, 1e-9), soil_force=(1e-6, None))  # atol relative to peak


def _heavier(m):
    return dataclasses.replace(m, mass=m.mass + np.array([0.0, 0.0, 10.0]))


def _stops_q0(m):
    """Started past the bucket's stroke end and 0.2 rad off the boom's reference."""
    lo, hi = backhoe.joint_limits(m).T
    q0 = backhoe.sample_cycle(m, "paper-dig", dt=1e-2).q[0] + [-0.2, 0.0, 0.0]
    q0[2] = hi[2] + 0.02
    return q0


def _batch_q0(m):
    rng = np.random.default_rng(20261212)
    return backhoe.sample_cycle(m, "paper-dig", dt=1e-2).q[0] + rng.normal(scale=1e-3, size=(3, 3))


# soil runs once at the 10 rad/s computed-torque gains and otherwise at the 50 rad/s default: with
# the cut continuous in time (the soil's mobilisation) the two runs agree to rounding at both
CT10 = {"kp": 100.0, "kd": 20.0}
TERRAIN = "profile:1.0,-0.45,2.0,-0.6,2.6,-0.75,3.5,-0.65"
CASES = {
    # id: (machine, cycle, simulate keywords (callables of the machine are evaluated), tolerances)
    "bare": ("mini", "paper-dig", dict(cycle_loads=False), EXACT),
    "bare, mismatched model": ("mini", "paper-dig", dict(cycle_loads=False, model=_heavier), EXACT),
    "pd-gravity": ("mini", "paper-dig", dict(cycle_loads=False, controller="pd-gravity"), EXACT),
    "pd-gravity, mismatched model": ("mini", "paper-dig", dict(
        cycle_loads=False, controller="pd-gravity", model=_heavier), EXACT),
    "limits and stops act": ("mini", "paper-dig", dict(
        cycle_loads=False, q0=_stops_q0, gains={"kp": [400.0] * 3, "kd": [40.0] * 3}), EXACT),
    "batch of 3": ("mini", "paper-dig", dict(cycle_loads=False, q0=_batch_q0), EXACT),
    "cycle loads, paper-dig": ("mini", "paper-dig", {}, LOADED),
    "cycle loads, work-cycle": ("mini", "work-cycle", {}, LOADED),
    "soil mckyes": ("mini", "work-cycle", dict(
        soil="loam", soil_model="mckyes", terrain="flat:-0.6", gains=CT10), SOIL),
    "soil balovnev": ("mini", "work-cycle", dict(
        soil="loam", soil_model="balovnev", terrain="flat:-0.6"), SOIL),
    "soil constant": ("mini", "work-cycle", dict(
        soil=backhoe.ResistiveForce(3000.0, 0.1, 0.2), soil_model="constant",
        terrain="flat:-0.6"), SOIL),
    "soil on a terrain profile": ("mini", "work-cycle", dict(
        soil="loam", soil_model="balovnev", terrain=TERRAIN), SOIL),
    "4-DOF": ("swing", "work-cycle-swing", dict(cycle_loads=False), EXACT),
    # semi-implicit Euler: the same generated module as RK4 (a flag of the loop), no new compile
    "semi-implicit euler": ("mini", "paper-dig", dict(
        cycle_loads=False, integrator="semi-implicit-euler"), EXACT),
    "semi-implicit euler, limits and stops act": ("mini", "paper-dig", dict(
        cycle_loads=False, q0=_stops_q0, gains={"kp": [400.0] * 3, "kd": [40.0] * 3},
        integrator="semi-implicit-euler"), EXACT),
    "semi-implicit euler, cycle loads": ("mini", "work-cycle", dict(
        integrator="semi-implicit-euler"), LOADED),
    # the constant soil: no failure-angle search (McKyes' is converged to its own tolerance,
    # which Euler's rougher cut at 10 ms exposes: 5e-6 of the peak; Balovnev at these gains
    # blows up under Euler at 10 ms, whose stability region is smaller than RK4's)
    "semi-implicit euler, soil constant": ("mini", "work-cycle", dict(
        soil=backhoe.ResistiveForce(3000.0, 0.1, 0.2), soil_model="constant",
        terrain="flat:-0.6", integrator="semi-implicit-euler"), SOIL),
}  # fmt: skip


@pytest.mark.parametrize("case", list(CASES))
def test_kernel_equals_numpy_path(case, request, requires_numba):
    name, cycle, kw, tol = CASES[case]
    m = request.getfixturevalue(name)
    kw = {k: v(m) if callable(v) and k in ("model", "q0") else v for k, v in kw.items()}
    a = backhoe.simulate(m, cycle, dt=1e-2, fast=False, **kw)
    b = backhoe.simulate(m, cycle, dt=1e-2, fast=True, **kw)
    assert np.all(a.outcomes.integration_ok), a.message
    assert a.verdict == b.verdict  # the same outcomes (success means more than integrating)
    assert b.q.shape == a.q.shape
    if "soil" in kw:
        assert np.abs(a.soil_force).max() > 1e3  # it digs
        if kw["terrain"] == "flat:-0.6":
            _assert_dump_empties_the_bucket(m, a)
    if tol is LOADED:
        assert np.abs(a.soil_force).max() > 1e3  # the loads act
    if case == "limits and stops act":
        lo, hi = backhoe.joint_limits(m).T
        assert (np.abs(a.tau - a.tau_command) > 1.0).any(axis=1).sum() > 10  # limited steps
        assert ((a.q > hi) | (a.q < lo)).any(axis=1).sum() > 10  # past a stroke end
    np.testing.assert_allclose(b.q, a.q, atol=tol["q"])
    for field, (rtol, atol) in ((k, v) for k, v in tol.items() if k != "q"):
        ref = getattr(a, field)
        if atol is None:  # relative to the peak
            rtol, atol = 0, rtol * np.abs(ref).max()
        np.testing.assert_allclose(getattr(b, field), ref, rtol=rtol, atol=atol, err_msg=field)


def _same_outcomes(a, b):
    for k, x in vars(a).items():
        y = getattr(b, k)
        if x is None or y is None or isinstance(x, tuple):
            assert x == y, k
        else:
            np.testing.assert_array_equal(np.asarray(y), np.asarray(x), err_msg=k)


@pytest.mark.parametrize("case", list(CASES))
def test_kernel_outcomes_equal_those_of_its_arrays_and_lean_recording(case, request,
                                                                      requires_numba):  # fmt: skip
    """The outcomes the kernel counts as it runs equal outcomes_of on its full recording (the
    numpy path's computation), and record="outcomes" (nothing kept) or a subset gives the same
    outcomes with the left-out series None."""
    name, cycle, kw, _ = CASES[case]
    m = request.getfixturevalue(name)
    kw = {k: v(m) if callable(v) and k in ("model", "q0") else v for k, v in kw.items()}
    full = backhoe.simulate(m, cycle, dt=1e-2, fast=True, **kw)
    from_arrays = result_module.outcomes_of(
        _recording_of(full), _run_like(full, m, kw), full.t
    )  # fmt: skip
    _same_outcomes(full.outcomes, from_arrays)
    lean = backhoe.simulate(m, cycle, dt=1e-2, fast=True, record="outcomes", **kw)
    _same_outcomes(full.outcomes, lean.outcomes)
    assert lean.success == full.success and lean.q is None and lean.soil_force is None
    some = backhoe.simulate(m, cycle, dt=1e-2, fast=True, record=["q", "soil_force"], **kw)
    _same_outcomes(full.outcomes, some.outcomes)
    np.testing.assert_array_equal(some.q, full.q)
    np.testing.assert_array_equal(some.soil_force, full.soil_force)
    assert some.tau is None and some.payload_volume is None
    with pytest.raises(backhoe.InputError, match="energy needs q and qd"):
        _ = lean.energy


def test_record_refuses_unknown_names(mini):
    for bad in ("some", ["q", "torque"], 3):
        with pytest.raises(backhoe.InputError, match="`record`"):
            backhoe.simulate(mini, "paper-dig", dt=1e-2, record=bad)


def test_kernel_series_are_writable_and_disjoint(mini, requires_numba):
    """The kernel's series are views of one block (sim.compiled._recording): each is writable
    and writing one leaves every other as it was, batched or not, with and without a tip force."""
    names = list(backhoe.sim.setup.RECORDABLE)
    for kw in (dict(cycle_loads=False), dict(q0=_batch_q0(mini))):
        r = backhoe.simulate(mini, "paper-dig", dt=1e-2, fast=True, **kw)
        before = {k: getattr(r, k).copy() for k in names}
        for k in names:
            getattr(r, k)[...] = np.nan
            for other in names:
                if other != k:
                    np.testing.assert_array_equal(getattr(r, other), before[other], err_msg=k)
            getattr(r, k)[...] = before[k]
        if kw.get("cycle_loads") is False:
            assert not np.any(r.soil_force)  # zeroed, not left as the block's old contents


@pytest.mark.parametrize("case", ["limits and stops act", "limits off", "batch of 3",
                                  "soil mckyes", "4-DOF"])  # fmt: skip
def test_cylinder_forces_after_the_loop_equal_the_loops(case, request, monkeypatch,
                                                          requires_numba):  # fmt: skip
    """simulate's kernel computes the recorded cylinder forces after its loop from the stage-1
    cosines and sines it kept (codegen.run_fast(cs=...)); the loop computing them at every
    sample (cs=None, as backhoe.env's steps do) gives every series bit for bit the same, where
    the relief limits clip (and with them off) too."""
    name, cycle, kw, _ = CASES["limits and stops act" if case == "limits off" else case]
    m = request.getfixturevalue(name)
    kw = {k: v(m) if callable(v) and k in ("model", "q0") else v for k, v in kw.items()}
    if case == "limits off":
        kw["force_limits"] = False
    late = backhoe.simulate(m, cycle, dt=1e-2, fast=True, **kw)
    run_fast, seen = codegen.run_fast, []

    def in_loop(*args, cs=None, **kwargs):
        seen.append(cs is not None)
        return run_fast(*args, **kwargs)

    monkeypatch.setattr(codegen, "run_fast", in_loop)
    loop = backhoe.simulate(m, cycle, dt=1e-2, fast=True, **kw)
    assert seen and all(seen)  # the late path was the one taken
    assert np.abs(loop.cylinder_force).max() > 1e3
    for k in backhoe.sim.setup.RECORDABLE:
        np.testing.assert_array_equal(getattr(late, k), getattr(loop, k), err_msg=k)
    _same_outcomes(late.outcomes, loop.outcomes)
    seen.clear()  # without the commands kept, the forces are the loop's
    alone = backhoe.simulate(m, cycle, dt=1e-2, fast=True, record=["cylinder_force"], **kw)
    assert seen and not any(seen) and alone.tau_command is None
    np.testing.assert_array_equal(alone.cylinder_force, late.cylinder_force)


def test_forces_after_the_loop_are_the_arms_and_count_non_finite_samples_once(mini, rng,
                                                                               requires_numba):  # fmt: skip
    """The generated module's `forces` (the cylinder forces after the loop): u / ds with ds the
    moment arms of arms.cylinder_state_cs at the kept cosines and sines, clipped to [-pull,
    push] with the limits on; a sample whose force is not finite adds to the non-finite count
    only when the loop found its other outputs finite (CS[6] = 1), so it counts once."""
    mod = sys.modules[codegen.build(mini).kernel.py_func.__module__]
    N, lo_hi = 50, backhoe.joint_limits(mini)
    ang = rng.uniform(lo_hi[:, 0], lo_hi[:, 1], (N, 3)) + mini.theta_offset
    CS = np.empty((7, N))
    CS[0:6:2], CS[1:6:2], CS[6] = np.cos(ang).T, np.sin(ang).T, 1.0
    geo, cyl = arms.geometry(mini), mini.hydraulics.cylinders
    push, pull = (np.array([getattr(c, f"{x}_capacity") for c in cyl]) for x in ("push", "pull"))
    ds = np.array([arms.moment_arms_cs(*CS[:6, i], geo) for i in range(N)])
    CMD = rng.uniform(-2, 2, (N, 3)) * push * np.abs(ds)  # beyond capacity now and then
    CS[0, 7] = np.nan  # a non-finite force, the rest of the sample finite: counted
    CS[0, 9], CS[6, 9] = np.nan, 0.0  # the loop counted this sample already
    for limits in (True, False):
        F, ST = np.zeros((N, 3)), np.zeros(11)
        mod.forces(CS, CMD, F, ST, geo, push, pull, limits, N)
        w = CMD / ds
        want = np.clip(w, -pull, push) if limits else w
        ok = np.isfinite(CS[:6]).all(axis=0)
        np.testing.assert_allclose(F[ok], want[ok], rtol=1e-12)
        assert np.isnan(F[[7, 9], 0]).all() and ST[10] == 1 and not ST[:10].any()
        assert limits == bool((np.abs(w[ok] - want[ok]) > 0).any())  # the clip acted


def _recording_of(r):
    """The Recording of a kernel run's result, without the kernel's statistics."""
    one = r.q.ndim == 2
    arrays = [x[None] if one else x for x in (r.q, r.qd, r.qdd, r.tau, r.tau_command,
                                              r.cylinder_force, r.soil_force, r.payload_volume)]  # fmt: skip
    ok = np.asarray(r.outcomes.integration_ok).reshape(-1)
    return Recording(*arrays, r.t.size, ok)


def _run_like(r, m, kw):
    """What outcomes_of reads of a Run, for the result r of simulate(m, ..., **kw)."""
    lo, hi = backhoe.joint_limits(m).T
    hyd = m.hydraulics.cylinders
    plant = SimpleNamespace(lo=lo, hi=hi, push=np.array([c.push_capacity for c in hyd]),
                            pull=np.array([c.pull_capacity for c in hyd]))  # fmt: skip
    q_ref = r.q_ref if r.q_ref.ndim == 2 else r.q_ref[0]
    return SimpleNamespace(
        B=1 if r.q.ndim == 2 else r.q.shape[0], n=m.n, single=r.q.ndim == 2, machine=m,
        ref=SimpleNamespace(traj=SimpleNamespace(q=q_ref)), plant=plant,
        tracking_tolerance=backhoe.sim.setup.TRACKING_TOLERANCE, force_limits=True,
        end_stops=True,
    )  # fmt: skip


def _assert_dump_empties_the_bucket(m, a):
    """The payload fills, and the dump segment empties it linearly to zero at its end."""
    ref = backhoe.sample_cycle(m, "work-cycle", dt=1e-2)
    (idx,) = ref.dump_segments
    sel = np.flatnonzero(ref.segment == idx)
    assert a.payload_volume[sel[0] - 1] > 0.01
    assert a.payload_volume[sel[-1]] == pytest.approx(0, abs=1e-15)
    assert np.all(np.diff(a.payload_volume[sel]) < 0)


def test_kernel_soil_batch_equals_single_runs(mini, requires_numba):
    """A list of soils runs one rollout per soil, each as it would alone."""
    names = ["loam", "dry-sand", "clay-loam"]
    kw = dict(dt=1e-2, terrain="flat:-0.6", fast=True)
    batch = backhoe.simulate(mini, "work-cycle", soil=names, **kw)
    for j, name in enumerate(names):
        one = backhoe.simulate(mini, "work-cycle", soil=name, **kw)
        np.testing.assert_allclose(batch.q[j], one.q, atol=1e-12)
        np.testing.assert_allclose(batch.payload_volume[j], one.payload_volume, atol=1e-12)
    peak = np.abs(batch.soil_force).max(axis=(1, 2))
    assert np.ptp(peak) > 0.1 * peak.max()  # the soils differ


def test_kernel_refuses_what_it_cannot_do(mini, requires_numba):
    for kw in (dict(noise=1e-3), dict(controller="cylinder-pid"), dict(integrator="solve_ivp"),
               dict(hold=False)):  # fmt: skip
        with pytest.raises(backhoe.BackhoeError, match="`fast=True` needs"):
            backhoe.simulate(mini, "paper-dig", dt=1e-2, fast=True, **kw)


# --------------------------------------------------------------------------------------------
# the moment arms against hydraulics/geometry.py (through cylinder_jacobian)
# --------------------------------------------------------------------------------------------


def test_moment_arms_are_nan_where_the_four_bar_cannot_assemble():
    # side and connecting links of 0.12 m: the linkage assembles over the bucket's range but not
    # over about 30 % of a turn; there the kernel's arms are NaN (a failed run), as the numpy
    # path's, and elsewhere they are cylinder_jacobian's
    data = preset_data("mini-backhoe", hydraulics="synthetic")
    data["hydraulics"]["linkage"].update(side_link_length=0.12, connecting_link_length=0.12)
    m = backhoe.machine_from_dict(data, source="short links")
    q = np.tile(backhoe.joint_limits(m).mean(axis=1), (721, 1))
    q[:, 2] = np.linspace(-np.pi, np.pi, 721)
    geo = arms.geometry(m)
    got = np.array([arms.cylinder_state(*t, geo) for t in q + m.theta_offset])
    broken = np.zeros(len(q), bool)
    want = np.full((len(q), 2), np.nan)
    for i, row in enumerate(q):
        try:
            want[i] = (
                backhoe.cylinder_lengths(m, row, fast=False)[2],
                backhoe.cylinder_jacobian(m, row, fast=False)[2, 2],
            )
        except backhoe.InputError:
            broken[i] = True
    assert 0.1 < broken.mean() < 0.5
    assert np.all(np.isnan(got[broken, 2]) & np.isnan(got[broken, 5]))
    np.testing.assert_allclose(got[~broken][:, [2, 5]], want[~broken], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("name", ["mini", "swing"])
def test_moment_arms_equal_cylinder_jacobian(name, request, rng):
    m = request.getfixturevalue(name)
    lim = backhoe.joint_limits(m)
    q = lim[:, 0] + rng.random((50, m.n)) * (lim[:, 1] - lim[:, 0])
    k = m.n - 3
    jac = cylinder_jacobian(m, q)
    geo = arms.geometry(m)
    th = q + m.theta_offset
    got = np.array([arms.moment_arms(*t[k:], geo) for t in th])
    want = np.stack([jac[:, c, k + c] for c in range(3)], axis=1)
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)
    assert np.all(np.abs(want) > arms.arm_min(m))  # arm_min is below every sampled arm


@pytest.mark.parametrize("name", ["mini", "swing"])
def test_arm_slope_bounds_the_arm_within_a_step(name, request, rng):
    """Within a step the kernel skips the force limits while |u| < capacity * (|arm(q)| -
    arm_slope |x - q|) at a stage's angles x, so that must bound the arm: here for turns of up to
    0.05 rad (50 rad/s at 1 ms) from poses over the joint ranges, by cylinder_jacobian."""
    m = request.getfixturevalue(name)
    lim = backhoe.joint_limits(m)
    k = m.n - 3
    q = lim[:, 0] + rng.random((4000, m.n)) * (lim[:, 1] - lim[:, 0])
    x = np.clip(q + rng.uniform(-0.05, 0.05, q.shape), lim[:, 0], lim[:, 1])

    def arm(p):
        return np.stack([cylinder_jacobian(m, p)[:, c, k + c] for c in range(3)], axis=1)

    bound = np.abs(arm(q)) - arms.arm_slope(m) * np.abs(x - q)[:, k:]
    assert np.all(np.abs(arm(x)) >= bound)
    assert np.any(bound > arms.arm_min(m))  # tighter than the stroke range's smallest arm


# --------------------------------------------------------------------------------------------
# the on-disk cache
# --------------------------------------------------------------------------------------------

PROBE = """
import json, sys, backhoe
from backhoe.sim.kernel import codegen
m = backhoe.load_machine("mini-backhoe")
r = backhoe.simulate(m, "paper-dig", dt=1e-2, cycle_loads=False, fast=True)
b = codegen.build(m)
print(json.dumps(dict(success=bool(r.success), source_hit=b.source_hit, path=b.path,
                      compiled=b.compiled, compiled_hit=b.compiled_hit, q_end=r.q[-1].tolist())))
"""


def _probe(cache_dir):
    env = dict(os.environ, BACKHOE_CACHE_DIR=str(cache_dir), PYTHONPATH=SRC)
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True,
                         check=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def _cli(cache_dir):
    env = dict(os.environ, BACKHOE_CACHE_DIR=str(cache_dir), PYTHONPATH=SRC)
    cmd = [sys.executable, "-m", "backhoe", "simulate", "--machine", "mini-backhoe", "--cycle",
           "paper-dig", "--dt", "0.01", "--no-cycle-loads"]  # fmt: skip
    return subprocess.run(cmd, env=env, capture_output=True, text=True)


@pytest.fixture(scope="module")
def warm(tmp_path_factory):
    """A cache folder after one CLI run (the first compiles) and the second run's output."""
    d = tmp_path_factory.mktemp("cache")
    first, second = _cli(d), _cli(d)
    return d, first, second


def test_cli_announces_only_the_first_compile(warm, requires_numba):
    _, first, second = warm
    assert first.returncode == 0 and second.returncode == 0, first.stderr + second.stderr
    assert "backhoe: compiling the simulation kernel" in first.stderr
    assert "compiling" not in second.stderr and "deriving" not in second.stderr
    assert first.stdout == second.stdout  # the same run


def test_fresh_process_hits_the_cache(warm, requires_numba):
    d, _, _ = warm
    got = _probe(d)
    assert got["success"] and got["source_hit"] and got["compiled_hit"] and not got["compiled"]
    assert Path(got["path"]).parent == d / "kernel"


def test_same_process_hits_the_cache(warm, monkeypatch, mini, requires_numba):
    monkeypatch.setenv("BACKHOE_CACHE_DIR", str(warm[0]))
    assert codegen.build(mini) is codegen.build(mini)


def test_changed_parameter_misses(warm, monkeypatch, mini, requires_numba):
    monkeypatch.setenv("BACKHOE_CACHE_DIR", str(warm[0]))
    other = dataclasses.replace(mini, mass=mini.mass * 1.01)
    b, c = codegen.build(mini), codegen.build(other)
    assert b.key != c.key and not c.source_hit
    assert lagrange.parameter_values(other) != lagrange.parameter_values(mini)


def test_corrupt_entries_are_ignored_and_rewritten(warm, tmp_path, requires_numba):
    d = tmp_path / "cache"
    shutil.copytree(warm[0], d)
    want = _probe(warm[0])
    module = d / "kernel" / Path(want["path"]).name
    module.write_text("this is not python")
    for p in (d / "lagrange").glob("*.pickle"):
        p.write_bytes(b"not a pickle")
    got = _probe(d)
    assert got["success"] and not got["source_hit"]  # generated again
    assert got["q_end"] == want["q_end"]
    compile(module.read_text(), str(module), "exec")  # rewritten as a module
    assert _probe(d)["source_hit"]


def test_unwritable_cache_dir_still_runs(warm, tmp_path, requires_numba):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    got = _probe(blocker / "cache")  # a folder below a regular file cannot be made
    assert got["success"] and got["path"] is None and got["compiled"]
    assert got["q_end"] == _probe(warm[0])["q_end"]


BITS = """
import hashlib, json, backhoe
from backhoe.sim.kernel import codegen
from backhoe.sim.plant import payload_unit
m = backhoe.load_machine("mini-backhoe")
r = backhoe.simulate(m, "work-cycle", dt=1e-2, soil="loam", terrain="flat:-0.6", fast=True)
b = codegen.build(m, None, payload_unit(m))
h = hashlib.sha256()
for a in (r.q, r.qd, r.qdd, r.tau, r.soil_force, r.payload_volume):
    h.update(a.tobytes())
print(json.dumps(dict(compiled=b.compiled, compiled_hit=b.compiled_hit, digest=h.hexdigest())))
"""


@pytest.mark.xfail(
    "reassoc" in codegen._FASTMATH, strict=True,
    reason="reassociation makes numba's per-caller copies of the callees differ (codegen._FASTMATH)",
)  # fmt: skip
def test_compiled_and_cache_loaded_kernels_give_the_same_bits(tmp_path, requires_numba):
    """The process that compiles the soil kernel into an empty cache and a later one that loads
    it from numba's cache give every series bit for bit. With reassociation in the kernel's
    fast-math flags they do not (2026-12-18: q, qd, tau of this run differ at rounding level,
    amplified by the stalled cut at -0.6 m): numba links a re-optimised copy of each callee
    into each caller, and which copy runs depends on the load order (codegen._FASTMATH).
    Without it they agree (run then: 25 s, the soil kernel's compile)."""
    env = dict(os.environ, BACKHOE_CACHE_DIR=str(tmp_path), PYTHONPATH=SRC)

    def run():
        out = subprocess.run([sys.executable, "-c", BITS], env=env, capture_output=True,
                             text=True, check=True)  # fmt: skip
        return json.loads(out.stdout.strip().splitlines()[-1])

    fresh, loaded = run(), run()
    assert fresh["compiled"] and not fresh["compiled_hit"]
    assert loaded["compiled_hit"] and not loaded["compiled"]
    assert fresh["digest"] == loaded["digest"]


def test_compiled_on_disk_finds_numbas_cache_below_numba_cache_dir(tmp_path, monkeypatch):
    """With NUMBA_CACHE_DIR set numba writes its index below it, in a folder of its own naming
    (seen with numba 0.68: kernel_<hash>/k_<key>.run-<line>.py311.nbi), not next to the module;
    the compile notice then appeared on every run."""
    numba = pytest.importorskip("numba")
    module = tmp_path / "backhoe" / "kernel" / "k_abc.py"
    b = codegen.Build(kernel=None, key="abc", source_hit=True, path=str(module))
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path / "numba"))
    assert not b.compiled_on_disk()
    index = tmp_path / "numba" / "kernel_0123" / "k_abc.run-180.py311.nbi"
    index.parent.mkdir(parents=True)
    index.write_bytes(b"")
    assert b.compiled_on_disk()
    monkeypatch.setattr(numba.config, "CACHE_DIR", "")
    assert not b.compiled_on_disk()


def test_cache_write_is_atomic_and_reports_unwritable(tmp_path, monkeypatch):
    monkeypatch.setenv("BACKHOE_CACHE_DIR", str(tmp_path))
    path = cache.write("kind", "entry", b"one")
    assert path == tmp_path / "kind" / "entry" and cache.read("kind", "entry") == b"one"
    cache.write("kind", "entry", b"two")
    assert cache.read("kind", "entry") == b"two"
    assert [p.name for p in (tmp_path / "kind").iterdir()] == ["entry"]  # no temporary left
    (tmp_path / "file").write_text("")
    monkeypatch.setenv("BACKHOE_CACHE_DIR", str(tmp_path / "file"))
    assert cache.write("kind", "entry", b"x") is None and cache.read("kind", "entry") is None


def test_cache_folder_resolution(monkeypatch, tmp_path):
    monkeypatch.setenv("BACKHOE_CACHE_DIR", str(tmp_path / "a"))
    assert cache.cache_dir() == tmp_path / "a"
    monkeypatch.delenv("BACKHOE_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "x"))
    assert cache.cache_dir() == tmp_path / "x" / "backhoe"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert cache.cache_dir() == Path.home() / ".cache" / "backhoe"


def test_derivation_from_disk_equals_a_fresh_one(tmp_path, monkeypatch, mini):
    """The pickled derivation read back equals deriving again."""
    monkeypatch.setenv("BACKHOE_CACHE_DIR", str(tmp_path))
    structure = lagrange._structure(mini)
    fresh = symbolic.derive(structure)
    lagrange._derive.cache_clear()
    try:
        lagrange._derive(structure)  # derived and written
        assert list((tmp_path / "lagrange").glob("derivation_*.pickle"))
        lagrange._derive.cache_clear()
        again = lagrange._derive(structure)  # read from the disk
    finally:
        lagrange._derive.cache_clear()
    assert again.M == fresh.M and again.C == fresh.C and again.G == fresh.G
    assert again.params == fresh.params


def test_version_flag():
    out = subprocess.run([sys.executable, "-m", "backhoe", "--version"], capture_output=True,
                         text=True, env=dict(os.environ, PYTHONPATH=SRC))  # fmt: skip
    assert out.returncode == 0 and out.stdout.strip() == f"backhoe {backhoe.__version__}"


@pytest.mark.parametrize("alpha_deg", [30.0, 45.0, 70.0])
def test_kernel_fee_components_with_adhesion_equal_the_numpy_model(mini, alpha_deg):
    """The scalar FEE of the kernel (called as plain Python) gives the numpy model's H and V for
    a soil with adhesion, the term the presets (c_a = 0) leave unexercised."""
    soil = backhoe.soil.Soil(15e3, 20e3, 10e3, np.radians(20.0), np.radians(10.0))
    P = kernel_soil.soil_parameters("mckyes", soil, 0, mini.bucket, 0.0)
    d, alpha = 0.2, np.radians(alpha_deg)
    h, v, beta = kernel_soil.cutting_force(P, d, alpha, 0.0, -1.0)
    r = backhoe.soil.soil_force("mckyes", soil, d, mini.bucket.width, alpha)
    assert h == pytest.approx(float(r.horizontal), rel=1e-9)
    assert v == pytest.approx(float(r.vertical), rel=1e-9, abs=1e-9)
    assert beta == pytest.approx(float(r.failure_angle), abs=1e-6)


@pytest.mark.parametrize("alpha_deg", [20.0, 45.0, 80.0])
def test_kernel_fee_warm_newton_finds_the_cold_search_minimum(alpha_deg):
    """From a previous angle within one grid step, the kernel's warm search (Newton on the
    analytic slopes) lands on the minimum the cold grid-and-parabola search (soil_force's
    algorithm) finds, as the hydraulic kernel's bracketing parabolas do: the same angle to 1e-8
    rad and the same FEE objective to 1e-13; from farther off, or from an inadmissible angle, it
    falls back to the grid (the same bits)."""
    soil = backhoe.soil.Soil(15e3, 20e3, 10e3, np.radians(20.0), np.radians(10.0))
    alpha = np.radians(alpha_deg)
    args = (alpha, soil.phi, soil.delta, soil.gamma * 0.2, soil.c, soil.c_a, 1e3)
    cold = kernel_soil.fee_beta(*args, math.nan)
    assert 0.0 < cold < np.pi / 2
    f_cold = kernel_soil.fee_objective(cold, *args)
    h = kernel_soil.GRID_H
    for off in np.linspace(-0.9, 0.9, 7) * h:
        for newton in (True, False):  # the torque kernel's search, the hydraulic kernel's
            warm = kernel_soil.fee_beta(*args, cold + off, newton)
            assert warm == pytest.approx(cold, abs=1e-8)
            assert kernel_soil.fee_objective(warm, *args) == pytest.approx(f_cold, rel=1e-13)
    for far in (cold + 3 * h, -1.0, 2.0):
        assert kernel_soil.fee_beta(*args, far) == cold


@pytest.mark.parametrize("name", ["mini", "swing"])
def test_traced_closed_forms_equal_the_dynamics(name, request):
    """The kernel's closed forms from the traced recursion (tracing.closed_form_lines, used for
    4 joints), run as plain Python: M equals backhoe.mass_matrix, C qd + G equals
    inverse_dynamics at qdd = 0 and G equals gravity_torque, to 1e-12 of their largest entry."""
    m = request.getfixturevalue(name)
    ns = {}
    src = tracing.closed_form_lines(m, "dyn", "dynamics")
    src += tracing.closed_form_lines(m, "grav", "gravity")
    exec("\n".join(src), ns)  # noqa: S102 - the library's own generated source
    rng = np.random.default_rng(20261217)
    n = m.n
    for _ in range(5):
        q, qd = rng.uniform(-1.0, 1.0, n), rng.normal(size=n)
        th = q + m.theta_offset
        cs = [x for j in range(n) for x in (math.cos(th[j]), math.sin(th[j]))]
        out = np.array(ns["dyn"](*cs, *qd, *m.gravity))
        M, bias = out[: n * n].reshape(n, n), out[n * n :]
        M_ref = backhoe.mass_matrix(m, q)
        bias_ref = backhoe.inverse_dynamics(m, q, qd, np.zeros(n))
        g_ref = backhoe.gravity_torque(m, q)
        np.testing.assert_allclose(M, M_ref, rtol=0, atol=1e-12 * np.abs(M_ref).max())
        np.testing.assert_allclose(bias, bias_ref, rtol=0, atol=1e-12 * np.abs(bias_ref).max())
        grav = np.array(ns["grav"](*cs, *m.gravity))
        np.testing.assert_allclose(grav, g_ref, rtol=0, atol=1e-12 * np.abs(g_ref).max())


def _with_bucket(m, rng):
    """A random 4-DOF machine (reference_models) with the 4-DOF preset's bucket, its payload's
    centre of mass moved to a random point of the last link's plane [m]."""
    bucket = backhoe.load_machine("mini-backhoe-swing").bucket
    com = rng.uniform(-0.5, 0.5, 2)
    return dataclasses.replace(m, bucket=dataclasses.replace(bucket, payload_com=com))


@pytest.mark.parametrize("which", ["swing", "random"])
def test_point_mass_closed_forms_equal_the_traced_ones(which, swing):
    """The unit payload's closed forms from the point's Jacobian (dynamics.point_mass, M =
    J^T J, C qd + G = J^T (Jdot qd - g), used beyond 3 joints), run as plain Python, equal the
    traced recursion's (closed_form_lines) and backhoe.mass_matrix / inverse_dynamics at qdd =
    0 of payload_unit(machine) to 1e-12 of their largest entry, at random states (with
    gravity along a random direction too); both leave the same exact zeros in M (the solve
    skips them), and a machine with mass off the last link is refused."""
    rng = np.random.default_rng(20261218)
    m = swing if which == "swing" else _with_bucket(random_machine(rng, 4), rng)
    unit = backhoe.sim.plant.payload_unit(m)
    point = point_mass_lines(unit, "point")
    traced = tracing.closed_form_lines(unit, "traced", "dynamics")
    ns = {}
    exec("\n".join(point + traced), ns)  # noqa: S102 - the library's own generated source
    n = m.n
    assert codegen._zeros_of("\n".join(point), n) == codegen._zeros_of("\n".join(traced), n)
    for k in range(8):
        q, qd = rng.uniform(-np.pi, np.pi, n), rng.normal(size=n) * 2.0
        g = m.gravity if k % 2 == 0 else rng.normal(size=3) * 5.0
        th = q + unit.theta_offset
        cs = [x for j in range(n) for x in (math.cos(th[j]), math.sin(th[j]))]
        got = np.array(ns["point"](*cs, *qd, *g))
        want = np.array(ns["traced"](*cs, *qd, *g))
        M, bias = got[: n * n].reshape(n, n), got[n * n :]
        um = dataclasses.replace(unit, gravity=np.asarray(g, dtype=float))
        M_ref = backhoe.mass_matrix(um, q, fast=False)
        bias_ref = backhoe.inverse_dynamics(um, q, qd, np.zeros(n), fast=False)
        for x, ref in ((M, want[: n * n].reshape(n, n)), (M, M_ref), (bias, want[n * n :]),
                       (bias, bias_ref)):  # fmt: skip
            np.testing.assert_allclose(x, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    with pytest.raises(ValueError, match="mass only on its last link"):
        point_mass_lines(m, "plant")


def test_plane_axes_of_a_swing_machine_are_the_frames_rotation(swing):
    """The digging plane's axes the 4-DOF kernel's recording turns the tip force into the base
    frame with (sim.reference.plane_axes, the swing's rotation formed entry by entry) equal the
    first two columns of frame {1}'s rotation from kinematics.chain.frames bit for bit, for the
    preset and a random 4-DOF machine (theta offset, alpha = 90 deg), angles beyond 2 pi too."""
    rng = np.random.default_rng(20261218)
    for m in (swing, random_machine(rng, 4)):
        q = rng.uniform(-7.0, 7.0, (200, m.n))
        got = plane_axes(m, q)
        want = frames(m, q)[:, 1, :3, :2]
        assert got.shape == want.shape and np.array_equal(got, want)


@pytest.mark.parametrize("model", ["mckyes", "balovnev", "zelenin", "constant"])
def test_kernel_cutting_force_cs_equals_cutting_force(mini, model):
    """The torque kernel's cutting force from the rake's unit vector (cutting_force_cs, run as
    plain Python: no atan2 and no sines and cosines inside the clamp range, Newton turning the
    warm angle's cosine and sine) equals cutting_force at the rake's angle, inside the clamp
    range and outside it (where the force is scaled and the rake held), cold and warm, to
    1e-12 relative (Newton's two searches differ by rounding only); the failure angle to 1e-9
    rad, its cosine and sine to 1e-12."""
    soil = (backhoe.ResistiveForce(3000.0, 0.1, 0.2) if model == "constant"
            else backhoe.soil.load_soil("loam"))  # fmt: skip
    P = kernel_soil.soil_parameters(model, soil, 0, mini.bucket, 0.5)
    d, q = 0.2, 1.5e3
    for alpha in np.radians([5.0, 20.0, 20.5, 35.0, 60.0, 89.9, 90.0, 100.0, 150.0]):
        ka, za = math.cos(alpha), math.sin(alpha)
        want = kernel_soil.cutting_force(P, d, alpha, q, math.nan)
        got = kernel_soil.cutting_force_cs(P, d, ka, za, q, math.nan, math.nan, math.nan)
        warm = want[2] + 0.5 * kernel_soil.GRID_H  # a previous angle half a grid step off
        want_w = kernel_soil.cutting_force(P, d, alpha, q, warm)
        got_w = kernel_soil.cutting_force_cs(P, d, ka, za, q, warm, math.cos(warm), math.sin(warm))
        for w, g in ((want, got), (want_w, got_w)):
            assert g[:2] == pytest.approx(w[:2], rel=1e-12, abs=1e-9, nan_ok=True)
            assert model == "zelenin" or np.all(np.isfinite(g[:2]))  # (no Zelenin numbers)
            if model == "mckyes":
                assert g[2] == pytest.approx(w[2], abs=1e-9)
                assert g[3:] == pytest.approx((math.cos(w[2]), math.sin(w[2])), abs=1e-12)
            else:
                assert math.isnan(g[2]) and math.isnan(w[2])


def test_kernel_solve_leaves_out_exact_zeros_of_the_mass_matrix(swing):
    """The entries of M the 4-DOF solve leaves out (the exact zeros of the traced closed forms of
    the plant and of the unit payload, zero_entries) are exact zeros of backhoe.mass_matrix at random states,
    for both: the swing row and column off the diagonal."""
    unit = backhoe.sim.plant.payload_unit(swing)
    rng = np.random.default_rng(20261217)
    q = rng.uniform(-np.pi, np.pi, (50, swing.n))
    for m in (swing, unit):
        zeros = codegen.zero_entries(m)
        assert zeros == {(0, 1), (0, 2), (0, 3), (1, 0), (2, 0), (3, 0)}
        M = backhoe.mass_matrix(m, q, fast=False)  # the recursion (fast-math sums round)
        for r, c in zeros:
            assert np.all(M[:, r, c] == 0.0)
