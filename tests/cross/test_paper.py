"""The seed paper's printed numbers against what the engine computes, and docs/paper.md's
quoted numbers against the engine (so the page fails when the engine changes).

Seed paper: "Dynamics of Mini Hydraulic Backhoe Excavator: A Lagrange-Euler (L-E) Approach";
section and table numbers below are the paper's.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import backhoe
from backhoe.dynamics import paper as P

DOC = (Path(__file__).parents[2] / "docs" / "paper.md").read_text()

# Seed paper, section IX: "The calculated torque vector for the proposed model" [N m]
PAPER_LE_TAU = np.array([-10518.0, -5346.0, -3788.0])
# Seed paper, section IX: "The calculated torque vector for Koivo's model" [N m]
PAPER_KOIVO_TAU = np.array([-9578.5, -4980.3, -3698.6])
# Seed paper, section IX: the stated differences between the two vectors [%]
PAPER_DIFFERENCE_PERCENT = np.array([8.93, 6.84, 2.36])
# Seed paper, Table I: lambda = theta_234 - 3 pi - rho [deg]
PAPER_LAMBDA_DEG = 54.63
# Seed paper, Table I: F_r [N], rho [deg], eta [rad]
PAPER_FR, PAPER_RHO_DEG, PAPER_ETA = 7626.0, 75.82, 0.1


def fmt(v):
    return ", ".join(f"{x:.2f}" for x in np.ravel(v))


@pytest.fixture(scope="module")
def breakout(mini):
    return mini.state("paper-breakout")


def tau_of(m, st, conventions, load=None):
    load = st.load if load is None else load
    return backhoe.inverse_dynamics(m, st.q, st.qd, st.qdd, load=load, conventions=conventions)


def test_table_one_load_is_the_machine_files(breakout):
    ld = breakout.load
    assert ld.force == PAPER_FR
    assert np.degrees(ld.digging_angle) == pytest.approx(PAPER_RHO_DEG, abs=1e-9)
    assert ld.split_angle == pytest.approx(PAPER_ETA, abs=1e-12)


@pytest.mark.parametrize("method", ["newton-euler", "lagrange-euler", "paper"])
def test_paper_vector_within_a_tenth_of_a_percent(mini, breakout, method):
    st = breakout
    tau = backhoe.inverse_dynamics(
        mini, st.q, st.qd, st.qdd, load=st.load, method=method, conventions="paper"
    )
    np.testing.assert_allclose(tau, PAPER_LE_TAU, rtol=1e-3)


def test_section_nine_differences_from_the_engine(mini, breakout):
    """Section IX's (L - K)/L with L from the engine (not the printed L) and K as printed. The
    engine's tau_4 is 0.046 % off the printed one, which moves that percentage by 0.045 point;
    0.05 point is the bound (measured: 8.939, 6.852, 2.405 against 8.93, 6.84, 2.36)."""
    L = tau_of(mini, breakout, "paper")
    diff = (L - PAPER_KOIVO_TAU) / L * 100
    np.testing.assert_allclose(diff, PAPER_DIFFERENCE_PERCENT, atol=0.05)
    assert f"{fmt(diff)} % against the printed 8.93, 6.84, 2.36 %" in " ".join(DOC.split())


def test_lambda_from_table_one_angles(mini, breakout):
    """Table I's lambda from Table I's own angles: 54.649 deg against the printed 54.63 deg
    (docs/paper.md section 4 lists it as an erratum)."""
    th = breakout.q + mini.theta_offset
    lam = np.degrees(th.sum() - 3 * np.pi - breakout.load.digging_angle)
    assert lam == pytest.approx(PAPER_LAMBDA_DEG, abs=0.02)
    assert f"{lam:.3f} deg" in DOC


def test_literal_reading_does_not_give_the_vector(mini, breakout):
    """Eq. (14) with F_n = +F_r sin(0.1) (as printed) misses the paper's vector by > 5 %."""
    literal = backhoe.Conventions("literal", -1.0, "paper", 1.0, "")
    tau = tau_of(mini, breakout, literal)
    assert np.max(np.abs(tau - PAPER_LE_TAU) / np.abs(PAPER_LE_TAU)) > 0.05


def test_physical_model_differs_in_sign_and_size(mini, breakout):
    st = breakout
    phys = backhoe.torque_terms(mini, st.q, st.qd, st.qdd, load=st.load)
    pap = backhoe.torque_terms(mini, st.q, st.qd, st.qdd, load=st.load, conventions="paper")
    np.testing.assert_allclose(phys.gravity, -pap.gravity)  # eq. (13) sign
    np.testing.assert_allclose(phys.inertia, pap.inertia)
    np.testing.assert_allclose(phys.coriolis, pap.coriolis)
    assert np.all(phys.tau > 0) and np.all(pap.tau < 0)


def test_koivo_vector_is_not_reproduced(mini, breakout):
    """Documented in docs/paper.md: no reading tried gives Koivo's vector; ours is 2-10 % off."""
    err = np.abs(tau_of(mini, breakout, "paper") - PAPER_KOIVO_TAU) / np.abs(PAPER_KOIVO_TAU)
    assert np.all(err > 0.02)


