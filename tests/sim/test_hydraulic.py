"""simulate(actuation="hydraulic") against the physics of the circuit (issue 12, sec. 5).

References, named beside each check:

* the bulk modulus, beta = -V dp/dV (Merritt 1967, *Hydraulic Control Systems*, ch. 2): a trapped
  chamber under a static force F sags by F V / (beta A^2) (spring k = beta A^2 / V), the two
  chambers of a cylinder in series give k = beta (A_cap^2 / V_cap + A_rod^2 / V_rod) (Merritt
  ch. 5, the hydraulic spring; Jelali & Kroll 2003, *Hydraulic Servo-systems*, ch. 3);
* the linearised machine M(q) qdd + J^T K J dq = 0 on those springs: its natural frequencies are
  the roots of det(K_q - w^2 M) = 0 (any vibration text, e.g. Meirovitch, *Elements of
  Vibration Analysis*, ch. 6);
* the turbulent orifice law Q = cd A sqrt(2 dp / rho) (Merritt ch. 3) at the load-sensing margin
  of a post-compensated section, and continuity Q = A sdot + V / beta dp/dt;
* a relief valve's characteristic p = setting + override x flow (the preset's override gradient);
* the pump's compensator cut-off, and ISO 6015:2006 tool forces at relief pressure
  (backhoe.hydraulics.ratings, issue 3);
* energy conservation: the pump's shaft energy equals the sum of the losses, the stored energy
  and the work on the soil (the energy audit).

The numbers come from the mini-backhoe preset (its [circuit]: 1200 MPa effective bulk modulus,
46 L/min pump, 2 MPa LS margin, 21 MPa cut-off, 23 MPa port reliefs). Each hydraulic run costs
~0.2-1 s on the compiled kernel (the first one compiles it, ~40 s, then numba caches it).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg

import backhoe
import backhoe.sim.kernel
from backhoe.cycles.spec import cycle_from_dict
from backhoe.hydraulics.circuit import pump_flow, spool_areas
from backhoe.sim import hydraulic as hyd
from backhoe.sim.kernel import hydraulic as hk

pytestmark = pytest.mark.usefixtures("requires_numba")

NAMES = ("boom", "arm", "bucket")

# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


def _same_outcomes(a, b):
    """Every field of two Outcomes equal, exactly (NaN equal to NaN)."""
    for name, x in vars(a).items():
        y = getattr(b, name)
        if x is None or y is None or name == "joint_names":
            assert x == y, name
        else:
            np.testing.assert_array_equal(np.asarray(x), np.asarray(y), err_msg=name)


@pytest.fixture(autouse=True)
def counted_outcomes_are_the_recorded_ones(monkeypatch):
    """Every hydraulic run of this file that the kernel counted (backhoe.sim.kernel.hydraulic.
    count) and recorded in full: its outcomes equal outcomes_of on the recorded arrays with
    the relief rule of backhoe.sim.hydraulic.relief_acted, exactly."""
    real = hyd.hydraulic_result
    checked = []

    def hydraulic_result(hrun, rec):
        result = real(hrun, rec)
        if rec.ST is not None and all(hrun.record.values()):
            _same_outcomes(result.outcomes, real(hrun, dataclasses.replace(rec, ST=None)).outcomes)
            checked.append(hrun)
        return result

    monkeypatch.setattr(hyd, "hydraulic_result", hydraulic_result)
    return checked


def _areas(m):
    """(A_cap (3,), A_rod (3,)) [m^2] of each function (all `count` cylinders together)."""
    cyl = m.hydraulics.cylinders
    return (np.array([c.count * c.cap_area for c in cyl]),
            np.array([c.count * c.rod_area for c in cyl]))  # fmt: skip


def _strokes(m):
    cyl = m.hydraulics.cylinders
    return np.array([c.length_min for c in cyl]), np.array([c.length_max for c in cyl])


def _volumes(m, q):
    """(V_cap (3,), V_rod (3,)) [m^3]: dead + line volume + the stroke's share at pose q."""
    ac, ar = _areas(m)
    lo, hi = _strokes(m)
    s = backhoe.cylinder_lengths(m, q)
    v0 = np.array([ch.dead_volume + ch.line_volume for ch in m.circuit.chambers])
    return v0[:, 0] + ac * (s - lo), v0[:, 1] + ar * (hi - s)


def _arms(m, q):
    """ds/dq (3,) [m/rad]: each cylinder drives one joint (the Jacobian is diagonal)."""
    return np.diag(backhoe.cylinder_jacobian(m, q))


def _static_force(m, q):
    """(3,) [N] the cylinder forces that hold pose q against gravity: G(q) / (ds/dq)."""
    return backhoe.gravity_torque(m, q) / _arms(m, q)


