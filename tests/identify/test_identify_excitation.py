"""Excitation design: the Fourier cycle segment, design_excitation and `backhoe excite`."""

import math

import numpy as np
import pytest
from helpers import run_cli

import backhoe
from backhoe.cycles import cycle_from_dict, fourier_series, load_cycle, sample_cycle
from backhoe.errors import InputError
from backhoe.identify.base import base_parameters
from backhoe.identify.excitation import (
    PUMP_SHARE,
    RAMP_TIME,
    design_excitation,
    excitation_limits,
)
from backhoe.identify.regressor import regressor

START = [22.452, 278.730, 353.818]  # deg: work-cycle's start pose (its file), inside the limits
# a hand-written series: sum_k a_k = 0 and sum_k k b_k = 0 per joint [deg/s]
A_DEG = [[5.0, -5.0], [3.0, -3.0], [4.0, -4.0]]
B_DEG = [[2.0, -1.0], [2.0, -1.0], [-2.0, 1.0]]


def fourier_cycle(a=A_DEG, b=B_DEG, **extra):
    seg = dict(name="ex", kind="fourier", base_frequency_hz=0.2, periods=2,
               fourier_a_deg_s=a, fourier_b_deg_s=b, **extra)  # fmt: skip
    return dict(name="f", start_deg=START, segments=[seg])


@pytest.fixture(scope="module")
def machine():
    return backhoe.load_machine("mini-backhoe")


@pytest.fixture(scope="module")
def design(machine):
    # small for CI time: 3 harmonics, 30 samples, 2 starts
    return design_excitation(
        machine, harmonics=3, samples=30, starts=2, max_iterations=60, seed=3, periods=2
    )


# --- the Fourier segment --------------------------------------------------------------------


def test_fourier_rates_are_the_derivatives_of_the_angles():
    # central differences of the analytic q: error h^2 / 6 q''' ~ 1e-10 at h = 1e-5 s
    t = np.linspace(0.0, 10.0, 101)
    h = 1e-5
    q0, a, b = np.radians(START), np.radians(A_DEG), np.radians(B_DEG)
    q, qd, qdd = fourier_series(q0, a, b, 0.2, t)
    qp, qdp, _ = fourier_series(q0, a, b, 0.2, t + h)
    qm, qdm, _ = fourier_series(q0, a, b, 0.2, t - h)
    np.testing.assert_allclose((qp - qm) / (2 * h), qd, atol=1e-8)
    np.testing.assert_allclose((qdp - qdm) / (2 * h), qdd, atol=1e-8)


def test_fourier_segment_starts_and_ends_at_rest_and_joins_the_next(machine):
    data = fourier_cycle()
    data["segments"].append(dict(name="j", kind="joint", target_deg=[20, 270, 350], duration=2.0))
    tr = sample_cycle(machine, cycle_from_dict(data), dt=0.01)
    end = np.flatnonzero(tr.segment == 0)[-1]  # 2 periods of 0.2 Hz: t = 10 s
    assert tr.t[end] == pytest.approx(10.0)
    for i in (0, end):
        np.testing.assert_allclose(tr.q[i], np.radians(START), atol=1e-12)
        np.testing.assert_allclose(tr.qd[i], 0.0, atol=1e-12)
        np.testing.assert_allclose(tr.qdd[i], 0.0, atol=1e-12)
    np.testing.assert_allclose(tr.q[-1], np.radians([20, 270, 350]), atol=1e-12)
    # the series moves: largest excursion of joint 1 = |a| / w + ... > 1 deg
    assert np.degrees(np.ptp(tr.q[: end + 1], axis=0)).min() > 1.0


def test_fourier_segment_counts_in_the_duration_bound(machine):
    # simulate's size check bounds the duration before sampling: 2 periods of 0.2 Hz = 10 s
    from backhoe.sim.setup import cycle_duration_bound

    data = fourier_cycle()
    assert cycle_duration_bound(machine, cycle_from_dict(data)) == pytest.approx(10.0)
    data["segments"][0]["periods"] = 10**9
    with pytest.raises(InputError, match="samples; the limit is"):  # refused before sampling
        backhoe.simulate(machine, cycle_from_dict(data), dt=1e-3)


