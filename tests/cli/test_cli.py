"""The command line: the JSON contract, readable output, one-line errors with exit status 2."""

import json
import subprocess
import sys

import numpy as np
import pytest

from backhoe.cli.main import main


def run(capsys, *argv):
    try:
        code = main(argv=list(argv))
    except SystemExit as stop:  # argparse's own errors
        code = stop.code
    out = capsys.readouterr()
    return code, out.out, out.err


def test_torques_json_paper(capsys):
    code, out, err = run(
        capsys,
        "torques",
        "--machine",
        "mini-backhoe",
        "--state",
        "paper-breakout",
        "--conventions",
        "paper",
        "--json",
    )
    assert code == 0 and err == ""
    d = json.loads(out)
    # seed paper, section IX: L-E tau = (-10518, -5346, -3788) N m
    np.testing.assert_allclose(d["tau"], [-10518, -5346, -3788], rtol=1e-3)
    parts = np.sum([d[k] for k in ("inertia", "coriolis", "gravity", "load")], axis=0)
    np.testing.assert_allclose(parts, d["tau"], rtol=1e-12)


def test_torques_default_is_physical(capsys):
    _, out, _ = run(
        capsys, "torques", "--machine", "mini-backhoe", "--state", "paper-breakout", "--json"
    )
    d = json.loads(out)
    assert d["conventions"] == "physical" and d["resistive_force"]["form"] == "jacobian"
    assert d["gravity"][0] > 0  # G = dV/dq: lifting the boom against gravity


def test_pose_by_hand_in_degrees_equals_radians(capsys):
    _, a, _ = run(
        capsys,
        "torques",
        "--machine",
        "mini-backhoe",
        "--q",
        "15",
        "295",
        "360",
        "--qd",
        "1",
        "2",
        "3",
        "--deg",
        "--json",
    )
    q = np.radians([15, 295, 360])
    qd = np.radians([1, 2, 3])
    _, b, _ = run(
        capsys,
        "torques",
        "--machine",
        "mini-backhoe",
        "--q",
        *map(str, q),
        "--qd",
        *map(str, qd),
        "--json",
    )
    np.testing.assert_allclose(json.loads(a)["tau"], json.loads(b)["tau"], rtol=1e-12)


def test_table_output(capsys):
    code, out, _ = run(capsys, "torques", "--machine", "mini-backhoe", "--state", "paper-breakout")
    assert code == 0 and "boom" in out and "tau [N m]" in out


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["torques", "--machine", "nope", "--q", "0", "0", "0"], "neither a built-in preset"),
        (["torques", "--machine", "mini-backhoe", "--q", "0", "0"], "expects 3 values"),
        (["torques", "--machine", "mini-backhoe", "--q", "0", "nan", "0"], "finite"),
        (["torques", "--machine", "mini-backhoe", "--q", "0", "inf", "0"], "finite"),
        (["torques", "--machine", "mini-backhoe", "--state", "nope"], "state 'nope'"),
        (["torques", "--machine", "mini-backhoe"], "state a pose"),
        (
            [
                "torques",
                "--machine",
                "mini-backhoe",
                "--state",
                "paper-breakout",
                "--conventions",
                "x",
            ],
            "invalid choice",
        ),
    ],
)
def test_errors_exit_2_in_one_line(capsys, argv, match):
    code, out, err = run(capsys, *argv)
    assert code == 2 and match in err and err.count("\n") == 1 and "Traceback" not in err
    assert out == ""