def _with_friction(m, **fields):
    """A copy of m whose cylinder chambers have the given friction fields (breakaway, coulomb,
    viscous: scalars or one per function)."""
    chambers = []
    for c, ch in enumerate(m.circuit.chambers):
        kw = {k: float(np.broadcast_to(v, (3,))[c]) for k, v in fields.items()}
        chambers.append(dataclasses.replace(ch, **kw))
    return dataclasses.replace(m, circuit=dataclasses.replace(m.circuit, chambers=tuple(chambers)))


def _log(duration, **columns):
    """A spool log [-] held at each function's value (or (t, x) pairs) over `duration` s."""
    table = {"t": [0.0, duration]}
    for name in NAMES:
        x = columns.get(name, 0.0)
        table[name] = [x, x] if np.isscalar(x) else x
    return backhoe.load_spool_log(table)


def _mid_stroke_pose(m, frac=0.5):
    """The pose with every cylinder at `frac` of its stroke [rad]."""
    lo, hi = _strokes(m)
    return backhoe.joint_angles_from_cylinders(m, lo + frac * (hi - lo))


def _hydraulic(m, cycle=None, **kw):
    return backhoe.simulate(m, cycle, actuation="hydraulic", **kw)


@pytest.fixture(scope="module")
def q_start(mini):
    """work-cycle's first pose: boom held out, the arm and bucket cylinders in tension."""
    return backhoe.load_cycle("work-cycle").start


# --------------------------------------------------------------------------------------------
# 1. load holding on trapped oil
# --------------------------------------------------------------------------------------------


def test_load_holding_sag_is_the_oil_compressibility(mini, q_start):
    """Valves closed, chambers at tank pressure at t = 0: gravity compresses the loaded chamber
    until p A carries the static force F = G / (ds/dq); the other side expands and fills through
    its make-up check, so it ends at the check's cracking pressure below tank (-0.03 MPa) and
    carries no stiffness. The sag is then F' V / (beta A^2) (Merritt ch. 2), F' = F less the
    check side's pull, V = dead + line + A x stroke of the loaded side.

    Coulomb and breakaway friction would stop the sag anywhere within +-F_coulomb / k (12 % of
    F for the boom), and an overshoot would let the check fill the unloaded side on the way
    down and pressurise it on the way back (a ratchet): so the copy has no dry friction and a
    viscous friction of 2x critical (c = 4 sqrt(k m_eq)), a monotone sag. Viscous friction
    vanishes at rest: the static sag does not depend on it."""
    circ = mini.circuit
    beta, crack = circ.fluid.bulk_modulus, circ.reliefs.check_cracking
    ac, ar = _areas(mini)
    vc, vr = _volumes(mini, q_start)
    arm = _arms(mini, q_start)
    F = _static_force(mini, q_start)
    push = F > 0  # boom: cap side loaded; arm and bucket: rod side (tension) at this pose
    assert push.tolist() == [True, False, False]
    A, V = np.where(push, ac, ar), np.where(push, vc, vr)
    k = beta * A**2 / V
    m_eq = np.diag(backhoe.mass_matrix(mini, q_start)) / arm**2
    damped = _with_friction(mini, breakaway=0.0, coulomb=0.0, viscous=4.0 * np.sqrt(k * m_eq))
    r = _hydraulic(damped, None, controller=None, q0=q_start, duration=5.0, pressure0="tank")

    # only the loaded side carries pressure; the other sits at the check's cracking pressure
    p_end = r.pressure[-1]
    loaded = np.where(push, p_end[:, 0], p_end[:, 1])
    other = np.where(push, p_end[:, 1], p_end[:, 0])
    np.testing.assert_allclose(other, -crack, atol=0.05 * crack)
    np.testing.assert_allclose(loaded * A, np.abs(F) - crack * np.where(push, ar, ac), rtol=0.02)

    carried = np.abs(F) - crack * np.where(push, ar, ac)  # the check side helps hold
    sag_expected = -np.sign(F) * carried * V / (beta * A**2)  # [m] of stroke
    sag = backhoe.cylinder_lengths(mini, r.q[-1]) - backhoe.cylinder_lengths(mini, q_start)
    np.testing.assert_allclose(sag, sag_expected, rtol=0.05)
    np.testing.assert_allclose(r.q[-1] - q_start, sag_expected / arm, rtol=0.05)
    # it has settled: the last second moves less than 0.1 % of the sag
    late = r.t >= 4.0
    assert np.all(np.ptp(r.q[late], axis=0) < 1e-3 * np.abs(sag_expected / arm))


def test_load_holding_from_static_pressures_does_not_drift(mini, q_start):
    """pressure0 "static" (the loaded side at F / A) is the equilibrium: with zero leakage in
    the preset nothing moves over 5 s."""
    assert all(ch.internal_leakage == ch.external_leakage == 0 for ch in mini.circuit.chambers)
    r = _hydraulic(mini, None, controller=None, q0=q_start, duration=5.0, pressure0="static")
    assert np.max(np.abs(r.q - q_start)) < 1e-6
    assert r.success


