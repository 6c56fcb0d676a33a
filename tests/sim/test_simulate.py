"""backhoe.simulate: the closed-loop plant against physics and two rigid-body engines.

References, named beside each check:

* conservation of energy (a passive rigid machine without friction is conservative) and the
  work-energy theorem with viscous friction (dE/dt = -qd^T D qd);
* the computed-torque law with the exact model: e'' + kd e' + kp e = 0 from e(0) = 0, so the
  tracking error is the integration error only;
* Pinocchio 4 ``pin.aba`` (Featherstone's articulated body algorithm) and MuJoCo
  (``mj_forward``'s qacc and MuJoCo's own ``mjINT_RK4`` integrator with ``qfrc_applied`` held
  over each step) replaying the torques backhoe applied, open loop, with the same RK4 scheme;
* the relief-pressure force limits (Cylinder.push_capacity / pull_capacity) and the virtual
  work relation tau = (ds/dq)^T f, ds/dq by central finite differences of the cylinder lengths;
* the end-stop spring (k = STOP_K): a load f applied suddenly at the stroke end deflects the
  spring by at most 2 f / k (work f x = spring energy k x^2 / 2).

Timing: each RK4 step of one rollout costs about 2 ms, and the first use of a machine's
structure waits for its symbolic Lagrange-Euler derivation (about 1 s for 3 DOF, 5 s for 4 DOF),
so runs are short and steps coarse wherever the check allows.
"""

from __future__ import annotations

import dataclasses
import functools

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import reference_models as rm

import backhoe
from backhoe.control import CT_OMEGA
from backhoe.cycles.spec import cycle_from_dict, load_cycle
from backhoe.errors import InputError
from backhoe.hydraulics.geometry import cylinder_kinematics
from backhoe.sim.simulate import end_stop_stiffness

# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


def _pose(machine, frac):
    """A pose inside backhoe.joint_limits: lower + frac (upper - lower), per joint."""
    lim = backhoe.joint_limits(machine)
    return lim[:, 0] + np.asarray(frac) * (lim[:, 1] - lim[:, 0])


def _joint_cycle(machine, segments, name="test-cycle"):
    """A cycle of joint segments [(profile, duration, target pose [rad])] from its first pose."""
    start, *rest = segments
    return cycle_from_dict(
        {
            "name": name,
            "start_deg": np.degrees(start).tolist(),
            "segments": [
                {
                    "name": f"s{i}",
                    "kind": "joint",
                    "profile": prof,
                    "duration": dur,
                    "target_deg": np.degrees(target).tolist(),
                }
                for i, (prof, dur, target) in enumerate(rest)
            ],
        }
    )


def _hold_cycle(machine, q, duration):
    """A reference that holds pose q for `duration` s (for callable controllers)."""
    return _joint_cycle(machine, [q, ("quintic", duration, q)], name="hold")


@functools.lru_cache(maxsize=4)
def _short_paper_dig(T: float):
    """paper-dig's start and per-joint cubic profiles scaled to T s: each joint covers T/10.3 of
    its travel in T/10.3 of its duration (the paper's mean rates, accelerations x 10.3/T)."""
    pd = load_cycle("paper-dig")
    (seg,) = pd.segments
    start = np.degrees(pd.start)
    frac = T / 10.3
    target = start + (np.array(seg.target_deg) - start) * frac
    return cycle_from_dict(
        {
            "name": f"paper-dig-{T:g}s",
            "machine_dof": 3,
            "start_deg": start.tolist(),
            "segments": [
                {
                    "name": "dig",
                    "kind": "joint",
                    "profile": "cubic",
                    "duration": (np.array(seg.duration) * frac).tolist(),
                    "target_deg": target.tolist(),
                }
            ],
        }
    )


def _rk4_replay(accel, q0, v0, t, tau):
    """Classical RK4 of q'' = accel(q, v, tau_i) with tau_i held over [t_i, t_i+1] (ZOH): the
    scheme of simulate(integrator="rk4", hold=True)."""
    q, v = np.array(q0, dtype=float), np.array(v0, dtype=float)
    out = [q.copy()]
    for i in range(len(t) - 1):
        h, u = t[i + 1] - t[i], tau[i]
        a1 = accel(q, v, u)
        a2 = accel(q + 0.5 * h * v, v + 0.5 * h * a1, u)
        v2 = v + 0.5 * h * a1
        a3 = accel(q + 0.5 * h * v2, v + 0.5 * h * a2, u)
        v3 = v + 0.5 * h * a2
        a4 = accel(q + h * v3, v + h * a3, u)
        v4 = v + h * a3
        q = q + h / 6 * (v + 2 * v2 + 2 * v3 + v4)
        v = v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        out.append(q.copy())
    return np.array(out)


def _rel_drift(E):
    return float(np.max(np.abs(E - E[0])) / abs(E[0]))


