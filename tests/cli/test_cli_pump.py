"""`backhoe cycle` and the pump: the summary's pump lines, the JSON key `pump` beside the
existing keys, the CSV columns and pump-flow.png, and machines without a circuit."""

import csv
import json

import numpy as np
import pytest
from helpers import preset_text

import backhoe
from backhoe.cli.main import main

# keys `backhoe cycle --json` printed before the pump was added; they must stay
OLD_KEYS = {
    "within_relief", "relief", "machine", "cycle", "conventions", "method", "joint_names", "t",
    "q", "qd", "qdd", "tau", "inertia", "coriolis", "gravity", "load", "cylinders", "tip",
    "soil_force", "soil", "payload", "joint_power", "hydraulic_power", "energy", "segment",
    "segment_names", "peaks", "units",
}  # fmt: skip
PUMP_KEYS = {"flow_available", "flow_needed", "power_needed", "power_available",
             "pump_pressure", "deliverable", "shortest_cycle_time", "limited_by"}  # fmt: skip


def run(capsys, *argv):
    try:
        code = main(argv=list(argv))
    except SystemExit as stop:
        code = stop.code
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def work():
    m = backhoe.load_machine("mini-backhoe")
    return backhoe.pump_demand(m, "work-cycle", dt=0.01)


def test_json_has_the_pump_beside_every_old_key(capsys, work):
    code, out, err = run(capsys, "cycle", "--machine", "mini-backhoe", "--cycle", "work-cycle",
                         "--json")  # fmt: skip
    assert code == 0, err
    d = json.loads(out)
    assert OLD_KEYS <= set(d) and "pump" in d
    pump = d["pump"]
    assert PUMP_KEYS <= set(pump) and set(pump) == set(d["units"]["pump"])
    assert len(pump["flow_needed"]) == len(d["t"])
    assert pump["deliverable"] is True and pump["limited_by"] == "flow"
    assert pump["shortest_cycle_time"] == pytest.approx(work.shortest_cycle_time, rel=1e-12)
    # the flow needed is the sum of the cylinders' supply flows the JSON already carries
    np.testing.assert_allclose(pump["flow_needed"], np.sum(d["cylinders"]["flow"], axis=1))
    assert d["units"]["pump"]["flow_needed"] == "m^3/s"


def test_summary_says_what_the_pump_needs_after_the_relief_check(capsys, work):
    code, out, err = run(capsys, "cycle", "--machine", "mini-backhoe", "--cycle", "work-cycle")
    assert code == 0, err
    lines = out.splitlines()
    assert lines[1].startswith("within relief pressures: yes")
    assert lines[2] == (
        f"pump: needs up to {work.peak_flow * 6e4:.2f} L/min at t = {work.peak_flow_time:.2f} s"
        f" of {work.flow_available * 6e4:.2f} L/min available (deliverable: yes);"
    )
    assert lines[3].startswith(
        f"  shortest cycle time the pump allows: {work.shortest_cycle_time:.2f} s (limited by flow;"
    )


def test_out_writes_the_pump_figure_and_columns(capsys, tmp_path, work):
    code, _, err = run(capsys, "cycle", "--machine", "mini-backhoe", "--cycle", "work-cycle",
                       "--out", str(tmp_path))  # fmt: skip
    assert code == 0, err
    assert (tmp_path / "pump-flow.png").stat().st_size > 0
    with (tmp_path / "cycle.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    col = np.array([float(r["pump_flow_needed [m^3/s]"]) for r in rows])
    np.testing.assert_array_equal(col, work.flow_needed)
    assert "pump_power_needed [W]" in rows[0] and "pump_pressure [Pa]" in rows[0]


def test_a_machine_without_a_circuit_runs_with_pump_null(capsys, tmp_path):
    """No [circuit]: the cycle runs as before, `pump` is null and no pump lines are printed
    (the library's pump_demand refuses it, tests/cycles/test_pump_demand.py)."""
    path = tmp_path / "no-circuit.toml"
    path.write_text(preset_text().split("\n[circuit.")[0])  # [circuit] is the file's last section
    code, out, err = run(capsys, "cycle", "--machine", str(path), "--cycle", "work-cycle",
                         "--json")  # fmt: skip
    assert code == 0, err
    assert json.loads(out)["pump"] is None
    code, out, err = run(capsys, "cycle", "--machine", str(path), "--cycle", "work-cycle")
    assert code == 0 and "pump:" not in out


def test_a_bad_pump_in_the_machine_file_is_exit_2(capsys, tmp_path):
    text = preset_text()
    assert "displacement_cm3_rev = 22.0" in text
    path = tmp_path / "bad-pump.toml"
    path.write_text(text.replace("displacement_cm3_rev = 22.0", "displacement_cm3_rev = -1.0"))
    code, out, err = run(capsys, "cycle", "--machine", str(path), "--cycle", "work-cycle")
    assert code == 2 and "displacement_cm3_rev" in err and err.count("\n") == 1 and out == ""
