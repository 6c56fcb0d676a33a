"""Cycle reports: JSON, CSV, terminal summary and figures."""

import csv
import json

import numpy as np
import pytest

import backhoe
from backhoe.cycles.analysis import analyze_cycle
from backhoe.cycles.sampling import Trajectory, sample_cycle
from backhoe.report.cycle import result_json, summary_table, write_csv
from backhoe.report.cycle_figures import write_figures

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def mini3():
    return backhoe.load_machine("mini-backhoe")


@pytest.fixture(scope="module")
def result3(mini3):
    return analyze_cycle(mini3, "paper-dig", dt=0.1)


@pytest.fixture(scope="module")
def mini4():
    return backhoe.load_machine("mini-backhoe-swing")


@pytest.fixture(scope="module")
def result4(mini3, mini4):
    """A hand-built 4-DOF trajectory: paper-dig's planar motion plus a cubic 30 deg swing, two
    segments (the soil load on the first)."""
    tr = sample_cycle(mini3, "paper-dig", dt=0.1)
    t = tr.t
    u = t / t[-1]
    amp = np.radians(30.0)
    swing = amp * (3 * u**2 - 2 * u**3)
    swing_d = amp * 6 * u * (1 - u) / t[-1]
    swing_dd = amp * (6 - 12 * u) / t[-1] ** 2
    traj = Trajectory(
        t,
        np.column_stack([swing, tr.q]),
        np.column_stack([swing_d, tr.qd]),
        np.column_stack([swing_dd, tr.qdd]),
        (t > 5.0).astype(int),
        ("dig", "lift"),
        (tr.loads[0], None),
        name="hand-swing",
    )
    return analyze_cycle(mini4, traj)


def _header(machine, hydraulics=True):
    J = machine.joint_names
    h = ["t [s]"]
    for key, unit in (("q", "rad"), ("qd", "rad/s"), ("qdd", "rad/s^2")):
        h += [f"{key}_{j} [{unit}]" for j in J]
    h += [f"tau_{j} [N m]" for j in J]
    for term in ("inertia", "coriolis", "gravity", "load"):
        h += [f"tau_{term}_{j} [N m]" for j in J]
    if hydraulics:
        for prefix, unit in (
            ("s", "m"),
            ("sd", "m/s"),
            ("sdd", "m/s^2"),
            ("ds_dq", "m/rad"),
            ("f", "N"),
            ("p_cap", "Pa"),
            ("p_rod", "Pa"),
            ("flow", "m^3/s"),
            ("power", "W"),
            ("pressure_ratio", "1"),
        ):
            h += [f"{prefix}_{c} [{unit}]" for c in ("boom", "arm", "bucket")]
    h.append("joint_power [W]")
    if hydraulics:
        h.append("hydraulic_power [W]")
    if hydraulics and machine.circuit is not None:  # backhoe.pump_demand's columns
        h += ["pump_flow_needed [m^3/s]", "pump_pressure [Pa]", "pump_power_needed [W]"]
    h += [f"energy_{k} [J]" for k in ("actuator_work", "kinetic", "potential", "soil_work")]
    h += [f"tip_{a} [m]" for a in "xyz"] + [f"soil_f{a} [N]" for a in "xyz"] + ["segment"]
    return h


@pytest.mark.parametrize("which", ["3dof", "4dof"])
def test_csv_rows_and_header(which, request, tmp_path):
    machine = request.getfixturevalue("mini3" if which == "3dof" else "mini4")
    result = request.getfixturevalue("result3" if which == "3dof" else "result4")
    path = write_csv(result, machine, tmp_path / "out" / "cycle.csv")
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    header, data = rows[0], rows[1:]
    assert header == _header(machine)
    assert len(data) == result.t.size
    assert all(len(r) == len(header) for r in data)
    col = header.index(f"tau_{machine.joint_names[-1]} [N m]")
    np.testing.assert_allclose([float(r[col]) for r in data], result.terms.tau[:, -1])
    assert [int(r[-1]) for r in data] == result.trajectory.segment.tolist()


def test_csv_without_hydraulics(mini3, tmp_path):
    plain = mini3.replace(hydraulics=None)
    result = analyze_cycle(plain, "paper-dig", dt=0.5)
    assert result.cylinders is None
    path = write_csv(result, plain, tmp_path / "plain.csv")
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == _header(plain, hydraulics=False)
    assert len(rows) - 1 == result.t.size