# --------------------------------------------------------------------------------------------
# 1. passive runs conserve energy
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["mini", "swing"])
def test_passive_energy_conserved(name, request):
    m = request.getfixturevalue(name)
    q0 = _pose(m, 0.4)
    qd0 = np.full(m.n, 0.3)
    r = backhoe.simulate(
        m,
        None,
        controller=None,
        q0=q0,
        qd0=qd0,
        duration=1.0,
        dt=1e-3,
        integrator="solve_ivp",
        end_stops=False,
        rtol=1e-12,
        atol=1e-12,
    )
    assert r.success, r.message
    assert r.q.shape == (1001, m.n) and r.tau_command.shape == (1001, m.n)
    assert np.all(r.tau == 0.0) and r.q_ref is None
    # the machine really moves (falls through a large part of its range) ...
    assert np.ptp(r.q, axis=0).max() > 1.0
    # ... and kinetic + potential energy stays put (reference: energy conservation of a
    # conservative Lagrangian system); measured 2e-11 (mini), 4e-12 (swing)
    assert _rel_drift(r.energy) < 1e-8


@pytest.mark.parametrize("fast", [False, None])
def test_semi_implicit_euler_step(mini, fast):
    """One passive step by the definition of semi-implicit Euler: qd1 = qd0 + h qdd0, then
    q1 = q0 + h qd1, with qdd0 from backhoe.forward_dynamics (Newton-Euler) at (q0, qd0)."""
    q0, qd0, h = _pose(mini, 0.4), np.array([0.3, -0.2, 0.5]), 1e-2
    r = backhoe.simulate(mini, None, controller=None, q0=q0, qd0=qd0, duration=h, dt=h,
                         integrator="semi-implicit-euler", fast=fast)  # fmt: skip
    qdd0 = backhoe.forward_dynamics(mini, q0, qd0, np.zeros(3))
    np.testing.assert_allclose(r.qdd[0], qdd0, rtol=1e-10)
    np.testing.assert_allclose(r.qd[1], qd0 + h * qdd0, rtol=1e-12)
    np.testing.assert_allclose(r.q[1], q0 + h * (qd0 + h * qdd0), rtol=1e-12)


def test_semi_implicit_euler_converges_at_first_order(mini):
    """A passive fall (no torque, no end-stops: only the integration differs) against RK4 at
    4 ms (its own error at 2 ms: 3.9e-12 rad over 0.4 s, against RK4 at 0.2 ms): Euler's max
    |dq| halves with the step (reference: semi-implicit Euler is a first-order method;
    measured ratio 2.000 at 2 and 1 ms)."""
    kw = dict(controller=None, q0=_pose(mini, 0.4), qd0=np.zeros(3), duration=0.4,
              end_stops=False)  # fmt: skip
    ref = backhoe.simulate(mini, None, dt=4e-3, integrator="rk4", **kw)
    err = []
    for dt in (4e-3, 2e-3):
        r = backhoe.simulate(mini, None, dt=dt, integrator="semi-implicit-euler", **kw)
        err.append(np.abs(r.q[:: round(4e-3 / dt)] - ref.q).max())
    assert np.ptp(ref.q, axis=0).max() > 0.3  # it really falls (0.40 rad)
    assert 1.8 < err[0] / err[1] < 2.2, err


# --------------------------------------------------------------------------------------------
# 2. computed torque with the exact model tracks to integration accuracy
# --------------------------------------------------------------------------------------------


def test_computed_torque_paper_dig_solve_ivp(mini):
    # no disturbance: the cycle's constant tip load (7626 N) is switched off
    r = backhoe.simulate(
        mini,
        "paper-dig",
        controller="computed-torque",
        dt=1e-2,
        integrator="solve_ivp",
        cycle_loads=False,
    )
    assert r.success, r.message
    assert r.t[-1] == pytest.approx(10.3)
    # reference: e'' + kd e' + kp e = 0 with e(0) = e'(0) = 0 gives e = 0; measured 4.2e-7 rad
    err = np.abs(r.q - r.q_ref).max()
    assert err < 1e-6, err


def test_computed_torque_quintic_rk4_continuous(mini):
    a, b = _pose(mini, 0.3), _pose(mini, 0.7)
    cyc = _joint_cycle(mini, [a, ("quintic", 0.6, b), ("quintic", [0.6, 0.5, 0.4], a)])
    r = backhoe.simulate(
        mini, cyc, controller="computed-torque", dt=2e-3, integrator="rk4", hold=False
    )
    assert r.success and r.t[-1] == pytest.approx(1.2)
    # reference: computed-torque error dynamics from zero error (as above); measured 1.6e-9 rad
    err = np.abs(r.q - r.q_ref).max()
    assert err < 1e-6, err
    assert np.abs(r.q[-1] - a).max() < 1e-6  # back at the start pose


# --------------------------------------------------------------------------------------------
# 3. the same torques in Pinocchio and MuJoCo
# --------------------------------------------------------------------------------------------


