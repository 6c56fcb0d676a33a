"""backhoe's kinematics and dynamics against two independent rigid-body engines.

References (built from the same Machine in tests/reference_models.py):

* Pinocchio 3/4 (Carpentier et al., "The Pinocchio C++ library", SII 2019):
  ``pin.rnea`` (recursive Newton-Euler), ``pin.crba`` (composite rigid body algorithm),
  ``pin.computeGeneralizedGravity``, ``pin.nonLinearEffects``, ``pin.aba`` (articulated body
  algorithm), ``pin.framesForwardKinematics`` and ``pin.computeFrameJacobian``;
* MuJoCo (Todorov, Erez & Tassa, IROS 2012): ``mujoco.mj_inverse``.

Agreement is measured per state as max|actual - reference| / max|reference| (an infinity-norm
relative error, robust to components that cancel to near zero), with tolerance 1e-9 against
Pinocchio and 1e-8 against MuJoCo. The Lagrange-Euler tests of the 4-DOF machines wait for a
symbolic derivation of several seconds (as does a general twisted 3-DOF chain) and are marked
``slow``; ``-m "not slow"`` skips them.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

import backhoe

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import reference_models as rm  # noqa: E402

RTOL_PIN = 1e-9
RTOL_MUJOCO = 1e-8
N_STATES = 64

CASES = ("mini-backhoe", "mini-backhoe-swing", "random-3dof", "random-4dof", "twisted-3dof")
FOUR_DOF = {"mini-backhoe-swing", "random-4dof"}
# Lagrange-Euler cases whose symbolic derivation takes more than a second or two
SLOW_LAGRANGE = FOUR_DOF | {"twisted-3dof"}
METHODS = ("newton-euler", "lagrange-euler")
SEEDS = {
    "mini-backhoe": 11,
    "mini-backhoe-swing": 12,
    "random-3dof": 13,
    "random-4dof": 14,
    "twisted-3dof": 15,
}
# In a planar chain (parallel joint axes) the joint torques do not depend on d, the COM's z,
# the products Ixz, Iyz or the gravity's z component. "twisted-3dof" is a random 3-DOF machine
# with the twists changed to 90, 30, 0 deg: not a backhoe, but a general spatial DH chain in
# which all of them matter and cos(alpha), sin(alpha) are both non-zero.
TWISTED_ALPHA_DEG = (90.0, 30.0, 0.0)


def _with_methods():
    out = []
    for case in CASES:
        for method in METHODS:
            slow = method == "lagrange-euler" and case in SLOW_LAGRANGE
            marks = [pytest.mark.slow] if slow else []
            out.append(pytest.param(case, method, marks=marks, id=f"{case}-{method}"))
    return out


CASE_METHODS = _with_methods()


@functools.cache
def _case(name: str) -> SimpleNamespace:
    rng = np.random.default_rng(SEEDS[name])
    if name.startswith("random-"):
        machine = rm.random_machine(rng, 4 if name in FOUR_DOF else 3)
    elif name == "twisted-3dof":
        machine = rm.random_machine(rng, 3).replace(alpha=np.radians(TWISTED_ALPHA_DEG))
    else:
        machine = backhoe.load_machine(name)
    q, qd, qdd = rm.random_states(rng, machine.n, N_STATES)
    model, data, tip = rm.pinocchio_model(machine)
    mj_model, mj_data = rm.mujoco_model(machine)
    return SimpleNamespace(
        machine=machine,
        q=q,
        qd=qd,
        qdd=qdd,
        qp=rm.engine_q(machine, q),
        model=model,
        data=data,
        tip=tip,
        mj_model=mj_model,
        mj_data=mj_data,
    )


def assert_rel(actual, expected, rtol, what=""):
    """Per state (leading axis): max|actual - expected| <= rtol * max|expected|."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    assert actual.shape == expected.shape, (what, actual.shape, expected.shape)
    axes = tuple(range(1, expected.ndim))
    err = np.max(np.abs(actual - expected), axis=axes)
    scale = np.max(np.abs(expected), axis=axes)
    assert np.all(scale > 0), f"{what}: a reference is identically zero"
    rel = err / scale
    worst = int(np.argmax(rel))
    assert rel[worst] <= rtol, (
        f"{what}: relative error {rel[worst]:.3e} > {rtol:g} at state {worst}\n"
        f"actual   = {actual[worst].tolist()}\nexpected = {expected[worst].tolist()}"
    )


