"""Logs for identification: reading (CSV, Parquet, column maps, units), the pressure -> torque
map through the exact moment arms, and the simulated logs that the fits are tested on."""

from __future__ import annotations

import math
import re
from types import SimpleNamespace

import numpy as np
import pytest

import backhoe
from backhoe.errors import BackhoeError, InputError
from backhoe.identify import log as L
from backhoe.identify import synthetic as S
from backhoe.identify import torques as T
from backhoe.identify.parameters import standard_parameters

CYL = ("boom", "arm", "bucket")


@pytest.fixture(scope="module")
def cycles():
    out = {}
    for name, cyc in (("mini-backhoe", "work-cycle"), ("mini-backhoe-swing", "work-cycle-swing")):
        m = backhoe.load_machine(name)
        out[m.n] = (m, backhoe.sample_cycle(m, cyc))
    return out


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _one_line(err):
    msg = str(err.value)
    assert "\n" not in msg and len(msg) < 300, msg
    return msg


# --- pressures -> torques ---------------------------------------------------------------


@pytest.mark.parametrize("n", [3, 4])
def test_torques_from_pressures_invert_cylinder_forces(cycles, n):
    """tau = (ds/dq)^T count (p_cap A_cap - p_rod A_rod) is the exact inverse of the library's
    own cylinder_forces (tau_planar / ds) and of the pressure split, to 1e-12 relative."""
    m, tr = cycles[n]
    tau = backhoe.inverse_dynamics(m, tr.q, tr.qd, tr.qdd)
    f = backhoe.cylinder_forces(m, tr.q, tau)
    p_cap, p_rod = T.chamber_pressures(m, f, back_pressure=5e5)
    f_back = T.cylinder_force_from_pressures(m, p_cap, p_rod)
    assert _rel(f_back, f) < 1e-12
    swing = tau[:, 0] if n == 4 else None
    assert _rel(T.joint_torques(m, tr.q, f_back, swing_torque=swing), tau) < 1e-12
    # the return chamber holds the back pressure; the working one at least balances it
    cap, rod = T.cylinder_areas(m)
    push = f >= 0
    assert np.all(np.where(push, p_rod, p_cap) == 5e5)
    assert np.all(np.where(push, p_cap * cap - 5e5 * rod, 5e5 * cap - p_rod * rod) * f >= 0)


@pytest.mark.parametrize("n", [3, 4])
def test_virtual_power(cycles, n):
    """f . ds/dt == tau . dq/dt over the cylinder joints (no work is created by the map)."""
    m, tr = cycles[n]
    rng = np.random.default_rng(3)
    f = rng.normal(0, 2e4, (tr.t.size, 3))
    tau = T.joint_torques(m, tr.q, f, swing_torque=np.zeros(tr.t.size) if n == 4 else None)
    sd = backhoe.cylinder_rates(m, tr.q, tr.qd)
    lhs, rhs = np.sum(f * sd, axis=1), np.sum(tau * tr.qd, axis=1)
    assert np.max(np.abs(lhs - rhs)) <= 1e-12 * np.max(np.abs(lhs))


def test_pressure_force_uses_counts_and_areas(mini):
    """f = count (p_cap pi D^2 / 4 - p_rod pi (D^2 - d^2) / 4), checked on the file's boom."""
    cyl = mini.hydraulics.cylinders[0]
    D, d = cyl.bore, cyl.rod_diameter
    f = T.cylinder_force_from_pressures(mini, [100e5, 0, 0], [20e5, 0, 0])
    want = cyl.count * (100e5 * math.pi * D**2 / 4 - 20e5 * math.pi * (D**2 - d**2) / 4)
    assert f[0] == pytest.approx(want, rel=1e-14) and f[1] == f[2] == 0


def test_swing_torque_rules(cycles):
    m4, tr4 = cycles[4]
    m3, tr3 = cycles[3]
    with pytest.raises(InputError) as err:
        T.joint_torques(m4, tr4.q, np.zeros((tr4.t.size, 3)))
    assert "swing_torque" in _one_line(err)
    with pytest.raises(InputError) as err:
        T.joint_torques(m3, tr3.q, np.zeros((tr3.t.size, 3)), swing_torque=0.0)
    assert "no swing joint" in _one_line(err)