@functools.lru_cache(maxsize=2)
def _engine_run(name):
    """backhoe RK4 (hold=True, 1 kHz, 0.3 s) under computed torque from a perturbed start:
    rigid machine only (no force limits, no end-stops, no friction)."""
    m = backhoe.load_machine(name)
    a, b = _pose(m, 0.3), _pose(m, 0.6)
    cyc = _joint_cycle(m, [a, ("quintic", 0.3, b)])
    q0, qd0 = a + 0.02, np.full(m.n, -0.1)
    r = backhoe.simulate(
        m,
        cyc,
        controller="computed-torque",
        dt=1e-3,
        integrator="rk4",
        hold=True,
        q0=q0,
        qd0=qd0,
        force_limits=False,
        end_stops=False,
    )
    assert r.outcomes.integration_ok, r.message
    # reference: the start is 0.02 rad (1.15 deg) off the reference, beyond the 1 deg default
    assert r.outcomes.tracking_ok is False and r.outcomes.tracking_exceeded_at == 0.0
    assert not r.success and r.verdict.startswith("FAILED:")
    assert np.all(m.friction_viscous == 0) and np.all(m.friction_coulomb == 0)
    return m, r, q0, qd0


ENGINE_MACHINES = ["mini-backhoe", "mini-backhoe-swing"]


@pytest.mark.parametrize("name", ENGINE_MACHINES)
def test_replay_pinocchio_aba(name):
    m, r, q0, qd0 = _engine_run(name)
    assert np.abs(r.tau).max() > 1e4  # the torques are far from trivial (up to ~18 kN m)
    model, data, _ = rm.pinocchio_model(m)

    def accel(q, v, tau):
        return pin.aba(model, data, q, v, tau).copy()  # reference: Pinocchio ABA

    Q = _rk4_replay(accel, rm.engine_q(m, q0), qd0, r.t, r.tau) - m.theta_offset
    # measured 3e-17 (mini), 6e-16 (swing) rad
    assert np.abs(Q - r.q).max() < 1e-9


@pytest.mark.parametrize("name", ENGINE_MACHINES)
def test_replay_mujoco(name):
    m, r, q0, qd0 = _engine_run(name)
    model, data = rm.mujoco_model(m)

    # (a) mj_forward's qacc for (qpos, qvel, qfrc_applied), stepped by the test's RK4
    def accel(q, v, tau):
        data.qpos[:], data.qvel[:], data.qfrc_applied[:] = q, v, tau
        mujoco.mj_forward(model, data)  # reference: MuJoCo forward dynamics
        return data.qacc.copy()

    Q = _rk4_replay(accel, rm.engine_q(m, q0), qd0, r.t, r.tau) - m.theta_offset
    assert np.abs(Q - r.q).max() < 1e-9  # measured 7e-15 (mini), 9e-16 (swing) rad

    # (b) MuJoCo's own RK4, qfrc_applied held over each step: exactly the ZOH torque of
    # hold=True (its Euler/implicit integrators differ by ~3.5e-3 rad here)
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.opt.timestep = 1e-3
    mujoco.mj_resetData(model, data)
    data.qpos[:], data.qvel[:] = rm.engine_q(m, q0), qd0
    Q = [data.qpos.copy()]
    for i in range(len(r.t) - 1):
        data.qfrc_applied[:] = r.tau[i]
        mujoco.mj_step(model, data)  # reference: MuJoCo mjINT_RK4
        Q.append(data.qpos.copy())
    Q = np.array(Q) - m.theta_offset
    assert data.time == pytest.approx(r.t[-1])
    assert np.abs(Q - r.q).max() < 1e-9  # measured 9e-15 (mini), 9e-16 (swing) rad


# --------------------------------------------------------------------------------------------
# 4. stroke end-stops
# --------------------------------------------------------------------------------------------


def _boom_push(m, q_hold):
    """Relief-pressure push on the boom cylinder (the torque asked is far beyond it); arm and
    bucket held at q_hold by gravity compensation and PD."""

    def ctrl(t, q, qd, ref):
        tau = backhoe.gravity_torque(m, q) + 2000.0 * (q_hold - q) - 200.0 * qd
        _, ds, _ = cylinder_kinematics(m, q)
        tau[:, 0] = 1e6 * np.sign(ds[:, 0])  # positive force: extend the boom cylinder
        return tau

    return ctrl