# --------------------------------------------------------------------------------------------
# Pinocchio references, one state at a time
# --------------------------------------------------------------------------------------------


def pin_rnea(c, qd=None, qdd=None, gravity=True):
    """Reference: pin.rnea(model, data, q, v, a) (M qdd + C qd + G)."""
    model = c.model
    if not gravity:
        model = pin.Model(c.model)
        model.gravity = pin.Motion.Zero()
    data = model.createData()
    qd = c.qd if qd is None else qd
    qdd = c.qdd if qdd is None else qdd
    return np.array([pin.rnea(model, data, c.qp[k], qd[k], qdd[k]) for k in range(len(c.qp))])


def pin_crba(c):
    """Reference: pin.crba (upper triangle, symmetrized)."""
    return np.array([rm.pin_mass_matrix(c.model, c.data, qp) for qp in c.qp])


def pin_gravity(c):
    """Reference: pin.computeGeneralizedGravity (= dV/dq)."""
    return np.array([pin.computeGeneralizedGravity(c.model, c.data, qp).copy() for qp in c.qp])


# --------------------------------------------------------------------------------------------
# Dynamics vs Pinocchio
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case, method", CASE_METHODS)
def test_inverse_dynamics_matches_pinocchio_rnea(case, method):
    c = _case(case)
    ref = pin_rnea(c)  # reference: pin.rnea
    assert np.max(np.abs(ref)) > 10.0  # a real, non-trivial load on the joints
    tau = backhoe.inverse_dynamics(c.machine, c.q, c.qd, c.qdd, method=method)
    assert_rel(tau, ref, RTOL_PIN, f"inverse_dynamics[{method}] vs pin.rnea")
    # a single state keeps shape (n,) and the same value
    one = backhoe.inverse_dynamics(c.machine, c.q[3], c.qd[3], c.qdd[3], method=method)
    assert one.shape == (c.machine.n,)
    assert_rel(one[None], ref[3:4], RTOL_PIN, "single state vs pin.rnea")


@pytest.mark.parametrize("case, method", CASE_METHODS)
def test_mass_matrix_matches_pinocchio_crba(case, method):
    c = _case(case)
    ref = pin_crba(c)  # reference: pin.crba
    M = backhoe.mass_matrix(c.machine, c.q, method=method)
    assert_rel(M, ref, RTOL_PIN, f"mass_matrix[{method}] vs pin.crba")
    assert np.all(np.linalg.eigvalsh(ref) > 0)


@pytest.mark.parametrize("case, method", CASE_METHODS)
def test_gravity_torque_matches_pinocchio(case, method):
    c = _case(case)
    ref = pin_gravity(c)  # reference: pin.computeGeneralizedGravity
    G = backhoe.gravity_torque(c.machine, c.q, method=method)
    assert_rel(G, ref, RTOL_PIN, f"gravity_torque[{method}] vs pin.computeGeneralizedGravity")


@pytest.mark.parametrize("case, method", CASE_METHODS)
def test_torque_terms_match_pinocchio(case, method):
    c = _case(case)
    terms = backhoe.torque_terms(c.machine, c.q, c.qd, c.qdd, method=method)
    # reference: pin.crba times qdd
    assert_rel(terms.inertia, np.einsum("nij,nj->ni", pin_crba(c), c.qdd), RTOL_PIN, "M qdd")
    # reference: pin.rnea with qdd = 0 and zero gravity (the velocity product C qd)
    ref_c = pin_rnea(c, qdd=np.zeros_like(c.qdd), gravity=False)
    assert_rel(terms.coriolis, ref_c, RTOL_PIN, "C qd vs pin.rnea(q, qd, 0), g = 0")
    # reference: pin.nonLinearEffects - pin.computeGeneralizedGravity, another route to C qd
    nle = np.array(
        [pin.nonLinearEffects(c.model, c.data, c.qp[k], c.qd[k]).copy() for k in range(N_STATES)]
    )
    assert_rel(terms.coriolis, nle - pin_gravity(c), RTOL_PIN, "C qd vs pin.nonLinearEffects")
    assert_rel(terms.gravity, pin_gravity(c), RTOL_PIN, "G vs pin.computeGeneralizedGravity")
    assert_rel(terms.tau, pin_rnea(c), RTOL_PIN, "tau vs pin.rnea")