# --------------------------------------------------------------------------------------------
# 2. hydraulic natural frequency
# --------------------------------------------------------------------------------------------


def test_ringing_after_a_spool_step_has_the_oil_spring_frequencies(mini, q_start):
    """The boom spool opened to 0.2 for 0.1 s, then closed: all chambers are trapped and the
    machine rings on its oil springs k_i = beta (A_cap^2 / V_cap + A_rod^2 / V_rod) (Merritt
    ch. 5), the joint stiffness K_q = J^T diag(k) J (J = ds/dq, diagonal).

    The single-joint value omega_h = sqrt(K_q,jj / M_jj) (10.6 Hz for the boom here) assumes
    the other joints held rigid; here they hang on their own trapped oil, springs as stiff as the
    boom's, and the mass matrix couples them, so the boom's motion is a mix of the three modes of
    the linearised machine, det(K_q - w^2 M) = 0 (7.3, 13.7 and 24.7 Hz). Each modal coordinate
    eta = Phi^T M qd rings at its own frequency, measured by zero crossings.

    Set-up: no cylinder friction (it would damp the ringing); every rod side preloaded to
    5 MPa and the cap side balancing gravity at that preload (a static state), so the ringing
    never reaches the make-up checks (-0.03 MPa) or the reliefs: the oil springs stay linear.
    dt = 0.5 ms: ROS2's phase error grows as (w dt)^2, +2.8 % on the 25 Hz mode at 1 ms."""
    beta = mini.circuit.fluid.bulk_modulus
    ac, ar = _areas(mini)
    free = _with_friction(mini, breakaway=0.0, coulomb=0.0, viscous=0.0)
    preload = 5e6  # Pa
    p0 = np.stack([(_static_force(mini, q_start) + preload * ar) / ac, np.full(3, preload)], 1)
    log = backhoe.load_spool_log(
        {
            "t": [0.0, 0.001, 0.1, 0.101, 1.5],
            "boom": [0.0, 0.2, 0.2, 0.0, 0.0],
            "arm": [0.0] * 5,
            "bucket": [0.0] * 5,
        }  # fmt: skip
    )
    r = _hydraulic(free, None, controller=log, q0=q_start, duration=1.5, pressure0=p0, dt=5e-4)
    overlap = mini.circuit.valves[0].overlap
    after = (r.t > 0.1) & np.all(np.abs(r.spool) <= overlap, axis=1)  # every spool closed
    after[: np.argmax(after)] = False
    assert after.sum() > 0.8 * (r.t > 0.2).sum()
    p = r.pressure[after]
    assert p.min() > 0.5e6 and p.max() < 20e6  # linear: no check, no relief
    assert np.ptp(r.q[after, 0]) > 2e-4  # it does ring [rad]

    q_mid = r.q[after].mean(axis=0)
    vc, vr = _volumes(mini, q_mid)
    k = beta * (ac**2 / vc + ar**2 / vr)  # [N/m]
    arm = _arms(mini, q_mid)
    M = backhoe.mass_matrix(mini, q_mid)
    w2, phi = scipy.linalg.eigh(np.diag(k * arm**2), M)
    f_expected = np.sqrt(w2) / (2 * np.pi)  # [Hz]
    eta = r.qd[after] @ M @ phi
    t = r.t[after]
    for mode in range(3):
        v = eta[:, mode]
        i = np.flatnonzero(np.sign(v[1:]) != np.sign(v[:-1]))
        crossing = t[i] - v[i] * (t[i + 1] - t[i]) / (v[i + 1] - v[i])
        assert crossing.size > 10
        f_measured = 0.5 / np.mean(np.diff(crossing))
        assert f_measured == pytest.approx(f_expected[mode], rel=0.05), mode


# --------------------------------------------------------------------------------------------
# 3. steady state: the orifice law and flow sharing
# --------------------------------------------------------------------------------------------


def _inflow_volume(m, r, c, extending, i1, i2):
    """Oil [m^3] that entered function c's fed chamber between samples i1 and i2, by continuity:
    A (chamber growth) + V / beta (pressure rise) (Merritt ch. 2)."""
    beta = m.circuit.fluid.bulk_modulus
    ac, ar = _areas(m)
    s = backhoe.cylinder_lengths(m, r.q)[:, c]
    vc, vr = _volumes(m, r.q[i1 : i2 + 1])  # (N, 3) each
    side = 0 if extending else 1
    V = (vc if extending else vr)[:, c]
    p = r.pressure[i1 : i2 + 1, c, side]
    swept = (ac[c] if extending else -ar[c]) * (s[i2] - s[i1])
    return swept + np.sum(0.5 * (V[1:] + V[:-1]) * np.diff(p)) / beta


