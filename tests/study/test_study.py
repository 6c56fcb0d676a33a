"""Studies (backhoe.study): the file, its rollouts and tasks, the rows against direct simulate
calls and physical limits, resume, a worker killed mid-run on a two-process LocalCluster, and
the main effects against means computed by hand."""

from __future__ import annotations

import importlib.util
import math
import os
import signal
import sys

import numpy as np
import pytest

import backhoe
from backhoe.cli.main import main
from backhoe.errors import BackhoeError, InputError
from backhoe.soil import load_soil
from backhoe.study import (
    main_effects,
    parts_folder,
    run_study,
    study_from_dict,
    study_rollouts,
    study_tasks,
)


def _require(module: str):
    """The extra's module; missing is a skip locally and a failure in CI (CI=1)."""
    if importlib.util.find_spec(module) is None:
        msg = f"{module} is not installed: pip install 'backhoe[study]'"
        if os.environ.get("CI"):
            pytest.fail(msg + " (CI installs .[test], which has it)")
        pytest.skip(msg)
    return importlib.import_module(module)


pq = None  # pyarrow.parquet, set by the fixture below


@pytest.fixture(autouse=True)
def _pyarrow():
    global pq
    pq = _require("pyarrow.parquet")


# The kernel the suite already builds: mini-backhoe with soil (tests/sim), work-cycle.
GAINS_SOILS = {
    "name": "gains x soils",
    "machine": "mini-backhoe",
    "cycle": "work-cycle",
    "terrain": "flat:-0.6",
    "batch": 3,
    "metrics": [
        "success",
        "tracking_error",
        "peak_torque",
        "peak_pressure",
        "energy",
        "payload",
        "cycle_time",
    ],  # fmt: skip
    "axes": {
        "soil": {"values": ["loam", "dry-sand"]},
        "soil.phi_deg": {"values": [28.0, 36.0]},
        "gains.kp": {"values": [900.0, 2500.0]},
        "gains.kd": {"values": [60.0]},
    },
}


@pytest.fixture(scope="module")
def gains_soils(tmp_path_factory):
    """(study, the serial run's table as a list of rows)."""
    pq_ = _require("pyarrow.parquet")
    study = study_from_dict(GAINS_SOILS)
    out = tmp_path_factory.mktemp("serial") / "serial.parquet"
    run_study(study, scheduler="serial", out=out, progress=False)
    return study, pq_.read_table(out).to_pylist()


def test_rollouts_are_the_grid_in_order_and_random_is_seeded():
    study = study_from_dict(GAINS_SOILS)
    rows = study_rollouts(study)
    assert len(rows) == 2 * 2 * 2 * 1
    assert [r["rollout"] for r in rows] == list(range(8))
    # itertools.product order: the first axis varies slowest
    assert [r["soil"] for r in rows] == ["loam"] * 4 + ["dry-sand"] * 4
    assert [r["gains.kp"] for r in rows[:4]] == [900.0, 2500.0] * 2

    def drawn(seed):
        d = dict(GAINS_SOILS, sampling={"method": "random", "samples": 20, "seed": seed},
                 axes={"soil.c": {"min": 0.0, "max": 2e4}, "gains.kp": {"min": 400.0, "max": 3600.0},
                       "gains.kd": {"min": 40.0, "max": 120.0}, "soil": {"values": ["loam"]}})  # fmt: skip
        return study_rollouts(study_from_dict(d))

    a, b, c = drawn(1), drawn(1), drawn(2)
    assert a == b and a != c
    assert all(0.0 <= r["soil.c"] < 2e4 and 400.0 <= r["gains.kp"] < 3600.0 for r in a)


