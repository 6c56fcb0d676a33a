"""Fuzzing the machine, soil and cycle files: mutated fields, damaged bytes, odd paths.

Every file either loads into an object whose uses give finite numbers, or fails with a
one-line BackhoeError, within seconds (each test is bounded by max_examples)."""

import os
import stat

import numpy as np
import pytest
from fuzz.fuzzkit import (
    check_error,
    finite_leaves,
    junk_text,
    mutated,
    outcome,
    preset_data,
    preset_text,
    to_toml,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import backhoe
from backhoe.errors import BackhoeError, MachineFileError
from backhoe.model.files import MAX_TOML_BYTES
from backhoe.soil import load_soil, soil_force
from backhoe.soil.models import BucketGeometry

FUZZ = settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
MACHINES = {name: preset_data(f"{name}.toml") for name in backhoe.preset_names()}
SOIL = preset_data("soils", "loam.toml")
CYCLES = {name: preset_data("cycles", f"{name}.toml") for name in backhoe.cycle_names()}


def exercise_machine(m):
    """The uses of a machine that loaded: all must be finite or a clean error."""
    q_mid = m.q_limits.mean(axis=1)
    poses = [q_mid, *(st_.q for st_ in m.states.values())]
    for q in poses:
        finite_leaves(outcome(backhoe.tip_position, m, q))
        finite_leaves(outcome(backhoe.mass_matrix, m, q))
        for st_ in m.states.values():
            tau = outcome(backhoe.inverse_dynamics, m, q, st_.qd, st_.qdd, load=st_.load)
            finite_leaves(tau)
    if m.hydraulics is not None:
        lo, hi = m.hydraulics.stroke_limits.T
        q = 0.5 * (lo + hi)
        finite_leaves(outcome(backhoe.cylinder_lengths, m, q))
        tau = backhoe.inverse_dynamics(m, q, np.zeros(m.n), np.zeros(m.n))
        finite_leaves(outcome(backhoe.cylinder_state, m, q, np.zeros(m.n), np.zeros(m.n), tau))
    if m.bucket is not None:
        geom = outcome(BucketGeometry.of, m.bucket)
        if geom is not None:
            res = outcome(
                soil_force, "balovnev", load_soil("loam"), 0.2, geom.width, 1.0, bucket=geom
            )
            if res is not None:
                finite_leaves([res.force, res.horizontal, res.vertical])


@FUZZ
@given(data=st.data(), name=st.sampled_from(sorted(MACHINES)))
def test_mutated_machine_files(tmp_path_factory, data, name):
    bad = data.draw(mutated(MACHINES[name]))
    path = tmp_path_factory.mktemp("m") / "machine.toml"
    path.write_text(to_toml(bad), encoding="utf-8")
    m = outcome(backhoe.load_machine, path)
    if m is not None:
        exercise_machine(m)


@FUZZ
@given(data=st.data(), name=st.sampled_from(sorted(MACHINES)))
def test_damaged_machine_bytes(tmp_path_factory, data, name):
    raw = data.draw(junk_text(preset_text(f"{name}.toml")))
    path = tmp_path_factory.mktemp("m") / "machine.toml"
    path.write_bytes(raw)
    m = outcome(backhoe.load_machine, path)
    if m is not None:
        exercise_machine(m)


@FUZZ
@given(data=st.data())
def test_mutated_soil_files(tmp_path_factory, data):
    bad = data.draw(mutated(SOIL))
    path = tmp_path_factory.mktemp("s") / "soil.toml"
    path.write_text(to_toml(bad), encoding="utf-8")
    soil = outcome(load_soil, path)
    if soil is None:
        return
    bucket = BucketGeometry.of(backhoe.load_machine("mini-backhoe").require_bucket())
    for model in ("mckyes", "balovnev", "zelenin"):
        for depth in (0.0, 0.2, 5.0):
            res = outcome(soil_force, model, soil, depth, bucket.width, 1.0, bucket=bucket)
            if res is not None:
                finite_leaves([res.force, res.horizontal, res.vertical, res.terms])


@FUZZ
@given(data=st.data(), name=st.sampled_from(sorted(CYCLES)))
def test_mutated_cycle_files(tmp_path_factory, data, name):
    bad = data.draw(mutated(CYCLES[name]))
    path = tmp_path_factory.mktemp("c") / "cycle.toml"
    path.write_text(to_toml(bad), encoding="utf-8")
    outcome(backhoe.load_cycle, path)


@FUZZ
@given(data=st.data(), kind=st.sampled_from(["soil", "cycle"]))
def test_damaged_soil_and_cycle_bytes(tmp_path_factory, data, kind):
    text = (
        preset_text("soils", "loam.toml")
        if kind == "soil"
        else preset_text("cycles", "paper-dig.toml")
    )
    path = tmp_path_factory.mktemp("x") / f"{kind}.toml"
    path.write_bytes(data.draw(junk_text(text)))
    outcome(load_soil if kind == "soil" else backhoe.load_cycle, path)


def odd_paths(tmp):
    fifo = tmp / "fifo.toml"
    os.mkfifo(fifo)  # opening it would block: it must be refused before
    loop = tmp / "loop.toml"
    loop.symlink_to(loop)
    big = tmp / "big.toml"
    big.write_text("# " + "x" * MAX_TOML_BYTES + "\n")
    return [
        "/dev/zero",
        "/dev/urandom",
        "/dev/null",
        "/",
        str(tmp),
        "a" * 5000,
        "/".join(["d"] * 3000),
        "nul\0byte.toml",
        str(fifo),
        str(loop),
        str(big),
        str(tmp / "absent.toml"),
        "",
        None,
        3.5,
        b"mini-backhoe",
    ]


@pytest.mark.parametrize("loader", [backhoe.load_machine, load_soil, backhoe.load_cycle])
def test_odd_paths_are_refused_in_one_line(tmp_path, loader):
    for path in odd_paths(tmp_path):
        with pytest.raises(BackhoeError) as info:
            loader(path)
        check_error(info.value)


def test_character_devices_are_not_read(tmp_path):
    # /dev/zero never ends: it must be refused by its type, before any read
    assert stat.S_ISCHR(os.stat("/dev/zero").st_mode)
    with pytest.raises(MachineFileError, match="character device"):
        backhoe.load_machine("/dev/zero")


def test_deep_nesting_is_one_line(tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text("a = " + "[" * 100_000 + "]" * 100_000)
    with pytest.raises(MachineFileError, match="nested too deeply") as info:
        backhoe.load_machine(path)
    check_error(info.value)