@pytest.mark.parametrize("case, method", CASE_METHODS)
def test_forward_dynamics_matches_pinocchio_aba(case, method):
    c = _case(case)
    rng = np.random.default_rng(SEEDS[case] + 100)
    tau = rng.uniform(-1.0, 1.0, size=c.q.shape) * np.max(np.abs(pin_rnea(c)), axis=0)
    # reference: pin.aba(model, data, q, v, tau)
    ref = np.array(
        [pin.aba(c.model, c.data, c.qp[k], c.qd[k], tau[k]).copy() for k in range(N_STATES)]
    )
    qdd = backhoe.forward_dynamics(c.machine, c.q, c.qd, tau, method=method)
    assert_rel(qdd, ref, RTOL_PIN, f"forward_dynamics[{method}] vs pin.aba")
    # and forward dynamics inverts pin.rnea: the sampled accelerations come back
    back = backhoe.forward_dynamics(c.machine, c.q, c.qd, pin_rnea(c), method=method)
    assert_rel(back, c.qdd, RTOL_PIN, f"forward_dynamics[{method}](pin.rnea) vs qdd")


@pytest.mark.parametrize("method", METHODS)
def test_batches_longer_than_a_chunk_match_pinocchio(method):
    """Batches are processed in chunks (4096 / 8192 states); states across the seams too."""
    machine = backhoe.load_machine("mini-backhoe")
    model, data, _ = rm.pinocchio_model(machine)
    q, qd, qdd = rm.random_states(np.random.default_rng(21), machine.n, 8192 + 4096 + 7)
    qp = rm.engine_q(machine, q)
    # reference: pin.rnea
    ref = np.array([pin.rnea(model, data, qp[k], qd[k], qdd[k]) for k in range(len(q))])
    tau = backhoe.inverse_dynamics(machine, q, qd, qdd, method=method)
    assert_rel(tau, ref, RTOL_PIN, f"inverse_dynamics[{method}], long batch, vs pin.rnea")


# --------------------------------------------------------------------------------------------
# Kinematics vs Pinocchio
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", CASES)
def test_tip_position_and_jacobian_match_pinocchio_frame(case):
    c = _case(case)
    pos, rot, jac = [], [], []
    for qp in c.qp:
        # reference: pin.framesForwardKinematics, placement oMf of a frame at the bucket tip
        pin.framesForwardKinematics(c.model, c.data, qp)
        pos.append(c.data.oMf[c.tip].translation.copy())
        rot.append(c.data.oMf[c.tip].rotation.copy())
        # reference: pin.computeFrameJacobian in LOCAL_WORLD_ALIGNED (rows: linear, angular)
        jac.append(
            pin.computeFrameJacobian(
                c.model, c.data, qp, c.tip, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            ).copy()
        )
    pos, rot, jac = np.array(pos), np.array(rot), np.array(jac)
    assert_rel(backhoe.tip_position(c.machine, c.q), pos, RTOL_PIN, "tip_position vs pin oMf")
    T = backhoe.frame_transforms(c.machine, c.q)
    assert_rel(T[:, -1, :3, :3], rot, RTOL_PIN, "tip frame rotation vs pin oMf")
    assert_rel(
        backhoe.tip_jacobian(c.machine, c.q),
        jac,
        RTOL_PIN,
        "tip_jacobian vs pin.computeFrameJacobian(LOCAL_WORLD_ALIGNED)",
    )