# --- round trips --------------------------------------------------------------------------


@pytest.mark.parametrize("n", [3, 4])
@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_round_trip_default_map(cycles, n, suffix, tmp_path):
    """Noise-free: the read log equals the written truth (floats are written exactly: repr in
    CSV, float64 in Parquet), and the torques from the pressures equal the inverse dynamics."""
    if suffix == ".parquet":
        pytest.importorskip("pyarrow")
    m, tr = cycles[n]
    truth = S.synthetic_log(tmp_path / f"log{suffix}", m, tr)
    log = L.read_log(truth.path, m)
    assert log.source == "pressures" and log.joint_names == m.joint_names
    np.testing.assert_array_equal(log.t, tr.t)
    np.testing.assert_array_equal(log.q, tr.q)
    np.testing.assert_array_equal(log.pressure, truth.pressure)
    assert _rel(log.tau, truth.tau) < 1e-12
    assert log.dt == pytest.approx(0.01, rel=1e-3)


def test_noise_levels_are_the_stated_ones(cycles, tmp_path):
    """The written angles and pressures differ from the truth by the requested standard
    deviations (sample std of ~5000 draws within 5 %, i.e. > 3 sigma of the estimate)."""
    m, tr = cycles[3]
    truth = S.synthetic_log(tmp_path / "n.csv", m, tr, angle_noise=1e-4, pressure_noise=1e5)
    log = L.read_log(truth.path, m)
    assert np.std(log.q - tr.q) == pytest.approx(1e-4, rel=0.05)
    assert np.std(log.pressure - truth.pressure) == pytest.approx(1e5, rel=0.05)


@pytest.mark.parametrize("n", [3, 4])
def test_lengths_forces_torques_maps_agree(cycles, n, tmp_path):
    """The same log read through lengths (exact four-bar closure), forces or torques gives the
    angles and torques of the default map (angles + pressures)."""
    m, tr = cycles[n]
    truth = S.synthetic_log(tmp_path / "log.csv", m, tr, angle_noise=1e-4, pressure_noise=1e5)
    ref = L.read_log(truth.path, m)
    swing = {"swing": {"column": "q_swing_rad", "unit": "rad"}} if n == 4 else {}
    tq = {"swing": {"column": "tau_swing_nm", "unit": "N m"}} if n == 4 else {}
    base = {"time": {"column": "t_s", "unit": "s"}}
    maps = {
        "lengths": base | {
            "lengths": {c: {"column": f"s_{c}_m", "unit": "m"} for c in CYL}, "angles": swing,
            "forces": {c: {"column": f"f_{c}_n", "unit": "N"} for c in CYL}, "torques": tq,
        },
        "torques": base | {
            "angles": {j: {"column": f"q_{j}_rad", "unit": "rad"} for j in m.joint_names},
            "torques": {j: {"column": f"tau_{j}_nm", "unit": "N m"} for j in m.joint_names},
        },
    }  # fmt: skip
    by_lengths = L.read_log(truth.path, m, L.ColumnMap.model_validate(maps["lengths"]))
    assert by_lengths.source == "forces"
    assert np.max(np.abs(by_lengths.q - ref.q)) < 1e-10  # rad: closure of cylinder_lengths
    assert _rel(by_lengths.tau, ref.tau) < 1e-9
    by_torques = L.read_log(truth.path, m, L.ColumnMap.model_validate(maps["torques"]))
    assert by_torques.source == "torques" and by_torques.force is None
    assert _rel(by_torques.tau, ref.tau) < 1e-12