# --- docs/paper.md section 2: every row of the readings table, recomputed -----------------------


def _origin_izz_reading(m, st, lam_deg=None):
    """The printed closed forms with Table I's Izz read as about the frame origins, eq. (13)
    gravity with g = +9.81 and eq. (14) with F_n = -F_r sin(eta)."""
    p = P.paper_parameters(m)
    for k, j in enumerate((2, 3, 4)):
        p[f"I{j}"] = float(m.inertia[k, 2, 2])  # Table I's number, taken as about the origin
    th = (st.q + m.theta_offset)[None]
    ft, fn = st.load.components(-1.0)
    rho = st.load.digging_angle
    load = P.printed_load(p, th, ft, fn, rho)
    if lam_deg is not None:
        lam = np.radians(lam_deg)
        load[:, 2] = p["a4"] * (-ft * np.sin(lam) + fn * np.cos(lam))
    rigid = np.einsum("nij,j->ni", P.printed_M(p, th), st.qdd)
    rigid += np.einsum("nij,j->ni", P.printed_H(p, th, st.qd[None]), st.qd)
    rigid += P.printed_G(p, th, 9.81)
    return (rigid + load)[0]


def _readings(m, st):
    C = backhoe.Conventions
    split_deg = backhoe.ResistiveForce(st.load.force, st.load.digging_angle, np.radians(0.1))
    return {
        "`paper` conventions (engine; Izz about the COM)": tau_of(m, st, "paper"),
        "printed closed forms, Table I Izz taken as about the frame origin": _origin_izz_reading(
            m, st
        ),
        "as above with lambda = 54.63 deg (Table I)": _origin_izz_reading(m, st, PAPER_LAMBDA_DEG),
        "literal: F_n = +F_r sin(0.1) as printed": tau_of(m, st, C("l", -1.0, "paper", 1.0, "")),
        "split angle 0.1 deg instead of 0.1 rad": tau_of(m, st, "paper", split_deg),
        "physical gravity sign, eq. (14) load with F_n = -F_r sin(0.1)": tau_of(
            m, st, C("p", 1.0, "paper", -1.0, "")
        ),
        "eq. (13) gravity sign, Jacobian-transpose load": tau_of(
            m, st, C("j", -1.0, "jacobian", -1.0, "")
        ),
        "**physical model** (default): G = dV/dq, -J^T F_soil": tau_of(m, st, "physical"),
    }


def _doc_table():
    rows = {}
    for line in DOC.split("## 2. What each reading gives")[1].split("## 3.")[0].splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 3 and re.match(r"^\**-?\d", cells[1]):
            rows[cells[0]] = (cells[1].strip("*"), cells[2])
    return rows


def test_docs_readings_table_is_what_the_engine_computes(mini, breakout):
    doc = _doc_table()
    computed = _readings(mini, breakout)
    assert set(doc) == set(computed), set(doc) ^ set(computed)
    for label, tau in computed.items():
        assert doc[label][0] == fmt(tau), label
        err = doc[label][1]
        if "sign flips" in err:
            assert np.all(np.sign(tau) != np.sign(PAPER_LE_TAU)), label
            continue
        quoted = [float(x) for x in err.split(",")]
        rel = (tau - PAPER_LE_TAU) / np.abs(PAPER_LE_TAU) * 100
        decimals = len(err.split(",")[0].split(".")[-1]) if "." in err.split(",")[0] else 0
        np.testing.assert_allclose(rel, quoted, atol=0.5 * 10.0**-decimals + 1e-9, err_msg=label)


def test_docs_terms_are_what_the_engine_computes(mini, breakout):
    st = breakout
    for conventions in ("paper", "physical"):
        terms = backhoe.torque_terms(
            mini, st.q, st.qd, st.qdd, load=st.load, conventions=conventions
        )
        for key in ("inertia", "coriolis", "tau"):
            assert f"({fmt(getattr(terms, key))})" in DOC, (conventions, key)
    pap = backhoe.torque_terms(mini, st.q, st.qd, st.qdd, load=st.load, conventions="paper")
    phys = backhoe.torque_terms(mini, st.q, st.qd, st.qdd, load=st.load)
    assert f"gravity ({fmt(pap.gravity)})" in DOC and f"load ({fmt(pap.load)})" in DOC
    assert f"G = ({fmt(pap.gravity)}) N m" in DOC
    plus = ", ".join(f"+{x:.2f}" for x in phys.gravity)
    assert f"gravity ({plus}), load ({fmt(phys.load)})" in DOC


