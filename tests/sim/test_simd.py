"""The batched SIMD kernel (backhoe.sim.kernel.simd) against the one-rollout kernel, rollout by
rollout: the same outcome statistics within rounding. One machine (mini-backhoe), so CI
compiles one SIMD module (see benchmarks/SIMULATE.md for its compile time)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import backhoe
from backhoe.sim.kernel import codegen, simd

B = 19  # not a multiple of simd.LANES (4): a last group with spare lanes


def _gains(n, seed):
    rng = np.random.default_rng(seed)
    w, z = rng.uniform(5, 15, (B, n)), rng.uniform(0.7, 1.2, (B, n))
    return {"kp": w**2, "kd": 2 * z * w}


def _run(monkeypatch, on_simd, **kw):
    monkeypatch.setattr(simd, "MIN_BATCH", 1 if on_simd else 10**9)
    return backhoe.simulate(fast=True, record="outcomes", cycle_loads=False, **kw).outcomes


def _assert_same(a, b, span):
    # the SIMD loop runs the same operations without reassociation and in vector order, so
    # the tracking error agrees to rounding: 1e-12 of the reference's range of q [rad]
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "tracking_error_max":
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-12 * span, err_msg=f.name)
        elif isinstance(x, np.ndarray) and x.dtype.kind == "f":
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-12, err_msg=f.name)
        else:
            assert np.array_equal(x, y), f.name


@pytest.mark.parametrize(
    "controller, integrator",
    [("computed-torque", "rk4"), ("pd-gravity", "rk4"), ("computed-torque", "semi-implicit-euler")],
)
def test_simd_batch_equals_the_one_rollout_kernel(monkeypatch, controller, integrator):
    m = backhoe.load_machine("mini-backhoe")
    kw = dict(machine=m, cycle="paper-dig", dt=1e-3, integrator=integrator, controller=controller,
              gains=_gains(m.n, 1))  # fmt: skip
    if controller == "pd-gravity":
        kw["gains"] = {k: v * 40 for k, v in kw["gains"].items()}
    # a tolerance half the rollouts keep, so that the first-exceeded times are compared too
    err = _run(monkeypatch, False, **kw).tracking_error_max.max(axis=1)
    kw["tracking_tolerance"] = float(np.median(err))
    calls, one = [], codegen.run_fast
    monkeypatch.setattr(codegen, "run_fast", lambda *x, **k: calls.append(1) or one(*x, **k))
    a = _run(monkeypatch, True, **kw)
    assert not calls  # every rollout ran on the SIMD kernel
    b = _run(monkeypatch, False, **kw)
    span = np.ptp(backhoe.simulate(m, "paper-dig", dt=1e-2, fast=False).q_ref, axis=0).max()
    _assert_same(a, b, span)
    # the first-exceeded times were exercised: some rollouts left the tolerance, some not
    assert 0 < np.sum(a.tracking_ok) < B


def test_a_lane_out_of_range_falls_back_to_the_one_rollout_kernel(monkeypatch):
    m = backhoe.load_machine("mini-backhoe")
    qd0 = np.zeros((B, m.n))
    qd0[5, 2] = 80.0  # |h qd| = 0.08 rad > 0.05: beyond the SIMD turn's Taylor range
    q0 = np.tile(backhoe.simulate(m, "paper-dig", dt=1e-2, fast=False).q_ref[0], (B, 1))
    kw = dict(machine=m, cycle="paper-dig", dt=1e-3, gains=_gains(m.n, 2), q0=q0, qd0=qd0)
    calls, one = [], codegen.run_fast
    monkeypatch.setattr(codegen, "run_fast", lambda *x, **k: calls.append(1) or one(*x, **k))
    a = _run(monkeypatch, True, **kw)
    assert len(calls) == 1  # rollout 5 alone, rerun on the one-rollout kernel
    _assert_same(a, _run(monkeypatch, False, **kw), 1.0)
