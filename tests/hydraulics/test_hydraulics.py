"""Cylinder space: round trips, Jacobians against finite differences, power balance, the
four-bar's closure, validation of the [hydraulics] section, and a force rating by hand."""

import numpy as np
import pytest
from helpers import preset_data, synthetic_hydraulic_machine

import backhoe
from backhoe.hydraulics.geometry import four_bar_joint


@pytest.fixture(scope="module", params=["mini-backhoe", "mini-backhoe-swing"])
def hm(request):
    return synthetic_hydraulic_machine(request.param)


def cross2(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def poses(m, rng, N=200):
    lim = backhoe.joint_limits(m)
    return rng.uniform(lim[:, 0], lim[:, 1], (N, m.n))


def test_round_trip_q_s_q(hm, rng):
    q = poses(hm, rng)
    s = backhoe.cylinder_lengths(hm, q)
    swing = q[:, 0] if hm.n == 4 else None
    back = backhoe.joint_angles_from_cylinders(hm, s, swing=swing)
    np.testing.assert_allclose(back, q, atol=1e-9)


def test_stroke_ends_map_to_joint_limits(hm):
    lim = backhoe.joint_limits(hm)
    k = hm.n - 3
    for c, cyl in enumerate(hm.hydraulics.cylinders):
        q = np.tile(lim[:, 0], (2, 1))
        q[:, k + c] = lim[k + c]
        s = backhoe.cylinder_lengths(hm, q)[:, c]
        # each end of the range is a stroke end or the file's limit
        for end in range(2):
            at_stroke = min(abs(s[end] - cyl.length_min), abs(s[end] - cyl.length_max)) < 1e-9
            at_file = abs(lim[k + c, end] - hm.q_limits[k + c, end]) < 1e-12
            assert at_stroke or at_file


def test_jacobian_against_finite_differences(hm, rng):
    q = poses(hm, rng, 30)
    J = backhoe.cylinder_jacobian(hm, q)
    h = 1e-6
    for j in range(hm.n):
        e = np.zeros(hm.n)
        e[j] = h
        fd = (backhoe.cylinder_lengths(hm, q + e) - backhoe.cylinder_lengths(hm, q - e)) / (2 * h)
        np.testing.assert_allclose(J[:, :, j], fd, atol=1e-8)


def test_accelerations_against_finite_differences(hm, rng):
    q, qd, qdd = poses(hm, rng, 30), rng.normal(size=(30, hm.n)), rng.normal(size=(30, hm.n))
    h = 1e-5

    def sd(t):
        return backhoe.cylinder_rates(hm, q + qd * t + 0.5 * qdd * t * t, qd + qdd * t)

    fd = (sd(h) - sd(-h)) / (2 * h)
    np.testing.assert_allclose(backhoe.cylinder_accelerations(hm, q, qd, qdd), fd, atol=1e-7)


def test_joint_rates_and_accelerations_from_cylinders(hm, rng):
    q, qd, qdd = poses(hm, rng, 50), rng.normal(size=(50, hm.n)), rng.normal(size=(50, hm.n))
    k = hm.n - 3
    sd = backhoe.cylinder_rates(hm, q, qd)
    sdd = backhoe.cylinder_accelerations(hm, q, qd, qdd)
    np.testing.assert_allclose(backhoe.joint_rates_from_cylinders(hm, q, sd), qd[:, k:], rtol=1e-12)
    np.testing.assert_allclose(
        backhoe.joint_accelerations_from_cylinders(hm, q, qd, sdd),
        qdd[:, k:],
        rtol=1e-9,
        atol=1e-12,
    )


def test_power_balance(hm, rng):
    """f . ds/dt = tau . dq/dt for the cylinder-driven joints."""
    q, qd, qdd = poses(hm, rng, 50), rng.normal(size=(50, hm.n)), rng.normal(size=(50, hm.n))
    tau = backhoe.inverse_dynamics(hm, q, qd, qdd)
    st = backhoe.cylinder_state(hm, q, qd, qdd, tau)
    k = hm.n - 3
    np.testing.assert_allclose(
        np.sum(st.force * st.velocity, axis=1), np.sum(tau[:, k:] * qd[:, k:], axis=1), rtol=1e-10
    )
    np.testing.assert_allclose(st.power, st.force * st.velocity)


def test_pressures_flows_and_areas(hm):
    cyl = hm.hydraulics.cylinders
    q = np.tile(backhoe.joint_limits(hm).mean(axis=1), (2, 1))
    J = backhoe.cylinder_jacobian(hm, q)
    k = hm.n - 3
    f = np.array([[1000.0, -2000.0, 3000.0], [-500.0, 700.0, -900.0]])  # chosen cylinder forces [N]
    tau = np.zeros((2, hm.n))
    tau[:, k:] = np.einsum("nck,nc->nk", J[:, :, k:], f)
    qd = np.zeros((2, hm.n))
    qd[:, k:] = [[0.1, -0.2, 0.3], [-0.1, 0.2, -0.3]]
    st = backhoe.cylinder_state(hm, q, qd, np.zeros_like(qd), tau)
    np.testing.assert_allclose(st.force, f, rtol=1e-12)
    for c, cy in enumerate(cyl):
        # piston force balance F = p_A A_A - p_B A_B (Merritt 1967, "Hydraulic Control Systems")
        A_cap = np.pi * cy.bore**2 / 4 * cy.count
        A_rod = np.pi * (cy.bore**2 - cy.rod_diameter**2) / 4 * cy.count
        for r in range(2):
            if f[r, c] > 0:
                assert (
                    st.cap_pressure[r, c] == pytest.approx(f[r, c] / A_cap)
                    and st.rod_pressure[r, c] == 0
                )
            else:
                assert (
                    st.rod_pressure[r, c] == pytest.approx(-f[r, c] / A_rod)
                    and st.cap_pressure[r, c] == 0
                )
            v = st.velocity[r, c]
            assert st.flow[r, c] == pytest.approx(A_cap * v if v > 0 else -A_rod * v)
            p = max(st.cap_pressure[r, c], st.rod_pressure[r, c])
            assert st.pressure_ratio[r, c] == pytest.approx(p / cy.relief_pressure)


def test_four_bar_closes_everywhere(hm, rng):
    q = poses(hm, rng)
    fb = hm.hydraulics.linkage
    K, Kd, _, C = four_bar_joint(hm, q[:, -1] + hm.theta_offset[-1])
    np.testing.assert_allclose(
        np.linalg.norm(K - fb.side_pivot, axis=1), fb.side_length, rtol=1e-12
    )
    np.testing.assert_allclose(np.linalg.norm(K - C, axis=1), fb.connecting_length, rtol=1e-12)
    # the assembly side is the file's everywhere
    side = np.sign(cross2(C - fb.side_pivot, K - fb.side_pivot))
    assert np.all(side == fb.assembly)
    # C is the bucket pin turned with the bucket about the arm's tip
    np.testing.assert_allclose(
        np.linalg.norm(C, axis=1), np.hypot(fb.bucket_pin[0] + hm.a[-1], fb.bucket_pin[1])
    )


def test_lengths_outside_stroke_are_refused(hm):
    s = backhoe.cylinder_lengths(hm, backhoe.joint_limits(hm).mean(axis=1))
    s[1] = hm.hydraulics.cylinders[1].length_max + 0.01
    with pytest.raises(backhoe.BackhoeError, match=r"arm cylinder length .* outside its stroke"):
        backhoe.joint_angles_from_cylinders(hm, s, swing=0.0 if hm.n == 4 else None)


def test_swing_required_for_four_dof():
    m = synthetic_hydraulic_machine("mini-backhoe-swing")
    with pytest.raises(backhoe.InputError, match="`swing`"):
        backhoe.joint_angles_from_cylinders(m, [0.5, 0.9, 0.5])


def test_machine_without_hydraulics(mini_plain):
    with pytest.raises(backhoe.BackhoeError, match=r"no \[hydraulics\] section"):
        backhoe.cylinder_lengths(mini_plain, np.zeros(3))


@pytest.fixture
def mini_plain():
    return backhoe.machine_from_dict(preset_data(hydraulics=None))


def _with(edit):
    data = preset_data(hydraulics="synthetic")
    edit(data["hydraulics"])
    return data


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (
            lambda h: h["arm"].update(rod_diameter=0.07),
            r"`hydraulics\.arm\.rod_diameter` = 0\.07: expected less than the bore",
        ),
        (
            lambda h: h["boom"].update(length_min=1.5, length_max=1.6),
            r"`hydraulics\.boom` stroke \[1\.5, 1\.6\] m excludes every pose",
        ),
        (
            lambda h: h["linkage"].update(side_link_length=0.01, connecting_link_length=0.01),
            r"linkage` cannot assemble",
        ),
        (
            lambda h: h["boom"]["rod_end"].update(body="arm"),
            r"`hydraulics\.boom` joins 'base' and 'arm'",
        ),
        (lambda h: h["bucket"].update(bore=-0.06), r"`hydraulics\.bucket\.bore` = -0\.06"),
        (lambda h: h["boom"].update(count=0), r"`hydraulics\.boom\.count` = 0"),
        (
            lambda h: h["arm"].update(length_min=0.5, length_max=1.14),
            r"moment arm ds/dq changes sign",
        ),
    ],
)
def test_bad_hydraulics_are_named(edit, match):
    with pytest.raises(backhoe.MachineFileError, match=match) as info:
        backhoe.machine_from_dict(_with(edit), source="test.toml")
    assert "\n" not in str(info.value)


