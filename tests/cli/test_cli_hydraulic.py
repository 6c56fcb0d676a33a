"""``backhoe simulate --actuation hydraulic``: the command lines of issue 12 §4 (a contract), the
passive hold on trapped oil, the --out files and the one-line errors.

Driven through ``backhoe.cli.main.main`` (the real parser and exit codes). The first hydraulic
run in a process compiles the kernel (30-60 s once, then the numba cache); the work-cycle JSON is
made once per module.
"""

import contextlib
import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from helpers import preset_text

from backhoe.cli.main import main
from backhoe.sim.hydraulic import ENERGY_TERMS

PNG = b"\x89PNG\r\n\x1a\n"
HYD = ["simulate", "--machine", "mini-backhoe", "--actuation", "hydraulic"]
# work-cycle's start pose (its start_deg), where "static" chamber pressures hold the machine
START_DEG = ["22.452", "278.73", "353.818"]
SPOOLS = str(Path(__file__).parents[2] / "docs" / "examples" / "joystick-dig.toml")
HYDRAULIC_KEYS = {"actuation", "pressure", "spool", "spool_command", "pump_pressure", "pump_flow",
                  "relief_flow", "energy_audit"}  # fmt: skip


def run(capsys, *argv):
    """(exit code, stdout, stderr) of ``backhoe argv...``."""
    code = main(argv=list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def _exit_code(doc):
    # the torque path's convention: 0 success, 1 integration failed, 3 another check failed
    if doc["success"]:
        return 0
    return 3 if doc["outcomes"]["integration_ok"] else 1


@pytest.fixture(scope="module")
def work_cycle_json():
    """The contract command's JSON, run once (capsys is function scoped: capture by hand)."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(argv=[*HYD, "--cycle", "work-cycle", "--json"])
    return code, json.loads(buf.getvalue())


def test_work_cycle_json_has_the_contract_keys_and_shapes(work_cycle_json, mini):
    code, doc = work_cycle_json
    N = len(doc["t"])
    assert N > 1000 and code == _exit_code(doc)
    assert doc["success"] == (doc["verdict"] == "ok") and isinstance(doc["message"], str)
    assert np.shape(doc["q"]) == np.shape(doc["q_ref"]) == (N, 3)
    assert np.shape(doc["pressure"]) == (N, 3, 2)
    assert np.shape(doc["spool"]) == np.shape(doc["spool_command"]) == (N, 3)
    assert np.shape(doc["pump_pressure"]) == np.shape(doc["pump_flow"]) == (N,)
    assert doc["actuation"] == "hydraulic" and doc["controller"] == "valve-servo"
    audit = doc["energy_audit"]
    assert list(audit) == list(ENERGY_TERMS)
    # issue 12 §5: the audit closes to 0.5 % of the pump shaft energy over work-cycle
    assert audit["pump_shaft"] > 0 and abs(audit["residual"]) < 5e-3 * audit["pump_shaft"]
    # a pump cannot deliver more than its displacement flow (circuit.pump.max_flow)
    assert max(doc["pump_flow"]) <= mini.circuit.pump.max_flow * (1 + 1e-9)
    assert np.all(np.abs(doc["spool"]) <= 1.0)


def test_hydraulic_json_keeps_every_key_of_a_torque_run(capsys, work_cycle_json):
    code, out, _ = run(capsys, "simulate", "--machine", "mini-backhoe", "--cycle", "paper-dig",
                       "--dt", "0.05", "--no-cycle-loads", "--json")  # fmt: skip
    torque = json.loads(out)
    hyd = work_cycle_json[1]
    assert set(torque) <= set(hyd)
    assert set(hyd) - set(torque) == HYDRAULIC_KEYS
    assert set(hyd["units"]) >= set(torque["units"]) | (HYDRAULIC_KEYS - {"actuation"})


def test_work_cycle_in_soil_contract_command(capsys):
    code, out, err = run(capsys, *HYD, "--cycle", "work-cycle", "--soil", "loam",
                         "--terrain", "flat:-0.6", "--json")  # fmt: skip
    doc = json.loads(out)
    assert code == _exit_code(doc)
    assert np.shape(doc["pressure"]) == (len(doc["t"]), 3, 2)
    assert max(np.linalg.norm(doc["soil_force"], axis=1)) > 0  # it dug
    audit = doc["energy_audit"]
    assert audit["soil"] > 0 and set(audit) == set(ENERGY_TERMS)


def _sag_deg(doc):
    q = np.array(doc["q"])
    return np.degrees(np.abs(q - q[0]).max())


def test_passive_run_holds_on_trapped_oil(capsys):
    code, out, _ = run(capsys, *HYD, "--passive", "--duration", "5", "--q0", *START_DEG,
                       "--deg", "--json")  # fmt: skip
    doc = json.loads(out)
    assert code == 0 and doc["success"] and doc["q_ref"] is None
    assert doc["t"][-1] == pytest.approx(5.0)
    assert _sag_deg(doc) < 0.5
    assert np.all(np.array(doc["spool"]) == 0.0)  # every spool held at zero
    assert doc["q"][0] == pytest.approx([math.radians(float(x)) for x in START_DEG], abs=1e-12)
    # from tank pressure the oil must first be compressed to carry the load: the machine sags
    # (a check that --pressure0 reaches the library)
    code, out, _ = run(capsys, *HYD, "--passive", "--duration", "1", "--q0", *START_DEG,
                       "--deg", "--pressure0", "tank", "--json")  # fmt: skip
    assert _sag_deg(json.loads(out)) > 0.05 + 10 * _sag_deg(doc)


def test_spool_log_out_writes_the_figures_and_csv(capsys, tmp_path):
    code, out, err = run(capsys, *HYD, "--spools", SPOOLS, "--q0", *START_DEG, "--deg",
                         "--out", str(tmp_path))  # fmt: skip
    lines = out.splitlines()
    assert (lines[0] == "ok") if code == 0 else lines[0].startswith("FAILED")
    assert "open-loop run" in out and "spool log 'joystick-dig.toml'" in out
    for heading in ("chamber pressure, peak against its port relief", "pump flow: peak",
                    "energy audit", "residual"):  # fmt: skip
        assert heading in out
    for name in ("pressures.png", "spools.png", "pump.png", "energy-flow.png", "joints.png"):
        assert (tmp_path / name).read_bytes()[:8] == PNG, name
    assert not (tmp_path / "torques.png").exists()
    with (tmp_path / "simulation.csv").open() as fh:
        rows = list(csv.reader(fh))
    head = rows[0]
    for col in ("p_cap_boom [Pa]", "p_rod_bucket [Pa]", "spool_arm [-]",
                "spool_command_boom [-]", "pump_pressure [Pa]", "pump_flow [m^3/s]"):  # fmt: skip
        assert col in head, col
    assert len(rows) - 1 == 6001  # the log's 6 s at 1 ms
    # the log's own command, read back from the CSV at t = 1 s: boom -0.4 (joystick-dig.toml)
    i = head.index("spool_command_boom [-]")
    assert float(rows[1 + 1000][i]) == pytest.approx(-0.4, abs=1e-12)


def _no_circuit_file(tmp_path):
    text = preset_text()
    path = tmp_path / "no-circuit.toml"
    path.write_text(text[: text.index("\n[circuit")] + "\n")
    return str(path)


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--cycle", "work-cycle"], "no [circuit]"),
        (["--cycle", "work-cycle", "--controller", "computed-torque"], "commands torques"),
        (["--cycle", "work-cycle", "--kd", "1"], "`--kd` is not a gain"),
        (
            ["--passive", "--duration", "1", "--q0", *START_DEG, "--deg", "--spools", SPOOLS],
            "--passive` applies no control",
        ),  # fmt: skip
    ],
)
def test_hydraulic_errors_exit_2_with_one_line(capsys, tmp_path, argv, match):
    machine = _no_circuit_file(tmp_path) if match == "no [circuit]" else "mini-backhoe"
    code, out, err = run(capsys, "simulate", "--machine", machine, "--actuation", "hydraulic",
                         *argv)  # fmt: skip
    assert code == 2 and out == ""
    assert err.startswith("backhoe: error:") and err.count("\n") == 1 and match in err


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--spools", SPOOLS, "--q0", *START_DEG, "--deg"], "needs `--actuation hydraulic`"),
        (["--cycle", "work-cycle", "--integrator", "ros2"], "is for --actuation hydraulic"),
        (["--cycle", "work-cycle", "--controller", "valve-servo"], "commands spools"),
    ],
)
def test_torque_runs_refuse_the_hydraulic_flags(capsys, argv, match):
    code, out, err = run(capsys, "simulate", "--machine", "mini-backhoe", *argv)
    assert code == 2 and out == ""
    assert err.startswith("backhoe: error:") and err.count("\n") == 1 and match in err