def test_bad_machine_file_through_the_console_script(tmp_path):
    bad = tmp_path / "m.toml"
    bad.write_text(
        (__import__("importlib").resources.files("backhoe.model") / "presets" / "mini-backhoe.toml")
        .read_text()
        .replace("mass = 51.664", "mass = -51.664")
    )
    proc = subprocess.run(
        [sys.executable, "-m", "backhoe", "torques", "--machine", str(bad), "--q", "0", "0", "0"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert (
        proc.stderr.strip().endswith("Input should be greater than 0")
        and "links[0].mass" in proc.stderr
    )
    assert "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1


def test_argparse_errors_are_one_line():
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "backhoe",
            "torques",
            "--machine",
            "mini-backhoe",
            "--state",
            "paper-breakout",
            "--method",
            "magic",
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "invalid choice" in proc.stderr


def test_latex_command(capsys):
    code, out, _ = run(capsys, "latex", "--machine", "mini-backhoe")
    assert code == 0 and out.startswith("M = ") and "G = " in out


def test_kinematics_and_ik_commands(capsys):
    code, out, _ = run(
        capsys,
        "kinematics",
        "--machine",
        "mini-backhoe",
        "--q",
        "0.2618",
        "5.1569",
        "6.2832",
        "--json",
    )
    d = json.loads(out)
    tip, phi = d["tip"], d["bucket_angle_deg"]
    code, out, _ = run(
        capsys,
        "ik",
        "--machine",
        "mini-backhoe",
        "--tip",
        str(tip[0]),
        str(tip[1]),
        "--bucket-angle",
        str(phi),
        "--json",
    )
    assert code == 0
    np.testing.assert_allclose(json.loads(out)["q"], [0.2618, 5.1569, 6.2832], atol=1e-9)


@pytest.fixture
def hyd_file(tmp_path):
    from helpers import SYNTHETIC_HYDRAULICS, preset_text

    text = preset_text().split("\n[hydraulics]")[0]
    path = tmp_path / "hyd.toml"
    path.write_text(text + SYNTHETIC_HYDRAULICS)
    return str(path)


def test_breakout_json(capsys, hyd_file):
    import backhoe

    code, out, err = run(capsys, "breakout", "--machine", hyd_file, "--json")
    assert code == 0, err
    d = json.loads(out)
    m = backhoe.load_machine(hyd_file)
    for key, kind in (("bucket_digging_force", "bucket"), ("arm_crowd_force", "arm")):
        assert d[key]["limited_by"] in ("boom", "arm", "bucket")
        assert d[key]["force"] == pytest.approx(backhoe.max_digging_force(m, kind=kind).force)


def test_cylinders_json_power_balance(capsys, hyd_file):
    code, out, err = run(
        capsys, "cylinders", "--machine", hyd_file, "--state", "paper-breakout", "--json"
    )
    assert code == 0, err
    d = json.loads(out)
    qd = [0.3156, 0.2402, 0.3442]  # Table I rates [rad/s]
    np.testing.assert_allclose(np.dot(d["force"], d["velocity"]), np.dot(d["tau"], qd), rtol=1e-9)
    assert set(d) >= {
        "length",
        "moment_arm",
        "force",
        "cap_pressure",
        "rod_pressure",
        "flow",
        "power",
    }


def test_torques_with_cylinders(capsys, hyd_file):
    code, out, _ = run(
        capsys,
        "torques",
        "--machine",
        hyd_file,
        "--state",
        "paper-breakout",
        "--cylinders",
        "--json",
    )
    d = json.loads(out)
    assert code == 0 and len(d["cylinders"]["force"]) == 3
    code, out, _ = run(
        capsys, "torques", "--machine", hyd_file, "--state", "paper-breakout", "--cylinders"
    )
    assert "p_cap [MPa]" in out


def test_cylinders_without_hydraulics(capsys, tmp_path):
    from helpers import preset_text

    path = tmp_path / "plain.toml"
    path.write_text(preset_text().split("\n[hydraulics]")[0])
    code, out, err = run(capsys, "breakout", "--machine", str(path))
    assert code == 2 and "no [hydraulics] section" in err


# --- cycle, breakout and cylinders: limits first, no leaking conventions ------------------------


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["torques", "--machine", "mini-backhoe", "--state", "paper-breakout", "--conventions",
          "paper", "--cylinders"], "`--cylinders` needs physical torques"),
        (["cycle", "--machine", "mini-backhoe", "--cycle", "paper-dig", "--conventions", "paper"],
         "cannot turn them into cylinder forces"),
        (["cycle", "--machine", "mini-backhoe", "--cycle", "paper-dig", "--gif"],
         "`--gif` writes into the report folder"),
        (["breakout", "--machine", "mini-backhoe", "--q", "15", "100", "360", "--deg"],
         "arm angle 100.000 deg is outside its stroke"),
    ],
)  # fmt: skip
def test_hydraulic_misuse_is_a_one_line_error(capsys, argv, match):
    code, out, err = run(capsys, *argv)
    assert code == 2 and match in err and err.count("\n") == 1 and out == ""