@pytest.mark.parametrize(
    "change, words",
    [
        (dict(a=[[5.0, -4.0], [3.0, -3.0], [4.0, -4.0]]), "sum_k a_k = 0"),
        (dict(b=[[2.0, 1.0], [2.0, -1.0], [-2.0, 1.0]]), "sum_k k b_k = 0"),
        (dict(b=[[2.0, -1.0], [2.0, -1.0], [-2.0, 1.0, 0.0]]), "same, non-zero number"),
        (dict(duration=3.0), "takes no `duration`"),
    ],
)
def test_fourier_segment_bad_input(change, words):
    with pytest.raises(InputError, match=words):
        cycle_from_dict(fourier_cycle(**change))


def test_fourier_segment_needs_its_fields_and_one_row_per_joint(machine):
    data = fourier_cycle()
    del data["segments"][0]["periods"]
    with pytest.raises(InputError, match="periods"):
        cycle_from_dict(data)
    two_rows = fourier_cycle(a=A_DEG[:2], b=B_DEG[:2])
    with pytest.raises(InputError, match="needs 3 rows"):
        sample_cycle(machine, cycle_from_dict(two_rows))


# --- limits -------------------------------------------------------------------------------


def test_default_rate_limit_is_a_third_of_the_pump_flow(machine):
    lim = excitation_limits(machine)
    # a physical law, on a finer grid than the one that set the limits: the cap-side flow
    # A_cap |ds/dt| of each cylinder at its joint's rate limit peaks at PUMP_SHARE of the pump
    q = np.linspace(lim.lower, lim.upper, 2001)
    sd = backhoe.cylinder_rates(machine, q, np.broadcast_to(lim.rate, q.shape))
    area = np.array([c.count * c.cap_area for c in machine.hydraulics.cylinders])
    share = (area * np.abs(sd)).max(0) / machine.circuit.pump.max_flow
    np.testing.assert_allclose(share, PUMP_SHARE, rtol=1e-3)
    np.testing.assert_allclose(lim.acceleration, lim.rate / RAMP_TIME, rtol=1e-15)
    np.testing.assert_allclose(
        lim.upper - lim.lower, np.ptp(backhoe.joint_limits(machine), axis=1) - np.radians(6.0)
    )


def test_limits_bad_input(machine):
    swing = backhoe.load_machine("mini-backhoe-swing")
    with pytest.raises(InputError, match="`rate_limit` is needed for joint.*swing"):
        excitation_limits(swing)
    with pytest.raises(InputError, match="`margin_deg` = 80.0 leaves no range"):
        excitation_limits(machine, margin_deg=80.0)
    with pytest.raises(InputError, match="`rate_limit` needs 1 or 3 values"):
        excitation_limits(machine, rate_limit=[0.1, 0.2])
    with pytest.raises(InputError, match="`acceleration_limit` must be positive"):
        excitation_limits(machine, acceleration_limit=-1.0)
    for kw, words in [
        (dict(harmonics=1), "`harmonics` must be an integer >= 2"),
        (dict(periods=0), "`periods` must be an integer >= 1"),
        (dict(base_frequency_hz=-0.1), "`base_frequency_hz` must be a positive"),
        (dict(samples=2), "`samples` must be an integer"),
    ]:
        with pytest.raises(InputError, match=words):
            design_excitation(machine, **kw)


# --- the design -----------------------------------------------------------------------------


def test_design_stays_within_limits_at_a_dense_sampling(machine, design):
    assert design.success and design.within_limits and design.converged
    lim = design.limits
    # 20x denser than the optimiser's 192 constraint samples per period, straight from the series
    T = design.periods / design.base_frequency_hz
    t = np.linspace(0.0, T, 20 * 192 * design.periods + 1)
    q, qd, qdd = fourier_series(design.start, design.a, design.b, design.base_frequency_hz, t)
    hard = backhoe.joint_limits(machine)
    assert np.all(q >= hard[:, 0]) and np.all(q <= hard[:, 1])
    assert np.all(q >= lim.lower - 1e-3) and np.all(q <= lim.upper + 1e-3)  # margin kept
    assert np.all(np.abs(qd) <= lim.rate) and np.all(np.abs(qdd) <= lim.acceleration)
    # starts and ends at rest at its start pose
    for i in (0, -1):
        np.testing.assert_allclose(q[i], design.start, atol=1e-12)
        np.testing.assert_allclose(qd[i], 0.0, atol=1e-12)
        np.testing.assert_allclose(qdd[i], 0.0, atol=1e-12)
    # pressures stay within relief and the pump can feed it (pump_demand, analyze_cycle)
    assert design.pressure_ratio < 1.0 and design.pump_flow_share <= 1.0


