"""``backhoe simulate``: the JSON contract, passive runs, --out files, gains, one-line errors.

The command is driven through a small parser built with ``add_simulate_parser`` (the same
``_Parser`` and error handling as ``backhoe.cli.main``), so these tests do not depend on the
subcommand being wired into ``backhoe.cli.build_parser``. Runs are kept short: a coarse step
(paper-dig at dt = 0.05 s is about 200 RK4 steps) and passive runs of a fraction of a second.
"""

import csv
import json
import sys

import numpy as np
import pytest

from backhoe.cli.common import Parser as _Parser
from backhoe.cli.simulate import add_parsers as add_simulate_parser
from backhoe.cli.simulate import cmd_simulate
from backhoe.errors import BackhoeError

PNG = b"\x89PNG\r\n\x1a\n"
# the motion alone (the 7626 N constant load would saturate the arm and bucket cylinders)
CT = [
    "simulate",
    "--machine",
    "mini-backhoe",
    "--cycle",
    "paper-dig",
    "--dt",
    "0.05",
    "--no-cycle-loads",
]
# the gains tests look at what the flags change, not at the outcomes of a 50 kg model error at
# dt = 0.05 s (at the relief limits 45 % of the time: exit 3)
LOOSE = ["--no-end-stops", "--tracking-tolerance", "180"]
PASSIVE = ["simulate", "--machine", "mini-backhoe", "--passive", "--duration", "0.2",
           "--q0", "10", "200", "250", "--deg", "--dt", "0.01"]  # fmt: skip


def parser():
    p = _Parser(prog="backhoe")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    add_simulate_parser(sub)
    return p


def run(capsys, *argv):
    """(exit code, stdout, stderr) as backhoe.cli.main would give them."""
    try:
        args = parser().parse_args(list(argv))
        try:
            code = args.func(args)
        except BackhoeError as err:
            print(f"backhoe: error: {err}", file=sys.stderr)
            code = 2
    except SystemExit as stop:  # argparse's own errors
        code = stop.code
    out = capsys.readouterr()
    return code, out.out, out.err


def run_json(capsys, *argv, codes=(0,)):
    code, out, err = run(capsys, *argv, "--json")
    assert code in codes, err
    assert err == ""
    return json.loads(out)


def test_parser_wires_cmd_simulate():
    args = parser().parse_args(CT)
    assert args.func is cmd_simulate
    # the integrator defaults to None: the library picks rk4 (torque) or ros2 (hydraulic)
    assert args.integrator is None and args.dt == 0.05 and args.controller is None
    assert args.actuation == "torque"


def test_json_contract(capsys):
    d = run_json(capsys, *CT)
    for key in ("t", "q", "qd", "qdd", "q_ref", "qd_ref", "tau", "tau_command",
                "cylinder_force", "soil_force", "payload_volume", "energy", "end_stop_events",
                "success", "message", "tracking_error_max", "machine", "cycle", "controller",
                "units"):  # fmt: skip
        assert key in d, key
    N = len(d["t"])
    assert N == 207 and d["t"][-1] == pytest.approx(10.3)
    for key in ("q", "qd", "qdd", "q_ref", "qd_ref", "tau", "tau_command"):
        assert np.shape(d[key]) == (N, 3), key
    assert np.shape(d["cylinder_force"]) == (N, 3) and np.shape(d["soil_force"]) == (N, 3)
    assert len(d["payload_volume"]) == N and len(d["energy"]) == N
    assert d["success"] is True and d["message"] == "ok"
    assert d["machine"] == "mini-backhoe" and d["cycle"] == "paper-dig"
    assert d["controller"] == "computed-torque"
    assert all(type(x) is float for x in d["q"][0] + d["tau"][-1] + d["tracking_error_max"])
    err = np.max(np.abs(np.array(d["q_ref"]) - d["q"]), axis=0)
    np.testing.assert_allclose(d["tracking_error_max"], err, rtol=1e-12)
    assert max(d["tracking_error_max"]) < 1e-2  # rad: the perfect-model computed torque
    assert d["units"]["t"] == "s" and d["units"]["q"] == "rad"


def test_passive_energy(capsys):
    d = run_json(capsys, *PASSIVE, "--no-end-stops")
    N = len(d["t"])
    assert N == 21 and d["q_ref"] is None and d["qd_ref"] is None
    assert d["controller"] is None and d["cycle"] is None and d["tracking_error_max"] is None
    np.testing.assert_allclose(d["q"][0], np.radians([10, 200, 250]), rtol=1e-12)
    assert np.all(np.array(d["tau"]) == 0)
    E = np.array(d["energy"])
    assert E.shape == (N,) and np.all(np.isfinite(E))
    assert np.ptp(E) < 1e-6 * (1 + np.max(np.abs(E)))  # no friction, no stops: conserved
    assert np.max(np.abs(np.array(d["qd"][-1]))) > 0.1  # and it did move


def test_gains_override_and_file(capsys, tmp_path):
    # without end-stops: at dt = 0.05 s they are soft (0.5/dt) and would mask the gains
    base = run_json(capsys, *CT, *LOOSE, "--mass-error", "50", codes=(0, 3))
    # softer than the defaults (kp = 100 1/s^2, kd = 20 1/s; dt = 0.05 s keeps kd dt < 1)
    soft = run_json(
        capsys, *CT, *LOOSE, "--mass-error", "50", "--kp", "25", "--kd", "10", codes=(0, 3)
    )
    assert soft["q"] != base["q"] and soft["tau_command"] != base["tau_command"]  # the flags act
    per_joint = run_json(capsys, *CT, *LOOSE, "--mass-error", "50", "--kp", "25", "25", "25",
                         "--kd", "10", codes=(0, 3))  # fmt: skip
    assert per_joint["q"] == soft["q"]
    f = tmp_path / "gains.toml"
    f.write_text("kp = [25.0, 25.0, 25.0]\nkd = 1.0\n")
    from_file = run_json(
        capsys, *CT, *LOOSE, "--mass-error", "50", "--gains", str(f), "--kd", "10", codes=(0, 3)
    )
    assert from_file["q"] == soft["q"]  # the flag overrides the file's kd


