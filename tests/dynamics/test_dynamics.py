"""Dynamics: the three formulations against each other and against physical laws."""

import numpy as np
import pytest
from helpers import random_states
from reference_models import random_machine

import backhoe
from backhoe.dynamics import paper


@pytest.fixture(scope="module")
def machines():
    rng = np.random.default_rng(7)
    return {
        "mini-backhoe": backhoe.load_machine("mini-backhoe"),
        "mini-backhoe-swing": backhoe.load_machine("mini-backhoe-swing"),
        "random-3": random_machine(rng, 3),
        "random-4": random_machine(rng, 4),
    }


NAMES = ["mini-backhoe", "mini-backhoe-swing", "random-3", "random-4"]


def rel(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


@pytest.mark.parametrize("name", NAMES)
def test_lagrange_euler_equals_newton_euler(machines, name, rng):
    m = machines[name]
    q, qd, qdd = random_states(rng, 200, m.n)
    le = backhoe.inverse_dynamics(m, q, qd, qdd, method="lagrange-euler")
    ne = backhoe.inverse_dynamics(m, q, qd, qdd, method="newton-euler")
    assert rel(le, ne) < 1e-10
    np.testing.assert_allclose(
        backhoe.mass_matrix(m, q, method="lagrange-euler"),
        backhoe.mass_matrix(m, q, method="newton-euler"),
        rtol=1e-10,
        atol=1e-10 * np.abs(backhoe.mass_matrix(m, q)).max(),
    )
    C = backhoe.coriolis_matrix(m, q, qd)
    h = backhoe.inverse_dynamics(m, q, qd, np.zeros_like(q)) - backhoe.gravity_torque(m, q)
    assert rel(np.einsum("nij,nj->ni", C, qd), h) < 1e-10


@pytest.mark.parametrize("name", NAMES)
def test_mass_matrix_symmetric_positive_definite(machines, name, rng):
    m = machines[name]
    q, _, _ = random_states(rng, 100, m.n)
    M = backhoe.mass_matrix(m, q, method="lagrange-euler")
    np.testing.assert_allclose(M, np.swapaxes(M, 1, 2), atol=1e-12 * np.abs(M).max())
    assert np.all(np.linalg.eigvalsh(M) > 0)


@pytest.mark.parametrize("name", NAMES)
def test_mdot_minus_2c_is_skew(machines, name, rng):
    m = machines[name]
    q, qd, _ = random_states(rng, 30, m.n)
    h = 1e-6
    Mdot = (backhoe.mass_matrix(m, q + h * qd) - backhoe.mass_matrix(m, q - h * qd)) / (2 * h)
    S = Mdot - 2 * backhoe.coriolis_matrix(m, q, qd)
    np.testing.assert_allclose(S, -np.swapaxes(S, 1, 2), atol=1e-6 * np.abs(Mdot).max())
    # and a nonzero C, so the check is not vacuous
    assert np.abs(backhoe.coriolis_matrix(m, q, qd)).max() > 1e-3


@pytest.mark.parametrize("name", NAMES)
def test_gravity_is_gradient_of_potential(machines, name, rng):
    m = machines[name]
    q, _, _ = random_states(rng, 30, m.n)
    G = backhoe.gravity_torque(m, q)
    h = 1e-6
    for j in range(m.n):
        e = np.zeros(m.n)
        e[j] = h
        dV = (backhoe.potential_energy(m, q + e) - backhoe.potential_energy(m, q - e)) / (2 * h)
        np.testing.assert_allclose(G[:, j], dV, atol=1e-6 * np.abs(G).max())


@pytest.mark.parametrize("name", NAMES)
def test_power_balance(machines, name, rng):
    """dE/dt = qd . tau for the torque of inverse dynamics without load (E = T + V)."""
    m = machines[name]
    q, qd, qdd = random_states(rng, 30, m.n)
    tau = backhoe.inverse_dynamics(m, q, qd, qdd)
    h = 1e-6

    def energy(t):
        qt, qdt = q + qd * t + 0.5 * qdd * t * t, qd + qdd * t
        return backhoe.kinetic_energy(m, qt, qdt) + backhoe.potential_energy(m, qt)

    dE = (energy(h) - energy(-h)) / (2 * h)
    power = np.einsum("ni,ni->n", qd, tau)
    np.testing.assert_allclose(dE, power, atol=1e-6 * np.abs(power).max())


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("method", ["newton-euler", "lagrange-euler"])
def test_forward_of_inverse(machines, name, method, rng):
    m = machines[name]
    q, qd, qdd = random_states(rng, 50, m.n)
    load = backhoe.ResistiveForce(5000.0, 1.2, 0.1)
    tau = backhoe.inverse_dynamics(m, q, qd, qdd, load=load, method=method)
    back = backhoe.forward_dynamics(m, q, qd, tau, load=load, method=method)
    np.testing.assert_allclose(back, qdd, atol=1e-9 * np.abs(qdd).max())


@pytest.mark.parametrize("name", ["mini-backhoe", "random-4"])
def test_batched_equals_looped(machines, name, rng):
    m = machines[name]
    q, qd, qdd = random_states(rng, 5, m.n)
    for method in ("newton-euler", "lagrange-euler"):
        tau = backhoe.inverse_dynamics(m, q, qd, qdd, method=method)
        M = backhoe.mass_matrix(m, q, method=method)
        for k in range(5):
            np.testing.assert_allclose(
                tau[k], backhoe.inverse_dynamics(m, q[k], qd[k], qdd[k], method=method), rtol=1e-13
            )
            np.testing.assert_allclose(
                M[k], backhoe.mass_matrix(m, q[k], method=method), rtol=1e-13
            )


def test_large_batch_crosses_chunks(machines, rng):
    m = machines["mini-backhoe"]
    q, qd, qdd = random_states(rng, 20_000, 3)
    le = backhoe.inverse_dynamics(m, q, qd, qdd, method="lagrange-euler")
    ne = backhoe.inverse_dynamics(m, q, qd, qdd, method="newton-euler")
    assert rel(le, ne) < 1e-10
    np.testing.assert_allclose(
        ne[-1], backhoe.inverse_dynamics(m, q[-1], qd[-1], qdd[-1]), rtol=1e-13
    )


def test_single_row_broadcasts(machines, rng):
    m = machines["mini-backhoe"]
    q, qd, qdd = random_states(rng, 4, 3)
    tau = backhoe.inverse_dynamics(m, q, qd[0], qdd[0])
    np.testing.assert_allclose(
        tau, backhoe.inverse_dynamics(m, q, np.tile(qd[0], (4, 1)), np.tile(qdd[0], (4, 1)))
    )


@pytest.mark.parametrize("conventions", ["physical", "paper"])
def test_terms_sum_and_agree_across_methods(machines, conventions, rng):
    m = machines["mini-backhoe"]
    q, qd, qdd = random_states(rng, 40, 3)
    load = backhoe.ResistiveForce(7626.0, np.radians(75.82), 0.1)
    ref = backhoe.torque_terms(m, q, qd, qdd, load=load, conventions=conventions)
    np.testing.assert_allclose(ref.inertia + ref.coriolis + ref.gravity + ref.load, ref.tau)
    np.testing.assert_allclose(
        ref.tau, backhoe.inverse_dynamics(m, q, qd, qdd, load=load, conventions=conventions)
    )
    for method in ("lagrange-euler", "paper"):
        other = backhoe.torque_terms(
            m, q, qd, qdd, load=load, method=method, conventions=conventions
        )
        for key in ("inertia", "coriolis", "gravity", "load", "tau"):
            a, b = getattr(other, key), getattr(ref, key)
            assert rel(a, b) < 1e-10, (method, key)


def test_printed_closed_forms_equal_the_derivation(machines, rng):
    """Section VIII-F's M, H, G as printed, with Izz about the frame origins, equal the
    trace-form derivation and Newton-Euler element by element (the paper's algebra holds)."""
    m = machines["mini-backhoe"]
    q, qd, _ = random_states(rng, 100, 3)
    p = paper.paper_parameters(m)
    np.testing.assert_allclose(
        paper.printed_M(p, q), backhoe.mass_matrix(m, q, method="lagrange-euler"), rtol=1e-12
    )
    np.testing.assert_allclose(
        paper.printed_H(p, q, qd), backhoe.coriolis_matrix(m, q, qd), atol=1e-10
    )
    np.testing.assert_allclose(
        paper.printed_G(p, q, -9.81), backhoe.gravity_torque(m, q), atol=1e-10
    )
    # eq. (13) as printed (g = +9.81): the opposite sign of dV/dq
    np.testing.assert_allclose(
        paper.printed_G(p, q, 9.81), -backhoe.gravity_torque(m, q), atol=1e-10
    )


def test_jacobian_load_obeys_power_balance(machines, rng):
    """Actuator power into the load equals the power the tip delivers against the soil."""
    for name in ("mini-backhoe", "mini-backhoe-swing"):
        m = machines[name]
        q, qd, _ = random_states(rng, 20, m.n)
        F = rng.normal(scale=1000.0, size=(20, 3))  # soil force on the tip, base frame [N]
        tau = backhoe.load_torque(m, q, F)
        v = np.einsum("nij,nj->ni", backhoe.tip_jacobian(m, q)[:, :3], qd)
        np.testing.assert_allclose(
            np.einsum("ni,ni->n", tau, qd), -np.einsum("ni,ni->n", F, v), rtol=1e-12
        )


def test_resistive_force_geometry(machines):
    m = machines["mini-backhoe"]
    q = m.state("paper-breakout").q
    rho, eta = np.radians(75.82), 0.1
    load = backhoe.ResistiveForce(1000.0, rho, eta)
    # the same force given as a vector: -(F_t t + F_n n), t at rho, n = t turned -90 deg
    t, n = np.array([np.cos(rho), np.sin(rho), 0]), np.array([np.sin(rho), -np.cos(rho), 0])
    F = -(1000 * np.cos(eta) * t + 1000 * np.sin(eta) * n)
    np.testing.assert_allclose(
        backhoe.load_torque(m, q, load), backhoe.load_torque(m, q, F), rtol=1e-12
    )
    # the paper form differs: each joint gets its own link length, not the lever to the tip
    paper_form = backhoe.ResistiveForce(1000.0, rho, eta, form="paper")
    assert rel(backhoe.load_torque(m, q, paper_form), backhoe.load_torque(m, q, load)) > 0.5
    # ... except at the bucket joint, whose lever to the tip is a_4 itself: there eq. (14) read
    # with F_n = -F_r sin(eta) is the moment of the soil force, the opposite of -J^T F
    paper_reading = backhoe.load_torque(m, q, paper_form, conventions="paper")
    assert paper_reading[2] == pytest.approx(-backhoe.load_torque(m, q, load)[2], rel=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"q": np.zeros(4)}, r"`q` must have shape \(3,\) or \(N, 3\); got \(4,\)"),
        ({"q": [0.0, np.nan, 0.0]}, r"`q` must be finite; got nan"),
        ({"qd": np.zeros((2, 3)), "q": np.zeros((3, 3))}, r"same number of rows"),
        ({"method": "euler"}, r"`method` must be one of"),
        ({"conventions": "koivo"}, r"`conventions` must be one of"),
        ({"load": [1.0, 2.0]}, r"`load` as a tip force must have shape"),
    ],
)
def test_bad_input(machines, kwargs, match):
    m = machines["mini-backhoe"]
    args = {"q": np.zeros(3), "qd": np.zeros(3), "qdd": np.zeros(3)}
    args.update(kwargs)
    with pytest.raises(backhoe.BackhoeError, match=match):
        backhoe.inverse_dynamics(m, **args)


def test_paper_method_refuses_other_machines(machines):
    with pytest.raises(backhoe.InputError, match="method 'paper'"):
        backhoe.inverse_dynamics(
            machines["mini-backhoe-swing"], np.zeros(4), np.zeros(4), np.zeros(4), method="paper"
        )


def test_latex(machines):
    tex = backhoe.latex_terms(machines["mini-backhoe"])
    assert set(tex) == {"M", "H", "G"}
    assert r"I_{zz2}" in tex["M"] and r"\cos" in tex["M"] and "g_{y}" in tex["G"]