def test_units_are_converted(cycles, tmp_path):
    """A log in ms, deg, mm, bar, kN and kN m, read through a TOML map, equals the SI log."""
    m, tr = cycles[4]
    truth = S.synthetic_log(tmp_path / "si.csv", m, tr, angle_noise=1e-4, pressure_noise=1e5)
    si = L.read_log(truth.path, m)
    cols = {"time": tr.t * 1e3, "slew": np.degrees(si.q[:, 0])}
    lengths = backhoe.cylinder_lengths(m, si.q)
    for i, c in enumerate(CYL):
        cols[f"{c}_mm"] = lengths[:, i] * 1e3
        cols[f"{c}_cap"], cols[f"{c}_rod"] = si.pressure[:, i, 0] / 1e5, si.pressure[:, i, 1] / 1e5
    cols["swing_knm"] = si.tau[:, 0] / 1e3
    S.write_columns(tmp_path / "units.csv", cols)
    toml = ['time = { column = "time", unit = "ms" }', "[angles]",
            'swing = { column = "slew", unit = "deg" }', "[lengths]"]  # fmt: skip
    toml += [f'{c} = {{ column = "{c}_mm", unit = "mm" }}' for c in CYL] + ["[pressures]"]
    toml += [f'{c} = {{ cap = {{ column = "{c}_cap", unit = "bar" }}, '
             f'rod = {{ column = "{c}_rod", unit = "bar" }} }}' for c in CYL]  # fmt: skip
    toml += ["[torques]", 'swing = { column = "swing_knm", unit = "kN m" }']
    (tmp_path / "map.toml").write_text("\n".join(toml))
    log = L.read_log(tmp_path / "units.csv", m, tmp_path / "map.toml")
    assert np.max(np.abs(log.t - si.t)) < 1e-12
    assert np.max(np.abs(log.q - si.q)) < 1e-10
    assert _rel(log.pressure, si.pressure) < 1e-14
    assert _rel(log.tau, si.tau) < 1e-9


def test_each_unit_factor():
    """The factors are the SI definitions (BIPM SI brochure, 9th ed.; 1 bar = 1e5 Pa)."""
    U = L.UNITS
    assert U["time"]["ms"] == 1e-3 and U["angle"]["deg"] == math.pi / 180
    assert U["length"]["mm"] == 1e-3 and U["pressure"]["bar"] == 1e5
    assert U["pressure"]["kPa"] == 1e3 and U["pressure"]["MPa"] == 1e6
    assert U["force"]["kN"] == 1e3 and U["torque"]["kN m"] == 1e3


# --- bad maps and files ---------------------------------------------------------------------


def _map(**tables):
    spec = {"time": {"column": "t_s", "unit": "s"}} | tables
    return spec


def _angles(m):
    return {j: {"column": f"q_{j}_rad", "unit": "rad"} for j in m.joint_names}


def _pressures():
    return {c: {k: {"column": f"p_{c}_{k}_pa", "unit": "Pa"} for k in ("cap", "rod")} for c in CYL}


@pytest.mark.parametrize(
    "toml, words",
    [
        ('time = { column = "t", unit = "h" }', ["time.unit", "'h'", "'s'"]),
        ('time = { column = "t", unit = "s" }\n[angles]\nboom = { column = "q", unit = "grad" }',
         ["angles.boom.unit", "grad"]),
        ('time = { column = "t", unit = "s" }\n[angles]\nstick = { column = "q", unit = "rad" }',
         ["angles.stick", "not a known field"]),
        ('[angles]\nboom = { column = "q", unit = "rad" }', ["time", "missing"]),
        ('time = { column = "", unit = "s" }', ["time.column"]),
        ("time = [", ["not valid TOML"]),
    ],
)  # fmt: skip
def test_bad_map_files(tmp_path, toml, words):
    path = tmp_path / "bad.toml"
    path.write_text(toml)
    with pytest.raises(InputError) as err:
        L.read_column_map(path)
    msg = _one_line(err)
    assert all(w in msg for w in words), msg