def _margin_flow(m, c, x):
    """cd A(x) sqrt(2 dp_margin / rho) [m^3/s]: a compensated section's flow at the LS margin."""
    valve, circ = m.circuit.valves[c], m.circuit
    area = spool_areas(x, valve)[0 if x > 0 else 2]  # P->A extending, P->B retracting
    return (
        valve.discharge_coefficient * area * np.sqrt(2 * circ.pump.ls_margin / circ.fluid.density)
    )


def test_constant_spool_gives_the_orifice_flow_and_speed(mini):
    """Boom spool at +0.5 (boom up, cap fed) and arm at -0.4 (arm out, rod fed), both against
    gravity, the pump unsaturated (20.4 + 8.8 L/min of 46): each post-compensated section passes
    Q = cd A(x) sqrt(2 margin / rho) whatever its load (the two loads differ by ~2 MPa), and the
    piston moves at Q / A of the fed side. Compared over 0.4-0.8 s (the spools settled after
    8 time constants, the strokes still mid-way): the speed to 1 %, the inflow by continuity
    (the chamber's growth plus its compression, V / beta dp) to 0.1 %."""
    q0 = _mid_stroke_pose(mini)
    F = _static_force(mini, q0)
    assert F[0] > 0 and F[1] < 0  # both motions lift a load: no overrunning
    x = {"boom": 0.5, "arm": -0.4}
    r = _hydraulic(mini, None, controller=_log(1.0, **x), q0=q0, duration=1.0)
    ac, ar = _areas(mini)
    sdot = backhoe.cylinder_rates(mini, r.q, r.qd)
    i1, i2 = np.searchsorted(r.t, [0.4, 0.8])
    lo, hi = _strokes(mini)
    s = backhoe.cylinder_lengths(mini, r.q[i2])
    assert np.all((s > lo + 0.01) & (s < hi - 0.01))  # not at a stroke end
    for c, xc in enumerate(x.values()):
        Q = _margin_flow(mini, c, xc)
        speed = Q / ac[c] if xc > 0 else -Q / ar[c]
        assert np.mean(sdot[i1:i2, c]) == pytest.approx(speed, rel=0.01), NAMES[c]
        volume = _inflow_volume(mini, r, c, xc > 0, i1, i2)
        assert volume == pytest.approx(Q * (r.t[i2] - r.t[i1]), rel=1e-3), NAMES[c]


def test_saturated_pump_shares_its_flow_in_proportion(mini):
    """All three spools fully open, each against gravity (boom up, arm out, bucket curl at
    mid-stroke): the demand at the margin (109 L/min) exceeds the pump's 46 L/min, the pump
    runs at its maximum (its own law, backhoe.hydraulics.circuit.pump_flow), the margin falls
    until demand meets supply, and every compensated section passes cd A sqrt(2 Delta / rho) at
    the same Delta: each section's share of its margin flow is the same. The oil rings between
    the three loads, so the flows are compared as volumes over 0.25-0.8 s (continuity), and
    their sum against the pump's delivered volume."""
    q0 = _mid_stroke_pose(mini)
    x = np.where(_static_force(mini, q0) > 0, 1.0, -1.0)  # the resistive direction
    r = _hydraulic(
        mini, None, controller=_log(1.0, **dict(zip(NAMES, x, strict=True))), q0=q0, duration=1.0
    )
    i1, i2 = np.searchsorted(r.t, [0.25, 0.8])
    full = np.array([_margin_flow(mini, c, x[c]) for c in range(3)])
    assert full.sum() > 2 * mini.circuit.pump.max_flow  # the demand saturates the pump
    window = slice(i1, i2 + 1)
    np.testing.assert_allclose(r.pump_flow[window], pump_flow(r.pump_pressure[window],
                               mini.circuit.pump), rtol=1e-9)  # fmt: skip
    fed = np.where(x > 0, r.pressure[window, :, 0], r.pressure[window, :, 1])
    assert fed.min() > 0.05e6  # no chamber fills through its check: all inflow is metered
    assert np.all(r.relief_flow[window] == 0)
    volumes = np.array([_inflow_volume(mini, r, c, x[c] > 0, i1, i2) for c in range(3)])
    T = r.t[i2] - r.t[i1]
    share = volumes / (full * T)
    assert share.max() < 0.6  # the flows did fall below the margin's
    np.testing.assert_allclose(share, share.mean(), rtol=0.02)
    delivered = np.sum(
        0.5 * (r.pump_flow[i1 + 1 : i2 + 1] + r.pump_flow[i1:i2]) * np.diff(r.t[window])
    )
    assert volumes.sum() == pytest.approx(delivered, rel=0.01)