@pytest.mark.parametrize("integrator", ["rk4", "solve_ivp"])
def test_end_stop_holds_boom_at_stroke_end(mini, integrator):
    boom = mini.hydraulics.cylinders[0]
    lim = backhoe.joint_limits(mini)
    q0 = lim.mean(axis=1)
    q0[0] = lim[0, 1] - 1e-4  # at rest, just inside the boom's stroke-limited upper limit
    s0 = cylinder_kinematics(mini, q0[None])[0][0, 0]
    assert boom.length_max - 2e-5 < s0 < boom.length_max  # joint_limits is the stroke end
    r = backhoe.simulate(
        mini,
        _hold_cycle(mini, q0, 0.3),
        controller=_boom_push(mini, q0),
        dt=1e-3,
        integrator=integrator,
    )
    assert r.outcomes.integration_ok, r.message
    # pushed at relief onto its stop: both checks fail, on the boom only
    assert r.outcomes.force_limits_ok is False and r.outcomes.end_stops_ok is False
    assert r.outcomes.force_limit_share[0] == 1.0 and r.outcomes.end_stop_share[0] > 0.5
    assert not r.success
    f = boom.push_capacity
    np.testing.assert_allclose(r.cylinder_force[:, 0], f, rtol=1e-12)  # at relief all along
    s = cylinder_kinematics(mini, r.q)[0][:, 0]
    over = s - boom.length_max
    # the stop is reached and holds: reference, the joint spring's static deflection
    # tau / k with tau = f ds/dq at the stroke end, at most doubled for a suddenly applied load
    ds = backhoe.cylinder_jacobian(mini, lim[:, 1] * 0 + np.r_[lim[0, 1], q0[1:]])[0, 0]
    static = f * ds / end_stop_stiffness(mini)[0][0]
    past = r.q[:, 0] - lim[0, 1]
    assert past.max() > 0.5 * static
    assert past.max() < 2 * static + 1e-5
    if integrator == "solve_ivp":
        # the stroke end is reported as an event: cylinder and end, at the first crossing
        assert r.end_stop_events, "no end-stop event"
        assert {e[1:] for e in r.end_stop_events} == {("boom", "max")}
        t_first = r.end_stop_events[0][0]
        i = int(np.argmax(over > 0))
        assert r.t[i - 1] <= t_first <= r.t[i]
    else:
        assert r.end_stop_events == []  # events come from solve_ivp only


def test_end_stop_holds_impact_from_mid_stroke(mini):
    boom = mini.hydraulics.cylinders[0]
    lim = backhoe.joint_limits(mini)
    q0 = lim.mean(axis=1)
    r = backhoe.simulate(mini, _hold_cycle(mini, q0, 0.4), controller=_boom_push(mini, q0), dt=2e-3)
    # an impact at relief pressure from mid-stroke: the boom must not leave its stroke-limited
    # range by more than a few degrees (impact energy ~20 kJ into the stop spring of
    # end_stop_stiffness), and the cylinder goes past its stroke by less than 1 cm
    assert r.outcomes.integration_ok, r.message
    assert r.outcomes.end_stops_ok is False and "end-stops hit on boom" in r.verdict
    assert r.q[:, 0].max() < lim[0, 1] + np.radians(4.0)
    assert boom.length_max < cylinder_kinematics(mini, r.q)[0][:, 0].max() < boom.length_max + 0.01


# --------------------------------------------------------------------------------------------
# 5. relief-pressure force limits
# --------------------------------------------------------------------------------------------


def _huge(n, k):
    def ctrl(t, q, qd, ref):
        tau = np.zeros_like(q)
        tau[:, k:] = np.array([3e5, -3e5, 3e5]) * np.sin(40.0 * t + np.arange(3))
        if k:
            tau[:, 0] = 5e4 * np.cos(30.0 * t)  # swing: not limited
        return tau

    return ctrl


def _ds_fd(m, q, h=1e-6):
    """ds_c/dq_(k+c) by central differences of the cylinder lengths (reference)."""
    k = m.n - 3
    out = np.empty((q.shape[0], 3))
    for c in range(3):
        e = np.zeros(m.n)
        e[k + c] = h
        sp, sm = backhoe.cylinder_lengths(m, q + e), backhoe.cylinder_lengths(m, q - e)
        out[:, c] = (sp[:, c] - sm[:, c]) / (2 * h)
    return out


