"""The compiled dynamics (numba) give the numpy path's numbers.

Reference: the numpy Newton-Euler path (``fast=False``) of the same function, itself checked
against Pinocchio and the Lagrange-Euler closed forms in tests/dynamics and tests/cross. Every
case runs each kernel family the dispatcher picks by batch size: the one-state entries, the
generic serial and parallel kernels and the straight-line code of the machine's structure
(serial and parallel; the size thresholds are lowered so the batches stay small).

"Relative" is per state: the largest |difference| among a state's outputs (its n torques, or
the n x n entries of its matrix) over the largest |value| among them, so a component near zero
is held to the scale of its state's other terms.

The Coriolis matrix has no Newton-Euler numpy path; its reference is the definition that
"lagrange-euler" implements (C_ij = sum_k Gamma_ijk qd_k with Gamma symmetric in j, k and
C(q, qd) qd the velocity torque), computed on the numpy Newton-Euler path by polarisation:
C(q, qd) e_j = (h(qd + e_j) - h(qd - e_j)) / 4 with h(v) = rnea(q, v, 0, g=0); for mini-backhoe
it is also checked against the "lagrange-euler" numbers themselves (the SymPy terms of the
swing and twisted machines take minutes to derive).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from reference_models import random_machine, random_states

import backhoe
from backhoe import batching
from backhoe.dynamics import api, newton_euler
from backhoe.errors import BackhoeError, InputError

SRC = str(Path(__file__).resolve().parents[2] / "src")
RTOL = 1e-12  # the bound: compiled == numpy to 1e-12 relative


def _twisted(n: int):
    """random_machine (COM z, products of inertia, d, theta offsets nonzero on some links) with
    every twist off the multiples of 90 deg, so no structural zero of alpha is left."""
    m = random_machine(np.random.default_rng(7 + n), n)
    return m.replace(alpha=m.alpha + np.deg2rad(np.arange(1, n + 1) * 7.0))


MACHINES = {
    "mini-backhoe": lambda: backhoe.load_machine("mini-backhoe"),
    "mini-backhoe-swing": lambda: backhoe.load_machine("mini-backhoe-swing"),
    "twisted-3": lambda: _twisted(3),
    "twisted-4": lambda: _twisted(4),
}
_cache: dict = {}


def machine(name):
    if name not in _cache:
        _cache[name] = MACHINES[name]()
    return _cache[name]


# batch shapes -> (rows, PARALLEL_MIN, STRUCTURED_MIN) for the kernel each one exercises
SHAPES = {
    "single": (None, 4096, 100_000),
    "one-row": (1, 4096, 100_000),
    "generic-serial": (37, 4096, 100_000),
    "generic-parallel": (70, 50, 100_000),
    "structured-serial": (70, 4096, 50),
    "structured-parallel": (70, 50, 50),
}


def _call(fn, m, rows, rng, fast):
    n = m.n
    q, qd, qdd = random_states(rng, n, 1 if rows is None else rows)
    if rows is None:
        q, qd, qdd = q[0], qd[0], qdd[0]
    tau = 1e4 * qdd
    load = backhoe.ResistiveForce(force=2e4, digging_angle=0.4, split_angle=0.3)
    return {
        "inverse": lambda: backhoe.inverse_dynamics(m, q, qd, qdd, fast=fast),
        "inverse-paper": lambda: backhoe.inverse_dynamics(
            m, q, qd, qdd, load=load, conventions="paper", fast=fast
        ),
        "inverse-load": lambda: backhoe.inverse_dynamics(m, q, qd, qdd, load=load, fast=fast),
        "inverse-tip-force": lambda: backhoe.inverse_dynamics(
            m, q, qd, qdd, load=np.array([3e3, -2e4, 1e3]), fast=fast
        ),
        "forward": lambda: backhoe.forward_dynamics(m, q, qd, tau, fast=fast),
        "forward-load": lambda: backhoe.forward_dynamics(m, q, qd, tau, load=load, fast=fast),
        "mass": lambda: backhoe.mass_matrix(m, q, fast=fast),
        "gravity": lambda: backhoe.gravity_torque(m, q, fast=fast),
        "gravity-paper": lambda: backhoe.gravity_torque(m, q, conventions="paper", fast=fast),
        "coriolis": lambda: (
            backhoe.coriolis_matrix(m, q, qd, fast=True) if fast else _christoffel(m, q, qd)
        ),
    }[fn]()


def _christoffel(m, q, qd):
    """C(q, qd) by polarisation of the numpy Newton-Euler velocity torque (module docstring)."""
    Q, V = np.atleast_2d(q), np.atleast_2d(qd)
    cols = []
    for j in range(m.n):
        e = np.zeros(m.n)
        e[j] = 1.0
        h = [newton_euler.rnea(m, Q, V + s * e, None, None) for s in (1.0, -1.0)]
        cols.append((h[0] - h[1]) / 4)
    C = np.stack(cols, axis=-1)
    return C if np.ndim(q) == 2 else C[0]


def _close(got, want, single: bool):
    """Per state (module docstring): max |got - want| <= RTOL * max |want| over its outputs;
    `single`: the result is one state's (no batch axis)."""
    assert got.shape == want.shape
    rows = want.reshape(1 if single else want.shape[0], -1)
    err = np.abs(got.reshape(rows.shape) - rows).max(axis=1)
    scale = np.abs(rows).max(axis=1)
    assert np.all(err <= RTOL * scale), np.max(err / scale)