# --------------------------------------------------------------------------------------------
# 4. reliefs, 6. energy audit: work-cycle runs
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def work_cycle_runs(mini):
    """work-cycle on the valve servo: without soil (the cycle's own tip loads), in loam 0.6 m
    down (the bucket stalls: a relief run) and 0.8 m down (the machine digs it)."""
    runs = {}
    for key, soil, terrain in ((None, None, None), ("stall", "loam", "flat:-0.6"),
                               ("dig", "loam", "flat:-0.8")):  # fmt: skip
        runs[key] = _hydraulic(mini, "work-cycle", controller="valve-servo", soil=soil,
                               terrain=terrain)  # fmt: skip
    return runs


def test_no_chamber_exceeds_its_relief_by_more_than_the_override(mini, work_cycle_runs):
    """Digging into loam 0.6 m down stalls the bucket: its cap side reaches its 23 MPa port
    relief. A relief holds p = setting + override x (flow passed), so every chamber stays below
    setting + override x (its relief's flow) at every sample, and below setting + override x the
    full pump flow overall (0.92 MPa: the pump is the only source of flow here); the pump never
    exceeds its 21 MPa cut-off. force_limits_ok reports the relief."""
    r = work_cycle_runs["stall"]
    circ = mini.circuit
    ports, ovr = circ.reliefs.ports, circ.reliefs.override  # (3, 2) [Pa], [Pa s/m^3]
    over = r.pressure - ports[None]
    assert over.max() > 0  # the run does push into a relief
    # the relief's characteristic: linear, its opening rounded over the first RELIEF_BAND (so
    # the pressure over the setting is at most override x flow + RELIEF_BAND / 2)
    assert np.all(over <= ovr * r.relief_flow[..., None] + hk.RELIEF_BAND / 2 + 1.0)  # 1 Pa
    assert over.max() <= ovr * circ.pump.max_flow + hk.RELIEF_BAND / 2
    assert r.pump_pressure.max() <= circ.pump.max_pressure + 1.0
    assert r.outcomes.force_limits_ok is not None and not r.outcomes.force_limits_ok
    assert not r.success


# --------------------------------------------------------------------------------------------
# 5. stall force at relief
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("function", NAMES)
def test_stall_force_is_the_relief_rating(mini, function):
    """One spool fully open, its cylinder at the end of its stroke (on the end stop), the other
    spools closed (their functions hold on trapped oil): the fed (cap) chamber fills until the
    load-sensing signal reaches the pump's cut-off and the pump destrokes to zero flow, so it
    settles at the cut-off, 21 MPa = the relief pressure, and the rod side drains to tank
    through B->T. The stall force p_cap A_cap equals the cylinder's rated push capacity, count
    x relief x A_cap (issue 3), and for the arm and bucket the tool force it gives, tau / r,
    the ISO 6015 arm and bucket ratings' hydraulic force at that pose (backhoe.digging_force;
    the pose clipped to the joint limits: the end stop's spring deflects ~1e-4 m beyond), to
    1 %. Starting at the stroke end keeps the stall quasi-static: a cylinder driven into the
    stop from mid-stroke rebounds off the stop's spring, and the section's load check traps the
    rebound's pressure (up to 22.9 MPa measured, below the 23 MPa port reliefs)."""
    c = NAMES.index(function)
    q0 = backhoe.joint_angles_from_cylinders(mini, _stroke_at(mini, c, 1.0))
    r = _hydraulic(mini, None, controller=_log(1.0, **{function: 1.0}), q0=q0, duration=1.0)
    cyl = mini.hydraulics.cylinders[c]
    lo, hi = _strokes(mini)
    assert backhoe.cylinder_lengths(mini, r.q[-1])[c] == pytest.approx(hi[c], abs=1e-3)
    assert np.all(np.abs(backhoe.cylinder_rates(mini, r.q[-20:], r.qd[-20:])[:, c]) < 1e-5)
    pump = mini.circuit.pump
    assert pump.max_pressure == cyl.relief_pressure  # the preset: cut-off at the relief
    assert r.pressure[-1, c, 0] == pytest.approx(pump.max_pressure, rel=0.01)
    assert r.pump_pressure[-1] == pytest.approx(pump.max_pressure, rel=0.01)
    assert r.cylinder_force[-1, c] == pytest.approx(cyl.push_capacity, rel=0.01)
    if function in ("arm", "bucket"):
        lim = backhoe.joint_limits(mini)
        q = np.clip(r.q[-1], lim[:, 0], lim[:, 1])
        rating = backhoe.digging_force(mini, q, kind=function, standard="ISO 6015")
        tool = abs(r.tau[-1, c]) / rating.radius
        assert tool == pytest.approx(rating.hydraulic_force, rel=0.01)


def _stroke_at(m, c, frac):
    """Cylinder lengths (3,) [m]: function c at `frac` of its stroke, the others mid-stroke."""
    lo, hi = _strokes(m)
    s = 0.5 * (lo + hi)
    s[c] = lo[c] + frac * (hi[c] - lo[c])
    return s