def test_cycle_summary_leads_with_the_relief_exceedance(capsys):
    import backhoe

    code, out, err = run(capsys, "cycle", "--machine", "mini-backhoe", "--cycle", "paper-dig")
    assert code == 0, err
    lines = out.splitlines()
    assert lines[1].startswith("within relief pressures: NO, 2 of 3 cylinders")
    m = backhoe.load_machine("mini-backhoe")
    r = {x.cylinder: x for x in backhoe.analyze_cycle(m, "paper-dig", dt=0.01).relief}
    rows = {ln.split()[0]: ln.split() for ln in lines[4:6]}
    assert set(rows) == {"arm", "bucket"}  # the boom stays below relief
    for c, cols in rows.items():
        assert cols[1] == f"{r[c].share * 100:.1f}" and cols[2] == f"{r[c].t:.2f}"
        assert cols[-1] == f"{r[c].ratio:.2f}" and float(cols[-1]) > 1.0


def test_quick_start_cycle_is_within_relief(capsys, tmp_path):
    argv = ["cycle", "--machine", "mini-backhoe", "--cycle", "trench-dig", "--soil", "loam",
            "--terrain", "flat:-0.6"]  # fmt: skip
    code, out, err = run(capsys, *argv, "--json")
    assert code == 0, err
    d = json.loads(out)
    assert list(d)[:2] == ["within_relief", "relief"] and d["within_relief"] is True
    assert [x["cylinder"] for x in d["relief"]] == ["boom", "arm", "bucket"]
    p = np.maximum(d["cylinders"]["cap_pressure"], d["cylinders"]["rod_pressure"])  # (N, 3)
    relief = 21e6  # Pa, mini-backhoe.toml: every circuit
    for i, x in enumerate(d["relief"]):
        assert x["share_of_time"] == 0.0 and x["worst"]["pressure"] == p[:, i].max()
        assert (
            x["worst"]["ratio"] == pytest.approx(p[:, i].max() / relief) and p[:, i].max() < relief
        )
    code, out, err = run(capsys, *argv, "--out", str(tmp_path))
    assert code == 0 and out.splitlines()[1].startswith("within relief pressures: yes")
    assert (tmp_path / "cycle.csv").exists() and (tmp_path / "cylinders.png").exists()


def test_breakout_table_leads_with_the_data_sheet_figures(capsys):
    import backhoe

    code, out, err = run(capsys, "breakout", "--machine", "mini-backhoe")
    assert code == 0, err
    rows = out.splitlines()[3:]
    m = backhoe.load_machine("mini-backhoe")
    bucket = backhoe.hydraulics.ratings.positioned_digging_force(m, kind="bucket")
    arm = backhoe.hydraulics.ratings.positioned_digging_force(m, kind="arm")
    assert rows[0].startswith("ISO 6015 bucket digging force") and "SAE J1179 3.3.1" in rows[0]
    assert f"{bucket.force / 1e3:.2f}" in rows[0]
    assert rows[1].startswith("ISO 6015 arm crowd force") and "SAE J1179 3.3.2" in rows[1]
    assert f"{arm.force / 1e3:.2f}" in rows[1]
    assert all("envelope" in r for r in rows[2:4])


def test_readme_quick_start_runs_and_says_what_it_prints(capsys, tmp_path):
    """README's Quick start: exactly two commands, the first the main job; what the README says
    about its output is what it prints."""
    import re
    from pathlib import Path

    readme = (Path(__file__).parents[2] / "README.md").read_text("utf-8")
    block = readme.split("## Quick start", 1)[1].split("```sh\n", 1)[1].split("```", 1)[0]
    lines = block.strip().splitlines()
    assert len(lines) == 2 and lines[1] == "pip install '.[test]' && python -m pytest"
    install, job = lines[0].split(" && ")
    assert install == "pip install ." and job.startswith("backhoe cycle ")
    argv = job.split()[1:]
    argv[argv.index("--out") + 1] = str(tmp_path / "backhoe-report")
    code, out, err = run(capsys, *argv)
    assert code == 0, err
    words = " ".join(readme.split())
    said = re.search(r"Here it does: `([^`]+)`", words).group(1)
    assert out.splitlines()[1] == said
    soil = out.split("soil (mckyes): ")[1]
    claim = re.search(r"peak soil force [\d.]+ kN", words).group(0)
    assert soil.startswith(claim)
    assert "(depth 0.200 m" in soil and "(45.0 L)" in soil  # README: full 0.200 m, 45 L
    for name in ("cycle.csv", "joints.png", "torques.png", "cylinders.png", "power.png",
                 "soil.png", "poses.png"):  # fmt: skip
        assert (tmp_path / "backhoe-report" / name).stat().st_size > 0