def test_noise_seeded(capsys):
    a = run_json(capsys, *CT, "--noise", "1e-3", "--seed", "3")
    b = run_json(capsys, *CT, "--noise", "1e-3", "--seed", "3")
    c = run_json(capsys, *CT)
    assert a["q"] == b["q"] and a["q"] != c["q"]


def test_out_writes_csv_and_figures(capsys, tmp_path):
    out = tmp_path / "ct"
    code, text, err = run(capsys, *CT, "--out", str(out))
    assert code == 0 and err == ""
    assert "tracking error" in text and "Report written to" in text
    for name in ("tracking.png", "torques.png", "cylinders.png"):
        assert (out / name).read_bytes()[:8] == PNG, name
    assert not (out / "soil.png").exists()  # no soil
    with (out / "simulation.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert len(rows) == 1 + 207
    assert {"t [s]", "q_boom [rad]", "q_ref_boom [rad]", "error_bucket [rad]",
            "tau_command_arm [N m]", "f_bucket [N]", "energy [J]"} <= set(rows[0])  # fmt: skip

    out = tmp_path / "passive"
    code, text, err = run(capsys, *PASSIVE, "--out", str(out))
    assert code == 0 and "energy" in text
    for name in ("joints.png", "energy.png"):
        assert (out / name).read_bytes()[:8] == PNG, name
    assert not (out / "tracking.png").exists()


def test_summary_without_json(capsys):
    code, text, err = run(capsys, *PASSIVE)
    assert code == 0 and err == ""
    assert "passive run" in text and "start" in text and " J" in text


@pytest.mark.parametrize(
    "extra",
    [
        ["--cycle", "no-such-cycle"],
        ["--machine", "no-such-machine"],
        ["--dt", "-1"],
        ["--dt", "nan"],
        ["--q0", "1", "2"],
        ["--kp", "1", "2"],
        ["--kd", "-5"],
        ["--ki", "1"],
        ["--noise", "-1"],
        ["--mass-error", "-1e6"],
        ["--terrain", "flat:-0.6"],
        ["--soil", "loam"],
        ["--soil", "loam", "--terrain", "hill:1"],
        ["--duration", "1"],
        ["--integrator", "euler"],
        ["--controller", "magic"],
        ["--gains", "/no/such/gains.toml"],
        ["--deg"],
        ["--passive"],
    ],
)
def test_errors_are_one_line_exit_2(capsys, extra):
    code, out, err = run(capsys, *CT, *extra)
    assert code == 2
    assert out == ""
    assert err.startswith("backhoe: error:") and err.count("\n") == 1, err


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--machine", "mini-backhoe"],  # neither a cycle nor --passive
        ["simulate", "--machine", "mini-backhoe", "--passive", "--duration", "1"],  # no q0
        ["simulate", "--machine", "mini-backhoe", "--passive", "--q0", "0", "3", "4"],
        PASSIVE + ["--controller", "pd-gravity"],
        PASSIVE + ["--kp", "10"],
        PASSIVE + ["--duration", "-2"],
    ],
)
def test_passive_errors(capsys, argv):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert err.startswith("backhoe: error:") and err.count("\n") == 1, err


def test_gains_file_errors(capsys, tmp_path):
    bad_key = tmp_path / "k.toml"
    bad_key.write_text("kp = 1\nkq = 2\n")
    bad_toml = tmp_path / "t.toml"
    bad_toml.write_text("kp = = 1\n")
    bad_type = tmp_path / "v.toml"
    bad_type.write_text('kp = "high"\n')
    for f in (bad_key, bad_toml, bad_type):
        code, out, err = run(capsys, *CT, "--gains", str(f))
        assert code == 2 and err.startswith("backhoe: error: `--gains`"), err
        assert err.count("\n") == 1


def test_failed_run_exits_3_and_leads_with_the_verdict(capsys):
    """paper-dig with its 7626 N load cannot be followed within the relief limits
    (docs/simulation.md): exit 3, the first line says what went wrong; the JSON leads with it."""
    argv = ["simulate", "--machine", "mini-backhoe", "--cycle", "paper-dig", "--dt", "0.05"]
    code, out, err = run(capsys, *argv)
    assert code == 3 and err == ""
    first = out.splitlines()[0]
    assert first.startswith("FAILED: ") and "(tolerance 1 deg)" in first, first
    assert "relief limits acted" in first
    code, out, err = run(capsys, *argv, "--json")
    d = json.loads(out)
    assert code == 3 and list(d)[:3] == ["success", "verdict", "outcomes"]
    assert d["success"] is False and d["verdict"] == first
    assert d["outcomes"]["integration_ok"] is True and d["outcomes"]["force_limits_ok"] is False
    assert len(d["outcomes"]["force_limit_share"]) == 3
    # a looser tolerance is taken in degrees
    code, out, _ = run(capsys, *argv, "--json", "--tracking-tolerance", "5")
    assert json.loads(out)["outcomes"]["tracking_tolerance"] == pytest.approx(np.radians(5))
