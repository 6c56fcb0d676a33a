"""Trajectories and work cycles: profiles, trapezoid timing, sampled cycles (continuity,
derivatives, limits), the seed paper's section IX profile, Cartesian and cylinder segments, cycle
file errors, and the cycle analysis (torques, energy balance, power)."""

import dataclasses
import math
import re

import numpy as np
import pytest
from scipy.integrate import trapezoid

import backhoe
from backhoe.cycles.analysis import analyze_cycle
from backhoe.cycles.sampling import profile, trapezoid_timing
from backhoe.cycles.spec import cycle_from_dict

CYCLES = [
    ("mini-backhoe", "paper-dig"),
    ("mini-backhoe", "work-cycle"),
    ("mini-backhoe-swing", "work-cycle-swing"),
]
# cycles without constant loads (trench-dig is meant for a soil model) are only sampled here
SAMPLED = [*CYCLES, ("mini-backhoe", "trench-dig")]

# The work cycle's start pose (work-cycle.toml): tip on the ground at about (1.85, -0.60) m.
START_DEG = [22.452, 278.730, 353.818]


@pytest.fixture(scope="module")
def machines():
    return {name: backhoe.load_machine(name) for name in ("mini-backhoe", "mini-backhoe-swing")}


def _cycle(segments, start=START_DEG, **extra):
    return cycle_from_dict(
        {"name": "test", "start_deg": list(start), "segments": segments, **extra}
    )


def _segment_samples(traj, idx):
    """Indices of the samples that belong to segment `idx` (the shared start sample excluded)."""
    return np.flatnonzero(traj.segment == idx)


def _plane_tip(machine, q):
    """Tip (x, y) in the digging plane [m], (N, 2)."""
    T = backhoe.digging_plane(machine, q)
    tip = backhoe.tip_position(machine, q)
    return np.einsum("nji,nj->ni", T[:, :3, :3], tip - T[:, :3, 3])[:, :2]