@pytest.mark.parametrize("name,duration", [("mini", 0.4), ("swing", 0.1)])
def test_force_limits(name, duration, request):
    m = request.getfixturevalue(name)
    k = m.n - 3
    cyl = m.hydraulics.cylinders
    push = np.array([c.push_capacity for c in cyl])
    pull = np.array([c.pull_capacity for c in cyl])
    q0 = _pose(m, 0.5)
    cyc = _hold_cycle(m, q0, duration)
    r = backhoe.simulate(m, cyc, controller=_huge(m.n, k), dt=2e-3)
    assert r.outcomes.integration_ok and r.outcomes.force_limits_ok is False
    f = r.cylinder_force
    # reference: Cylinder.push_capacity / pull_capacity at relief pressure
    assert np.all(f <= push * (1 + 1e-12)) and np.all(f >= -pull * (1 + 1e-12))
    on_limit = np.isclose(f, push, rtol=1e-12) | np.isclose(f, -pull, rtol=1e-12)
    assert np.all(on_limit.mean(axis=0) > 0.9)  # saturated nearly all the time, both ways
    assert np.all(r.outcomes.force_limit_share >= on_limit.mean(axis=0))
    assert np.all(f.max(axis=0) == pytest.approx(push)) and np.all(
        f.min(axis=0) == pytest.approx(-pull)
    )
    # reference: virtual work, tau = (ds/dq)^T f, ds/dq by finite differences
    np.testing.assert_allclose(r.tau[:, k:], _ds_fd(m, r.q) * f, rtol=1e-7, atol=1e-6)
    # the same through backhoe.cylinder_jacobian (the full (3, n) matrix)
    J = backhoe.cylinder_jacobian(m, r.q)
    np.testing.assert_allclose(r.tau[:, k:], np.einsum("icj,ic->ij", J, f)[:, k:], rtol=1e-14)
    if k:
        np.testing.assert_array_equal(r.tau[:, 0], r.tau_command[:, 0])  # swing unlimited
    # without the limits the command goes through unchanged
    r2 = backhoe.simulate(m, cyc, controller=_huge(m.n, k), dt=2e-3, force_limits=False)
    np.testing.assert_allclose(r2.tau, r2.tau_command, rtol=1e-12, atol=1e-9)
    assert np.abs(r2.cylinder_force).max() > 2 * push.max()


# --------------------------------------------------------------------------------------------
# 6. friction dissipates
# --------------------------------------------------------------------------------------------


def test_viscous_friction_dissipates(mini):
    D = np.array([200.0, 100.0, 50.0])  # N m s/rad
    mf = dataclasses.replace(mini, friction_viscous=D)
    r = backhoe.simulate(
        mf,
        None,
        controller=None,
        q0=_pose(mini, 0.4),
        qd0=np.full(3, 0.3),
        duration=0.5,
        dt=1e-3,
        integrator="solve_ivp",
        end_stops=False,
        rtol=1e-11,
        atol=1e-11,
    )
    assert r.success
    E = r.energy
    # reference: dE/dt = -qd^T D qd <= 0 (within integration tolerance)
    assert np.diff(E).max() < 1e-9 * abs(E[0])
    assert E[0] - E[-1] > 100.0  # J: measured 217 J of 201 J + potential drop
    # reference: work-energy theorem, energy lost = dissipated work (trapezoid rule at 1 ms)
    P = np.einsum("ij,j,ij->i", r.qd, D, r.qd)
    W = np.sum(0.5 * (P[1:] + P[:-1]) * np.diff(r.t))
    assert E[0] - E[-1] == pytest.approx(W, rel=1e-4)


def test_coulomb_friction_dissipates(mini):
    mf = dataclasses.replace(mini, friction_coulomb=np.array([300.0, 150.0, 50.0]))
    r = backhoe.simulate(
        mf,
        None,
        controller=None,
        q0=_pose(mini, 0.4),
        qd0=np.full(3, 0.3),
        duration=0.3,
        dt=2e-3,
        end_stops=False,
    )
    E = r.energy
    # reference: dE/dt = -sum c_i qd_i tanh(qd_i / eps) <= 0; RK4 error ~1e-6 J at most
    assert np.diff(E).max() < 1e-6 * abs(E[0])
    assert E[0] - E[-1] > 10.0


# --------------------------------------------------------------------------------------------
# 7. PD-gravity, cylinder PID, model mismatch, measurement noise
# --------------------------------------------------------------------------------------------


_CT10 = {"kp": 100.0, "kd": 20.0}  # computed torque at 10 rad/s, the numbers measured below


@functools.lru_cache(maxsize=1)
def _ct_exact_3s():
    m = backhoe.load_machine("mini-backhoe")
    r = backhoe.simulate(
        m, _short_paper_dig(3.0), controller="computed-torque", dt=5e-3, gains=_CT10
    )
    return float(np.abs(r.q - r.q_ref).max())


@pytest.mark.parametrize(
    "controller,bound",
    [
        ("pd-gravity", 0.025),  # measured 0.0123 rad (bucket)
        ("cylinder-pid", 0.07),  # measured 0.0350 rad (arm)
    ],
)
def test_pd_gravity_and_cylinder_pid_track(mini, controller, bound):
    r = backhoe.simulate(
        mini, _short_paper_dig(3.0), controller=controller, dt=5e-3, integrator="rk4"
    )
    assert r.outcomes.integration_ok and r.t[-1] == pytest.approx(3.0)
    err = np.abs(r.q - r.q_ref).max()
    # reference: the reference motion itself (no exact-tracking law); bound measured x 2
    assert err < bound, err
    # these laws do not cancel the dynamics: worse than computed torque (measured 3.0e-4 rad)
    assert err > 10 * _ct_exact_3s()
    cyl = mini.hydraulics.cylinders
    assert np.all(np.abs(r.cylinder_force) <= [c.push_capacity for c in cyl])