def test_tasks_hold_every_rollout_once_and_share_what_simulate_cannot_batch():
    d = dict(GAINS_SOILS, batch=3, axes=dict(GAINS_SOILS["axes"], noise={"values": [0.0, 1e-4]},
                                             payload_error={"values": [0.0, 5.0]}))  # fmt: skip
    study = study_from_dict(d)
    tasks = study_tasks(study)
    numbers = [n for t in tasks for n in t.numbers]
    assert sorted(numbers) == list(range(len(study_rollouts(study))))
    assert [t.index for t in tasks] == list(range(len(tasks)))
    for t in tasks:
        assert 1 <= len(t.rollouts) <= 3
        assert len({(r["noise"], r["payload_error"]) for r in t.rollouts}) == 1


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"axes": {"soil.frobnicate": {"values": [1.0]}}}, "soil.frobnicate"),
        ({"axes": {"gains.kp": {"values": [1.0]}}}, "gains.kd"),
        ({"axes": {"machine": {"values": ["mini-backhoe"]}}}, "both fixed and an axis"),
        ({"metrics": ["success", "horsepower"]}, "horsepower"),
        ({"terrain": None, "axes": {"soil": {"values": ["loam"]}}}, "terrain"),
        ({"axes": {"soil": {"values": ["loam"]}, "noise": {"values": [-1.0]}}}, "noise"),
        ({"axes": {"soil": {"values": ["no-such-soil"]}}}, "no-such-soil"),
        ({"axes": {"design.hydraulics.boom.bored": {"values": [0.08]}}}, "bored"),
        ({"batch": 0}, "batch"),
    ],
)
def test_bad_study_is_one_line_naming_the_field(change, words):
    d = {k: v for k, v in (GAINS_SOILS | change).items() if v is not None}
    with pytest.raises(InputError, match=words) as err:
        study_from_dict(d)
    assert "\n" not in str(err.value)


