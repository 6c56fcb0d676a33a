"""backhoe.env: the Gymnasium environment against backhoe.simulate under the same torques,
the vectorised env against single ones, Gymnasium's own checker, options and bad input."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

try:
    import gymnasium
except ImportError:  # fail, not skip, in CI (the test extra installs gymnasium)
    if os.environ.get("CI"):
        raise
    pytest.skip("gymnasium not installed (pip install 'backhoe[env]'); CI=1 makes this a "
                "failure", allow_module_level=True)  # fmt: skip

import backhoe
from backhoe.env import ENV_ID, DiggingEnv, DiggingVectorEnv
from backhoe.errors import InputError
from backhoe.hydraulics.geometry import cylinder_kinematics

DT = 1e-2
# work-cycle's start (tip resting on the ground at (1.85, -0.60) m, the cycle file) and its first
# 0.6 s of penetration: the tooth enters the soil, so the soil force and the payload act
SHORT = """
name = "short-dig"
description = "work-cycle's start and 0.6 s of its penetration (tests)"
source = "tests/env"
machine_dof = 3
start_deg = [22.452, 278.730, 353.818]
[[segments]]
name = "penetrate"
kind = "cartesian"
path = "line"
target_tip = [1.80, -0.90]
bucket_angle_deg = -75.0
profile = "quintic"
duration = 0.6
"""
GROUND = dict(soil="loam", terrain="flat:-0.65")


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    path = tmp_path_factory.mktemp("env") / "short.toml"
    path.write_text(SHORT)
    return str(path)


@pytest.fixture(scope="module")
def recorded(short, mini):
    """simulate()'s computed-torque commands on the short cycle (the numpy path): a torque
    sequence that digs."""
    r = backhoe.simulate(mini, short, dt=DT, fast=False, **GROUND)
    return r.tau_command


def _replay(taus, every=1):
    def controller(t, q, qd, ref):
        return taus[min(int(round(t / DT)) // every * every, len(taus) - 1)][None, :]

    return controller


@pytest.mark.parametrize("every", [1, 2])
def test_env_equals_simulate_under_the_same_torques(short, mini, recorded, every):
    """The env under a fixed torque sequence is simulate() driven by a controller returning
    the same torques: the same plant, soil, relief limits and end-stops (to rounding)."""
    ref = backhoe.simulate(mini, short, controller=_replay(recorded, every), dt=DT, fast=False,
                           **GROUND)  # fmt: skip
    env = DiggingEnv(machine=mini, cycle=short, dt=DT, control_period=every * DT,
                     action="torque", normalize=False, terminate_full=False, **GROUND)  # fmt: skip
    obs, _ = env.reset(seed=0)
    n, steps = 3, (ref.t.size - 1) // every
    energy = 0.0
    for k in range(steps):
        obs, reward, terminated, truncated, info = env.step(recorded[k * every])
        i = (k + 1) * every
        np.testing.assert_allclose(obs[:n], ref.q[i], rtol=0, atol=1e-12)
        np.testing.assert_allclose(obs[n : 2 * n], ref.qd[i], rtol=0, atol=1e-10)
        assert obs[-1] == pytest.approx(ref.payload_volume[i], abs=1e-15)
        assert not terminated and truncated == (k == steps - 1)
        energy += info["energy"]
    # the energy is simulate's positive actuator work, rectangle rule on its samples
    h = np.diff(ref.t)[:, None]
    want = np.sum(h * np.maximum(ref.tau[:-1] * ref.qd[:-1], 0.0)[: steps * every])
    assert energy == pytest.approx(want, rel=1e-12)
    assert ref.payload_volume[-1] > 0  # the soil acted: the run is not a trivial one


def test_force_action_is_the_torque_through_the_moment_arms(mini):
    """action="force": f [N] per cylinder applies tau = (ds/dq) f, as the torque action would."""
    kw = dict(machine=mini, soil=None, terrain=None, dt=DT, normalize=False)
    by_force, by_torque = DiggingEnv(action="force", **kw), DiggingEnv(action="torque", **kw)
    o1, _ = by_force.reset(seed=0)
    o2, _ = by_torque.reset(seed=0)
    f = np.array([20e3, -5e3, 3e3])  # N: within the cylinders' capacities
    for _ in range(5):
        _, ds, _ = cylinder_kinematics(mini, o2[None, :3])
        o1, *_ = by_force.step(f)
        o2, *_ = by_torque.step(ds[0] * f)
        np.testing.assert_array_equal(o1, o2)


def test_normalised_actions_span_the_capacities(mini):
    env = DiggingEnv(machine=mini, soil=None, terrain=None, action="force")
    low, high = env.action_space.low, env.action_space.high
    assert np.all(low == -1) and np.all(high == 1)
    push = [c.push_capacity for c in mini.hydraulics.cylinders]
    assert env.task.command(None, np.ones((1, 3)), env.task.run.q0)[0] == pytest.approx(
        cylinder_kinematics(mini, env.task.run.q0)[1][0] * push
    )


def test_passes_gymnasiums_env_checker(short, mini):
    from gymnasium.utils.env_checker import check_env

    check_env(DiggingEnv(machine=mini, cycle=short, dt=DT, **GROUND), skip_render_check=True)


def test_registered_on_import_and_made_by_id():
    env = gymnasium.make(ENV_ID, soil=None, terrain=None)
    assert env.spec.id == "backhoe/Digging-v0"
    obs, _ = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    assert isinstance(env.unwrapped, DiggingEnv)


def test_reset_with_a_seed_is_deterministic(mini):
    env = DiggingEnv(machine=mini, soil=None, terrain=None, start_noise=0.05)
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    c, _ = env.reset(seed=8)
    np.testing.assert_array_equal(a, b)
    assert np.max(np.abs(a[:3] - c[:3])) > 1e-4


@pytest.mark.parametrize("fast", [False, True])
def test_vector_env_equals_single_envs(short, mini, fast, request):
    """B episodes stepped as one batch equal B single environments from the same starts
    (numpy: to rounding of the batched solve; compiled rigid-body kernel: 1e-9)."""
    if fast:
        request.getfixturevalue("requires_numba")
    B, steps = 3, 12
    kw = dict(machine=mini, cycle=short, dt=DT, **GROUND)
    vec = DiggingVectorEnv(B, fast=fast, start_noise=0.02, **kw)
    obs, _ = vec.reset(seed=11)
    singles = [DiggingEnv(q0=obs[j, :3], **kw) for j in range(B)]
    for s in singles:
        s.reset(seed=0)
    rng = np.random.default_rng(5)
    tol = 1e-9 if fast else 1e-12
    for _ in range(steps):
        a = rng.uniform(-0.05, 0.05, (B, 3))
        obs, reward, term, trunc, _ = vec.step(a)
        for j, s in enumerate(singles):
            o, r, te, tr, _ = s.step(a[j])
            np.testing.assert_allclose(obs[j], o, rtol=tol, atol=tol)
            assert reward[j] == pytest.approx(r, rel=1e-9, abs=1e-9)
            assert (term[j], trunc[j]) == (te, tr)


def test_vector_env_resets_an_ended_episode_on_the_next_step(mini):
    """Next-step autoreset: a terminated episode comes back at its start, the others go on."""
    kw = dict(machine=mini, soil=None, terrain=None, dt=0.05, normalize=False)
    vec = DiggingVectorEnv(2, fast=False, **kw)
    start, _ = vec.reset(seed=0)
    hold = vec.task.scale * 0  # no torque: the machine falls under the cycle loads
    ended = None
    for k in range(100):
        obs, _, term, trunc, _ = vec.step(np.stack([hold, hold]))
        if term.any() or trunc.any():
            ended = k
            break
    assert ended is not None
    obs, reward, term, trunc, _ = vec.step(np.zeros((2, 3)))
    np.testing.assert_array_equal(obs, start)  # both ended together (the same start): reset
    assert not term.any() and not trunc.any() and np.all(reward == 0)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        (dict(action="spool"), "`action` must be one of"),
        (dict(control_period=0.015), "`control_period` must be a whole multiple"),
        (dict(dt=-1.0), "`dt` must be > 0"),
        (dict(cycle=None), "start pose `q0`"),
        (dict(torque_scale=[1.0, 2.0]), "`torque_scale` must be 3 positive"),
        (dict(soil=None), "`terrain` needs a `soil`"),
    ],
)
def test_bad_options_are_one_line_input_errors(mini, kw, match):
    with pytest.raises(InputError, match=match):
        DiggingEnv(machine=mini, **kw)


def test_energy_floor_is_the_reward_unit(mini):
    """reward = 1000 * payload gained [kg] / (energy + floor) [J] less the penalties: with no
    payload gained it is only the penalties (0 here: at rest within the strokes, no relief)."""
    env = DiggingEnv(machine=mini, soil=None, terrain=None, cycle="work-cycle")
    env.reset(seed=0)
    _, reward, *_, info = env.step(np.zeros(3))
    assert info["payload_gained"] == 0 and reward == -0.1 * (
        info["relief_samples"] + info["stop_samples"]
    )
    assert math.isfinite(reward)