@pytest.mark.parametrize("which", ["3dof", "4dof"])
def test_json_round_trip(which, request):
    machine = request.getfixturevalue("mini3" if which == "3dof" else "mini4")
    result = request.getfixturevalue("result3" if which == "3dof" else "result4")
    out = json.loads(json.dumps(result_json(result, machine)))
    np.testing.assert_array_equal(np.array(out["tau"]), result.terms.tau)
    np.testing.assert_array_equal(np.array(out["q"]), result.trajectory.q)
    assert len(out["t"]) == result.t.size
    assert out["machine"] == machine.name
    assert out["segment"] == result.trajectory.segment.tolist()
    assert out["segment_names"] == list(result.trajectory.segment_names)
    assert set(out["cylinders"]) == set(out["units"]["cylinders"])
    np.testing.assert_array_equal(np.array(out["cylinders"]["force"]), result.cylinders.force)
    assert len(out["peaks"]) == len(result.peaks)
    for key in out:
        assert key in out["units"], key
    for key in ("inertia", "coriolis", "gravity", "load"):
        np.testing.assert_array_equal(np.array(out[key]), getattr(result.terms, key))


def test_json_plain_floats(result3, mini3):
    out = result_json(result3, mini3)

    def walk(x):
        if isinstance(x, dict):
            for v in x.values():
                walk(v)
        elif isinstance(x, list):
            for v in x:
                walk(v)
        else:
            assert x is None or type(x) in (float, int, str, bool), type(x)

    walk(out)


@pytest.mark.parametrize("which", ["3dof", "4dof"])
def test_summary_has_peaks(which, request):
    machine = request.getfixturevalue("mini3" if which == "3dof" else "mini4")
    result = request.getfixturevalue("result3" if which == "3dof" else "result4")
    text = summary_table(result, machine)
    for p in result.peaks:
        if p.quantity == "joint torque":
            assert f"{p.value:+.1f}" in text
    assert "MPa" in text and "L/min" in text and "kJ" in text and "kW" in text
    assert f"{result.t.size} samples" in text


@pytest.mark.parametrize("which", ["3dof", "4dof"])
def test_figures_written(which, request, tmp_path):
    machine = request.getfixturevalue("mini3" if which == "3dof" else "mini4")
    result = request.getfixturevalue("result3" if which == "3dof" else "result4")
    seen = []
    paths = write_figures(
        result, machine, tmp_path / "fig", gif=which == "4dof", progress=seen.append, gif_frames=4
    )
    names = [p.name for p in paths]
    expected = ["joints.png", "torques.png", "cylinders.png", "power.png", "soil.png", "poses.png"]
    if machine.circuit is not None:  # the pump's demand against what it gives
        expected.insert(4, "pump-flow.png")
    assert names == expected + (["cycle.gif"] if which == "4dof" else [])
    assert seen == names
    for p in paths:
        data = p.read_bytes()
        assert len(data) > 1000
        if p.suffix == ".png":
            assert data[:8] == PNG
        else:
            assert data[:6] in (b"GIF89a", b"GIF87a")


def test_figures_without_hydraulics(mini3, tmp_path):
    plain = mini3.replace(hydraulics=None)
    result = analyze_cycle(plain, "paper-dig", dt=0.5)
    paths = write_figures(result, plain, tmp_path)
    assert "cylinders.png" not in [p.name for p in paths]
    assert all(p.read_bytes()[:8] == PNG for p in paths)


def test_shared_csv_writer_keeps_integers_and_exact_floats(tmp_path):
    from backhoe.report.common import write_columns

    x = np.array([0.1, 1 / 3, -2.5e-17])
    path = write_columns(tmp_path / "a.csv", [("x [m]", x), ("segment", np.array([0, 1, 1]))])
    rows = list(csv.reader(path.open()))
    assert rows[0] == ["x [m]", "segment"] and [r[1] for r in rows[1:]] == ["0", "1", "1"]
    np.testing.assert_array_equal([float(r[0]) for r in rows[1:]], x)  # repr round-trips


def test_shared_table_aligns_columns():
    from backhoe.report.common import table

    lines = table(["name", "value"], [["boom", "1.5"], ["bucket", "-12.25"]])
    assert lines[0] == "name     value" and lines[1] == "------  ------"
    assert lines[2] == "boom       1.5" and lines[3] == "bucket  -12.25"


def test_summary_leads_with_the_relief_check(result3, mini3):
    """paper-dig asks the arm and bucket cylinders for more than their 21 MPa relief."""
    lines = summary_table(result3, mini3).splitlines()
    assert lines[1].startswith("within relief pressures: NO")
    over = {r.cylinder for r in result3.relief if r.exceeded}
    assert over == {"arm", "bucket"}
    cyl = result3.cylinders
    p = np.maximum(cyl.cap_pressure, cyl.rod_pressure)
    assert {c for i, c in enumerate(("boom", "arm", "bucket")) if p[:, i].max() > 21e6} == over
    d = result_json(result3, mini3)
    assert d["within_relief"] is False and [x["exceeded"] for x in d["relief"]] == [
        False,
        True,
        True,
    ]
