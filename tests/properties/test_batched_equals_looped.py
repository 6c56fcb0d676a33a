"""Every batched public function gives, row by row, what it gives for the single state.

Dynamics and kinematics run on random machines; the cylinder functions on the presets (their
hydraulic pins are designed for the preset links), at random poses inside the joint ranges the
cylinders allow.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from properties.strategies import PRESETS, le_machines, machines, poses_inside, states

import backhoe

FEW = settings(max_examples=8, deadline=None)


def assert_rows(batched, single_fn, N):
    for k in range(N):
        one = single_fn(k)
        np.testing.assert_allclose(
            batched[k], one, rtol=1e-12, atol=1e-12 * max(1.0, float(np.max(np.abs(one))))
        )


DYNAMICS = {
    "inverse_dynamics": lambda m, q, qd, qdd, F: backhoe.inverse_dynamics(m, q, qd, qdd, load=F),
    "inverse_dynamics[lagrange-euler]": lambda m, q, qd, qdd, F: backhoe.inverse_dynamics(
        m, q, qd, qdd, method="lagrange-euler"
    ),
    "torque_terms": lambda m, q, qd, qdd, F: np.stack(
        list(backhoe.torque_terms(m, q, qd, qdd, load=F).as_dict().values()), -1
    ),
    "mass_matrix": lambda m, q, qd, qdd, F: backhoe.mass_matrix(m, q),
    "mass_matrix[lagrange-euler]": lambda m, q, qd, qdd, F: backhoe.mass_matrix(
        m, q, method="lagrange-euler"
    ),
    "coriolis_matrix": lambda m, q, qd, qdd, F: backhoe.coriolis_matrix(m, q, qd),
    "gravity_torque": lambda m, q, qd, qdd, F: backhoe.gravity_torque(m, q),
    "load_torque": lambda m, q, qd, qdd, F: backhoe.load_torque(m, q, F),
    "forward_dynamics": lambda m, q, qd, qdd, F: backhoe.forward_dynamics(m, q, qd, qdd, load=F),
    "potential_energy": lambda m, q, qd, qdd, F: backhoe.potential_energy(m, q),
    "kinetic_energy": lambda m, q, qd, qdd, F: backhoe.kinetic_energy(m, q, qd),
    "frame_transforms": lambda m, q, qd, qdd, F: backhoe.frame_transforms(m, q),
    "tip_position": lambda m, q, qd, qdd, F: backhoe.tip_position(m, q),
    "com_positions": lambda m, q, qd, qdd, F: backhoe.com_positions(m, q),
    "tip_jacobian": lambda m, q, qd, qdd, F: backhoe.tip_jacobian(m, q),
    "bucket_angle": lambda m, q, qd, qdd, F: backhoe.bucket_angle(m, q),
    "digging_plane": lambda m, q, qd, qdd, F: backhoe.digging_plane(m, q),
}


@pytest.mark.parametrize("name", sorted(DYNAMICS))
@FEW
@given(data=st.data())
def test_dynamics_and_kinematics(name, data):
    fn = DYNAMICS[name]
    uses_le = "lagrange-euler" in name or name == "coriolis_matrix"
    m = data.draw(le_machines() if uses_le else machines())
    q, qd, qdd = data.draw(states(m.n))
    F = np.random.default_rng(int(abs(q[0, 0]) * 1e6)).uniform(-5e3, 5e3, (q.shape[0], 3))
    batched = fn(m, q, qd, qdd, F)
    assert batched.shape[0] == q.shape[0]
    assert_rows(batched, lambda k: fn(m, q[k], qd[k], qdd[k], F[k]), q.shape[0])


@FEW
@given(data=st.data())
def test_inverse_kinematics(data):
    m = data.draw(machines())
    q, _, _ = data.draw(states(m.n))
    tip, phi = backhoe.tip_position(m, q), backhoe.bucket_angle(m, q)
    res = backhoe.inverse_kinematics(m, tip, phi, branch="elbow-up")
    for k in range(q.shape[0]):
        one = backhoe.inverse_kinematics(m, tip[k], phi[k], branch="elbow-up")
        assert res.success[k] == one.success and res.message[k] == one.message
        np.testing.assert_allclose(res.q[k], one.q, rtol=0, atol=1e-12)
        if one.success:  # and it is a solution: forward kinematics gives the target back
            np.testing.assert_allclose(backhoe.tip_position(m, one.q), tip[k], atol=1e-9)


CYLINDERS = {
    "cylinder_lengths": lambda m, q, qd, qdd, tau, c: backhoe.cylinder_lengths(m, q),
    "cylinder_jacobian": lambda m, q, qd, qdd, tau, c: backhoe.cylinder_jacobian(m, q),
    "cylinder_rates": lambda m, q, qd, qdd, tau, c: backhoe.cylinder_rates(m, q, qd),
    "cylinder_accelerations": lambda m, q, qd, qdd, tau, c: backhoe.cylinder_accelerations(
        m, q, qd, qdd
    ),
    "joint_rates_from_cylinders": lambda m, q, qd, qdd, tau, c: backhoe.joint_rates_from_cylinders(
        m, q, c
    ),
    "joint_accelerations_from_cylinders": lambda m, q, qd, qdd, tau, c: (
        backhoe.joint_accelerations_from_cylinders(m, q, qd, c)
    ),
    "joint_angles_from_cylinders": lambda m, q, qd, qdd, tau, c: (
        backhoe.joint_angles_from_cylinders(
            m, backhoe.cylinder_lengths(m, q), swing=q[..., 0] if m.n == 4 else None
        )
    ),
    "cylinder_forces": lambda m, q, qd, qdd, tau, c: backhoe.cylinder_forces(m, q, tau),
    "cylinder_state": lambda m, q, qd, qdd, tau, c: np.stack(
        list(backhoe.cylinder_state(m, q, qd, qdd, tau).as_dict().values()), -1
    ),
}


@pytest.mark.parametrize("name", sorted(CYLINDERS))
@pytest.mark.parametrize("preset", sorted(PRESETS))
@FEW
@given(data=st.data())
def test_cylinder_functions(name, preset, data):
    fn, m = CYLINDERS[name], PRESETS[preset]
    q = data.draw(poses_inside(m))
    _, qd, qdd = data.draw(states(m.n))
    tau = backhoe.inverse_dynamics(m, q, qd, qdd)
    c = np.random.default_rng(int(abs(q[0, -1]) * 1e6)).uniform(-0.2, 0.2, (q.shape[0], 3))
    batched = fn(m, q, qd, qdd, tau, c)
    assert batched.shape[0] == q.shape[0]
    assert_rows(batched, lambda k: fn(m, q[k], qd[k], qdd[k], tau[k], c[k]), q.shape[0])