# --- profiles --------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["cubic", "quintic", "trapezoid"])
def test_profile_end_conditions(kind):
    p, dp, ddp = profile(kind, np.array([0.0, 1.0]))
    np.testing.assert_allclose(p, [0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(dp, [0.0, 0.0], atol=1e-15)
    if kind == "quintic":
        np.testing.assert_allclose(ddp, [0.0, 0.0], atol=1e-12)
    if kind == "cubic":  # the cubic starts and stops with a jump of +-6 in d2p/dtau2
        np.testing.assert_allclose(ddp, [6.0, -6.0], atol=1e-15)


@pytest.mark.parametrize(
    "kind, frac", [("cubic", 0.25), ("quintic", 0.25), ("trapezoid", 0.25), ("trapezoid", 0.5)]
)
def test_profile_derivatives_match_finite_differences(kind, frac):
    h = 1e-6
    tau = np.linspace(0.01, 0.99, 397)
    if kind == "trapezoid":  # stay clear of the kinks of dp at frac and 1 - frac
        tau = tau[(np.abs(tau - frac) > 1e-3) & (np.abs(tau - (1 - frac)) > 1e-3)]
    p, dp, ddp = profile(kind, tau, accel_fraction=frac)
    pp, dpp, _ = profile(kind, tau + h, accel_fraction=frac)
    pm, dpm, _ = profile(kind, tau - h, accel_fraction=frac)
    np.testing.assert_allclose((pp - pm) / (2 * h), dp, atol=1e-7)
    np.testing.assert_allclose((dpp - dpm) / (2 * h), ddp, atol=1e-6)


@pytest.mark.parametrize("frac", [0.1, 0.25, 0.4, 0.5])
def test_trapezoid_cruise_rate_and_area(frac):
    tau = np.linspace(0.0, 1.0, 200001)
    p, dp, ddp = profile("trapezoid", tau, accel_fraction=frac)
    cruise = (tau > frac + 1e-9) & (tau < 1 - frac - 1e-9)
    v = 1.0 / (1.0 - frac)  # the cruise rate that makes the area under dp equal to 1
    if cruise.any():
        np.testing.assert_allclose(dp[cruise], v, rtol=1e-14)
        np.testing.assert_allclose(ddp[cruise], 0.0, atol=0)
    assert dp.max() == pytest.approx(v, rel=1e-12)
    np.testing.assert_allclose(np.abs(ddp[(tau < frac) | (tau > 1 - frac)]), v / frac, rtol=1e-14)
    assert trapezoid(dp, tau) == pytest.approx(1.0, abs=1e-9)  # area = total displacement
    assert profile("trapezoid", frac, accel_fraction=frac)[0] == pytest.approx(
        0.5 * v * frac, rel=1e-14
    )


def test_profile_rejects_bad_input():
    with pytest.raises(backhoe.BackhoeError, match="profile"):
        profile("linear", 0.5)
    with pytest.raises(backhoe.BackhoeError, match="accel_fraction"):
        profile("trapezoid", 0.5, accel_fraction=0.6)


# --- trapezoid timing ------------------------------------------------------------------------


def _peaks(distance, T, frac):
    """Sampled max |rate| and |acceleration| of a trapezoid over `distance` in time T."""
    tau = np.linspace(0.0, 1.0, 20001)
    _, dp, ddp = profile("trapezoid", tau, accel_fraction=frac)
    return np.abs(distance * dp / T).max(), np.abs(distance * ddp / T**2).max()


@pytest.mark.parametrize(
    "distance, vmax, amax, triangle",
    [
        (2.0, 0.5, 1.0, False),  # cruise phase: 4 s at 0.5 plus 0.5 s ramps
        (-1.5, 0.8, 0.8, False),  # negative distance: same timing as +1.5 (> 0.8^2 / 0.8)
        (0.1, 0.5, 1.0, True),  # 0.1 < vmax^2 / amax = 0.25: never reaches the rate limit
        (0.25, 0.5, 1.0, True),  # exactly vmax^2 / amax: the triangle just touches the limit
    ],
)
def test_trapezoid_timing_respects_limits_and_is_fastest(distance, vmax, amax, triangle):
    T, frac = trapezoid_timing(distance, vmax, amax)
    v_peak, a_peak = _peaks(distance, T, frac)
    assert v_peak <= vmax * (1 + 1e-12)
    assert a_peak <= amax * (1 + 1e-12)
    # it is bang-coast-bang, which is time-optimal: the acceleration limit is used, and the rate
    # limit too unless it is a triangle
    assert a_peak == pytest.approx(amax, rel=1e-12)
    d = abs(distance)
    if triangle:
        assert frac == 0.5
        assert T == pytest.approx(2 * math.sqrt(d / amax), rel=1e-14)
        assert v_peak == pytest.approx(math.sqrt(d * amax), rel=1e-4)
    else:
        assert frac < 0.5
        assert v_peak == pytest.approx(vmax, rel=1e-12)
    # no trapezoid over the same distance in 0.5 % less time stays within both limits
    T_short = 0.995 * T
    fr = np.linspace(1e-3, 0.5, 5000)
    rate = d / (T_short * (1 - fr))  # the trapezoid's peak rate
    acc = d / (T_short**2 * fr * (1 - fr))  # its acceleration
    assert not np.any((rate <= vmax) & (acc <= amax))


def test_trapezoid_timing_edge_cases():
    assert trapezoid_timing(0.0, 1.0, 1.0) == (0.0, 0.5)
    with pytest.raises(backhoe.BackhoeError, match="positive"):
        trapezoid_timing(1.0, 0.0, 1.0)
    with pytest.raises(backhoe.BackhoeError, match="positive"):
        trapezoid_timing(1.0, 1.0, -2.0)


# --- sampled cycles --------------------------------------------------------------------------


@pytest.mark.parametrize("machine_name, cycle", SAMPLED)
def test_sampled_cycle_is_continuous_and_at_rest_between_segments(machines, machine_name, cycle):
    m = machines[machine_name]
    tr = backhoe.sample_cycle(m, cycle, dt=0.01)
    assert np.all(np.diff(tr.t) > 0)
    assert len(tr.segment_names) == len(backhoe.load_cycle(cycle).segments)
    np.testing.assert_allclose(tr.qd[0], 0.0, atol=1e-12)
    for idx in range(len(tr.segment_names)):
        last = _segment_samples(tr, idx)[-1]
        # each segment ends at rest
        np.testing.assert_allclose(tr.qd[last], 0.0, atol=1e-9, err_msg=tr.segment_names[idx])
        if last + 1 < tr.t.size:
            # the next segment starts from the last pose: at rest there, the first step can move
            # the joints by about half the acceleration times the step squared (5 % for the
            # change of the acceleration over the step), far less than a step at speed
            h = tr.t[last + 1] - tr.t[last]
            acc = np.abs(tr.qdd[last : last + 2]).max(axis=0)
            jump = np.abs(tr.q[last + 1] - tr.q[last])
            assert np.all(jump <= 0.5 * acc * h**2 * 1.05 + 1e-12), tr.segment_names[idx]


@pytest.mark.parametrize("machine_name, cycle", SAMPLED)
@pytest.mark.parametrize("dt", [0.01, 0.004])
def test_sampled_rates_and_accelerations_match_finite_differences(
    machines, machine_name, cycle, dt
):
    """Central differences over each segment's interior samples (uniform step h <= dt).

    The error bounds are local: for qd, 0.5 h |step of qdd| (h^2 |jerk| / 6 where the motion is
    smooth, at most h |jump of qdd| / 4 next to a jump such as a trapezoid's corners); for qdd,
    |second difference of qdd| (h^2 |q''''| / 6 where smooth, half a jump next to one)."""
    m = machines[machine_name]
    tr = backhoe.sample_cycle(m, cycle, dt=dt)
    for idx, name in enumerate(tr.segment_names):
        sel = _segment_samples(tr, idx)
        t, q, qd, qdd = tr.t[sel], tr.q[sel], tr.qd[sel], tr.qdd[sel]
        h = np.diff(t)
        np.testing.assert_allclose(h, h[0], rtol=1e-9)
        h = h[0]
        assert h <= dt * (1 + 1e-12)
        scale_v = np.abs(qd).max() + 1e-3
        scale_a = np.abs(qdd).max() + 1e-3
        fd_v = (q[2:] - q[:-2]) / (2 * h)
        fd_a = (qd[2:] - qd[:-2]) / (2 * h)
        step = np.abs(np.diff(qdd, axis=0))
        bound_v = 0.5 * h * np.maximum(step[:-1], step[1:]) + 1e-9 * scale_v
        bound_a = np.abs(qdd[2:] - 2 * qdd[1:-1] + qdd[:-2]) + 1e-9 * scale_a
        err_v = np.abs(fd_v - qd[1:-1])
        err_a = np.abs(fd_a - qdd[1:-1])
        assert np.all(err_v <= bound_v), (name, err_v.max(), (err_v - bound_v).max())
        assert np.all(err_a <= bound_a), (name, err_a.max(), (err_a - bound_a).max())
        # and, against the scale of the motion, the errors are small: O(h) at most
        assert err_v.max() <= 2 * h * scale_a, name


@pytest.mark.parametrize("machine_name, cycle", SAMPLED)
def test_every_sample_within_joint_limits(machines, machine_name, cycle):
    m = machines[machine_name]
    tr = backhoe.sample_cycle(m, cycle, dt=0.01)
    lim = backhoe.joint_limits(m)
    assert np.all(tr.q >= lim[:, 0]) and np.all(tr.q <= lim[:, 1])
    if m.hydraulics is not None:
        s = backhoe.cylinder_lengths(m, tr.q)
        lo = np.array([c.length_min for c in m.hydraulics.cylinders])
        hi = np.array([c.length_max for c in m.hydraulics.cylinders])
        assert np.all(s >= lo - 1e-12) and np.all(s <= hi + 1e-12)


def test_work_cycles_structure(machines):
    """The built-in work cycles: segment names, total time, the drag's load, the swing."""
    tr = backhoe.sample_cycle(machines["mini-backhoe"], "work-cycle")
    assert tr.segment_names == ("penetrate", "drag", "curl", "lift", "dump", "return")
    assert 15.0 <= tr.t[-1] <= 20.0
    np.testing.assert_allclose(tr.q[-1], np.radians(START_DEG), atol=1e-12)  # back to start
    drag = tr.loads[tr.segment_names.index("drag")]
    assert drag.force == 3000.0 and drag.digging_angle == pytest.approx(math.pi)
    m4 = machines["mini-backhoe-swing"]
    tr4 = backhoe.sample_cycle(m4, "work-cycle-swing")
    assert tr4.segment_names == ("penetrate", "drag", "curl", "lift", "swing", "dump", "return")
    assert 15.0 <= tr4.t[-1] <= 20.0
    sw = _segment_samples(tr4, tr4.segment_names.index("swing"))
    assert math.degrees(tr4.q[sw[-1], 0] - tr4.q[sw[0] - 1, 0]) == pytest.approx(90.0)
    assert 2.5 <= tr4.t[sw[-1]] - tr4.t[sw[0] - 1] <= 3.5
    # the swing's trapezoid stays within its limits (45 deg/s, 45 deg/s^2)
    assert np.degrees(np.abs(tr4.qd[sw, 0])).max() <= 45.0 * (1 + 1e-12)
    assert np.degrees(np.abs(tr4.qdd[sw, 0])).max() <= 45.0 * (1 + 1e-12)
    # during the dig the tip is at or below the ground line (y = -0.60 m), and above it later
    tip = _plane_tip(m4, tr4.q)
    dig = np.isin(tr4.segment, [0, 1])
    assert np.all(tip[dig, 1] <= -0.6 + 1e-3)
    later = np.isin(tr4.segment, [3, 4, 5])
    assert np.all(tip[later, 1] > -0.6)


# --- the seed paper's profile (section IX, Table I) ------------------------------------------


def test_paper_profile_reproduces_table_I_boom_and_arm(mini):
    tr = backhoe.sample_cycle(mini, "paper-dig", dt=0.01)

    def at(t):
        i = int(np.argmin(np.abs(tr.t - t)))
        assert abs(tr.t[i] - t) < 1e-9
        return i

    i = at(3.97)  # s: boom's time to the breakout pose (section IX)
    assert tr.qd[i, 0] == pytest.approx(0.3156, rel=0.01)  # rad/s: Table I, theta2 dot
    assert tr.qdd[i, 0] == pytest.approx(0.0223, rel=0.05)  # rad/s^2: Table I, theta2 double dot
    i = at(7.54)  # s: arm's time to the breakout pose (section IX)
    assert tr.qd[i, 1] == pytest.approx(0.2402, rel=0.01)  # rad/s: Table I, theta3 dot
    assert tr.qdd[i, 1] == pytest.approx(-0.0552, rel=0.05)  # rad/s^2: Table I, theta3 double dot
    # the moves: 117.64, 120.46, 157.52 deg in 9.5, 10.3, 8.48 s (section IX)
    np.testing.assert_allclose(np.degrees(tr.q[-1] - tr.q[0]), [117.64, 120.46, 157.52], rtol=1e-12)


# --- Cartesian and cylinder segments ---------------------------------------------------------


def _start_tip(machine, start_deg):
    q0 = np.radians(start_deg)
    return _plane_tip(machine, q0[None])[0], float(backhoe.bucket_angle(machine, q0))


def _wrap(x):
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi


@pytest.mark.parametrize("machine_name", ["mini-backhoe", "mini-backhoe-swing"])
def test_cartesian_line_keeps_tip_on_line(machines, machine_name):
    m = machines[machine_name]
    start = START_DEG if m.n == 3 else [30.0, *START_DEG]
    p0, phi0 = _start_tip(m, start)
    p1 = np.array([1.45, -0.85])
    seg = dict(
        name="cut",
        kind="cartesian",
        path="line",
        target_tip=p1.tolist(),
        bucket_angle_deg=-95.0,
        profile="quintic",
        duration=2.0,
    )
    tr = backhoe.sample_cycle(m, _cycle([seg], start=start), dt=0.01)
    P = _plane_tip(m, tr.q)
    d = (p1 - p0) / np.linalg.norm(p1 - p0)
    dist = np.abs((P - p0) @ np.array([-d[1], d[0]]))
    assert dist.max() < 1e-9
    u = profile("quintic", tr.t / 2.0)[0]
    np.testing.assert_allclose(P, p0 + u[:, None] * (p1 - p0), atol=1e-9)
    phi1 = phi0 + _wrap(math.radians(-95.0) - phi0)
    phi = backhoe.bucket_angle(m, tr.q)
    assert np.abs(_wrap(phi - (phi0 + u * (phi1 - phi0)))).max() < 1e-9
    if m.n == 4:
        np.testing.assert_allclose(tr.q[:, 0], math.radians(30.0), atol=1e-12)  # swing held


def test_cartesian_arc_keeps_tip_on_circle(mini):
    p0, phi0 = _start_tip(mini, START_DEG)
    c = p0 + np.array([-0.4, 0.0])
    r = np.linalg.norm(p0 - c)
    a1 = math.radians(-50.0)  # 50 deg clockwise about c: down and toward the machine
    p1 = c + r * np.array([math.cos(a1), math.sin(a1)])
    seg = dict(
        name="scoop",
        kind="cartesian",
        path="arc",
        arc_center=c.tolist(),
        target_tip=p1.tolist(),
        bucket_angle_deg=-100.0,
        profile="trapezoid",
        accel_fraction=0.3,
        duration=2.5,
    )
    tr = backhoe.sample_cycle(mini, _cycle([seg]), dt=0.01)
    P = _plane_tip(mini, tr.q)
    assert np.abs(np.linalg.norm(P - c, axis=1) - r).max() < 1e-9
    u = profile("trapezoid", tr.t / 2.5, accel_fraction=0.3)[0]
    ang = np.arctan2(P[:, 1] - c[1], P[:, 0] - c[0])
    np.testing.assert_allclose(_wrap(ang - u * a1), 0.0, atol=1e-9)  # a0 = 0: p0 is at +x of c
    phi1 = phi0 + _wrap(math.radians(-100.0) - phi0)
    phi = backhoe.bucket_angle(mini, tr.q)
    assert np.abs(_wrap(phi - (phi0 + u * (phi1 - phi0)))).max() < 1e-9
    np.testing.assert_allclose(P[-1], p1, atol=1e-9)


def test_work_cycle_curl_has_constant_cylinder_speed(mini):
    tr = backhoe.sample_cycle(mini, "work-cycle", dt=0.01)
    idx = tr.segment_names.index("curl")
    sel = _segment_samples(tr, idx)
    t = tr.t[sel] - tr.t[sel[0] - 1]
    v = backhoe.cylinder_rates(mini, tr.q[sel], tr.qd[sel])
    s0 = backhoe.cylinder_lengths(mini, tr.q[sel[0] - 1])
    # work-cycle.toml: bucket cylinder to 0.725 m at 0.06 m/s, 0.2 m/s^2
    T, frac = trapezoid_timing(0.725 - s0[2], 0.06, 0.2)
    cruise = (t > frac * T + 1e-9) & (t < (1 - frac) * T - 1e-9)
    assert cruise.sum() > 100
    np.testing.assert_allclose(v[cruise, 2], 0.06, rtol=1e-9)
    np.testing.assert_allclose(v[:, :2], 0.0, atol=1e-9)  # boom and arm held
    assert np.abs(v[:, 2]).max() <= 0.06 * (1 + 1e-9)


def test_cylinder_segment_with_duration_has_constant_speeds(mini):
    s0 = backhoe.cylinder_lengths(mini, np.radians(START_DEG))
    target = s0 + np.array([0.05, 0.03, -0.02])
    seg = dict(
        name="move",
        kind="cylinder",
        target_length=target.tolist(),
        profile="trapezoid",
        accel_fraction=0.25,
        duration=2.0,
    )
    tr = backhoe.sample_cycle(mini, _cycle([seg]), dt=0.01)
    v = backhoe.cylinder_rates(mini, tr.q, tr.qd)
    a = backhoe.cylinder_accelerations(mini, tr.q, tr.qd, tr.qdd)
    cruise = (tr.t > 0.5 + 1e-9) & (tr.t < 1.5 - 1e-9)
    np.testing.assert_allclose(v[cruise], np.broadcast_to((target - s0) / 1.5, v[cruise].shape))
    np.testing.assert_allclose(a[cruise], 0.0, atol=1e-9)
    np.testing.assert_allclose(backhoe.cylinder_lengths(mini, tr.q[-1]), target, atol=1e-12)


# --- errors ----------------------------------------------------------------------------------


def _one_line(err):
    msg = str(err.value)
    assert "\n" not in msg and msg
    return msg


def test_joint_target_beyond_range_names_segment_time_joint_and_limits(mini):
    seg = dict(name="over-crowd", kind="joint", target_deg=[20.0, 320.0, 350.0], duration=1.0)
    with pytest.raises(backhoe.BackhoeError) as err:
        backhoe.sample_cycle(mini, _cycle([seg]))
    msg = _one_line(err)
    lim = np.degrees(backhoe.joint_limits(mini)[1])
    assert "segment 'over-crowd'" in msg
    assert "t = " in msg and " s" in msg
    assert "arm" in msg
    assert f"{lim[0]:.3f}" in msg and f"{lim[1]:.3f}" in msg


def test_joint_target_inside_file_limits_but_beyond_stroke(mini):
    # 312 deg is inside the file's arm limits [180, 315] but beyond the arm cylinder's stroke
    seg = dict(name="long", kind="joint", target_deg=[20.0, 312.0, 350.0], duration=1.0)
    with pytest.raises(backhoe.BackhoeError, match=r"segment 'long' at t = .*arm.*stroke"):
        backhoe.sample_cycle(mini, _cycle([seg]))


def test_start_outside_limits(mini):
    seg = dict(name="a", kind="joint", target_deg=START_DEG, duration=1.0)
    with pytest.raises(backhoe.BackhoeError, match="'start'.*bucket"):
        backhoe.sample_cycle(mini, _cycle([seg], start=[22.0, 278.0, 218.0]))


GOOD_SEGMENT = """
[[segments]]
name = "a"
kind = "joint"
target_deg = [20.0, 290.0, 350.0]
duration = 1.0
"""


@pytest.mark.parametrize(
    "text, pattern",
    [
        ('name = "x"\n' + GOOD_SEGMENT, r"`start_deg` is missing"),  # missing field
        (
            'name = "x"\nstart_deg = [22.452, 278.73, 353.818]\n'
            '[[segments]]\nname = "a"\nkind = "joint"\nduration = 1.0\n',
            r"segment 'a' \(joint\) needs `target_deg`",
        ),  # missing field for the kind
        (
            'name = "x"\nstart_deg = [22.452, 278.73, 353.818]\n' + GOOD_SEGMENT + "speed = 2.0\n",
            r"`segments\[0\]\.speed` is not a known field",
        ),  # unknown field
        (
            'name = "x"\nspeed = 1\nstart_deg = [22.452, 278.73, 353.818]\n' + GOOD_SEGMENT,
            r"`speed` is not a known field",
        ),
        (
            'name = "x"\nstart_deg = [22.452, 278.73, 353.818]\n'
            '[[segments]]\nname = "a"\nkind = "joint"\ntarget_deg = [20.0, 290.0]\nduration = 1.0\n',
            r"segment 'a': `target_deg` needs 3 values; got 2",
        ),  # wrong number of values
        (
            'name = "x"\nstart_deg = [0.0, 22.452, 278.73, 353.818]\n' + GOOD_SEGMENT,
            r"starts from 4 joint angles.*has 3",
        ),
        (
            'name = "x"\nstart_deg = [22.452, 278.73, 353.818]\n'
            '[[segments]]\nname = "c"\nkind = "cylinder"\ntarget_length = [0.9, 0.4]\nduration = 1.0\n',
            r"segment 'c': `target_length` needs 3 values",
        ),
        (
            'name = "x"\nstart_deg = [22.452, 278.73, 353.818]\n'
            '[[segments]]\nname = "p"\nkind = "cartesian"\npath = "line"\n'
            "target_tip = [1.5, -0.8, 0.0]\nbucket_angle_deg = -90.0\nduration = 1.0\n",
            r"segment 'p': `target_tip` needs \(x, y\)",
        ),
        (
            'name = "x"\nstart_deg = [22.452, 278.73, 353.818]\n'
            '[[segments]]\nname = "far"\nkind = "cartesian"\npath = "line"\n'
            "target_tip = [4.0, 0.0]\nbucket_angle_deg = -60.0\nduration = 1.0\n",
            r"segment 'far' at t = [0-9.]+ s \(tip \[.*\] m\): .*(out of reach|outside)",
        ),  # unreachable Cartesian target
        (
            'name = "x"\nstart_deg = [22.452, 278.73, 353.818]\n'
            '[[segments]]\nname = "a"\nkind = "joint"\ntarget_deg = [20.0, 290.0, 350.0]\n',
            r"segment 'a' needs `duration` \[s\] or `rate_limit_deg_s` and `accel_limit_deg_s2`",
        ),
        (
            'name = "x"\nstart_deg = [22.452, 278.73, 353.818]\n'
            '[[segments]]\nname = "a"\nkind = "joint"\ntarget_deg = [20.0, 290.0, 350.0]\n'
            "rate_limit_deg_s = 10.0\naccel_limit_deg_s2 = 20.0\n",
            r'set profile = "trapezoid"',
        ),
        ('name = "x"\nstart_deg = [1.0, 2.0, 3.0\n', r"not valid TOML"),
    ],
)
def test_bad_cycle_files_give_one_line_errors(mini, tmp_path, text, pattern):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(backhoe.BackhoeError) as err:
        backhoe.sample_cycle(mini, path)
    msg = _one_line(err)
    assert re.search(pattern, msg), msg


def test_joint_duration_list_of_wrong_length(mini):
    seg = dict(name="a", kind="joint", target_deg=[20.0, 290.0, 350.0], duration=[1.0, 2.0])
    with pytest.raises(backhoe.BackhoeError, match="`duration` needs 1 or 3 values"):
        backhoe.sample_cycle(mini, _cycle([seg]))


def test_arc_center_of_wrong_length(mini):
    seg = dict(
        name="arc",
        kind="cartesian",
        path="arc",
        arc_center=[1.45, -0.6, 0.0],
        target_tip=[1.7, -0.9],
        bucket_angle_deg=-100.0,
        duration=1.0,
    )
    with pytest.raises(backhoe.BackhoeError, match="arc_center"):
        backhoe.sample_cycle(mini, _cycle([seg]))


def test_unknown_cycle_name():
    with pytest.raises(backhoe.BackhoeError, match="neither a built-in cycle"):
        backhoe.load_cycle("no-such-cycle")


def test_builtin_cycle_names():
    assert {"paper-dig", "work-cycle", "work-cycle-swing", "trench-dig"} <= set(
        backhoe.cycle_names()
    )


# --- cycle analysis --------------------------------------------------------------------------


@pytest.mark.parametrize("machine_name, cycle", CYCLES)
def test_cycle_torques_equal_inverse_dynamics_with_segment_loads(machines, machine_name, cycle):
    m = machines[machine_name]
    res = backhoe.analyze_cycle(m, cycle, dt=0.01)
    tr = res.trajectory
    expected = np.empty_like(tr.q)
    for idx, load in enumerate(tr.loads):
        sel = tr.segment == idx
        expected[sel] = backhoe.inverse_dynamics(m, tr.q[sel], tr.qd[sel], tr.qdd[sel], load=load)
    scale = np.abs(expected).max()
    np.testing.assert_allclose(res.terms.tau, expected, rtol=1e-10, atol=1e-10 * scale)
    parts = res.terms.inertia + res.terms.coriolis + res.terms.gravity + res.terms.load
    np.testing.assert_allclose(parts, res.terms.tau, rtol=1e-10, atol=1e-10 * scale)
    assert any(load is not None for load in tr.loads)


def _energy_residual(res):
    e = res.energy
    return e["actuator_work"] - e["kinetic"] - e["potential"] - e["soil_work"]


@pytest.mark.parametrize("machine_name, cycle", CYCLES)
def test_energy_balance(machines, machine_name, cycle):
    """actuator work = delta kinetic + delta potential + work against the soil."""
    m = machines[machine_name]
    errors = []
    for dt in (0.02, 0.01, 0.005):
        res = backhoe.analyze_cycle(m, cycle, dt=dt)
        w = res.energy["actuator_work"][-1]
        err = abs(_energy_residual(res)[-1]) / abs(w)
        errors.append(err)
        if dt == 0.01:
            assert err < 1e-3
            # and at every instant, against the total |work| done so far
            absw = trapezoid(np.abs(res.joint_power), res.t)
            assert np.abs(_energy_residual(res)).max() / absw < 1e-3
            assert res.energy["soil_work"][-1] > 0  # the soil takes energy
    assert errors[1] < errors[0] and errors[2] < errors[1]  # converges as dt shrinks
    assert errors[2] < 0.6 * errors[0]


def test_work_cycle_soil_work_is_force_times_path(mini):
    """Constant loads along straight paths: the soil takes F . displacement in each segment."""
    res = backhoe.analyze_cycle(mini, "work-cycle", dt=0.01)
    # penetrate: 2000 N along the path (1.85, -0.60) -> (1.80, -0.90); drag: 3000 N at 15 deg
    # to the 0.60 m path
    expected = 2000.0 * math.hypot(0.05, 0.30) * math.cos(
        math.atan2(-0.30, -0.05) - math.radians(-99.46)
    ) + 3000.0 * 0.60 * math.cos(math.radians(15.0))
    assert res.energy["soil_work"][-1] == pytest.approx(expected, rel=2e-4)


@pytest.mark.parametrize("cycle", ["paper-dig", "work-cycle"])
def test_joint_power_equals_cylinder_power(mini, cycle):
    res = backhoe.analyze_cycle(mini, cycle, dt=0.01)
    cyl_power = res.cylinders.power.sum(axis=1)
    scale = np.abs(res.joint_power).max()
    np.testing.assert_allclose(cyl_power, res.joint_power, rtol=1e-9, atol=1e-9 * scale)
    f_v = (res.cylinders.force * res.cylinders.velocity).sum(axis=1)
    np.testing.assert_allclose(f_v, res.joint_power, rtol=1e-9, atol=1e-9 * scale)


def test_joint_power_with_swing_is_cylinders_plus_swing(swing):
    res = backhoe.analyze_cycle(swing, "work-cycle-swing", dt=0.01)
    tr = res.trajectory
    total = res.cylinders.power.sum(axis=1) + res.terms.tau[:, 0] * tr.qd[:, 0]
    scale = np.abs(res.joint_power).max()
    np.testing.assert_allclose(total, res.joint_power, rtol=1e-9, atol=1e-9 * scale)


def test_cylinder_target_beyond_stroke_names_segment_cylinder_and_stroke(mini):
    s0 = backhoe.cylinder_lengths(mini, np.radians(START_DEG))
    seg = dict(name="over-curl", kind="cylinder", target_length=[*s0[:2], 0.80], duration=1.0)
    with pytest.raises(backhoe.BackhoeError) as err:
        backhoe.sample_cycle(mini, _cycle([seg]))
    msg = _one_line(err)
    # (the message gives the sample's row, not its time as the joint-limit message does)
    assert "segment 'over-curl'" in msg and "bucket" in msg and "0.553" in msg and "0.748" in msg


def test_energy_balance_holds_under_the_paper_conventions(mini):
    """With gravity's sign flipped (paper conventions) the potential flips too (a machine
    without hydraulics: the paper's torques are not turned into cylinder forces)."""
    plain = dataclasses.replace(mini, hydraulics=None)
    r = analyze_cycle(plain, "paper-dig", dt=0.01, conventions="paper")
    e = {k: v[-1] for k, v in r.energy.items()}
    lhs = e["actuator_work"]
    rhs = e["kinetic"] + e["potential"] + e["soil_work"]
    assert abs(lhs - rhs) <= 1e-3 * abs(lhs)


def test_paper_conventions_are_refused_before_any_cylinder_force(mini):
    """The paper's torque signs (gravity flipped, eq. (14) load) are no cylinder loads."""
    with pytest.raises(backhoe.BackhoeError) as err:
        analyze_cycle(mini, "paper-dig", dt=0.1, conventions="paper")
    msg = _one_line(err)
    assert "'paper'" in msg and "cylinder forces" in msg and "'physical'" in msg


def test_hydraulic_power_is_driving_power(mini):
    """Supplied pressure times supply flow: f v for a driving cylinder, zero for an overrunning one."""
    r = analyze_cycle(mini, "work-cycle", dt=0.02)
    fv = r.cylinders.force * r.cylinders.velocity
    np.testing.assert_allclose(
        r.hydraulic_power, np.sum(np.maximum(fv, 0.0), axis=1), rtol=1e-9, atol=1e-9
    )


def test_cycle_for_another_machine_is_refused(swing):
    with pytest.raises(backhoe.BackhoeError, match="is for a 3-DOF machine"):
        backhoe.sample_cycle(swing, "paper-dig")
