"""URDF and MJCF export checked by the engines that read them.

* The URDF loaded by Pinocchio (``pin.buildModelFromXML``, RNEA: Featherstone, "Rigid Body
  Dynamics Algorithms", 2008) and the MJCF loaded by MuJoCo (``mj_inverse``: Todorov, Erez &
  Tassa, IROS 2012) give backhoe's own inverse dynamics to 1e-9 relative at random states; the
  engines use their default gravity (0, 0, -9.81) for the URDF, so this also checks the
  documented frame (world z up).
* MuJoCo's tendons are backhoe's cylinder lengths and moment arms, and its closed four-bar (the
  connect equality solved by Newton steps on MuJoCo's own residual and Jacobian) follows
  backhoe.hydraulics.geometry's four-bar over the bucket's whole range to 1e-6 rad.
"""

import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import backhoe
from backhoe.cli.main import main
from backhoe.export import to_mjcf, to_urdf
from backhoe.export.mjcf import FOUR_BAR_BODIES, KEYFRAME
from backhoe.hydraulics.geometry import four_bar_joint
from tests.reference_models import random_machine

PRESETS = ["mini-backhoe", "mini-backhoe-swing"]
STATES = 25


def _states(machine, rng, count=STATES):
    """Random q inside backhoe.joint_limits (MuJoCo's ranges stay inactive), qd, qdd."""
    lim = backhoe.joint_limits(machine)
    q = rng.uniform(lim[:, 0], lim[:, 1], size=(count, machine.n))
    return q, rng.uniform(-2, 2, (count, machine.n)), rng.uniform(-5, 5, (count, machine.n))


def _machines():
    rng = np.random.default_rng(15)
    out = [(name, backhoe.load_machine(name)) for name in PRESETS]
    # random machines (no hydraulics): products of inertia, d, offsets, 3-DOF on a slope
    return out + [(f"random-{n}dof", random_machine(rng, n)) for n in (3, 4)]


MACHINES = _machines()
IDS = [name for name, _ in MACHINES]


def _assert_relative(got, want, rtol=1e-9):
    scale = np.max(np.abs(want))
    np.testing.assert_allclose(got, want, rtol=0, atol=rtol * scale)


@pytest.mark.parametrize("machine", [m for _, m in MACHINES], ids=IDS)
def test_urdf_in_pinocchio_gives_backhoes_inverse_dynamics(machine, rng):
    model = pin.buildModelFromXML(to_urdf(machine))
    data = model.createData()
    # Pinocchio's default gravity: the URDF's world has z up (docs/export.md)
    np.testing.assert_array_equal(model.gravity.linear, [0.0, 0.0, -9.81])
    assert model.nq == machine.n
    q, qd, qdd = _states(machine, rng)
    want = backhoe.inverse_dynamics(machine, q, qd, qdd)
    got = np.array([pin.rnea(model, data, *x) for x in zip(q, qd, qdd, strict=True)])
    _assert_relative(got, want)
    lim = backhoe.joint_limits(machine)
    np.testing.assert_array_equal(model.lowerPositionLimit, lim[:, 0])
    np.testing.assert_array_equal(model.upperPositionLimit, lim[:, 1])


@pytest.mark.parametrize("machine", [m for _, m in MACHINES], ids=IDS)
def test_urdf_tip_frame_and_gravity_direction(machine, rng):
    """The tip's distance from the base and its height against gravity are backhoe's."""
    model = pin.buildModelFromXML(to_urdf(machine))
    data = model.createData()
    tip = model.getFrameId("bucket_tip")
    q, _, _ = _states(machine, rng, 5)
    g_hat = np.asarray(machine.gravity) / np.linalg.norm(machine.gravity)
    for qk in q:
        pin.framesForwardKinematics(model, data, qk)
        p = data.oMf[tip].translation
        want = backhoe.tip_position(machine, qk)
        assert np.linalg.norm(p) == pytest.approx(np.linalg.norm(want), rel=1e-12)
        assert p[2] == pytest.approx(-g_hat @ want, abs=1e-12)