# --------------------------------------------------------------------------------------------
# MuJoCo
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", CASES)
def test_mujoco_inverse_matches_backhoe(case):
    c = _case(case)
    # reference: mujoco.mj_inverse (qfrc_inverse)
    ref = rm.mujoco_inverse(c.mj_model, c.mj_data, c.qp, c.qd, c.qdd)
    tau = backhoe.inverse_dynamics(c.machine, c.q, c.qd, c.qdd)
    assert_rel(tau, ref, RTOL_MUJOCO, "inverse_dynamics vs mujoco.mj_inverse")


@pytest.mark.parametrize("case", CASES)
def test_mujoco_reference_matches_pinocchio(case):
    """The two reference models agree with each other (dynamics and the tip site)."""
    import mujoco

    c = _case(case)
    mj = rm.mujoco_inverse(c.mj_model, c.mj_data, c.qp, c.qd, c.qdd)  # reference: mj_inverse
    assert_rel(mj, pin_rnea(c), RTOL_MUJOCO, "mujoco.mj_inverse vs pin.rnea")
    tip = []
    for qp in c.qp:
        c.mj_data.qpos[:] = qp
        mujoco.mj_kinematics(c.mj_model, c.mj_data)  # reference: MuJoCo site_xpos
        tip.append(c.mj_data.site_xpos[0].copy())
    assert_rel(
        backhoe.tip_position(c.machine, c.q),
        np.array(tip),
        RTOL_MUJOCO,
        "tip_position vs MuJoCo site",
    )
    assert c.mj_model.nv == c.machine.n
    assert np.allclose(c.mj_model.opt.gravity, c.machine.gravity)


# --------------------------------------------------------------------------------------------
# The reference models themselves
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", ["mini-backhoe", "random-4dof", "twisted-3dof"])
def test_theta_offset_in_q_or_in_placement_is_the_same_model(case):
    c = _case(case)
    model, data, _ = rm.pinocchio_model(c.machine, offsets="placement")
    qp = rm.engine_q(c.machine, c.q, offsets="placement")
    assert np.array_equal(qp, c.q)
    # reference: pin.rnea on the two equivalent Pinocchio models
    alt = np.array([pin.rnea(model, data, qp[k], c.qd[k], c.qdd[k]) for k in range(N_STATES)])
    assert_rel(alt, pin_rnea(c), 1e-12, "offsets in placement vs in q")
    mj_model, mj_data = rm.mujoco_model(c.machine, offsets="placement")
    alt_mj = rm.mujoco_inverse(mj_model, mj_data, qp, c.qd, c.qdd)  # reference: mj_inverse
    assert_rel(alt_mj, pin_rnea(c), RTOL_MUJOCO, "MuJoCo, offsets in placement")


@pytest.mark.parametrize("n", [3, 4])
def test_random_machine_is_general_and_valid(n):
    m = rm.random_machine(np.random.default_rng(5), n)
    again = rm.random_machine(np.random.default_rng(5), n)
    assert m.parameter_key() == again.parameter_key()  # reproducible from the seed
    assert m.n == n
    assert np.all(m.mass > 0)
    for tensor in m.inertia:
        ev = np.linalg.eigvalsh(tensor)
        assert ev[0] > 0 and ev[0] + ev[1] > ev[2]
    off_diag = np.abs(m.inertia[:, [0, 0, 1], [1, 2, 2]]).max(axis=1)
    assert np.any(off_diag > 1e-6) and np.any(off_diag == 0)  # products on some links only
    assert np.any(m.d != 0) and np.any(m.d == 0)
    assert np.any(m.theta_offset != 0) and np.any(m.theta_offset == 0)
    assert np.any(m.com[:, 2] != 0) and np.any(m.com[:, 2] == 0)
    assert np.allclose(m.alpha[n - 3 :], 0.0)
    assert np.isclose(np.linalg.norm(m.gravity), 9.81)
    if n == 4:
        assert np.isclose(m.alpha[0], np.pi / 2)
        assert np.array_equal(m.gravity, [0.0, 0.0, -9.81])
