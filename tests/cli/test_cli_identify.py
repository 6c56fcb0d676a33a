"""``backhoe identify``: exit codes, the files written, and one-line errors (exit 2).

Logs are simulated (identify.synthetic) from a perturbed mini-backhoe with joint friction,
20 s at 100 Hz with encoder-class angle noise (1e-4 rad) and 1 bar pressure noise.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import sum_of_sines

import backhoe
from backhoe.cli.main import main
from backhoe.identify.synthetic import machine_friction, perturbed_machine, synthetic_log

PNG = b"\x89PNG\r\n\x1a\n"


def _multisine(machine, hold=None, fs=100.0, T=20.0):
    lim = backhoe.joint_limits(machine)
    t = np.arange(0.0, T, 1.0 / fs)
    mid, amp = lim.mean(axis=1), 0.35 * (lim[:, 1] - lim[:, 0])
    freqs, joints = (0.23, 0.51, 0.89), range(machine.n)
    a = [[amp[j] / 3] * 3 for j in joints]
    w = [[2 * np.pi * f * (1 + 0.17 * j) for f in freqs] for j in joints]
    ph = [[1.3 * k + j for k in range(3)] for j in joints]
    return (t, *sum_of_sines(t, mid, a, w, ph, hold))


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    prior = backhoe.load_machine("mini-backhoe")
    truth = perturbed_machine(prior, seed=5).replace(
        friction_viscous=np.array([250.0, 120.0, 60.0]),
        friction_coulomb=np.array([180.0, 90.0, 40.0]),
    )
    d = tmp_path_factory.mktemp("logs")
    out = {}
    for name, hold in (("good", None), ("held", 0)):
        out[name] = synthetic_log(
            d / f"{name}.csv", truth, _multisine(prior, hold), friction=machine_friction(truth, "joint"),
            angle_noise=1e-4, pressure_noise=1e5, seed=2,
        ).path  # fmt: skip
    return out


def test_consistent_run_writes_everything_and_succeeds(logs, tmp_path, capsys):
    out = tmp_path / "fit"
    argv = [
        "identify",
        "--machine",
        "mini-backhoe",
        "--log",
        str(logs["good"]),
        "--out",
        str(out),
        "--consistent",
    ]
    assert main(argv=argv) == 0
    text = capsys.readouterr().out
    assert text.splitlines()[0] == "identification of mini-backhoe: succeeded"
    for name in ("machine.toml", "report.json", "report.md", "torques.png", "parameters.png"):
        assert (out / name).is_file(), name
    assert (out / "torques.png").read_bytes()[:8] == PNG
    report = json.loads((out / "report.json").read_text())
    assert report["success"] and report["rank"] == report["base_parameters_count"] == 15
    assert report["consistent"]["status"] == "optimal"
    md = (out / "report.md").read_text()
    assert md.startswith("# Identification of mini-backhoe: succeeded")
    # the written machine file loads, with the identified masses and friction
    m = backhoe.load_machine(str(out / "machine.toml"))
    std = {r["name"]: r["identified"] for r in report["standard_parameters"]}
    np.testing.assert_allclose(m.mass, [std[f"{k}.m"] for k in m.link_names], rtol=1e-12)
    np.testing.assert_allclose(
        m.friction_coulomb, [std[f"{k}.fc"] for k in m.link_names], rtol=1e-12
    )
    assert m.hydraulics is not None and m.circuit is not None  # the rest of the file kept


def test_held_joint_exits_3_naming_combinations(logs, tmp_path, capsys):
    out = tmp_path / "held"
    argv = [
        "identify",
        "--machine",
        "mini-backhoe",
        "--log",
        str(logs["held"]),
        "--out",
        str(out),
        "--no-figures",
    ]
    assert main(argv=argv) == 3
    cap = capsys.readouterr()
    assert cap.out.startswith("identification of mini-backhoe: FAILED")
    assert "boom.fv" in cap.err and "not fitted" in cap.err
    report = json.loads((out / "report.json").read_text())
    assert not report["success"] and "boom.fc" in report["unidentifiable"]


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--log", "missing.csv"], "missing.csv"),
        (["--cutoff-hz", "-1"], "--cutoff-hz"),
        (["--rank-tol", "2"], "--rank-tol"),
        (["--decimate", "0"], "--decimate"),
        (["--machine", "no-such-machine"], "no-such-machine"),
        (["--friction", "stiction"], "--friction"),
        (["--min-speed", "-0.1"], "--min-speed"),
    ],
)
def test_bad_input_exits_2_with_one_line(logs, tmp_path, capsys, extra, needle):
    argv = [
        "identify",
        "--machine",
        "mini-backhoe",
        "--log",
        str(logs["good"]),
        "--out",
        str(tmp_path / "x"),
    ]
    for i in range(0, len(extra), 2):
        flag = extra[i]
        if flag in argv:
            argv[argv.index(flag) + 1] = extra[i + 1]
        else:
            argv += extra[i : i + 2]
    with pytest.raises(SystemExit) if needle == "--friction" else _nothing() as exc:
        code = main(argv=argv)
    if needle == "--friction":
        assert exc.value.code == 2
        return
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err and err.startswith("backhoe: error:")


class _nothing:
    def __enter__(self):
        return None

    def __exit__(self, *exc):
        return False


def test_plain_fit_refuses_a_non_physical_machine_file(logs, tmp_path, capsys):
    # without --consistent the standard parameters are the file's moved by the minimum-norm
    # change that reproduces the base parameters; on this log a link's inertia about its COM
    # comes out indefinite
    out = tmp_path / "plain"
    argv = [
        "identify",
        "--machine",
        "mini-backhoe",
        "--log",
        str(logs["good"]),
        "--out",
        str(out),
        "--no-figures",
    ]
    assert main(argv=argv) == 3
    assert "NOT physical" in capsys.readouterr().out
    assert not (out / "machine.toml").exists()
    report = json.loads((out / "report.json").read_text())
    assert report["full_rank"] and not report["physical"] and not report["success"]
    assert any("principal moments" in v for v in report["violations"])


def _column_map(path, bucket_column):
    path.write_text(
        'time = { column = "t_s", unit = "s" }\n[angles]\n'
        'boom = { column = "q_boom_rad", unit = "rad" }\narm = { column = "q_arm_rad", unit = "rad" }\n'
        f'bucket = {{ column = "{bucket_column}", unit = "rad" }}\n[pressures]\n'
        + "".join(
            f'{c} = {{ cap = {{ column = "p_{c}_cap_pa", unit = "Pa" }}, rod = {{ column = "p_{c}_rod_pa", unit = "Pa" }} }}\n'
            for c in ("boom", "arm", "bucket")
        )
    )
    return path


def test_columns_map_is_used(logs, tmp_path, capsys):
    base = ["identify", "--machine", "mini-backhoe", "--log", str(logs["good"]), "--no-figures"]
    good = _column_map(tmp_path / "good.toml", "q_bucket_rad")
    assert main(argv=[*base, "--columns", str(good), "--out", str(tmp_path / "a")]) in (0, 3)
    assert json.loads((tmp_path / "a" / "report.json").read_text())["rank"] == 15
    # a map naming a column the log does not have: the reader's one-line error, exit 2
    bad = _column_map(tmp_path / "bad.toml", "bucket_angle")
    capsys.readouterr()
    assert main(argv=[*base, "--columns", str(bad), "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bucket_angle" in err