def test_bad_map_against_the_machine(cycles, tmp_path):
    m3, tr = cycles[3]
    m4, _ = cycles[4]
    ang, prs = _angles(m3), _pressures()
    s = {c: {"column": f"s_{c}_m", "unit": "m"} for c in CYL}
    f = {c: {"column": f"f_{c}_n", "unit": "N"} for c in CYL}
    cases = [
        (m3, _map(angles=ang), "the actuator side must be one of"),
        (m3, _map(angles=ang, pressures=prs, forces=f), "`pressures` and `forces`"),
        (m3, _map(angles={"boom": ang["boom"]}, pressures=prs), "`angles.arm` is missing"),
        (m3, _map(angles=ang, lengths=s, pressures=prs), "both `angles.boom` and `lengths`"),
        (m3, _map(angles=ang, pressures={"boom": prs["boom"]}), "`pressures.arm` is missing"),
        (m3, _map(angles=ang | {"swing": ang["boom"]}, pressures=prs), "no swing joint"),
        (m4, _map(angles=_angles(m4), pressures=prs), "`torques.swing` is missing"),
        (m4, _map(lengths=s, forces=f, torques={"swing": {"column": "x", "unit": "N m"}}),
         "`angles.swing` is missing"),
    ]  # fmt: skip
    path = S.synthetic_log(tmp_path / "ok.csv", m3, tr).path
    for machine, spec, words in cases:
        with pytest.raises(InputError) as err:
            L.read_log(path, machine, L.ColumnMap.model_validate(spec))
        assert words in _one_line(err), (words, str(err.value))


def _edit_csv(path, out, edit):
    lines = path.read_text().splitlines()
    out.write_text("\n".join(edit(lines)) + "\n")
    return out


def test_bad_files(cycles, tmp_path):
    m, tr = cycles[3]
    good = S.synthetic_log(tmp_path / "good.csv", m, tr).path
    header = good.read_text().splitlines()[0].split(",")
    iq = header.index("q_arm_rad")

    def cell(lines, row, col, value):
        cells = lines[row].split(",")
        cells[col] = value
        lines[row] = ",".join(cells)
        return lines

    def drop_col(lines):
        return [",".join(c for k, c in enumerate(x.split(",")) if k != iq) for x in lines]

    def slow_step(lines):
        cells = lines[5].split(",")
        cells[0] = repr(float(cells[0]) + 0.003)
        lines[5] = ",".join(cells)
        return lines

    cases = [
        (drop_col, "column 'q_arm_rad' is missing"),
        (lambda x: cell(x, 7, iq, "abc"), "line 8, column 'q_arm_rad' = 'abc': expected a number"),
        (lambda x: cell(x, 7, iq, ""), "line 8, column 'q_arm_rad'"),
        (lambda x: cell(x, 7, iq, "nan"), "column 'q_arm_rad' row 6 = nan: expected a finite"),
        (lambda x: cell(x, 7, 0, x[5].split(",")[0]), "expected strictly increasing times"),
        (slow_step, "expected a uniform step"),
        (lambda x: x[:3], "2 samples; a log needs at least 3"),
        (lambda x: [x[0] + ",t_s", *(r + ",0" for r in x[1:])], "'t_s' appears twice"),
        (lambda x: [x[0], x[1] + ",1"] + x[2:], "line 2 has"),
    ]
    for k, (edit, words) in enumerate(cases):
        path = _edit_csv(good, tmp_path / f"bad{k}.csv", edit)
        with pytest.raises(InputError) as err:
            L.read_log(path, m)
        assert words in _one_line(err), (words, str(err.value))
    for name, words in (("log.txt", "must be a .csv or .parquet"), ("none.csv", "no such file")):
        with pytest.raises(InputError) as err:
            L.read_log(tmp_path / name, m)
        assert words in _one_line(err)


