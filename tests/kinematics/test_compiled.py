"""The compiled tip and cylinder kinematics (numba) give the numpy path's numbers.

Reference: the numpy path (``fast=False``) of the same function: the DH chain of
backhoe.kinematics.chain (checked against Pinocchio in tests/cross) and the cylinder geometry of
backhoe.hydraulics.geometry (checked against the seed paper in tests/hydraulics). Each case runs
the kernel the dispatcher picks: the one-state entry, the serial batch and the parallel batch
(threshold lowered so the batch stays small), on the lean path (float C-contiguous arrays) and
on the validated one (lists, strided arrays).
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import backhoe
from backhoe import batching
from backhoe.errors import BackhoeError, InputError

SRC = str(Path(__file__).resolve().parents[2] / "src")
RTOL = 1e-12  # issue 14: compiled == numpy to 1e-12 relative


def _twisted_swing():
    """mini-backhoe-swing with the swing's twist 7 deg off 90, a swing offset d and nonzero
    theta offsets: no structural zero of the 4-DOF chain is left."""
    m = backhoe.load_machine("mini-backhoe-swing")
    return m.replace(
        alpha=m.alpha + np.radians([7.0, 0.0, 0.0, 0.0]),
        d=m.d + np.array([0.0, 0.05, -0.02, 0.03]),
        theta_offset=np.array([0.1, 0.05, -0.03, 0.02]),
    )


MACHINES = {
    "mini-backhoe": lambda: backhoe.load_machine("mini-backhoe"),
    "mini-backhoe-swing": lambda: backhoe.load_machine("mini-backhoe-swing"),
    "twisted-swing": _twisted_swing,
}
_cache: dict = {}


def machine(name):
    if name not in _cache:
        _cache[name] = MACHINES[name]()
    return _cache[name]


FUNCTIONS = {
    "tip_position": backhoe.tip_position,
    "tip_jacobian": backhoe.tip_jacobian,
    "cylinder_lengths": backhoe.cylinder_lengths,
    "cylinder_jacobian": backhoe.cylinder_jacobian,
}
# shape -> (rows or None for one (n,) vector, parallel threshold, how q is passed)
SHAPES = {
    "single": (None, 10**9, "array"),
    "single-list": (None, 10**9, "list"),
    "one-row": (1, 10**9, "array"),
    "serial": (37, 10**9, "array"),
    "serial-strided": (37, 10**9, "strided"),
    "parallel": (2500, 100, "array"),
    "parallel-list": (300, 100, "list"),
}


def _poses(m, rows):
    """Poses inside the stroke-limited joint ranges (the four-bar assembles there)."""
    lim = backhoe.joint_limits(m)
    rng = np.random.default_rng(11 + m.n)
    q = rng.uniform(lim[:, 0], lim[:, 1], (1 if rows is None else rows, m.n))
    return q[0] if rows is None else q


def _as(q, how):
    if how == "list":
        return q.tolist()
    if how == "strided":
        return np.asfortranarray(q)
    return q


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("name", MACHINES)
@pytest.mark.parametrize("fn", FUNCTIONS)
def test_compiled_equals_numpy(fn, name, shape, requires_numba, monkeypatch):
    from backhoe.hydraulics import compiled as hyd
    from backhoe.kinematics import compiled as kin

    rows, par, how = SHAPES[shape]
    monkeypatch.setattr(kin, "PARALLEL_MIN", par)
    monkeypatch.setattr(hyd, "PARALLEL_MIN", par)
    m = machine(name)
    q = _poses(m, rows)
    got = FUNCTIONS[fn](m, _as(q, how), fast=True)
    want = FUNCTIONS[fn](m, q, fast=False)
    assert got.shape == want.shape
    scale = np.max(np.abs(want))
    assert np.max(np.abs(got - want)) <= RTOL * scale


@pytest.mark.parametrize("fast", [None, True, False])
@pytest.mark.parametrize("fn", FUNCTIONS)
def test_bad_input_is_reported_on_every_path(fn, fast, requires_numba):
    f, m = FUNCTIONS[fn], machine("mini-backhoe")
    for bad, what in ((np.array([0.0, np.nan, 0.0]), "finite"), (np.array([0, 0, 2e12]), "within")):
        with pytest.raises(InputError, match=f"`q` must be {what}"):
            f(m, bad.astype(float), fast=fast)
        with pytest.raises(InputError, match=f"`q` must be {what}"):
            f(m, np.stack([np.zeros(3), bad]).astype(float), fast=fast)
    with pytest.raises(InputError, match=r"`q` must have shape \(3,\)"):
        f(m, np.zeros(4), fast=fast)
    with pytest.raises(InputError, match="`machine` must be a backhoe Machine"):
        f("mini-backhoe", np.zeros(3), fast=fast)
    with pytest.raises(InputError, match="`fast` must be True, False or None"):
        f(m, np.zeros(3), fast="yes")


@pytest.mark.parametrize("fast", [None, True])
def test_cylinders_need_hydraulics_and_an_assembling_four_bar(fast, requires_numba):
    m = machine("mini-backhoe")
    bare = m.replace(hydraulics=None)
    for f in (backhoe.cylinder_lengths, backhoe.cylinder_jacobian):
        with pytest.raises(BackhoeError, match="hydraulics"):
            f(bare, np.zeros(3), fast=fast)
    # a connecting link too short to reach the bucket pin from the side link: no assembly
    fb = dataclasses.replace(m.hydraulics.linkage, connecting_length=1e-3)
    short = m.replace(hydraulics=dataclasses.replace(m.hydraulics, linkage=fb))
    for f in (backhoe.cylinder_lengths, backhoe.cylinder_jacobian):
        with pytest.raises(InputError, match="four-bar cannot assemble"):
            f(short, np.zeros((5, 3)), fast=fast)


def test_without_numba_the_numpy_path_gives_the_numbers(monkeypatch):
    m = machine("mini-backhoe")
    q = np.zeros(3)
    want = {k: f(m, q, fast=False) for k, f in FUNCTIONS.items()}
    monkeypatch.setattr(batching, "HAS_NUMBA", False)
    for k, f in FUNCTIONS.items():
        np.testing.assert_array_equal(f(m, q), want[k])
        with pytest.raises(InputError, match="`fast=True` needs numba"):
            f(m, q, fast=True)


SHARED = """
import json, sys, backhoe, numpy as np
m = backhoe.load_machine("mini-backhoe")
q = np.zeros(3)
KERNELS = ("backhoe.kinematics.compiled", "backhoe.hydraulics.compiled")
backhoe.tip_position(m, q), backhoe.cylinder_jacobian(m, q)
first = [k in sys.modules for k in KERNELS]
backhoe.inverse_dynamics(m, q, q, q, fast=True)  # loads the dynamics kernels (and numba)
backhoe.tip_position(m, q), backhoe.cylinder_jacobian(m, q)
print(json.dumps(dict(first=first, after=[k in sys.modules for k in KERNELS])))
"""


def test_the_automatic_switch_is_shared_with_the_dynamics(requires_numba):
    # a one-off call stays on numpy (no numba load); once any compiled kernels are loaded, the
    # automatic choice (fast=None) takes the compiled path here too (backhoe.batching.use_fast)
    env = dict(os.environ, PYTHONPATH=SRC)
    out = subprocess.run([sys.executable, "-c", SHARED], env=env, capture_output=True, text=True,
                         check=True)  # fmt: skip
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got == {"first": [False, False], "after": [True, True]}