def test_design_lowers_the_condition_number(machine, design):
    assert design.condition < design.condition_start
    # the multi-sine inside the limits is one of the starts: the best feasible point beats it
    assert design.condition < design.condition_multisine
    # cond recomputed from the sampled cycle, not from the optimiser's linear maps
    samples = 30
    t = np.arange(samples) / (samples * design.base_frequency_hz)
    q, qd, qdd = fourier_series(design.start, design.a, design.b, design.base_frequency_hz, t)
    cols = base_parameters(machine).columns
    Y = regressor(machine, q, qd, qdd)[..., cols].reshape(-1, cols.size)
    assert np.linalg.cond(Y) == pytest.approx(design.condition, rel=1e-9)
    assert math.isfinite(design.condition_naive) and design.condition_naive > 1.0


def test_design_is_deterministic_for_a_seed(machine):
    kw = dict(harmonics=2, samples=20, starts=1, max_iterations=3, seed=7)
    one, two = design_excitation(machine, **kw), design_excitation(machine, **kw)
    np.testing.assert_array_equal(one.a, two.a)
    np.testing.assert_array_equal(one.b, two.b)
    np.testing.assert_array_equal(one.start, two.start)


def test_cycle_file_round_trips(machine, design, tmp_path):
    path = tmp_path / "excite.toml"
    path.write_text(design.cycle_toml(joint_names=machine.joint_names, header="test"))
    cyc = load_cycle(path)
    (seg,) = cyc.segments
    assert seg.kind == "fourier" and seg.periods == design.periods
    # the file's degrees read back bit for bit (repr); radians to the conversion's rounding
    np.testing.assert_array_equal(seg.fourier_a_deg_s, np.degrees(design.a))
    np.testing.assert_array_equal(seg.fourier_b_deg_s, np.degrees(design.b))
    np.testing.assert_allclose(cyc.start, design.start, rtol=1e-15)
    tr = sample_cycle(machine, cyc, dt=0.05)
    q, qd, qdd = fourier_series(design.start, design.a, design.b, design.base_frequency_hz, tr.t)
    np.testing.assert_allclose(tr.q, q, rtol=0, atol=1e-14)
    np.testing.assert_allclose(tr.qdd, qdd, rtol=0, atol=1e-14)


# --- the command --------------------------------------------------------------------------


def test_cli_excite_writes_a_cycle_that_backhoe_cycle_runs(capsys, tmp_path):
    out = tmp_path / "ex.toml"
    code, text, err = run_cli(
        capsys, "excite", "--machine", "mini-backhoe", "--out", str(out), "--harmonics", "2",
        "--samples", "20", "--starts", "1", "--max-iterations", "20", "--json",
    )  # fmt: skip
    import json

    d = json.loads(text)
    assert list(d)[0] == "success"
    # 3: it ran, but the design broke a limit or stalled
    assert code == (0 if d["success"] else 3), err
    assert d["condition"] < d["condition_start"]
    assert [j["joint"] for j in d["joints"]] == ["boom", "arm", "bucket"]
    assert load_cycle(out).segments[0].kind == "fourier"
    code, text, err = run_cli(capsys, "cycle", "--machine", "mini-backhoe", "--cycle", str(out))
    assert code == 0, err
    assert "within relief pressures: yes" in text


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--harmonics", "1"], "`harmonics` must be an integer >= 2"),
        (["--rate-limit", "10", "20"], "`--rate-limit` expects 1 or 3 values"),
        (["--margin", "90"], "leaves no range"),
    ],
)
def test_cli_excite_bad_input(capsys, tmp_path, argv, words):
    code, text, err = run_cli(
        capsys, "excite", "--machine", "mini-backhoe", "--out", str(tmp_path / "x.toml"), *argv
    )
    assert code == 2 and words in err and "Traceback" not in err
    assert not (tmp_path / "x.toml").exists()


def test_cli_excite_swing_needs_a_rate_limit(capsys, tmp_path):
    out = str(tmp_path / "x.toml")
    code, _, err = run_cli(capsys, "excite", "--machine", "mini-backhoe-swing", "--out", out)
    assert code == 2 and "`rate_limit` is needed for joint(s) swing" in err