FUNCTIONS = ["inverse", "inverse-paper", "inverse-load", "inverse-tip-force", "forward",
             "forward-load", "mass", "gravity", "gravity-paper", "coriolis"]  # fmt: skip


def _cases():
    """Every function x machine x shape, except that the straight-line code, compiled per machine
    structure and kind (CI's fresh cache compiles each), runs every kind for mini-backhoe,
    inverse dynamics for the others and the swing's loaded kinds; in parallel, mini-backhoe's inverse dynamics. The Coriolis
    matrix runs the straight-line code at every size: serial for every machine, in parallel for
    mini-backhoe."""
    for fn in FUNCTIONS:
        for name in MACHINES:
            for shape in SHAPES:
                if fn == "coriolis":
                    if shape in ("single", "one-row", "generic-serial") or (
                        shape == "generic-parallel" and name == "mini-backhoe"
                    ):
                        yield fn, name, shape
                    continue
                if shape == "structured-parallel" and (name != "mini-backhoe" or fn != "inverse"):
                    continue
                swing_load = name == "mini-backhoe-swing" and fn in ("inverse-load", "forward-load")
                if shape == "structured-serial" and name != "mini-backhoe" and fn != "inverse":
                    if not swing_load:  # the load in the swing's frame {1}, not the base's
                        continue
                yield fn, name, shape


@pytest.mark.parametrize(("fn", "name", "shape"), list(_cases()))
def test_compiled_equals_numpy(fn, name, shape, requires_numba, monkeypatch):
    from backhoe.dynamics import compiled

    rows, par, struct = SHAPES[shape]
    monkeypatch.setattr(compiled, "PARALLEL_MIN", par)
    monkeypatch.setattr(compiled, "STRUCTURED_MIN", struct)
    monkeypatch.setattr(compiled, "LOADED_MIN", struct)  # generic stays generic once loaded
    m = machine(name)
    got = _call(fn, m, rows, np.random.default_rng(3), True)
    want = _call(fn, m, rows, np.random.default_rng(3), False)
    _close(got, want, rows is None)


def test_a_loaded_structure_serves_mid_size_batches(requires_numba, monkeypatch):
    # once the straight-line code of a structure is loaded, batches from LOADED_MIN states use
    # it (same numbers); before, and below LOADED_MIN, the generic kernels run
    from backhoe.dynamics import compiled

    m = machine("mini-backhoe")
    P = compiled.pack(m)
    used = []
    real = compiled._straight
    monkeypatch.setattr(compiled, "_straight", lambda kind, *a: used.append(kind) or real(kind, *a))
    monkeypatch.setattr(compiled, "_structured", {})  # nothing loaded yet in this process
    q, qd, qdd = random_states(np.random.default_rng(11), 3, 300)
    want = backhoe.inverse_dynamics(m, q, qd, qdd, fast=False)
    _close(backhoe.inverse_dynamics(m, q, qd, qdd, fast=True), want, False)
    assert used == []  # 300 < STRUCTURED_MIN and the structure not loaded: generic
    compiled.structured(P, m.gravity)
    _close(backhoe.inverse_dynamics(m, q, qd, qdd, fast=True), want, False)
    assert used == ["inverse"]
    k = compiled.LOADED_MIN - 1
    backhoe.inverse_dynamics(m, q[:k], qd[:k], qdd[:k], fast=True)
    assert used == ["inverse"]  # below LOADED_MIN the call's fixed cost dominates: generic


