"""The regressor against the inverse dynamics it must reproduce (Newton-Euler, an independent
algorithm: backhoe.dynamics.newton_euler), the compiled path against numpy, the parameter map
and its inverse, shapes and bad input."""

import numpy as np
import pytest

import backhoe
from backhoe.identify import (
    machine_with_parameters,
    parameter_names,
    regressor,
    standard_parameters,
)
from backhoe.model.friction import COULOMB_EPS, CYLINDER_COULOMB_EPS
from tests.reference_models import random_machine


def _states(machine, rng, N):
    lo, hi = machine.q_limits[:, 0], machine.q_limits[:, 1]
    q = rng.uniform(lo, hi, size=(N, machine.n))
    return q, rng.uniform(-2, 2, size=q.shape), rng.uniform(-5, 5, size=q.shape)


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.fixture(scope="module")
def machines():
    rng = np.random.default_rng(16)
    return {
        "mini-backhoe": backhoe.load_machine("mini-backhoe"),
        "mini-backhoe-swing": backhoe.load_machine("mini-backhoe-swing"),
        "random-3": random_machine(rng, 3),
        "random-4": random_machine(rng, 4),
    }


@pytest.mark.parametrize("name", ["mini-backhoe", "mini-backhoe-swing", "random-3", "random-4"])
def test_y_pi_is_the_inverse_dynamics(machines, name, rng):
    m = machines[name]
    q, qd, qdd = _states(m, rng, 40)
    Y = regressor(m, q, qd, qdd, fast=False)
    tau = backhoe.inverse_dynamics(m, q, qd, qdd, fast=False)  # Newton-Euler (numpy)
    assert Y.shape == (40, m.n, 10 * m.n)
    assert _rel(Y @ standard_parameters(m), tau) < 1e-12


@pytest.mark.parametrize("name", ["mini-backhoe", "mini-backhoe-swing", "random-3", "random-4"])
def test_compiled_equals_numpy(machines, name, rng, requires_numba):
    m = machines[name]
    q, qd, qdd = _states(m, rng, 30)
    Yn = regressor(m, q, qd, qdd, fast=False)
    Yc = regressor(m, q, qd, qdd, fast=True)
    assert np.max(np.abs(Yc - Yn)) <= 1e-12 * np.max(np.abs(Yn))


def test_joint_friction_is_the_plants(machines, rng):
    # the plant's friction law (backhoe.sim.plant: tau - fv qd - fc tanh(qd / COULOMB_EPS))
    from backhoe.sim.plant import COULOMB_EPS as plant_eps

    assert plant_eps == COULOMB_EPS
    m0 = machines["mini-backhoe-swing"]
    m = m0.replace(friction_viscous=np.array([900.0, 400.0, 200.0, 50.0]),
                   friction_coulomb=np.array([300.0, 150.0, 80.0, 20.0]))  # fmt: skip
    q, qd, qdd = _states(m, rng, 20)
    qd[0] = 0.3 * COULOMB_EPS  # inside the smoothing band
    tau = backhoe.inverse_dynamics(m, q, qd, qdd)
    tau += m.friction_viscous * qd + m.friction_coulomb * np.tanh(qd / COULOMB_EPS)
    Y = regressor(m, q, qd, qdd, friction="joint")
    pi = standard_parameters(m, friction="joint")
    assert parameter_names(m, friction="joint")[-2:] == ("bucket.fv", "bucket.fc")
    assert _rel(Y @ pi, tau) < 1e-12


def test_cylinder_friction_through_the_moment_arms(machines, rng):
    from backhoe.sim.kernel.hydraulic import FRICTION_EPS

    assert FRICTION_EPS == CYLINDER_COULOMB_EPS  # the hydraulic kernel's smoothing
    m = machines["mini-backhoe"]
    q, qd, qdd = _states(m, rng, 20)
    J = backhoe.cylinder_jacobian(m, q)  # (N, 3, n)
    sd = np.einsum("kcj,kj->kc", J, qd)  # s' = (ds/dq) q'
    ch = m.circuit.chambers
    f = np.array([c.viscous for c in ch]) * sd
    f += np.array([c.coulomb for c in ch]) * np.tanh(sd / CYLINDER_COULOMB_EPS)
    tau = backhoe.inverse_dynamics(m, q, qd, qdd) + np.einsum("kcj,kc->kj", J, f)
    Y = regressor(m, q, qd, qdd, friction="cylinder")
    pi = standard_parameters(m, friction="cylinder")
    assert parameter_names(m, friction="cylinder")[30:32] == (
        "boom_cylinder.fv",
        "boom_cylinder.fc",
    )
    assert pi[30:32].tolist() == [ch[0].viscous, ch[0].coulomb]
    assert _rel(Y @ pi, tau) < 1e-12