def _open_chain(machine):
    """The exported MJCF with the four-bar bodies' tiny masses set to zero, their hinges given
    armature (so the mass matrix stays regular; their qacc is 0, so no torque on the chain)
    and equality and contacts off: the joint chain alone."""
    model = mujoco.MjModel.from_xml_string(to_mjcf(machine))
    if machine.hydraulics is not None:
        for name in FOUR_BAR_BODIES:
            b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
            assert 0 < model.body_mass[b] < 1e-5 * machine.mass[-1]
            model.body_mass[b], model.body_inertia[b] = 0.0, 0.0
            model.dof_armature[model.body_dofadr[b]] = 1.0
    off = mujoco.mjtDisableBit
    model.opt.disableflags |= off.mjDSBL_EQUALITY | off.mjDSBL_CONTACT
    return model, mujoco.MjData(model)


@pytest.mark.parametrize("machine", [m for _, m in MACHINES], ids=IDS)
def test_mjcf_in_mujoco_gives_backhoes_inverse_dynamics(machine, rng):
    model, data = _open_chain(machine)
    q, qd, qdd = _states(machine, rng)
    want = backhoe.inverse_dynamics(machine, q, qd, qdd)
    n, got = machine.n, []
    for qk, qdk, qddk in zip(q, qd, qdd, strict=True):
        data.qpos[:n], data.qvel[:], data.qacc[:] = qk, 0.0, 0.0
        data.qvel[:n], data.qacc[:n] = qdk, qddk
        mujoco.mj_inverse(model, data)
        got.append(data.qfrc_inverse[:n].copy())
    _assert_relative(np.array(got), want)
    g = [0, 0, -np.linalg.norm(machine.gravity)]
    np.testing.assert_allclose(model.opt.gravity, g, rtol=0, atol=1e-12)


def _close_four_bar(model, data, n):
    """Newton steps on the loop hinges until MuJoCo's connect residual vanishes."""
    loop = slice(n, n + 2)
    for _ in range(30):
        mujoco.mj_forward(model, data)
        rows = data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        r = data.efc_pos[rows]
        if np.max(np.abs(r)) < 1e-14:
            return
        J = data.efc_J.reshape(data.nefc, model.nv)[rows][:, loop]
        data.qpos[loop] -= np.linalg.lstsq(J, r, rcond=None)[0]
    raise AssertionError(f"four-bar did not close: residual {r}")


def _hydraulic_model(machine):
    model = mujoco.MjModel.from_xml_string(to_mjcf(machine))
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(KEYFRAME).id)
    return model, data


@pytest.mark.parametrize("name", PRESETS)
def test_closed_four_bar_follows_backhoes_over_the_bucket_range(name):
    machine = backhoe.load_machine(name)
    model, data = _hydraulic_model(machine)
    n, fb = machine.n, machine.hydraulics.linkage
    lo, hi = backhoe.joint_limits(machine)[-1]
    worst = 0.0
    for qb in np.linspace(lo, hi, 41):  # the bucket's whole stroke, in small steps
        data.qpos[n - 1] = qb
        _close_four_bar(model, data, n)
        K, _, _, C = four_bar_joint(machine, np.array([qb + machine.theta_offset[-1]]))
        side = np.arctan2(*(K[0] - fb.side_pivot)[::-1])
        conn = np.arctan2(*(C[0] - K[0])[::-1]) - side
        for got, want in ((data.qpos[n], side), (data.qpos[n + 1], conn)):
            worst = max(worst, abs(np.angle(np.exp(1j * (got - want)))))
        s = backhoe.cylinder_lengths(machine, data.qpos[:n].copy())
        assert data.ten_length[2] == pytest.approx(s[2], abs=1e-9)
    assert worst < 1e-6, f"link angles off by {worst:.3g} rad"