def test_the_coriolis_reference_is_the_lagrange_euler_definition():
    m = machine("mini-backhoe")
    q, qd, _ = random_states(np.random.default_rng(5), 3, 20)
    want = backhoe.coriolis_matrix(m, q, qd, fast=False)
    _close(_christoffel(m, q, qd), want, False)


def test_coriolis_fast_none_compiles_only_large_batches(requires_numba, monkeypatch):
    from backhoe.dynamics import compiled

    calls = []
    monkeypatch.setattr(compiled, "STRUCTURED_MIN", 50)
    monkeypatch.setattr(api, "_kernels", compiled)  # as after any compiled call
    real = compiled.coriolis
    monkeypatch.setattr(compiled, "coriolis", lambda *a, **k: calls.append(1) or real(*a, **k))
    m = machine("mini-backhoe")
    for rows in (49, 50):
        q, qd, _ = random_states(np.random.default_rng(rows), 3, rows)
        got = backhoe.coriolis_matrix(m, q, qd)
        _close(got, backhoe.coriolis_matrix(m, q, qd, fast=False), False)
    assert calls == [1]  # only the 50-row batch
    with pytest.raises(InputError, match='computes method "lagrange-euler"'):
        backhoe.coriolis_matrix(m, q, qd, method="paper", fast=True)


def test_large_angles_keep_the_numbers(requires_numba, monkeypatch):
    # the kernels' own sin/cos: reduction by multiples of pi/2 up to |q| = 1e5, libm beyond;
    # angles near those multiples and far out hold the numpy path's numbers too
    from backhoe.dynamics import compiled

    monkeypatch.setattr(compiled, "STRUCTURED_MIN", 1)
    m = machine("mini-backhoe")
    k = np.array([0.0, 1.0, 7.0, 4e3, 6e4, 6.3e4, 1e6, 3e8])[:, None]
    q = np.pi / 2 * k + np.array([1e-9, -3e-12, 0.3])
    q, qd, qdd = q, np.full_like(q, 0.7), np.full_like(q, -1.3)
    for fn in (backhoe.inverse_dynamics, backhoe.forward_dynamics):
        _close(fn(m, q, qd, qdd, fast=True), fn(m, q, qd, qdd, fast=False), False)
    _close(backhoe.mass_matrix(m, q, fast=True), backhoe.mass_matrix(m, q, fast=False), False)
    _close(backhoe.coriolis_matrix(m, q, qd, fast=True), _christoffel(m, q, qd), False)


@pytest.mark.parametrize("struct", [100_000, 1])
@pytest.mark.parametrize("fast", [None, True])
def test_the_lean_path_still_validates(fast, struct, requires_numba, monkeypatch):
    from backhoe.dynamics import compiled

    # struct 1: every batch on the straight-line code, which checks its inputs as it reads them
    monkeypatch.setattr(compiled, "STRUCTURED_MIN", struct)
    m = machine("mini-backhoe")
    q = np.zeros(3)
    for bad, what in ((np.array([0.0, np.nan, 0.0]), "finite"), (np.array([0, 0, 2e12]), "within")):
        with pytest.raises(InputError, match=f"`qd` must be {what}"):
            backhoe.inverse_dynamics(m, q, bad.astype(float), q, fast=fast)
        with pytest.raises(InputError, match=f"`q` must be {what}"):
            backhoe.mass_matrix(m, bad.astype(float), fast=fast)
        with pytest.raises(InputError, match=f"`tau` must be {what}"):
            backhoe.forward_dynamics(m, q, q, np.stack([bad, bad]).astype(float), fast=fast)
        with pytest.raises(InputError, match=f"`qd` must be {what}"):
            backhoe.coriolis_matrix(m, np.stack([q, q]), np.stack([q, bad]), fast=True)
    with pytest.raises(InputError, match=r"`q` must have shape \(3,\)"):
        backhoe.gravity_torque(m, np.zeros(4), fast=fast)
    for fn in (backhoe.gravity_torque, lambda m_, q_, fast: backhoe.coriolis_matrix(m_, q_, q_)):
        with pytest.raises(InputError, match="`q` must be real numbers"):  # numpy cannot shape it
            fn(m, [[1.0, 2.0], [3.0]], fast=fast)
    with pytest.raises(InputError, match="`machine` must be a backhoe Machine"):
        backhoe.inverse_dynamics("mini-backhoe", q, q, q, fast=fast)
    with pytest.raises(InputError, match="`load` as a tip force must have shape"):
        backhoe.inverse_dynamics(m, np.zeros((4, 3)), q, q, load=np.zeros((2, 3)), fast=fast)
    nomass = m.replace(mass=np.full(3, np.nan))
    with pytest.raises(BackhoeError, match="needs the links' masses"):
        backhoe.inverse_dynamics(nomass, q, q, q, fast=fast)