# ---- issue 10: silent slips become errors; bad input is one line -------------------------


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        # degrees without --deg: 295 deg is 47 turns in radians, far beyond the arm's limits
        (["torques", "--machine", "mini-backhoe", "--q", "15", "295", "360"], "add `--deg`"),
        (["kinematics", "--machine", "mini-backhoe", "--q", "15", "295", "360"], "add `--deg`"),
        # a cut above the surface is a sign slip, not 0 N
        (
            [
                "soil",
                "--model",
                "mckyes",
                "--soil",
                "loam",
                "--depth",
                "-0.2",
                "--width",
                "0.6",
                "--rake",
                "70",
            ],
            "`--depth` must be >= 0 m",
        ),  # fmt: skip
        (
            [
                "torques",
                "--machine",
                "mini-backhoe",
                "--q",
                "0",
                "5",
                "6",
                "--qd",
                "1e13",
                "0",
                "0",
            ],
            "`qd` must be within +-1e+12",
        ),  # fmt: skip
        (
            [
                "torques",
                "--machine",
                "mini-backhoe",
                "--state",
                "paper-breakout",
                "--force",
                "1e300",
                "--digging-angle",
                "75",
                "--split-angle",
                "5",
            ],
            "`--force` must be in [0, 1e+09] N",
        ),  # fmt: skip
        (["torques", "--machine", "/dev/zero", "--q", "0", "0", "0"], "got a character device"),
        (["kinematics", "--machine", "a" * 5000, "--q", "0", "0", "0"], "File name too long"),
        (["latex", "--machine", "/tmp"], "got a directory"),
        (
            ["ik", "--machine", "mini-backhoe", "--tip", "2", "0", "--bucket-angle", "1e300"],
            "`bucket_angle` must be finite and within",
        ),  # fmt: skip
    ],
)
def test_slips_are_one_line_errors(capsys, argv, match):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == "" and match in err, err
    assert err.count("\n") == 1 and len(err) < 400


def test_printed_bucket_angle_is_wrapped_like_ik_takes_it(capsys):
    # Table I pose; README: `backhoe ik ... --bucket-angle -49.53` reaches the same tip
    argv = ["kinematics", "--machine", "mini-backhoe", "--q", "0.2618", "5.1569", "6.2832"]
    _, out, _ = run(capsys, *argv, "--json")
    phi = json.loads(out)["bucket_angle_deg"]
    total = np.degrees(0.2618 + 5.1569 + 6.2832)  # DH offsets are zero: 670.47 deg
    assert -180 < phi <= 180 and phi == pytest.approx(total - 720, abs=1e-9)
    assert round(phi, 2) == -49.53
    _, out, _ = run(capsys, *argv)
    assert "bucket angle -49.5305 deg, in (-180, 180]" in out


def test_torques_header_names_the_pose(capsys):
    _, out, _ = run(
        capsys, "torques", "--machine", "mini-backhoe", "--q", "0.2618", "5.1569", "6.2832"
    )
    header = out.splitlines()[0]
    assert "at the pose given by --q/--qd/--qdd" in header and "by hand" not in header
    _, out, _ = run(capsys, "torques", "--machine", "mini-backhoe", "--state", "paper-breakout")
    assert "at state 'paper-breakout'" in out.splitlines()[0]


def test_ik_without_solution_has_no_nan(capsys):
    code, out, err = run(
        capsys,
        "ik",
        "--machine",
        "mini-backhoe",
        "--tip",
        "20",
        "0",
        "--bucket-angle",
        "0",
        "--json",
    )
    assert code == 1 and err == "" and "NaN" not in out
    d = json.loads(out)
    assert d["success"] is False and d["q"] is None and "out of reach" in d["message"]


def test_strict_machine_file_through_the_cli(capsys, tmp_path):
    from helpers import preset_text

    for old, new, match in [
        ("mass = 51.664", "mass = true", "`links[0].mass` = True: Input should be a valid number"),
        ("mass = 51.664", 'mass = "51.664"', "`links[0].mass` = '51.664'"),
        ("bore = 0.080", "bore = 1e300", "`hydraulics.boom.bore` = 1e+300"),
    ]:
        path = tmp_path / "m.toml"
        path.write_text(preset_text().replace(old, new, 1))
        code, out, err = run(capsys, "torques", "--machine", str(path), "--q", "0", "5", "6")
        assert code == 2 and match in err and err.count("\n") == 1, err