def test_computed_torque_model_mismatch(mini):
    heavy = dataclasses.replace(mini, mass=mini.mass + np.array([0.0, 0.0, 20.0]))
    r = backhoe.simulate(mini, _short_paper_dig(3.0), controller="computed-torque", dt=5e-3, model=heavy,
                         gains=_CT10)  # fmt: skip
    err = np.abs(r.q - r.q_ref).max()
    exact = _ct_exact_3s()
    # reference: the exact-model run (e'' + kd e' + kp e = 0, measured 3.0e-4 rad, the ZOH
    # error at 5 ms); a 20 kg heavier bucket in the model: measured 0.043 rad (bucket)
    assert exact < 1e-3
    assert err > 10 * exact
    assert err < 0.1


def test_measurement_noise_reproducible(mini):
    cyc = _short_paper_dig(1.0)

    def run(seed, noise=1e-4):
        return backhoe.simulate(
            mini, cyc, controller="computed-torque", dt=5e-3, noise=noise, seed=seed
        )

    a, b, c, clean = run(7), run(7), run(8), run(0, noise=0.0)
    np.testing.assert_array_equal(a.q, b.q)  # same seed, same run
    np.testing.assert_array_equal(a.tau_command, b.tau_command)
    assert np.abs(a.q - c.q).max() > 1e-7  # another seed, another run
    assert np.abs(a.tau_command - clean.tau_command).max() > 0  # the noise is seen
    # reference: the noise-free computed-torque run; noise 1e-4 rad moves it by ~1e-5 rad
    err, err_clean = np.abs(a.q - a.q_ref).max(), np.abs(clean.q - clean.q_ref).max()
    assert err < err_clean + 1e-3


# --------------------------------------------------------------------------------------------
# 8. batched rollouts
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("integrator,tol", [("rk4", 0.0), ("solve_ivp", 1e-8)])
def test_batched_equals_single(mini, integrator, tol):
    q0 = np.stack([_pose(mini, 0.3), _pose(mini, 0.7), _pose(mini, 0.5)])
    qd0 = np.array([[0.1, 0.0, 0.0], [0.0, -0.2, 0.1], [0.0, 0.0, 0.0]])
    kw = dict(controller=None, duration=0.1, dt=2e-3, integrator=integrator)
    rb = backhoe.simulate(mini, None, q0=q0, qd0=qd0, **kw)
    assert rb.q.shape == (3, 51, 3) and rb.energy.shape == (3, 51)
    assert rb.cylinder_force.shape == (3, 51, 3) and rb.payload_volume.shape == (3, 51)
    for j in range(3):
        # reference: the single-rollout run from the same state
        r1 = backhoe.simulate(mini, None, q0=q0[j], qd0=qd0[j], **kw)
        assert r1.q.shape == (51, 3)
        np.testing.assert_allclose(rb.q[j], r1.q, rtol=0, atol=tol)
        np.testing.assert_allclose(rb.qd[j], r1.qd, rtol=0, atol=100 * tol)
        np.testing.assert_allclose(rb.energy[j], r1.energy, rtol=1e-10 if tol else 0)


# --------------------------------------------------------------------------------------------
# 9. bad input
# --------------------------------------------------------------------------------------------

_Q0 = np.radians([30.0, 250.0, 300.0])


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(cycle="paper-dig", integrator="euler"), "integrator"),
        (dict(cycle="paper-dig", integrator="semi-implicit-euler", hold=False), "hold"),
        (dict(cycle="paper-dig", controller="lqr"), "controller"),
        (dict(cycle="paper-dig", controller="pd-gravity", gains={"kq": 1.0}), "gain"),
        (dict(cycle="paper-dig", dt=-1e-3), "dt"),
        (dict(cycle="paper-dig", dt=0.0), "dt"),
        (dict(cycle="paper-dig", noise=-1.0), "noise"),
        (dict(controller=None, duration=1.0), "q0"),
        (dict(controller=None, q0=_Q0), "duration"),
        (dict(controller=None, q0=_Q0, duration=-1.0), "duration"),
        (dict(controller="computed-torque", q0=_Q0, duration=1.0), "passive"),
        (dict(cycle="paper-dig", soil="loam"), "terrain"),
    ],
)
def test_bad_input(mini, kwargs, match):
    kwargs = dict(kwargs)
    cycle = kwargs.pop("cycle", None)
    with pytest.raises(backhoe.BackhoeError, match=match) as info:
        backhoe.simulate(mini, cycle, **kwargs)
    assert "\n" not in str(info.value)


# --------------------------------------------------------------------------------------------
# bugs found
# --------------------------------------------------------------------------------------------