# --------------------------------------------------------------------------------------------
# 6. energy audit
# --------------------------------------------------------------------------------------------

LOSSES = ("pump_loss", "throttling", "relief", "make_up", "leakage", "cylinder_friction",
          "joint_friction", "end_stops", "soil")  # fmt: skip


@pytest.mark.parametrize("key", [None, "dig"])
def test_energy_audit_closes_over_work_cycle(mini, work_cycle_runs, key):
    """The pump's shaft energy = losses + stored compression + work on the soil (or the cycle's
    tip loads) + the machine's mechanical energy change, to 0.5 % of the shaft energy; the
    hydraulic side (shaft - pump loss - valve, relief, make-up, leakage losses - compression =
    the pistons' pressure work) and the mechanical side (pressure work = friction + end stops +
    soil + mechanical) each close on their own. Every loss and the soil's work are >= 0 (the
    end stops start and end unloaded: their stored energy returns). In loam 0.8 m down the
    machine digs: the run succeeds and fills the bucket."""
    r = work_cycle_runs[key]
    e = r.energy_audit
    tol = 5e-3 * e["pump_shaft"]
    assert e["pump_shaft"] > 0
    assert abs(e["residual"]) <= tol
    for name in LOSSES:
        assert e[name] >= -1e-9 * e["pump_shaft"], name
    hydraulic = (e["pump_shaft"] - e["pump_loss"] - e["throttling"] - e["relief"] - e["make_up"]
                 - e["leakage"] - e["compression"])  # fmt: skip
    assert hydraulic == pytest.approx(e["actuator_work"], abs=tol)
    mechanical = (e["cylinder_friction"] + e["joint_friction"] + e["end_stops"] + e["soil"]
                  + e["mechanical"])  # fmt: skip
    assert mechanical == pytest.approx(e["actuator_work"], abs=tol)
    if key == "dig":
        assert r.success
        assert r.payload_volume.max() > 0.2 * mini.bucket.heaped_capacity


# --------------------------------------------------------------------------------------------
# 7. the plain-Python body against the compiled kernel
# --------------------------------------------------------------------------------------------


def _short_dig(m):
    """0.12 s of the valve servo from work-cycle's start towards its pose at 0.5 s, in loam
    whose surface is 0.1 m above the tip (the soil, payload and servo paths all run)."""
    tr = backhoe.sample_cycle(m, "work-cycle", dt=1e-3)
    q1 = tr.q[np.searchsorted(tr.t, 0.5)]
    return cycle_from_dict({
        "name": "dig-start", "start_deg": np.degrees(tr.q[0]).tolist(),
        "segments": [{"name": "in", "kind": "joint", "profile": "quintic", "duration": 0.12,
                      "target_deg": np.degrees(q1).tolist()}],
    })  # fmt: skip


FIELDS = ("q", "qd", "pressure", "spool", "pump_pressure", "pump_flow", "power",
          "cylinder_force", "soil_force", "payload_volume")  # fmt: skip


def test_numpy_fallback_equals_the_compiled_kernel(mini, q_start, monkeypatch):
    """The kernel body run as plain Python (backhoe.sim.kernel.available() False) on the
    numpy closed forms against the compiled kernel.

    One right-hand side and its power flows agree to 1e-12 relative at random states (they
    differ in the last digits only: the generated and the numpy closed forms round
    differently). A run cannot agree that closely: the Jacobian is a finite difference with a
    1e-7 relative step, which turns those ~1e-15 differences into ~1e-8 differences of the
    Jacobian, and the Rosenbrock-W step depends on its Jacobian at first order in the stiff
    components, and the kernel keeps its W while the state stays in one regime of the laws (a
    decision those digits can flip): runs of 0.1 s agree to ~1e-7 of each array's range
    (measured), checked at 1e-6. The plain body costs ~15 ms per step: the runs are short."""
    log = backhoe.load_spool_log({"t": [0.0, 0.05, 0.1], "boom": [0.0, 0.6, 0.6],
                                  "arm": [0.0, -0.5, 0.3], "bucket": [0.3, 0.8, -0.4]})  # fmt: skip
    cycle = _short_dig(mini)

    def runs():
        return (
            _hydraulic(mini, cycle, controller="valve-servo", soil="loam", terrain="flat:-0.5"),
            _hydraulic(mini, None, controller=log, q0=q_start, duration=0.1),
        )

    compiled = runs()
    compiled_rhs = hyd.entries(mini).evaluate
    monkeypatch.setattr(backhoe.sim.kernel, "available", lambda: False)
    plain = runs()
    plain_rhs = hyd.entries(mini).evaluate
    assert compiled_rhs is not plain_rhs
    assert np.abs(compiled[0].soil_force).max() > 100  # the soil path ran [N]
    for a, b in zip(compiled, plain, strict=True):
        for name in FIELDS:
            x, y = getattr(a, name), getattr(b, name)
            np.testing.assert_allclose(y, x, rtol=0, atol=1e-6 * np.abs(x).max(), err_msg=name)

    args = hyd.args_for(_prepared(mini, log, q_start), 0)
    rng = np.random.default_rng(12)
    for _ in range(5):
        y = np.zeros(hk.NY)
        y[hk.IQ : hk.IQ + 3] = q_start + rng.normal(0.0, 0.05, 3)
        y[hk.IV : hk.IV + 3] = rng.normal(0.0, 0.3, 3)
        y[hk.IPC : hk.IX] = rng.uniform(0.0, 15e6, 6)
        y[hk.IX : hk.IX + 3] = rng.uniform(-1.0, 1.0, 3)
        xc = rng.uniform(-1.0, 1.0, 3)
        out = []
        for rhs in (compiled_rhs, plain_rhs):
            dy, aux = np.zeros(hk.NY), np.zeros(hk.NAUX)
            rhs(y, xc, dy, aux, np.zeros((hk.NY, hk.NY)), np.zeros(hk.NY), False, args, hyd.work())
            out.append(np.r_[dy, aux])
        np.testing.assert_allclose(out[1], out[0], rtol=1e-12, atol=1e-300)