@pytest.mark.parametrize("name", PRESETS)
def test_cylinder_tendons_are_backhoes_lengths_and_moment_arms(name, rng):
    """Tendon length = pin-to-pin length; the moment arm through the closed loop (the loop
    hinges' rates from MuJoCo's constraint Jacobian) = backhoe.cylinder_jacobian."""
    machine = backhoe.load_machine(name)
    model, data = _hydraulic_model(machine)
    n = machine.n
    for qk in _states(machine, rng, 8)[0]:
        data.qpos[:n] = qk
        _close_four_bar(model, data, n)
        q = data.qpos[:n].copy()
        np.testing.assert_allclose(
            data.ten_length, backhoe.cylinder_lengths(machine, q), atol=1e-12
        )
        rows = data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        J = data.efc_J.reshape(data.nefc, model.nv)[rows]
        loop_rates = -np.linalg.lstsq(J[:, n:], J[:, :n], rcond=None)[0]  # (2, n) per joint rate
        moment = np.zeros((model.ntendon, model.nv))  # ten_J is sparse (row-compressed)
        mujoco.mju_sparse2dense(
            moment, data.ten_J, model.ten_J_rownnz, model.ten_J_rowadr, model.ten_J_colind
        )
        arms = moment[:, :n] + moment[:, n:] @ loop_rates
        np.testing.assert_allclose(arms, backhoe.cylinder_jacobian(machine, q), atol=1e-9)


def test_mjcf_keyframe_is_assembled_and_actuators_are_the_capacities():
    machine = backhoe.load_machine("mini-backhoe")
    model, data = _hydraulic_model(machine)
    mujoco.mj_forward(model, data)
    rows = data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    assert np.max(np.abs(data.efc_pos[rows])) < 1e-12
    for c, cyl in enumerate(machine.hydraulics.cylinders):
        a = model.actuator(f"{cyl.name}_cylinder")
        np.testing.assert_allclose(a.ctrlrange, [-cyl.pull_capacity, cyl.push_capacity])
        assert model.tendon(a.trnid[0]).name == f"{cyl.name}_cylinder"
        assert c == a.id


def test_bad_arguments_are_one_line_errors():
    with pytest.raises(backhoe.InputError, match=r"`machine` must be a backhoe.Machine.*str"):
        to_urdf("mini-backhoe")
    m = backhoe.load_machine("mini-backhoe")
    bare = m.replace(mass=np.full(m.n, np.nan))
    for writer in (to_urdf, to_mjcf):
        with pytest.raises(backhoe.BackhoeError, match="export needs the links' masses") as err:
            writer(bare)
        assert "\n" not in str(err.value)


def run(capsys, *argv):
    try:
        code = main(argv=list(argv))
    except SystemExit as stop:  # argparse's own errors
        code = stop.code
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("fmt", ["urdf", "mjcf"])
def test_cli_writes_a_file_that_parses(capsys, tmp_path, fmt):
    path = tmp_path / f"machine.{fmt}"
    code, out, err = run(
        capsys, "export", "--machine", "mini-backhoe-swing", "--format", fmt, "--out", str(path)
    )
    assert code == 0 and err == "" and out.startswith("wrote ")
    text = path.read_text()
    assert ET.fromstring(text.split("?>", 1)[1]).tag == {"urdf": "robot", "mjcf": "mujoco"}[fmt]
    if fmt == "urdf":
        assert pin.buildModelFromXML(text).nq == 4
    else:
        assert mujoco.MjModel.from_xml_string(text).nq == 6  # 4 joints + 2 four-bar hinges


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--format", "sdf", "--out", "x"], "invalid choice: 'sdf'"),
        (["--format", "urdf"], "--out"),
        (["--format", "urdf", "--out", "/nonexistent/dir/x.urdf"], "`--out`.*cannot be written"),
    ],
)
def test_cli_errors_exit_2_in_one_line(capsys, argv, match):
    code, out, err = run(capsys, "export", "--machine", "mini-backhoe", *argv)
    assert code == 2 and out == ""
    assert err.startswith("backhoe: error:") and err.count("\n") == 1
    assert __import__("re").search(match, err)


def test_cli_unknown_machine(capsys, tmp_path):
    code, _, err = run(
        capsys, "export", "--machine", "nope", "--format", "mjcf", "--out", str(tmp_path / "x")
    )
    assert code == 2 and "'nope' is neither a built-in preset" in err and err.count("\n") == 1