def test_iso_bucket_force_by_hand():
    """Recompute one ISO 6015 bucket-cylinder rating from its definition (module docstring)."""
    m = synthetic_hydraulic_machine()
    q = m.state("paper-breakout").q
    r = backhoe.digging_force(m, q, kind="bucket", standard="ISO 6015")
    cyl = m.hydraulics.cylinders[2]
    f = cyl.count * cyl.relief_pressure * np.pi * cyl.bore**2 / 4  # push at relief [N]
    ds = backhoe.cylinder_jacobian(m, q)[2, 2]
    r_lip = m.a[2] - m.hydraulics.tooth_length  # lip radius about the bucket pivot
    F_hyd = f * abs(ds) / r_lip
    assert r.hydraulic_force == pytest.approx(F_hyd, rel=1e-12)
    assert r.radius == pytest.approx(r_lip, rel=1e-12)
    # the holding check: torques about arm and boom joints of F at the lip
    T = backhoe.frame_transforms(m, q)
    pivots = T[1:, :2, 3]  # arm pivot {1}, bucket pivot {2} origins ... and the boom foot {0}
    pivots = np.vstack([[0.0, 0.0], pivots[:2]])
    phi = np.sum(q)
    lip = pivots[2] + r_lip * np.array([np.cos(phi), np.sin(phi)])
    t = np.array([-np.sin(phi), np.cos(phi)]) * np.sign(ds)
    F = F_hyd * t
    tau = [cross2(lip - p, F) for p in pivots]
    J = backhoe.cylinder_jacobian(m, q)
    need = [tau[c] / J[c, c] for c in range(3)]
    caps = [
        (cy.push_capacity if need[c] >= 0 else cy.pull_capacity)
        for c, cy in enumerate(m.hydraulics.cylinders)
    ]
    ratios = np.abs(need) / np.array(caps)
    expected = F_hyd / max(1.0, ratios.max())
    assert r.force == pytest.approx(expected, rel=1e-10)
    assert r.limited_by == (
        "bucket" if ratios.max() <= 1 else ("boom", "arm", "bucket")[int(np.argmax(ratios))]
    )
    assert r.pressure_ratios.max() == pytest.approx(1.0)