def test_cli_bad_input_exits_2_without_traceback(tmp_path, capsys):
    bad = tmp_path / "s.toml"
    bad.write_text('machine = "mini-backhoe"\ncycle = "work-cycle"\nmetrics = ["success"]\n'
                   '[axes]\n"gains.kp" = { values = [1.0] }\n')  # fmt: skip
    assert main(argv=["study", "run", str(bad), "--out", str(tmp_path / "r.parquet")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("backhoe: error: ") and "gains.kd" in err and "Traceback" not in err
    assert main(argv=["study", "summary", str(tmp_path / "missing.parquet")]) == 2
    assert main(argv=["study", "run", str(bad), "--out", "r.csv"]) == 2


def test_rows_equal_each_rollout_simulated_alone(gains_soils, requires_numba):
    """The batched task's rows are each rollout's own run (simulate batching is per rollout)
    and the metrics are their definitions on its full recording."""
    study, rows = gains_soils
    assert [r["rollout"] for r in rows] == list(range(8))
    m = backhoe.load_machine("mini-backhoe")
    for j in (0, 5):
        r = rows[j]
        soil = load_soil(r["soil"])
        soil = type(soil)(**{**vars(soil), "phi": math.radians(r["soil.phi_deg"])})
        one = backhoe.simulate(m, "work-cycle", soil=[soil], terrain="flat:-0.6",
                               gains={"kp": r["gains.kp"], "kd": r["gains.kd"]})  # fmt: skip
        assert r["success"] == bool(one.outcomes.success[0])
        assert r["tracking_error"] == pytest.approx(np.abs(one.q - one.q_ref).max(), rel=1e-9)
        for i, joint in enumerate(m.joint_names):
            assert r[f"peak_torque.{joint}"] == pytest.approx(np.abs(one.tau[0, :, i]).max(), rel=1e-12)  # fmt: skip
        assert r["payload"] == pytest.approx(one.payload_volume[0].max(), rel=1e-12)
        assert r["cycle_time"] == pytest.approx(one.t[-1] - one.t[0])


def test_peak_pressures_keep_to_relief_and_reach_it_where_the_limits_acted(gains_soils):
    """With force limits on, a cylinder's force stays within count x relief x area, so the
    loaded chamber's pressure never exceeds relief; where the limits acted it equals relief."""
    _, rows = gains_soils
    cyl = backhoe.load_machine("mini-backhoe").hydraulics.cylinders
    relief = np.array([c.relief_pressure for c in cyl])
    acted = 0
    for r in rows:
        p = np.array([r[f"peak_pressure.{c.name}"] for c in cyl])
        assert np.all(p <= relief * (1 + 1e-9)), (r["rollout"], p)
        if r["force_limits_ok"] is False:
            acted += 1
            assert np.any(np.isclose(p, relief, rtol=1e-9))
        assert r["energy"] > 0 and r["payload"] > 0
    assert acted > 0  # loam at 0.3 m deep drives the arm and bucket to relief (measured)


def test_resume_runs_only_missing_or_broken_parts(gains_soils, tmp_path):
    study, rows = gains_soils
    out = tmp_path / "r.parquet"
    first = run_study(study, scheduler="serial", out=out, progress=False)
    assert (first.tasks_run, first.tasks_skipped) == (3, 0)
    parts = sorted(parts_folder(out).glob("part-*.parquet"))
    parts[0].unlink()
    parts[2].write_bytes(b"not parquet")  # a part cut short
    again = run_study(study, scheduler="serial", out=out, resume=True, progress=False)
    assert (again.tasks_run, again.tasks_skipped) == (2, 1)
    assert pq.read_table(out).to_pylist() == rows
    other = study_from_dict(dict(GAINS_SOILS, batch=2))  # another study, same folder
    with pytest.raises(InputError, match="another study"):
        run_study(other, scheduler="serial", out=out, resume=True, progress=False)


SHORT = """name = "short"
machine_dof = 3
start_deg = [22.452, 278.730, 353.818]
[[segments]]
name = "lift"
kind = "joint"
profile = "cubic"
duration = 0.5
target_deg = [27.452, 276.730, 353.818]
"""


def test_payload_error_worsens_tracking(requires_numba, tmp_path):
    """A heavier bucket in the controller's model (20 kg, the kernel tests/sim builds) leaves
    computed torque with a residual e'' + kd e' + kp e = M^-1 d: more tracking error than the
    exact model's (the zero-order hold's alone, on a cycle without tip loads)."""
    (tmp_path / "short.toml").write_text(SHORT)
    d = {"machine": "mini-backhoe", "cycle": "short.toml", "metrics": ["success", "tracking_error"],
         "axes": {"payload_error": {"values": [0.0, 20.0]}}}  # fmt: skip
    study = study_from_dict(d, base_dir=tmp_path)
    run_study(study, scheduler="serial", out=tmp_path / "p.parquet", progress=False)
    exact, heavy = pq.read_table(tmp_path / "p.parquet").column("tracking_error").to_pylist()
    assert heavy > 10 * exact


def test_design_axis_pressure_goes_as_one_over_bore_squared(tmp_path):
    """The same motion under exact computed torque needs the same cylinder force whatever the
    bore (bore changes no moment arm), so the boom's peak cap pressure scales as 1 / D^2.
    Noise is an axis too (the numpy path: fast = false, a 0.5 s cycle at 10 ms)."""
    (tmp_path / "short.toml").write_text(SHORT)
    (tmp_path / "s.toml").write_text(
        'machine = "mini-backhoe"\ncycle = "short.toml"\ndt = 0.01\nfast = false\n'
        'metrics = ["success", "peak_pressure", "tracking_error"]\n[axes]\n'
        '"design.hydraulics.boom.bore" = { values = [0.08, 0.1] }\n'
        'noise = { values = [0.0, 1e-3] }\n'
    )  # fmt: skip
    out = tmp_path / "d.parquet"
    assert main(argv=["study", "run", str(tmp_path / "s.toml"), "--out", str(out),
                      "--scheduler", "serial"]) == 0  # fmt: skip
    rows = pq.read_table(out).to_pylist()
    clean = {r["design.hydraulics.boom.bore"]: r for r in rows if r["noise"] == 0.0}
    assert all(r["success"] for r in clean.values())
    ratio = clean[0.08]["peak_pressure.boom"] / clean[0.1]["peak_pressure.boom"]
    assert ratio == pytest.approx((0.1 / 0.08) ** 2, rel=1e-9)
    noisy = [r for r in rows if r["noise"] > 0]
    assert all(r["tracking_error"] > clean[0.08]["tracking_error"] for r in noisy)


def test_a_design_that_does_not_assemble_is_a_failed_row(tmp_path):
    """A boom cylinder retracted longer than extended (mini-backhoe's length_max is 1.134 m)
    fails to load: its row says why, with success false and no metrics."""
    d = {"machine": "mini-backhoe", "cycle": "work-cycle", "metrics": ["success", "energy"],
         "axes": {"design.hydraulics.boom.length_min": {"values": [1.2]}}}  # fmt: skip
    run_study(study_from_dict(d), scheduler="serial", out=tmp_path / "f.parquet", progress=False)
    (row,) = pq.read_table(tmp_path / "f.parquet").to_pylist()
    assert row["success"] is False and "length" in row["message"]
    assert row.get("energy") is None


def test_without_the_extra_running_on_dask_names_it(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if not installed
    study = study_from_dict(dict(GAINS_SOILS, axes={"soil": {"values": ["loam"]}}))
    with pytest.raises(BackhoeError, match=r"pip install 'backhoe\[study\]'"):
        run_study(study, out=tmp_path / "x.parquet", progress=False)


def _write_results(path, columns, axes):
    pa = _require("pyarrow")
    meta = {b"backhoe.study.axes": __import__("json").dumps(axes).encode()}
    pq.write_table(pa.table(columns).replace_schema_metadata(meta), path)


def test_main_effects_are_the_means_per_level_and_bin(tmp_path, capsys):
    rng = np.random.default_rng(3)
    n = 60
    x = rng.uniform(0.0, 1.0, n)
    s = rng.choice(["a", "b"], n)
    y = 2 * x + (s == "b")
    ok = y > 1.0
    path = tmp_path / "fake.parquet"
    _write_results(path, {"rollout": np.arange(n), "x": x, "s": s, "y": y, "success": ok},
                   ["x", "s"])  # fmt: skip
    eff = main_effects(path, bins=4)
    assert eff.metrics == ["success", "y"]
    by = {a.column: a for a in eff.axes}
    assert by["s"].labels == ["a", "b"]
    assert by["s"].means["y"][1] == pytest.approx(y[s == "b"].mean(), rel=1e-12)
    edges = np.linspace(x.min(), x.max(), 5)
    for k in range(4):
        inside = (x >= edges[k]) & ((x < edges[k + 1]) if k < 3 else (x <= edges[k + 1]))
        assert by["x"].counts[k] == inside.sum()
        assert by["x"].means["y"][k] == pytest.approx(y[inside].mean(), rel=1e-12)
        assert by["x"].means["success"][k] == pytest.approx(ok[inside].mean(), rel=1e-12)
    fig = tmp_path / "fx.png"
    assert main(argv=["study", "summary", str(path), "--out", str(fig), "--bins", "4"]) == 0
    printed = capsys.readouterr().out
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    header = next(line for line in printed.splitlines() if line.startswith("axis"))
    assert header.split()[3] == "success"  # the summary leads with it


def _kill_once(plugin_base, marker, index):
    """A worker plugin (built here: its base class comes with the extra): the worker that starts
    task `index` first kills its own process (SIGKILL, as a node lost mid-task), once; the
    marker file says it happened. A local class, so cloudpickle sends it by value."""

    class KillOnce(plugin_base):
        name = "kill-once"

        def transition(self, key, start, finish, **kwargs):
            if finish != "executing" or not str(key).endswith(f"-{index}"):
                return
            try:
                os.close(os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
            except FileExistsError:
                return
            os.kill(os.getpid(), signal.SIGKILL)

    return KillOnce()


def _same_rows(got, want):
    """Rows equal, their floats to 1e-9 relative: a process that compiles the kernel (the serial
    run on an empty cache) and one that loads it from the disk cache (the workers) were seen to
    differ by about 1e-14 relative (CI, 2026-12-17; cause not yet found)."""
    assert [sorted(r) for r in got] == [sorted(r) for r in want]
    for g, w in zip(got, want, strict=True):
        for k, v in w.items():
            if isinstance(v, float) and not isinstance(v, bool):
                assert g[k] == pytest.approx(v, rel=1e-9, nan_ok=True), (w["rollout"], k)
            else:
                assert g[k] == v, (w["rollout"], k)


def test_a_worker_killed_mid_run_loses_no_rollout(gains_soils, tmp_path, requires_numba):
    """Two worker processes; the one running task 1 is killed; every row is there exactly once
    and equals the serial run's (to rounding: see _same_rows)."""
    distributed = _require("distributed")
    plugin = _require("distributed.diagnostics.plugin")
    study, rows = gains_soils
    marker = tmp_path / "killed"
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                 dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):  # fmt: skip
        client.register_plugin(_kill_once(plugin.WorkerPlugin, str(marker), 1))
        out = tmp_path / "dask.parquet"
        done = run_study(study, scheduler=client, out=out, progress=False)
    assert marker.exists()  # the kill happened
    got = pq.read_table(out).to_pylist()
    assert [r["rollout"] for r in got] == list(range(len(rows)))
    _same_rows(got, rows)
    assert done.rollouts == len(rows)


def test_a_task_runs_its_batch_on_the_workers_threads_not_every_core():
    """On a worker the batch gets the worker's thread count (a LocalCluster of one worker per
    core would otherwise run cores^2 threads); off a worker, None (one per core)."""
    distributed = _require("distributed")
    from backhoe.study.run import worker_threads

    assert worker_threads() is None
    with (
        distributed.LocalCluster(n_workers=1, threads_per_worker=3, processes=False,
                                 dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):  # fmt: skip
        assert client.submit(worker_threads, pure=False).result() == 3