def test_without_numba_the_numpy_path_gives_the_numbers(monkeypatch):
    m = machine("mini-backhoe")
    st = m.state("paper-breakout")
    monkeypatch.setattr(batching, "HAS_NUMBA", False)
    tau = backhoe.inverse_dynamics(m, st.q, st.qd, st.qdd, load=st.load, conventions="paper")
    # Table I reading of the seed paper's breakout state, as the doctest of inverse_dynamics
    assert [round(float(t)) for t in tau] == [-10519, -5347, -3790]
    with pytest.raises(InputError, match="`fast=True` needs numba"):
        backhoe.inverse_dynamics(m, st.q, st.qd, st.qdd, fast=True)


def test_fast_keyword_is_checked(requires_numba):
    m = machine("mini-backhoe")
    st = m.state("paper-breakout")
    with pytest.raises(InputError, match="`fast` must be True, False or None"):
        backhoe.gravity_torque(m, st.q, fast="yes")
    with pytest.raises(InputError, match='computes method "newton-euler"'):
        backhoe.mass_matrix(m, st.q, method="lagrange-euler", fast=True)


PROBE = """
import json, logging, backhoe, numpy as np
from backhoe.dynamics import compiled
compiled.STRUCTURED_MIN = 8
notices = []
logging.getLogger("backhoe.compile").addHandler(logging.Handler())
logging.getLogger("backhoe.compile").handlers[0].emit = lambda r: notices.append(r.getMessage())
logging.getLogger("backhoe.compile").setLevel(logging.INFO)
m = backhoe.load_machine("mini-backhoe")
q = np.linspace(-1, 1, 30).reshape(10, 3)
tau = backhoe.inverse_dynamics(m, q, q, q, fast=True)
one = backhoe.inverse_dynamics(m, q[0], q[0], q[0], fast=True)
mod = compiled.structured(compiled.pack(m), m.gravity)
kernels = [mod.inverse_serial, compiled.inverse_one]
print(json.dumps(dict(notices=notices, tau=tau.tolist(), one=one.tolist(),
                      misses=sum(len(k.stats.cache_misses) for k in kernels),
                      hits=sum(len(k.stats.cache_hits) for k in kernels))))
"""


def _probe(cache_dir):
    env = dict(os.environ, BACKHOE_CACHE_DIR=str(cache_dir), PYTHONPATH=SRC)
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True,
                         check=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


AUTO = """
import json, sys, backhoe, numpy as np
m = backhoe.load_machine("mini-backhoe")
st = m.state("paper-breakout")
backhoe.inverse_dynamics(m, st.q, st.qd, st.qdd)
KERNELS = "backhoe.dynamics.compiled"  # imported when the compiled path first runs
once = KERNELS in sys.modules
calls = 1
while KERNELS not in sys.modules and calls < 10_000:
    backhoe.inverse_dynamics(m, st.q, st.qd, st.qdd)
    calls += 1
print(json.dumps(dict(once=once, calls=calls)))
"""


def test_automatic_path_waits_until_the_numpy_work_would_pay_for_the_kernels(requires_numba):
    # a one-off call (a CLI command) must not pay the kernels' cache load (0.5-2 s); a loop
    # switches after about AUTO_SECONDS of estimated numpy work: 0.5 / (3e-4 + 5e-7) calls
    env = dict(os.environ, PYTHONPATH=SRC)
    out = subprocess.run([sys.executable, "-c", AUTO], env=env, capture_output=True, text=True,
                         check=True)  # fmt: skip
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["once"] is False
    assert got["calls"] == math.floor(0.5 / (3e-4 + 5e-7)) + 1


def test_a_second_process_does_not_compile(tmp_path, requires_numba):
    first, second = _probe(tmp_path), _probe(tmp_path)
    assert first["notices"] and "compiling the dynamics" in first["notices"][0]
    assert second["notices"] == [] and second["misses"] == 0 and second["hits"] == 2
    assert first["tau"] == second["tau"] and first["one"] == second["one"]
