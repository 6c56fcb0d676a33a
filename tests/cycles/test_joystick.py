"""Spool logs (backhoe.cycles.joystick): the TOML and CSV forms agree, linear interpolation and
hold at the ends (values computed by hand), the batch shapes of the controller call, fitting a log
to a machine, and one error per refusal, each naming the field."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import backhoe
from backhoe.cycles import joystick
from backhoe.cycles.joystick import SpoolLog, load_spool_log
from backhoe.errors import InputError

EXAMPLES = Path(__file__).parents[2] / "docs" / "examples"

# the brief's TOML example
SMALL = {"t": [0.0, 0.5, 1.0], "boom": [0.0, 0.6, 0.6], "arm": [0.0, 0.0, -0.4]}


@pytest.fixture(scope="module")
def machine():
    return backhoe.load_machine("mini-backhoe")


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


# --- the two file forms ----------------------------------------------------------------------


def test_toml_and_csv_examples_give_the_same_log():
    a = load_spool_log(EXAMPLES / "joystick-dig.toml")
    b = load_spool_log(EXAMPLES / "joystick-dig.csv")
    assert a.functions == b.functions == ("boom", "arm", "bucket")
    assert a.name == b.name == "joystick-dig"
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.spool, b.spool)
    # the brief's bounds on the example: a 6 s dig with spools within +-0.8
    assert a.duration == 6.0 and np.abs(a.spool).max() <= 0.8


def test_csv_columns_in_any_order_and_a_subset(tmp_path):
    path = _write(tmp_path, "log.csv", "arm, t ,boom\n0,0,0\n\n0,0.5,0.6\n-0.4,1.0,0.6\n")
    log = load_spool_log(path)
    ref = load_spool_log(SMALL)
    assert log.functions == ref.functions == ("boom", "arm")  # machine order, not the header's
    np.testing.assert_array_equal(log.t, ref.t)
    np.testing.assert_array_equal(log.spool, ref.spool)
    assert log.name == "log" and log.source.endswith("log.csv")


def test_toml_file_dict_and_spoollog_sources_agree(tmp_path):
    text = 'name = "pass"\nt = [0.0, 0.5, 1.0]\nboom = [0.0, 0.6, 0.6]\narm = [0, 0, -0.4]\n'
    from_file = load_spool_log(_write(tmp_path, "x.toml", text))
    from_dict = load_spool_log(SMALL)
    assert from_file.name == "pass" and from_dict.source == "<dict>"
    np.testing.assert_array_equal(from_file.spool, from_dict.spool)
    assert load_spool_log(from_dict) is from_dict


# --- interpolation ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "t, expected",
    [
        # by hand from SMALL: boom 0 -> 0.6 over [0, 0.5], arm 0 -> -0.4 over [0.5, 1]
        (0.0, [0.0, 0.0]),
        (0.25, [0.3, 0.0]),
        (0.5, [0.6, 0.0]),
        (0.75, [0.6, -0.2]),
        (0.9, [0.6, -0.32]),
        (1.0, [0.6, -0.4]),
        (7.0, [0.6, -0.4]),  # held after the end
        (-2.0, [0.0, 0.0]),  # held before the start
    ],
)
def test_linear_interpolation_and_hold(t, expected):
    np.testing.assert_allclose(load_spool_log(SMALL)(t), expected, rtol=0, atol=1e-15)


def test_hold_before_a_late_first_sample_and_a_single_sample():
    late = SpoolLog(t=[2.0, 4.0], spool=[[0.5], [-0.5]], functions=("bucket",))
    assert (
        late(0.0).tolist() == [0.5] and late(3.0).tolist() == [0.0] and late(9).tolist() == [-0.5]
    )
    one = SpoolLog(t=[0.0], spool=[[0.3, -0.2]], functions=("boom", "arm"))
    assert one(5.0).tolist() == [0.3, -0.2] and one.duration == 0.0


def test_call_shapes(machine):
    log = load_spool_log(SMALL).for_machine(machine)
    q = np.zeros((5, 3))
    assert log(0.25).shape == (3,)
    assert log(0.25, q[0], q[0], None).shape == (3,)
    batch = log(0.25, q, q, None)
    assert batch.shape == (5, 3)
    np.testing.assert_allclose(batch, np.tile([0.3, 0.0, 0.0], (5, 1)), atol=1e-15)
    times = log(np.array([0.25, 0.75, 2.0]))
    assert times.shape == (3, 3)
    np.testing.assert_allclose(times[:, 1], [0.0, -0.2, -0.4], atol=1e-15)


@st.composite
def logs(draw):
    n_samples = draw(st.integers(2, 12))
    steps = draw(st.lists(st.floats(1e-3, 10.0), min_size=n_samples - 1, max_size=n_samples - 1))
    t0 = draw(st.floats(0.0, 5.0))
    spool = draw(
        st.lists(
            st.lists(st.floats(-1.0, 1.0), min_size=2, max_size=2),
            min_size=n_samples,
            max_size=n_samples,
        )
    )
    t = t0 + np.concatenate([[0.0], np.cumsum(steps)])
    if not np.all(np.diff(t) > 0):  # a step lost to rounding next to a large t0
        t = t0 + np.arange(n_samples, dtype=float)
    return SpoolLog(t=t, spool=spool, functions=("arm", "bucket"))


@settings(max_examples=200, deadline=None)
@given(logs(), st.floats(-1.0, 2.0))
def test_interpolated_values_lie_between_neighbouring_samples(log, where):
    t = log.t[0] + where * (log.t[-1] - log.t[0])
    u = log(t)
    i = int(np.clip(np.searchsorted(log.t, t, side="right"), 1, log.t.size - 1))
    a, b = log.spool[i - 1], log.spool[i]
    assert np.all(u >= np.minimum(a, b)) and np.all(u <= np.maximum(a, b))
    np.testing.assert_array_equal(log(np.array([t, t])), [u, u])  # the array path agrees
    np.testing.assert_array_equal(log(log.t), log.spool)  # exact at the samples
    np.testing.assert_array_equal(log(float(log.t[-1])), log.spool[-1])


# --- fitting to a machine ----------------------------------------------------------------------


def test_for_machine_fills_an_omitted_function_with_zero(machine):
    log = load_spool_log(SMALL).for_machine(machine)
    assert log.functions == ("boom", "arm", "bucket")
    np.testing.assert_array_equal(log.spool[:, 2], 0.0)
    np.testing.assert_array_equal(log.spool[:, :2], load_spool_log(SMALL).spool)
    swing = backhoe.load_machine("mini-backhoe-swing")
    fitted = load_spool_log({**SMALL, "swing": [0.1, 0.2, 0.3]}).for_machine(swing)
    assert fitted.functions == ("swing", "boom", "arm", "bucket")
    np.testing.assert_array_equal(fitted.spool[:, 0], [0.1, 0.2, 0.3])


def test_for_machine_refuses_swing_on_a_three_joint_machine(machine):
    log = load_spool_log({**SMALL, "swing": [0.0, 0.1, 0.0], "name": "turn"})
    with pytest.raises(InputError, match=r"spool log 'turn': function 'swing' is not on machine "
                       r"'mini-backhoe' \(3 joints\); expected boom, arm, bucket"):  # fmt: skip
        log.for_machine(machine)
    with pytest.raises(InputError, match="must be a Machine"):
        log.for_machine("mini-backhoe")


def test_for_machine_refuses_swing_without_a_swing_valve():
    swing = backhoe.load_machine("mini-backhoe-swing")
    no_valve = dataclasses.replace(swing.circuit, swing_valve=None)
    bare = dataclasses.replace(swing, circuit=no_valve)
    log = load_spool_log({**SMALL, "swing": [0.0, 0.1, 0.0]})
    with pytest.raises(InputError, match="function 'swing' has no valve"):
        log.for_machine(bare)


def test_functions_argument(machine):
    log = load_spool_log(SMALL, functions=machine.joint_names)
    assert log.functions == ("boom", "arm", "bucket")
    with pytest.raises(InputError, match="function 'arm' is not on the requested functions"):
        load_spool_log(SMALL, functions=("boom",))
    with pytest.raises(InputError, match="`functions` names unknown function 'stick'"):
        load_spool_log(SMALL, functions=("boom", "stick"))
    with pytest.raises(InputError, match="machine order"):
        load_spool_log(SMALL, functions=("arm", "boom"))


# --- refusals ----------------------------------------------------------------------------------

TOML_REFUSALS = [
    ("", r"`t` is missing"),
    ("t = []\nboom = []", r"`t` = \[\]: List should have at least 1 item"),
    ("t = [0.0, 1.0]", r"no spool column; give at least one of swing, boom, arm, bucket"),
    ("t = [0.0, nan]\nboom = [0, 0]", r"`t\[1\]` = nan: Input should be a finite number"),
    ("t = [0.0, 1.0]\nboom = [0, inf]", r"`boom\[1\]` = inf: Input should be a finite number"),
    ("t = [0.0, 1.0]\narm = [0, 1.2]", r"`arm\[1\]` = 1.2: Input should be less than or equal to 1"),
    ("t = [0.0, 1.0]\narm = [-1.5, 0]", r"`arm\[0\]` = -1.5: Input should be greater than or"),
    ("t = [0.0, 1.0, 1.0]\nboom = [0, 0, 0]", r"`t` must increase strictly; t\[2\] = 1.0 s follows t\[1\] = 1.0 s"),
    ("t = [-0.5, 1.0]\nboom = [0, 0]", r"`t\[0\]` = -0.5: Input should be greater than or equal to 0"),
    ("t = [0.0, 1.0]\nbucket = [0, 0, 0]", r"`bucket` has 3 samples; `t` has 2"),
    ("t = [0.0, 1.0]\nstick = [0, 0]", r"`stick` is not a known field; expected `t` and spool columns swing, boom"),
    ("t = [0.0, 1.0]\nboom = [true, 0]", r"`boom\[0\]` = True: Input should be a valid number"),
    ("t = [0.0, 1.0]\nboom = [0, 0]\nname = 3", r"`name` = 3: Input should be a valid string"),
    ("t = [0.0, 1.0\n", r"not valid TOML"),
]  # fmt: skip


@pytest.mark.parametrize("text, message", TOML_REFUSALS)
def test_toml_refusals_name_the_field(tmp_path, text, message):
    path = _write(tmp_path, "bad.toml", text)
    with pytest.raises(InputError, match=message) as err:
        load_spool_log(path)
    assert "bad.toml" in str(err.value) and "\n" not in str(err.value)


CSV_REFUSALS = [
    ("", r"empty; expected a header row such as t,boom,arm,bucket"),
    ("\n\n", r"empty; expected a header row"),
    ("t,boom\n", r"no data rows after the header"),
    ("boom,arm\n0,0\n", r"the header \['boom', 'arm'\] has no `t` column"),
    ("t,boom,stick\n0,0,0\n", r"column 'stick' is not known; expected `t` and any of swing, boom"),
    ("t,boom,boom\n0,0,0\n", r"column `boom` appears twice"),
    ("t\n0\n1\n", r"no spool column"),
    ("t,boom\n0,0\n1,0,0\n", r"line 3 has 3 values; the header has 2 columns"),
    ("t,boom\n0,0\n1,\n", r"line 3, column `boom` = '': expected a number"),
    ("t,boom\n0,0\n1,half\n", r"line 3, column `boom` = 'half': expected a number"),
    ("t,boom\n0,0\n1,nan\n", r"`boom\[1\]` = nan: Input should be a finite number"),
    ("t,boom\n0,0\n1,1.01\n", r"`boom\[1\]` = 1.01: Input should be less than or equal to 1"),
    ("t,arm\n0,0\n0.5,0\n0.4,0\n", r"`t` must increase strictly; t\[2\] = 0.4 s follows t\[1\] = 0.5 s"),
]  # fmt: skip


@pytest.mark.parametrize("text, message", CSV_REFUSALS)
def test_csv_refusals_name_the_field(tmp_path, text, message):
    with pytest.raises(InputError, match=message) as err:
        load_spool_log(_write(tmp_path, "bad.csv", text))
    assert "bad.csv" in str(err.value) and "\n" not in str(err.value)


def test_file_refusals(tmp_path, monkeypatch):
    with pytest.raises(InputError, match=r"must be a .toml or .csv file; got '.txt'"):
        load_spool_log(_write(tmp_path, "log.txt", "t,boom\n0,0\n"))
    with pytest.raises(InputError, match=r"got ''"):
        load_spool_log(_write(tmp_path, "log", "t,boom\n0,0\n"))
    with pytest.raises(InputError, match=r"missing.csv: no such file"):
        load_spool_log(tmp_path / "missing.csv")
    (tmp_path / "dir.csv").mkdir()
    with pytest.raises(InputError, match=r"expected a regular spool log file; got a directory"):
        load_spool_log(tmp_path / "dir.csv")
    (tmp_path / "bin.csv").write_bytes(b"\xff\xfe")
    with pytest.raises(InputError, match=r"not UTF-8 text \(byte 0\); expected a CSV file"):
        load_spool_log(tmp_path / "bin.csv")
    big = _write(tmp_path, "big.csv", "t,boom\n" + "".join(f"{i},0\n" for i in range(40)))
    monkeypatch.setattr(joystick, "MAX_SPOOL_LOG_BYTES", 100)
    with pytest.raises(
        InputError, match=r"big.csv: \d+ bytes; a spool log file must be at most 100"
    ):
        load_spool_log(big)
    with pytest.raises(
        InputError, match=r"must be a path to a .toml or .csv file, a dict or a Spool"
    ):
        load_spool_log(3.5)


def test_direct_construction_is_checked_and_frozen():
    with pytest.raises(InputError, match=r"`functions` = \('arm', 'boom'\) must name distinct"):
        SpoolLog(t=[0.0, 1.0], spool=[[0, 0], [0, 0]], functions=("arm", "boom"))
    with pytest.raises(InputError, match=r"`spool` must have shape \(N, n\) = \(2, 1\)"):
        SpoolLog(t=[0.0, 1.0], spool=[[0, 0], [0, 0]], functions=("arm",))
    with pytest.raises(InputError, match=r"`arm\[1\]` = 2.0: a spool position must be a finite"):
        SpoolLog(t=[0.0, 1.0], spool=[[0], [2]], functions=("arm",))
    with pytest.raises(InputError, match=r"`t` must increase strictly"):
        SpoolLog(t=[1.0, 0.5], spool=[[0], [0]], functions=("arm",))
    with pytest.raises(InputError, match=r"`t` must be real numbers"):
        SpoolLog(t=["0", "1"], spool=[[0], [0]], functions=("arm",))
    with pytest.raises(InputError, match=r"`spool` must be real numbers"):
        SpoolLog(t=[0.0, 1.0], spool=[[0], [0, 1]], functions=("arm",))
    with pytest.raises(InputError, match=r"`spool` must be real numbers"):
        SpoolLog(t=[0.0, 1.0], spool=[[True], [False]], functions=("arm",))
    log = load_spool_log(SMALL)
    with pytest.raises(ValueError, match="read-only"):
        log.spool[0, 0] = 0.5
    with pytest.raises(
        InputError, match=r"spool log time `t` must be a finite time \[s\]; got nan"
    ):
        log(float("nan"))
    with pytest.raises(InputError, match="scalar `t` with a batch"):
        log(np.array([0.0, 1.0]), np.zeros((2, 3)))