def test_cylinder_pid_integral_reported_solve_ivp(mini):
    """Once a bug: the outputs were re-evaluated after the run with the controller's final
    integral. Now a continuous controller's integral is a state of the ODE."""
    a, b = _pose(mini, 0.3), _pose(mini, 0.4)
    cyc = _joint_cycle(mini, [a, ("quintic", 0.2, b)])
    r = backhoe.simulate(
        mini,
        cyc,
        controller="cylinder-pid",
        gains={"kp": 2e6, "kd": 2e5, "ki": 1e6},
        dt=1e-2,
        integrator="solve_ivp",
        rtol=1e-6,
        atol=1e-8,
    )
    # reference: at t = 0 the error and its integral are zero, so the law gives gravity only
    np.testing.assert_allclose(r.tau[0], backhoe.gravity_torque(mini, a), rtol=1e-9, atol=1e-6)


# the compiled kernel (numba) against the numpy path: tests/sim/test_kernel.py


def test_continuous_cylinder_pid_integral_is_a_state(mini):
    """A continuous cylinder PID (ki > 0) is one ODE whether RK4 (hold=False) or DOP853 integrates
    it: its integral is a state of both, so the two agree to the RK4 error. (Before, the PID
    summed its integral from the stage times it was called at, which RK4's stages revisit.)"""
    a, b = _pose(mini, 0.3), _pose(mini, 0.4)
    cyc = _joint_cycle(mini, [a, ("quintic", 0.5, b)])
    kw = dict(gains={"kp": 2e6, "kd": 2e5, "ki": 2e7}, dt=1e-3, cycle_loads=False)
    rk = backhoe.simulate(mini, cyc, controller="cylinder-pid", hold=False, **kw)
    iv = backhoe.simulate(mini, cyc, controller="cylinder-pid", integrator="solve_ivp", **kw)
    assert rk.outcomes.integration_ok and iv.outcomes.integration_ok
    err = np.abs(rk.q - iv.q).max()
    track = np.abs(iv.q - iv.q_ref).max()
    assert err < 1e-3 * track, (err, track)


# --------------------------------------------------------------------------------------------
# many rollouts: per-rollout gains and soils
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("fast", [False, True])
def test_per_rollout_gains_equal_single_runs(mini, fast):
    """Gains of shape (B, n) run B rollouts, each as if simulated alone with its own gains."""
    if fast:
        pytest.importorskip("numba")
    kp = np.array([[100.0] * 3, [25.0] * 3, [400.0, 100.0, 9.0]])
    kd = 2 * np.sqrt(kp)
    kw = dict(dt=1e-2, cycle_loads=False, fast=fast)
    q0 = backhoe.sample_cycle(mini, "paper-dig", dt=1e-2).q[0] + [0.05, -0.05, 0.05]
    batch = backhoe.simulate(mini, "paper-dig", gains={"kp": kp, "kd": kd}, q0=q0, **kw)
    assert batch.q.shape[0] == 3
    for j in range(3):
        one = backhoe.simulate(mini, "paper-dig", gains={"kp": kp[j], "kd": kd[j]}, q0=q0, **kw)
        np.testing.assert_allclose(batch.q[j], one.q, atol=1e-12)
    # the gains matter: after the initial offset decays, the softest rollout tracks worst
    late = batch.t > 1.0
    err = np.abs(batch.q - batch.q_ref)[:, late].max(axis=(1, 2))
    assert err[1] > 2 * err[0]


def test_rollout_counts_must_agree(mini):
    q0 = np.tile(backhoe.sample_cycle(mini, "paper-dig", dt=1e-2).q[0], (2, 1))
    with pytest.raises(
        backhoe.BackhoeError, match="disagree on their number.*q0/qd0 gives 2.*gains gives 3"
    ):
        backhoe.simulate(mini, "paper-dig", dt=1e-2, q0=q0, gains={"kp": np.full((3, 3), 100.0)})
    with pytest.raises(backhoe.BackhoeError, match=r"gain `kd` must be .*\(B, 3\)"):
        backhoe.simulate(mini, "paper-dig", dt=1e-2, gains={"kd": [1.0, 2.0]})


def test_cycle_starting_with_a_dump_segment(mini):
    """Once a bug: on the numpy path a cycle whose first segment is ``dump = true`` raised
    UnboundLocalError (the payload at the dump's start was only taken on entering it from an
    earlier segment). An empty bucket that dumps stays empty (reference: mass balance, the
    payload only falls over a dump segment), and the kernel gives the same run."""
    a, b = _pose(mini, 0.4), _pose(mini, 0.45)
    cyc = cycle_from_dict(
        {
            "name": "dump-first",
            "start_deg": np.degrees(a).tolist(),
            "segments": [
                {"name": "dump", "kind": "joint", "profile": "quintic", "duration": 0.1,
                 "target_deg": np.degrees(b).tolist(), "dump": True},
                {"name": "back", "kind": "joint", "profile": "quintic", "duration": 0.1,
                 "target_deg": np.degrees(a).tolist()},
            ],
        }
    )  # fmt: skip
    kw = dict(dt=1e-2, soil="loam", terrain="flat:-0.6")
    r = backhoe.simulate(mini, cyc, fast=False, **kw)
    assert r.outcomes.integration_ok, r.message
    assert np.all(r.payload_volume == 0.0)
    if backhoe.sim.kernel.available():
        f = backhoe.simulate(mini, cyc, fast=True, **kw)
        np.testing.assert_allclose(f.q, r.q, atol=1e-12)