@pytest.mark.parametrize("name", ["mini-backhoe", "random-4"])
def test_parameters_round_trip(machines, name):
    m = machines[name]
    back = machine_with_parameters(m, standard_parameters(m))
    np.testing.assert_allclose(back.mass, m.mass, rtol=1e-14)
    np.testing.assert_allclose(back.com, m.com, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(back.inertia, m.inertia, rtol=1e-10, atol=1e-10 * np.max(m.inertia))
    # and the inertia about the origin is the standard one (Ixy = I_o[0, 1])
    Io = m.inertia_about_origin()[0]
    pi = standard_parameters(m)
    assert pi[4:10].tolist() == [Io[0, 0], Io[0, 1], Io[0, 2], Io[1, 1], Io[1, 2], Io[2, 2]]


def test_friction_round_trip(machines):
    m = machines["mini-backhoe"]
    pi = standard_parameters(m, friction="cylinder")
    pi[-2:] = [1234.0, 321.0]  # bucket cylinder fv, fc
    back = machine_with_parameters(m, pi, friction="cylinder")
    ch = back.circuit.chambers[2]
    assert (ch.viscous, ch.coulomb) == (1234.0, 321.0)
    old = m.circuit.chambers[2]
    assert ch.breakaway - ch.coulomb == pytest.approx(old.breakaway - old.coulomb)
    pj = standard_parameters(m, friction="joint")
    pj[-1] = 7.0
    assert machine_with_parameters(m, pj, friction="joint").friction_coulomb[-1] == 7.0


def test_one_state_and_broadcast(machines):
    m = machines["mini-backhoe"]
    st = m.state("paper-breakout")
    Y1 = regressor(m, st.q, st.qd, st.qdd, friction="joint")
    assert Y1.shape == (3, 36)
    Yb = regressor(m, np.stack([st.q, st.q]), st.qd, st.qdd, friction="joint")
    assert Yb.shape == (2, 3, 36)
    np.testing.assert_array_equal(Yb[1], Y1)
    assert backhoe.regressor is regressor


def test_bad_input(machines):
    z4 = np.zeros(4)
    with pytest.raises(backhoe.BackhoeError, match="hydraulics"):
        regressor(machines["random-4"], z4, z4, z4, friction="cylinder")
    m = machines["mini-backhoe"]
    z = np.zeros(3)
    with pytest.raises(backhoe.InputError, match="friction"):
        regressor(m, z, z, z, friction="stribeck")
    with pytest.raises(backhoe.InputError, match="qd"):
        regressor(m, z, np.zeros(4), z)
    with pytest.raises(backhoe.InputError, match="machine"):
        regressor("mini-backhoe", z, z, z)
    pi = standard_parameters(m)
    bad = pi.copy()
    bad[10] = -1.0  # the arm's mass
    with pytest.raises(backhoe.InputError, match="link 'arm'.*mass"):
        machine_with_parameters(m, bad)
    bad = pi.copy()
    bad[19] = 0.0  # the arm's Izz about the origin below m |c|^2: not a rigid body
    with pytest.raises(backhoe.InputError, match="link 'arm'.*principal moments"):
        machine_with_parameters(m, bad)
    with pytest.raises(backhoe.InputError, match="30 finite numbers"):
        machine_with_parameters(m, pi[:-1])
    pj = standard_parameters(m, friction="joint")
    pj[-1] = -5.0
    with pytest.raises(backhoe.InputError, match="bucket.fc"):
        machine_with_parameters(m, pj, friction="joint")
