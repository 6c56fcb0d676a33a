"""Laws of rigid-body dynamics on random machines and states (hypothesis).

Each law can fail: a wrong sign, a missing term or a wrong inertia shift breaks it.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from properties.strategies import le_machines, machines, states

import backhoe

FEW = settings(max_examples=12, deadline=None)
METHODS = st.sampled_from(["newton-euler", "lagrange-euler"])


def scale(x):
    return max(1.0, float(np.max(np.abs(x))))


@FEW
@given(st.data(), METHODS)
def test_mass_matrix_is_symmetric_positive_definite(data, method):
    m = data.draw(machines() if method == "newton-euler" else le_machines())
    q, _, _ = data.draw(states(m.n))
    M = backhoe.mass_matrix(m, q, method=method)
    np.testing.assert_allclose(M, M.transpose(0, 2, 1), rtol=0, atol=1e-12 * scale(M))
    assert np.all(np.linalg.eigvalsh(M) > 0)


@FEW
@given(st.data(), METHODS)
def test_forward_of_inverse_is_identity(data, method):
    m = data.draw(machines() if method == "newton-euler" else le_machines())
    q, qd, qdd = data.draw(states(m.n))
    tau = backhoe.inverse_dynamics(m, q, qd, qdd, method=method)
    back = backhoe.forward_dynamics(m, q, qd, tau, method=method)
    np.testing.assert_allclose(back, qdd, rtol=0, atol=1e-7 * scale(qdd))


@settings(max_examples=6, deadline=None)
@given(st.data())
def test_newton_euler_equals_lagrange_euler(data):
    m = data.draw(machines(presets=("mini-backhoe",)))
    q, qd, qdd = data.draw(states(m.n))
    ne = backhoe.torque_terms(m, q, qd, qdd, method="newton-euler")
    le = backhoe.torque_terms(m, q, qd, qdd, method="lagrange-euler")
    for key in ("inertia", "coriolis", "gravity", "tau"):
        a, b = getattr(ne, key), getattr(le, key)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * scale(b), err_msg=key)
    np.testing.assert_allclose(
        backhoe.mass_matrix(m, q, method="newton-euler"),
        backhoe.mass_matrix(m, q, method="lagrange-euler"),
        rtol=0,
        atol=1e-9 * scale(backhoe.mass_matrix(m, q)),
    )


@FEW
@given(st.data())
def test_kinetic_energy_rate_at_zero_acceleration(data):
    """qdd = 0: dT/dt = qd . (tau - G) = qd^T C qd (the power of the velocity torque), with T
    differentiated numerically along q(t) = q + qd t (central difference, step h [s])."""
    m = data.draw(machines())
    q, qd, _ = data.draw(states(m.n))
    tau = backhoe.inverse_dynamics(m, q, qd, np.zeros_like(q))
    G = backhoe.gravity_torque(m, q)
    h = 1e-5
    dT = (backhoe.kinetic_energy(m, q + h * qd, qd) - backhoe.kinetic_energy(m, q - h * qd, qd)) / (
        2 * h
    )
    power = np.einsum("ni,ni->n", qd, tau - G)
    np.testing.assert_allclose(dT, power, rtol=0, atol=1e-6 * scale(power))


@FEW
@given(st.data())
def test_power_balance(data):
    """d(T + V)/dt = qd . tau along q(t) = q + qd t + qdd t^2 / 2 (no load, no friction)."""
    m = data.draw(machines())
    q, qd, qdd = data.draw(states(m.n))
    tau = backhoe.inverse_dynamics(m, q, qd, qdd)

    def energy(t):
        qt, qdt = q + qd * t + 0.5 * qdd * t * t, qd + qdd * t
        return backhoe.kinetic_energy(m, qt, qdt) + backhoe.potential_energy(m, qt)

    h = 1e-5
    dE = (energy(h) - energy(-h)) / (2 * h)
    power = np.einsum("ni,ni->n", qd, tau)
    np.testing.assert_allclose(dE, power, rtol=0, atol=1e-6 * scale(power))


@FEW
@given(st.data())
def test_gravity_torque_is_the_gradient_of_potential_energy(data):
    """G = dV/dq under the physical conventions, by central differences."""
    m = data.draw(machines())
    q, _, _ = data.draw(states(m.n, N=1))
    q = q[0]
    h = 1e-6
    grad = [
        (backhoe.potential_energy(m, q + h * e) - backhoe.potential_energy(m, q - h * e)) / (2 * h)
        for e in np.eye(m.n)
    ]
    G = backhoe.gravity_torque(m, q)
    np.testing.assert_allclose(G, grad, rtol=0, atol=1e-6 * scale(G))


@FEW
@given(st.data())
def test_tip_load_torque_is_virtual_work(data):
    """A tip force F (base frame) needs tau = -J^T F: qd . tau = -v_tip . F for any qd."""
    m = data.draw(machines())
    q, qd, _ = data.draw(states(m.n))
    F = np.random.default_rng(int(abs(q[0, 0]) * 1e6)).uniform(-5e3, 5e3, (q.shape[0], 3))
    tau = backhoe.load_torque(m, q, F)
    h = 1e-6
    v = (backhoe.tip_position(m, q + h * qd) - backhoe.tip_position(m, q - h * qd)) / (2 * h)
    np.testing.assert_allclose(
        np.einsum("ni,ni->n", qd, tau), -np.einsum("ni,ni->n", v, F), rtol=0, atol=1e-5 * 5e3
    )