def _prepared(m, log, q0):
    """A prepared hydraulic run (its kernel arguments) for a spool log from q0."""
    return hyd.prepare_hydraulic(
        m, None, log, None, 1e-3, None, gains=None, soil_model=None, terrain=None, q0=q0,
        qd0=None, duration=0.1, end_stops=True, hold=True, cycle_loads=True, oversample=100,
        rtol=1e-8, atol=1e-10, tracking_tolerance=None, pressure0=None, force_limits=True,
    )  # fmt: skip


# --------------------------------------------------------------------------------------------
# 8. bad input
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "change, match",
    [
        ({"pressure0": np.zeros((2, 2))}, r"`pressure0` must be a finite \(3, 2\) array"),
        ({"pressure0": np.full((3, 2), -2e5)}, r"`pressure0` = -200000 Pa: expected >="),
        ({"pressure0": "hot"}, r"`pressure0` must be \"static\", \"tank\""),
        ({"gains": {"kq": 1.0}}, r"valve-servo gain 'kq' is unknown"),
        ({"gains": {"kp": [1.0, 2.0]}}, r"valve-servo gain `kp` must be one value or 3"),
        ({"controller": "computed-torque"}, r"`controller` = 'computed-torque' commands torques"),
        ({"integrator": "rk4"}, r"`integrator` with actuation=\"hydraulic\" must be one of"),
    ],
)
def test_bad_input_names_the_field(mini, q_start, change, match):
    kw = {"controller": "valve-servo", **change}
    with pytest.raises(backhoe.InputError, match=match) as err:
        _hydraulic(mini, "work-cycle", **kw)
    assert isinstance(err.value, ValueError)


def test_machines_the_circuit_cannot_drive(mini, swing, q_start):
    no_circuit = dataclasses.replace(mini, circuit=None)
    with pytest.raises(backhoe.InputError, match=r"no \[circuit\]"):
        _hydraulic(no_circuit, None, controller=None, q0=q_start, duration=0.1)
    with pytest.raises(backhoe.InputError, match=r"3-joint machine; this one has 4 joints"):
        _hydraulic(swing, None, controller=None, q0=np.r_[0.0, q_start], duration=0.1)


def test_compiled_and_implicit_integrators_agree_on_work_cycle(mini):
    """The compiled fixed-step ROS2 (dt 0.25 ms, the servo evaluated at both stages) and scipy's
    implicit Radau (rtol 1e-5, the servo evaluated continuously) on work-cycle without its
    constant segment loads: the joint angles agree to 1e-4 rad (issue 12, sec. 5). The segment
    loads are force steps at the segment boundaries, which a fixed step meets at first order: with
    them the two differ by up to 4.6e-4 rad at this step (docs/hydraulics.md, "Integrators and
    the step"). Measured here 3.2e-5 rad (the same
    against Radau at rtol 1e-6); the slowest test of the file (Radau, ~20 s)."""
    kw = dict(actuation="hydraulic", controller="valve-servo", cycle_loads=False)
    radau = backhoe.simulate(
        mini, "work-cycle", integrator="solve_ivp", rtol=1e-6, atol=1e-10, **kw
    )
    ros2 = backhoe.simulate(mini, "work-cycle", dt=2.5e-4, hold=False, **kw)
    assert radau.success and ros2.success, (radau.verdict, ros2.verdict)
    q = np.stack([np.interp(radau.t, ros2.t, ros2.q[:, j]) for j in range(3)], axis=1)
    assert np.abs(q - radau.q).max() < 1e-4