# --------------------------------------------------------------------------------------------
# default computed-torque gains and the outcomes
# --------------------------------------------------------------------------------------------


def test_default_gains_track_work_cycle_and_the_error_is_the_load(mini):
    """work-cycle with its constant tip loads, which the controller's model leaves out: the
    error dynamics e'' + kd e' + kp e = -M^-1 tau_load settle to e = -M^-1 tau_load / kp
    (reference: the final-value theorem on that linear system) mid-drag, where the load and the
    pose change slowly; the default bandwidth keeps it within the 1 deg default tolerance."""
    r = backhoe.simulate(mini, "work-cycle", dt=1e-3)
    assert r.success, r.verdict
    wn = CT_OMEGA
    assert r.outcomes.tracking_error_max.max() < np.radians(1.0)  # measured 0.745 deg (bucket)
    ref = backhoe.sample_cycle(mini, "work-cycle", dt=1e-3)
    i = int(np.flatnonzero(ref.segment == 1)[len(np.flatnonzero(ref.segment == 1)) // 2])
    tau = backhoe.load_torque(mini, r.q[i], ref.loads[1])  # the torque holding the load
    predicted = np.linalg.solve(backhoe.mass_matrix(mini, r.q[i]), tau) / wn**2
    # the load pushes the error its way; measured agreement to ~1 % mid-drag
    np.testing.assert_allclose(r.q_ref[i] - r.q[i], predicted, rtol=0.05, atol=2e-5)


def test_success_means_the_run_did_what_was_asked(mini):
    """paper-dig with its 7626 N load: the relief limits cannot hold it (docs/simulation.md), so
    the run integrates but fails tracking and the force limits; the verdict says so."""
    r = backhoe.simulate(mini, "paper-dig", dt=1e-2)
    o = r.outcomes
    assert o.integration_ok and not r.success
    assert o.tracking_ok is False and o.force_limits_ok is False
    assert r.verdict.startswith("FAILED:") and "relief limits acted" in r.verdict
    assert o.force_limit_share[1] > 0.3 and o.force_limit_share[2] > 0.3  # arm, bucket
    # a looser tolerance alone does not make it a success (the limits still act)
    loose = backhoe.simulate(mini, "paper-dig", dt=1e-2, tracking_tolerance=10.0)
    assert loose.outcomes.tracking_ok and not loose.success


def test_batched_outcomes_are_per_rollout(mini):
    q0 = backhoe.sample_cycle(mini, "paper-dig", dt=5e-2).q[0]
    q0s = np.stack([q0, q0 + [0.1, 0.0, 0.0]])  # the second starts 5.7 deg off its reference
    r = backhoe.simulate(mini, "paper-dig", dt=5e-2, q0=q0s, cycle_loads=False, fast=False)
    assert r.outcomes.tracking_ok.tolist() == [True, False]
    assert r.outcomes.tracking_exceeded_at[1] == 0.0 and np.isnan(
        r.outcomes.tracking_exceeded_at[0]
    )
    assert r.success is False and r.verdict.startswith("FAILED in 1 of 2 rollouts; rollout 1")


@pytest.mark.parametrize("controller", ["computed-torque", "pd-gravity"])
@pytest.mark.parametrize("gain", ["ki", "swing_kp", "swing_kd"])
def test_a_gain_the_law_has_no_term_for_is_refused(mini, controller, gain):
    """Once a bug: `ki` given to computed torque was accepted and dropped (the run equalled the
    default one), where the CLI refused it. The library now refuses it too."""
    with pytest.raises(InputError, match=rf"\['{gain}'\] apply to the cylinder-pid controller"):
        backhoe.simulate(mini, "paper-dig", controller=controller, gains={gain: 1.0}, dt=1e-2)


def test_soil_checks_are_remembered_only_for_the_same_inputs(mini):
    """The kernel path remembers that the numpy soil model accepted (machine, soil, model,
    terrain, start); any other combination is checked again: loam has no DorNII blow count, so
    Zelenin's model refuses it right after McKyes' run in the same loam was accepted."""
    kw = dict(dt=1e-2, fast=True, soil="loam", terrain="flat:-0.8")
    for _ in range(2):
        assert backhoe.simulate(mini, "work-cycle", **kw).outcomes.integration_ok
    with pytest.raises(InputError, match="zelenin.*blow_count"):
        backhoe.simulate(mini, "work-cycle", soil_model="zelenin", **kw)
