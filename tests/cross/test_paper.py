"""The seed paper's published result, reproduced by the engine under the `paper` conventions."""

import numpy as np
import pytest

import backhoe

# Seed paper, section IX: "The calculated torque vector for the proposed model" [N m]
PAPER_LE_TAU = np.array([-10518.0, -5346.0, -3788.0])
# Seed paper, section IX: "The calculated torque vector for Koivo's model" [N m]
PAPER_KOIVO_TAU = np.array([-9578.5, -4980.3, -3698.6])


@pytest.mark.parametrize("method", ["newton-euler", "lagrange-euler", "paper"])
def test_paper_vector_within_a_tenth_of_a_percent(mini, method):
    st = mini.state("paper-breakout")
    tau = backhoe.inverse_dynamics(
        mini, st.q, st.qd, st.qdd, load=st.load, method=method, conventions="paper"
    )
    np.testing.assert_allclose(tau, PAPER_LE_TAU, rtol=1e-3)


def test_literal_reading_does_not_give_the_vector(mini):
    """Eq. (14) with F_n = +F_r sin(0.1) (as printed) misses the paper's vector by > 5 %."""
    st = mini.state("paper-breakout")
    literal = backhoe.Conventions("literal", -1.0, "paper", 1.0, "")
    tau = backhoe.inverse_dynamics(mini, st.q, st.qd, st.qdd, load=st.load, conventions=literal)
    assert np.max(np.abs(tau - PAPER_LE_TAU) / np.abs(PAPER_LE_TAU)) > 0.05


def test_physical_model_differs_in_sign_and_size(mini):
    st = mini.state("paper-breakout")
    phys = backhoe.torque_terms(mini, st.q, st.qd, st.qdd, load=st.load)
    pap = backhoe.torque_terms(mini, st.q, st.qd, st.qdd, load=st.load, conventions="paper")
    np.testing.assert_allclose(phys.gravity, -pap.gravity)  # eq. (13) sign
    np.testing.assert_allclose(phys.inertia, pap.inertia)
    np.testing.assert_allclose(phys.coriolis, pap.coriolis)
    assert np.all(phys.tau > 0) and np.all(pap.tau < 0)


def test_koivo_vector_is_not_reproduced(mini):
    """Documented in docs/paper.md: no reading tried gives Koivo's vector; ours is 2-10 % off."""
    st = mini.state("paper-breakout")
    tau = backhoe.inverse_dynamics(mini, st.q, st.qd, st.qdd, load=st.load, conventions="paper")
    err = np.abs(tau - PAPER_KOIVO_TAU) / np.abs(PAPER_KOIVO_TAU)
    assert np.all(err > 0.02)
    # section IX's stated differences, (L - K) / L: 8.93 %, 6.84 %, 2.36 %
    np.testing.assert_allclose(
        (PAPER_LE_TAU - PAPER_KOIVO_TAU) / PAPER_LE_TAU * 100, [8.93, 6.84, 2.36], atol=0.01
    )