def test_a_spool_log_without_a_function_drives_the_right_valves(mini, q_start):
    """A log of boom and bucket only: its bucket column reaches the bucket's spool, the omitted
    arm's spool stays at zero (SpoolLog.for_machine), on the fixed step and on Radau."""
    log = backhoe.load_spool_log({"t": [0.0, 0.2], "boom": [0.0, 0.0], "bucket": [0.5, 0.5]})
    for integrator in ("ros2", "solve_ivp"):
        r = _hydraulic(mini, None, controller=log, q0=q_start, duration=0.2, integrator=integrator)
        np.testing.assert_array_equal(r.spool_command[-1], [0.0, 0.0, 0.5])
        assert r.spool[-1, 1] == 0.0 and r.spool[-1, 2] > 0.4


# --------------------------------------------------------------------------------------------
# 9. what is recorded: record="outcomes" and lists of series
# --------------------------------------------------------------------------------------------


def test_the_kernel_counts_in_the_layout_of_the_torque_kernel():
    lay = backhoe.sim.recording.stats_layout(3)
    assert (hk.S_ERR, hk.S_STOPS, hk.S_FORCES) == (0, 3, 6)
    assert (lay["err_max"], lay["stops"], lay["forces"]) == (slice(0, 3), slice(3, 6), slice(6, 9))
    assert (hk.S_FIRST, hk.S_NONFIN, hk.S_SIZE) == (lay["first"], lay["nonfinite"], lay["size"])


LEAN_CASES = {
    "work-cycle": ("work-cycle", dict(controller="valve-servo")),
    "stall in loam": ("work-cycle", dict(controller="valve-servo", soil="loam",
                                         terrain="flat:-0.6")),
    "paper-dig gain sets": ("paper-dig", dict(controller="valve-servo", cycle_loads=False,
                                              gains={"kp": [[5.0] * 3, [10.0] * 3, [40.0] * 3]})),
    "passive on a cycle": ("paper-dig", dict(controller=None)),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(LEAN_CASES))
def test_lean_and_full_runs_give_the_same_outcomes(
    mini, case, counted_outcomes_are_the_recorded_ones
):
    """record="outcomes" (the kernel writes one row per output and counts the outcomes) against
    the full recording, whose counted outcomes equal those of its arrays (the autouse check):
    the same outcomes exactly; a list keeps its series bit for bit and leaves the others None."""
    cycle, kw = LEAN_CASES[case]
    full = _hydraulic(mini, cycle, **kw)
    assert counted_outcomes_are_the_recorded_ones  # the full run was checked against its arrays
    lean = _hydraulic(mini, cycle, record="outcomes", **kw)
    _same_outcomes(lean.outcomes, full.outcomes)
    assert lean.success == full.success
    for name in ("q", "qdd", "pressure", "power", "soil_force", "spool_command"):
        assert getattr(lean, name) is None, name
    np.testing.assert_array_equal(lean.t, full.t)
    some = _hydraulic(mini, cycle, record=["pressure", "spool_command", "soil_force"], **kw)
    _same_outcomes(some.outcomes, full.outcomes)
    for name in ("pressure", "spool_command", "soil_force"):
        np.testing.assert_array_equal(getattr(some, name), getattr(full, name), err_msg=name)
    for name in ("q", "qd", "tau", "cylinder_force", "pump_pressure", "power", "spool"):
        assert getattr(some, name) is None, name


def test_a_spool_log_run_without_a_reference_counts_no_tracking(mini, q_start):
    log = _log(0.3, boom=0.5, arm=-0.4, bucket=0.9)
    full = _hydraulic(mini, None, controller=log, q0=q_start, duration=0.3)
    lean = _hydraulic(mini, None, controller=log, q0=q_start, duration=0.3, record="outcomes")
    _same_outcomes(lean.outcomes, full.outcomes)
    assert lean.outcomes.tracking_ok is None and lean.outcomes.tracking_error_max is None


def test_what_a_lean_run_cannot_give_is_a_clear_error(mini):
    r = _hydraulic(mini, "paper-dig", controller="valve-servo", record=["q", "qd", "pressure"])
    with pytest.raises(
        backhoe.InputError, match=r"energy audit needs \['payload_volume', 'power'\]"
    ):
        _ = r.energy_audit
    lean = _hydraulic(mini, "paper-dig", controller="valve-servo", record="outcomes")
    with pytest.raises(backhoe.InputError, match="the energy needs q and qd"):
        _ = lean.energy
    with pytest.raises(backhoe.InputError, match=r"`record` names \['flow'\], which are not"):
        _hydraulic(mini, "paper-dig", controller="valve-servo", record=["q", "flow"])
    with pytest.raises(backhoe.InputError, match=r'`record` must be "all", "outcomes"'):
        _hydraulic(mini, "paper-dig", controller="valve-servo", record="some")
