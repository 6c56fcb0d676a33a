"""Base parameters (Gautier 1991): Y_b beta == Y pi, the rank against a large random stack,
and the planar machine's regrouping against the parallel-axis theorem."""

import numpy as np
import pytest

import backhoe
from backhoe.identify import base_parameters, regressor, standard_parameters


def _stack(m, rng, N, friction=None):
    lo, hi = m.q_limits[:, 0], m.q_limits[:, 1]
    q = rng.uniform(lo, hi, size=(N, m.n))
    qd, qdd = rng.uniform(-2, 2, size=q.shape), rng.uniform(-5, 5, size=q.shape)
    return regressor(m, q, qd, qdd, friction=friction)


@pytest.mark.parametrize("name", ["mini-backhoe", "mini-backhoe-swing"])
@pytest.mark.parametrize("friction", [None, "joint", "cylinder"])
def test_base_reproduces_the_torques_and_has_the_full_rank(name, friction, rng):
    m = backhoe.load_machine(name)
    bp = base_parameters(m, friction=friction)
    Y = _stack(m, rng, 1000, friction)
    pi = standard_parameters(m, friction=friction)
    beta = bp.matrix @ pi
    tau = Y @ pi
    assert np.max(np.abs(Y[..., bp.columns] @ beta - tau)) < 1e-10 * np.max(np.abs(tau))
    W = Y.reshape(-1, Y.shape[-1])
    assert len(bp.names) == np.linalg.matrix_rank(W) == np.linalg.matrix_rank(W[:, bp.columns])


def test_planar_regrouping_is_the_parallel_axis_theorem():
    # Links turning about parallel z axes, DH frames at the distal joints: the inertia about
    # joint i's axis is Izz_i + 2 a_i mx_i + a_i^2 m_i (parallel axes), and the links beyond
    # act through their total mass at distance a_i, so (Khalil and Dombre, "Modeling,
    # identification and control of robots" (2002), sec. 12.5) only Izz, mx, my of each link
    # enter, with beta_mx_i = mx_i + a_i M_i and beta_Izz_i = Izz_i - a_i^2 M_i, M_i the mass
    # of links i..n.
    m = backhoe.load_machine("mini-backhoe")
    bp = base_parameters(m)
    assert bp.names == tuple(f"{lk}.{k}" for lk in m.link_names for k in ("mx", "my", "Izz"))
    pi = standard_parameters(m)
    beta = dict(zip(bp.names, bp.matrix @ pi, strict=True))
    for i, lk in enumerate(m.link_names):
        M = float(np.sum(m.mass[i:]))
        a = m.a[i]
        assert beta[f"{lk}.mx"] == pytest.approx(pi[10 * i + 1] + a * M, rel=1e-9)
        assert beta[f"{lk}.my"] == pytest.approx(pi[10 * i + 2], rel=1e-9)
        assert beta[f"{lk}.Izz"] == pytest.approx(pi[10 * i + 9] - a * a * M, rel=1e-9)
    out_of_plane = {
        f"{lk}.{k}" for lk in m.link_names for k in ("mz", "Ixx", "Ixy", "Ixz", "Iyy", "Iyz")
    }
    assert set(bp.unidentifiable) == out_of_plane
    assert bp.expressions[0] == "boom.mx + 1.34658*boom.m + 1.34658*arm.m + 1.34658*bucket.m"


def test_swing_machine_lumps_into_the_swing_inertia():
    # the swing turns about the vertical z_0 = y_1 (alpha_1 = 90 deg), so one inertia about
    # that axis is all the swing link shows; gravity along z_0 does no work on it
    m = backhoe.load_machine("mini-backhoe-swing")
    bp = base_parameters(m)
    assert bp.names[0] == "swing.Iyy"
    assert {"swing.my", "swing.mz", "swing.Ixx", "swing.Izz"} <= set(bp.unidentifiable)
    assert len(bp.names) == np.linalg.matrix_rank(
        _stack(m, np.random.default_rng(3), 500).reshape(-1, 40)
    )


def test_docs_quote_the_base_parameters():
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[2] / "docs" / "identification.md").read_text()
    block = doc.split("there are 9 inertial base parameters:", 1)[1]
    block = block.split("```text\n", 1)[1].split("```", 1)[0]
    assert (
        tuple(block.strip().splitlines())
        == base_parameters(backhoe.load_machine("mini-backhoe")).expressions
    )
    assert "`mini-backhoe-swing`\nhas 22" in doc
    assert len(base_parameters(backhoe.load_machine("mini-backhoe-swing")).names) == 22


def test_random_machines_rank(rng):
    # offsets d, theta offsets, COM z and products of inertia (tests/reference_models.py)
    from tests.reference_models import random_machine

    for n in (3, 4):
        m = random_machine(np.random.default_rng(16), n)
        bp = base_parameters(m, friction="joint")
        Y = _stack(m, rng, 600, "joint")
        pi = standard_parameters(m, friction="joint")
        tau = Y @ pi
        assert np.max(np.abs(Y[..., bp.columns] @ (bp.matrix @ pi) - tau)) < 1e-10 * np.max(
            np.abs(tau)
        )
        assert len(bp.names) == np.linalg.matrix_rank(Y.reshape(-1, Y.shape[-1]))


def test_bad_input():
    m = backhoe.load_machine("mini-backhoe")
    with pytest.raises(backhoe.InputError, match="states"):
        base_parameters(m, states=5)
    with pytest.raises(backhoe.InputError, match="friction"):
        base_parameters(m, friction="viscous")