def test_sae_rates_at_the_tooth_tips():
    m = synthetic_hydraulic_machine()
    q = m.state("paper-breakout").q
    iso = backhoe.digging_force(m, q, standard="ISO 6015")
    sae = backhoe.digging_force(m, q, standard="SAE J1179")
    assert sae.radius == pytest.approx(m.a[2])
    # same bucket torque over a longer lever
    assert sae.hydraulic_force == pytest.approx(iso.hydraulic_force * iso.radius / sae.radius)


def test_max_rating_is_a_maximum(rng):
    m = synthetic_hydraulic_machine()
    best = backhoe.max_digging_force(m, kind="arm")
    lim = backhoe.joint_limits(m)
    for q in rng.uniform(lim[:, 0], lim[:, 1], (200, 3)):
        assert backhoe.digging_force(m, q, kind="arm").force <= best.force * (1 + 1e-9)


# --- the preset's representative design (docs/hydraulics.md) ---

PAPER_TRAVEL_DEG = {"boom": 117.64, "arm": 120.46, "bucket": 157.52}  # seed paper, section IX
# the section IX motion read as increasing DH angles, ending and starting at Table I's pose
PAPER_RANGE_DEG = {"boom": (-29.13, 88.51), "arm": (187.78, 308.24), "bucket": (222.69, 380.21)}


def test_preset_ranges_contain_the_paper_motion(mini):
    lim = np.degrees(backhoe.joint_limits(mini))
    for j, name in enumerate(("boom", "arm", "bucket")):
        assert lim[j, 1] - lim[j, 0] >= PAPER_TRAVEL_DEG[name]
        lo, hi = PAPER_RANGE_DEG[name]
        assert lim[j, 0] <= lo and hi <= lim[j, 1], name
    q = mini.state("paper-breakout").q
    assert np.all(backhoe.joint_limits(mini)[:, 0] <= q) and np.all(
        q <= backhoe.joint_limits(mini)[:, 1]
    )