def test_quoted_csv(cycles, tmp_path):
    """Quoted cells (a text column holding commas) are counted the csv module's way."""
    m, tr = cycles[3]
    good = S.synthetic_log(tmp_path / "good.csv", m, tr).path
    lines = good.read_text().splitlines()
    lines = [lines[0] + ",note"] + [r + ',"digging, bucket full"' for r in lines[1:]]
    (tmp_path / "q.csv").write_text("\n".join(lines) + "\n")
    np.testing.assert_array_equal(L.read_log(tmp_path / "q.csv", m).q, tr.q)
    lines[9] = lines[9] + ',"x"'
    (tmp_path / "q.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError) as err:
        L.read_log(tmp_path / "q.csv", m)
    assert "line 10 has" in _one_line(err)


def test_default_columns_are_documented(cycles):
    """Every column of the default map matches a documented pattern."""
    for n in (3, 4):
        m, _ = cycles[n]
        cmap = L.default_column_map(m)
        cols = [cmap.time.column] + [c.column for _, c in cmap.angles if c is not None]
        cols += [x.column for _, ch in cmap.pressures for x in (ch.cap, ch.rod)]
        cols += [c.column for _, c in cmap.torques if c is not None]
        patterns = [p.replace("<joint>", "(swing|boom|arm|bucket)").replace("<cylinder>", "(boom|arm|bucket)")
                    for p in L.DEFAULT_COLUMNS]  # fmt: skip
        for c in cols:
            assert any(re.fullmatch(p, c) for p in patterns), c
        assert len(cols) == 1 + n + 6 + (n == 4)


def test_length_outside_stroke(cycles, tmp_path):
    m, tr = cycles[3]
    path = S.synthetic_log(tmp_path / "s.csv", m, tr).path
    lines = path.read_text().splitlines()
    i = lines[0].split(",").index("s_arm_m")
    cells = lines[4].split(",")
    cells[i] = "0.6"  # beyond the arm cylinder's 0.569 m (mini-backhoe.toml length_max)
    lines[4] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    spec = _map(
        lengths={c: {"column": f"s_{c}_m", "unit": "m"} for c in CYL}, pressures=_pressures()
    )
    with pytest.raises(InputError) as err:
        L.read_log(path, m, L.ColumnMap.model_validate(spec))
    assert "column 's_arm_m' row 3 = 0.6 m: outside the arm cylinder's stroke" in _one_line(err)


def test_bad_parquet(cycles, tmp_path):
    pytest.importorskip("pyarrow")
    m, _ = cycles[3]
    (tmp_path / "x.parquet").write_text("not parquet")
    with pytest.raises(InputError) as err:
        L.read_log(tmp_path / "x.parquet", m)
    assert "not a Parquet file" in _one_line(err)
    S.write_columns(tmp_path / "y.parquet", {"t_s": np.arange(5.0)})
    with pytest.raises(InputError) as err:
        L.read_log(tmp_path / "y.parquet", m)
    assert "column 'q_boom_rad' is missing" in _one_line(err)


# --- synthetic logs and perturbed machines ---------------------------------------------------


@pytest.mark.parametrize("kind", ["joint", "cylinder"])
def test_friction_is_the_regressors(cycles, kind):
    """The synthetic logs' friction torque is the regressor's friction columns times the
    machine's friction parameters (one model on both sides of the fit)."""
    m, tr = cycles[4]
    p = S.perturbed_machine(m, friction=0.3, seed=2)
    p = p.replace(friction_viscous=np.array([900.0, 500, 300, 100]),
                  friction_coulomb=np.array([400.0, 200, 150, 50]))  # fmt: skip
    fr = S.machine_friction(p, kind)
    k = 2 * (p.n if kind == "joint" else 3)
    Y = backhoe.regressor(p, tr.q, tr.qd, tr.qdd, friction=kind)[..., -k:]
    pi = standard_parameters(p, friction=kind)[-k:]
    assert _rel(fr.torque(p, tr.q, tr.qd), Y @ pi) < 1e-12


@pytest.mark.parametrize("n", [3, 4])
def test_perturbed_machine_is_physical(cycles, n):
    m, tr = cycles[n]
    p = S.perturbed_machine(m, mass=0.3, com=0.05, inertia=0.3, seed=7)
    ratio = p.mass / m.mass
    assert np.all((ratio >= 0.7) & (ratio <= 1.3)) and np.any(np.abs(ratio - 1) > 0.01)
    assert np.all(np.linalg.norm(p.com - m.com, axis=1) <= 0.05)
    for tensor in p.inertia:  # positive definite, triangle inequality (rigid body)
        ev = np.linalg.eigvalsh(tensor)
        assert ev[0] > 0 and ev[0] + ev[1] >= ev[2]
    again = S.perturbed_machine(m, mass=0.3, com=0.05, inertia=0.3, seed=7)
    np.testing.assert_array_equal(again.mass, p.mass)
    ratio = [(a.viscous / b.viscous, a.coulomb / b.coulomb)
             for a, b in zip(p.circuit.chambers, m.circuit.chambers, strict=True)]  # fmt: skip
    assert np.all((np.array(ratio) >= 0.7) & (np.array(ratio) <= 1.3))
    assert _rel(backhoe.inverse_dynamics(p, tr.q, tr.qd, tr.qdd),
                backhoe.inverse_dynamics(m, tr.q, tr.qd, tr.qdd)) > 1e-2  # fmt: skip
    with pytest.raises(InputError):
        S.perturbed_machine(m, mass=1.5)


def test_friction_models(cycles, tmp_path):
    """Joint friction is fv qd + fc tanh(qd / eps); cylinder friction does the power
    f_fric . sd = tau_fric . qd; both end up in the logged torques."""
    m, tr = cycles[3]
    joint = S.Friction("joint", np.array([50.0, 40, 30]), np.array([20.0, 15, 10]), 1e-3)
    want = joint.viscous * tr.qd + joint.coulomb * np.tanh(tr.qd / 1e-3)
    np.testing.assert_allclose(joint.torque(m, tr.q, tr.qd), want, rtol=1e-15)
    cyl = S.Friction("cylinder", np.array([2e3, 1e3, 1e3]), np.array([300.0, 200, 100]), 1e-3)
    tau_f = cyl.torque(m, tr.q, tr.qd)
    sd = backhoe.cylinder_rates(m, tr.q, tr.qd)
    f_f = cyl.viscous * sd + cyl.coulomb * np.tanh(sd / 1e-3)
    np.testing.assert_allclose(np.sum(tau_f * tr.qd, 1), np.sum(f_f * sd, 1), rtol=1e-12, atol=1e-9)
    truth = S.synthetic_log(tmp_path / "f.csv", m, tr, friction=cyl)
    rigid = backhoe.inverse_dynamics(m, tr.q, tr.qd, tr.qdd)
    assert _rel(L.read_log(truth.path, m).tau, rigid + tau_f) < 1e-12


@pytest.mark.parametrize("n", [3, 4])
def test_log_from_simulation_duck_typed(cycles, n, tmp_path):
    """A run's cylinder forces (torque-driven) or chamber pressures (hydraulic) come back as the
    run's torques; the fake run has the SimulationResult fields the writer reads."""
    m, tr = cycles[n]
    tau = backhoe.inverse_dynamics(m, tr.q, tr.qd, tr.qdd)
    f = backhoe.cylinder_forces(m, tr.q, tau)
    run = SimpleNamespace(t=tr.t, q=tr.q, tau=tau, cylinder_force=f, pressure=None)
    path = S.log_from_simulation(run, tmp_path / "run.csv", machine=m)
    assert _rel(L.read_log(path, m).tau, tau) < 1e-12
    p_cap, p_rod = T.chamber_pressures(m, f, back_pressure=0.0)
    hyd = SimpleNamespace(t=tr.t, q=tr.q, tau=tau, cylinder_force=f,
                          pressure=np.stack([p_cap, p_rod], axis=-1))  # fmt: skip
    path = S.log_from_simulation(hyd, tmp_path / "hyd.csv", machine=m)
    log = L.read_log(path, m)
    np.testing.assert_array_equal(log.pressure, hyd.pressure)
    assert _rel(log.tau, tau) < 1e-12
    with pytest.raises(BackhoeError):
        S.log_from_simulation(run, tmp_path / "x.csv")


def test_log_from_a_simulated_run(mini, tmp_path):
    """A closed-loop, torque-driven run of the work cycle: its log reads back to the run's
    angles and actuator torques (the cylinder forces split into chambers and recombined)."""
    run = backhoe.simulate(mini, "work-cycle", duration=2.0)
    path = S.log_from_simulation(run, tmp_path / "run.csv", machine=mini)
    log = L.read_log(path, mini)
    np.testing.assert_array_equal(log.q, run.q)
    assert _rel(log.tau, run.tau) < 1e-12