def test_docs_force_direction_and_lever(mini, breakout):
    """Section 1.4 and 3: the soil force's direction, the tip velocity's, the boom-to-tip lever."""
    st = breakout
    # F_n flipped (the paper reading, which is also the physical model's force) and as printed
    flipped, printed = (st.load.soil_force_in_plane(s) for s in (1.0, -1.0))
    for F in (flipped, printed):
        assert f"{np.degrees(np.arctan2(F[1], F[0])):.2f} deg" in DOC
    ang = np.degrees(np.arctan2(flipped[1], flipped[0]))
    assert f"7626 N at {ang:.2f} deg" in DOC
    v = backhoe.tip_jacobian(mini, st.q)[:3] @ st.qd
    assert f"the tip moves at {np.degrees(np.arctan2(v[1], v[0])):.2f} deg" in DOC
    lever = np.linalg.norm(backhoe.tip_position(mini, st.q))
    assert f"boom joint to tip: {lever:.3f} m" in DOC


# --- docs/paper.md section 7: the trajectory of section IX --------------------------------------

# Seed paper, section IX: each joint's total move [deg] and duration [s], and the time at which
# it reaches the "maximum breakout force" state [s]
SECTION_IX_MOVE = {
    "boom": (117.64, 9.5, 3.97),
    "arm": (120.46, 10.3, 7.54),
    "bucket": (157.52, 8.48, 6.8),
}
# Seed paper, section IX: the angles moved by the breakout instant [deg]
SECTION_IX_MOVED = {"boom": 44.13, "arm": 107.69, "bucket": 137.31}
JOINT = {"boom": 0, "arm": 1, "bucket": 2}


def _profile_state(kind, joint, t=None, **kw):
    delta_deg, T, t_break = SECTION_IX_MOVE[joint]
    t = t_break if t is None else t
    D = np.radians(delta_deg)
    if kind == "literal quadratic":  # q = Delta (t/T)^2
        tau = t / T
        return D * tau**2, 2 * D * t / T**2, 2 * D / T**2
    p, dp, ddp = backhoe.cycles.profile(kind, t / T, **kw)
    return D * p, D * dp / T, D * ddp / T**2


def _section(n):
    return " ".join(DOC.split(f"## {n}.", 1)[1].split("\n## ", 1)[0].split())


@pytest.mark.parametrize("joint", ["boom", "arm"])
def test_docs_cubic_reproduces_table_one(breakout, joint):
    """Section 7's first table: Table I's rates against the cubic and the other profiles."""
    j = JOINT[joint]
    table = DOC.split("### Boom and arm: the cubic reproduces Table I", 1)[1].split("\n\n")[1]
    rows = [ln for ln in table.splitlines() if ln.startswith("|")]
    first = next(i for i, ln in enumerate(rows) if ln.startswith(f"| {joint},"))
    block = rows[first : first + 5]  # Table I, cubic, quintic, literal, piecewise
    assert f"| **Table I** | {breakout.qd[j]:.4f} | | {breakout.qdd[j]:.4f} |" in block[0]
    for line, (kind, kw) in zip(
        block[1:],
        [
            ("cubic", {}),
            ("quintic", {}),
            ("literal quadratic", {}),
            ("trapezoid", {"accel_fraction": 0.5}),
        ],
        strict=True,
    ):
        _, qd, qdd = _profile_state(kind, joint, **kw)
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert cells[2] == f"{qd:.5f}", (joint, kind)
        assert cells[4] in (f"{qdd:.5f}", f"{qdd:+.5f}"), (joint, kind)
        if kind == "cubic":  # its errors against Table I, as printed
            assert cells[3] == f"{(qd / breakout.qd[j] - 1) * 100:+.2f} %"
            assert cells[5] == f"{(qdd / breakout.qdd[j] - 1) * 100:+.2f} %"


def test_docs_moved_angles():
    text = _section(7)
    for joint, (_, _, t) in SECTION_IX_MOVE.items():
        q, _, _ = _profile_state("cubic", joint)
        moved = np.degrees(q)
        paper = SECTION_IX_MOVED[joint]
        assert f"| {joint} | {t:g} | {moved:.3f} | {paper} | {moved - paper:+.3f} |" in text


def test_docs_bucket_fit(breakout):
    """Section 7: the cubic through Table I's bucket rate and acceleration at 6.8 s."""
    text = _section(7)
    qd, qdd = breakout.qd[2], breakout.qdd[2]  # Table I [rad/s, rad/s^2]
    t = SECTION_IX_MOVE["bucket"][2]
    r = qdd / qd
    tau = (r * t - 1) / (r * t - 2)
    T = t / tau
    delta = np.degrees(qd * T / (6 * tau * (1 - tau)))
    p, _, _ = backhoe.cycles.profile("cubic", tau)
    assert f"r = qdd / qd = {r:.5f} 1/s" in text
    assert f"**T = {T:.4f} s**" in text and f"**{delta:.2f} deg**" in text
    assert f"**{delta * p:.2f} deg**" in text
    assert T == pytest.approx(SECTION_IX_MOVE["bucket"][1], abs=1e-3)  # the paper's 8.48 s
    _, qd_c, qdd_c = _profile_state("cubic", "bucket")
    assert f"gives {qd_c:.5f} rad/s ({(qd_c / qd - 1) * 100:+.2f} %)" in text
    assert f"{qdd_c:.5f} rad/s^2 ({(qdd_c / qdd - 1) * 100:+.2f} %)" in text