def test_preset_iso_bucket_force_is_the_papers_breakout_force(mini):
    r = backhoe.max_digging_force(mini, kind="bucket", standard="ISO 6015")
    assert r.force == pytest.approx(7626.0, rel=0.05)  # Table I F_r [N] (Patel & Prajapati 2012)
    assert r.limited_by == "bucket"


def test_preset_cylinders_are_plausible(mini):
    for cyl in mini.hydraulics.cylinders:
        assert 0.04 <= cyl.bore <= 0.1 and cyl.rod_diameter < cyl.bore
        assert cyl.length_min >= (cyl.length_max - cyl.length_min) + 0.12  # dead length
        assert 20e6 <= cyl.relief_pressure <= 25e6


def test_preset_round_trip(mini, rng):
    lim = backhoe.joint_limits(mini)
    q = rng.uniform(lim[:, 0], lim[:, 1], (500, 3))
    np.testing.assert_allclose(
        backhoe.joint_angles_from_cylinders(mini, backhoe.cylinder_lengths(mini, q)), q, atol=1e-9
    )


def test_swing_does_not_change_cylinders_or_ratings(mini, swing, rng):
    """The swing preset carries the same linkage: cylinder space is blind to the swing angle."""
    lim = backhoe.joint_limits(mini)
    q3 = rng.uniform(lim[:, 0], lim[:, 1], (50, 3))
    q4 = np.column_stack([rng.uniform(-1.5, 1.5, 50), q3])
    np.testing.assert_allclose(
        backhoe.cylinder_lengths(swing, q4), backhoe.cylinder_lengths(mini, q3), rtol=1e-12
    )
    np.testing.assert_allclose(backhoe.joint_limits(swing)[1:], lim)
    a = backhoe.digging_force(mini, q3[0])
    b = backhoe.digging_force(swing, q4[0])
    assert b.force == pytest.approx(a.force, rel=1e-12) and b.limited_by == a.limited_by


def test_positioned_rating_uses_the_largest_cylinder_moment(mini):
    """SAE J1179 3.3.1: bucket at its cylinder's largest output moment; the rating never exceeds
    the envelope maximum."""
    for kind in ("bucket", "arm"):
        pos = backhoe.positioned_digging_force(mini, kind=kind)
        env = backhoe.max_digging_force(mini, kind=kind)
        assert pos.force <= env.force * (1 + 1e-9)
        lim = backhoe.joint_limits(mini)
        Q = np.tile(pos.q, (2001, 1))
        Q[:, 2] = np.linspace(*lim[2], 2001)
        arm = np.abs(backhoe.cylinder_jacobian(mini, Q)[:, 2, 2])
        assert abs(backhoe.cylinder_jacobian(mini, pos.q)[2, 2]) >= arm.max() * (1 - 1e-9)


def _short_links(name):
    """The synthetic linkage with side and connecting links of 0.12 m: it assembles over the
    bucket's joint range but not over about 30 % of the full turn."""
    data = preset_data(name, hydraulics="synthetic")
    data["hydraulics"]["linkage"].update(side_link_length=0.12, connecting_link_length=0.12)
    return backhoe.machine_from_dict(data, source="short links")


@pytest.mark.parametrize("which", ["synthetic", "preset", "short-links"])
def test_one_pose_is_the_batch_row_bit_for_bit(hm, which, rng):
    # one pose takes the float path (geometry.cylinder_kinematics_one), a batch numpy's arrays:
    # the same operations in the same order, so the same numbers exactly; poses over the joint
    # ranges and far outside them (angles to +-4 pi; with short links the four-bar then often
    # cannot assemble: both paths raise the same error)
    m = {"synthetic": lambda: hm, "preset": lambda: backhoe.load_machine(hm.name),
         "short-links": lambda: _short_links(hm.name)}[which]()  # fmt: skip
    q = np.vstack([poses(m, rng, 100), rng.uniform(-4 * np.pi, 4 * np.pi, (100, m.n))])
    refused = 0
    for fn in (backhoe.cylinder_lengths, backhoe.cylinder_jacobian):
        for row in q:
            try:
                want = fn(m, np.stack([row, row]), fast=False)[0]
            except backhoe.InputError as e:
                with pytest.raises(backhoe.InputError, match="cannot assemble") as got:
                    fn(m, row, fast=False)
                assert str(got.value).split(": ")[-1] == str(e).split(": ")[-1]
                refused += 1
                continue
            got = fn(m, row, fast=False)
            assert got.shape == want.shape and np.array_equal(got, want)
            assert np.array_equal(fn(m, row.tolist(), fast=False), want)
    assert (refused > 0) == (which == "short-links")
