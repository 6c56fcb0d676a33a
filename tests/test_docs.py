"""Docs that can fail: numbers quoted in docs/soil.md, docs/conventions.md and the README's Python
API section, recomputed with the engine (docs/paper.md's are in tests/cross/test_paper.py).

Each check formats the engine's value as the page prints it and looks for that text, so a page
goes stale the moment the engine changes. Timings quoted in the docs are measurements, not checked.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import backhoe

ROOT = Path(__file__).parents[1]
SOIL_MD = (ROOT / "docs" / "soil.md").read_text()
README = (ROOT / "README.md").read_text()
CONVENTIONS_MD = (ROOT / "docs" / "conventions.md").read_text()
SIMULATION_MD = " ".join((ROOT / "docs" / "simulation.md").read_text().split())


def _script(name):
    """The module docs/figures/<name>.py, loaded from its file."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "docs" / "figures" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _figure_script():
    return _script("make_soil_figure")


def _md_table(text, heading):
    """Rows (list of cells) of the first markdown table after the line `heading`."""
    lines = text.split(f"\n{heading}\n", 1)[1].splitlines()
    rows, started = [], False
    for line in lines:
        if line.startswith("|"):
            started = True
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if not set("".join(cells)) <= set("-: "):
                rows.append(cells)
        elif started:
            break
    return rows


TEXT = " ".join(SOIL_MD.split())


def _says(text):
    assert " ".join(text.split()) in TEXT, f"docs/soil.md should say {text!r}"


@pytest.mark.parametrize("soil", backhoe.soil.soil_names())
def test_soil_md_cross_model_tables(soil):
    fig = _figure_script()
    for heading, key, values, rake in (
        (fig.depth_heading(soil), "d [m]", fig.TABLE_DEPTHS, fig.RAKE),
        (fig.rake_heading(soil), "rake [deg]", fig.TABLE_RAKES_DEG, np.radians(fig.TABLE_RAKES_DEG)),
    ):  # fmt: skip
        header, *rows = _md_table(SOIL_MD, heading)
        assert header == [key, "mckyes", "balovnev", "zelenin", "constant"]
        assert [float(r[0]) for r in rows] == pytest.approx(values)
        depth = values if key == "d [m]" else fig.DEPTH
        forces = fig.forces(soil, depth, rake)
        for i, row in enumerate(rows):
            assert row[1:] == [f"{forces[m][i] / 1e3:.2f}" for m in header[1:]], (soil, row[0])


def test_soil_md_preset_table():
    _, *rows = _md_table(SOIL_MD, "## Soil presets (`load_soil(name_or_path)`, `soil_names()`)")
    assert {r[0] for r in rows} == set(backhoe.soil.soil_names())
    fig = _figure_script()
    for name, gamma, c, c_a, phi, delta, tags in rows:
        s = backhoe.soil.load_soil(name)
        got = [s.gamma / 1e3, s.c / 1e3, s.c_a / 1e3, np.degrees(s.phi), np.degrees(s.delta)]
        np.testing.assert_allclose(
            got, [float(x) for x in (gamma, c, c_a, phi, delta)], err_msg=name
        )
        text = (fig.PRESETS / f"{name}.toml").read_text()
        for tag in tags.split(", "):  # every source the row names is cited in the file
            assert tag in text, (name, tag)
            assert tag in SOIL_MD.split("## Soil presets", 1)[1].split("[TSP] ", 1)[1]


def test_soil_md_balovnev_table_and_statements():
    fig = _figure_script()
    names = backhoe.soil.soil_names()
    header, *rows = _md_table(
        SOIL_MD, "(`make_soil_figure.py`; `tests/test_docs.py` recomputes them):"
    )
    assert header[0] == "preset" and rows == fig.balovnev_rows(names)
    ratio = {r[0]: float(r[-1]) for r in rows}
    cohesive = [ratio[n] for n in ("loam", "clay-loam", "clay")]
    _says(f"Balovnev now gives {min(ratio.values()):.2f}-{max(ratio.values()):.2f} times")
    _says(f"Balovnev is {min(cohesive):.2f}-{max(cohesive):.2f} times the FEE's H at 0.2 m")
    edge = {}
    for n in names:
        r = fig.results(n, fig.DEPTH, fig.RAKE)
        edge[n] = float(r["balovnev"].terms["cutting_edge"] / r["mckyes"].horizontal)
    _says(f"{edge['dry-sand']:.2f}-{edge['gravel']:.2f} times the FEE's H in dry sand and gravel, "
          f"{edge['sandy-loam']:.2f} times in sandy loam and "
          f"{min(edge[n] for n in ('loam', 'clay-loam', 'clay')):.2f}-"
          f"{max(edge[n] for n in ('loam', 'clay-loam', 'clay')):.2f} times")  # fmt: skip
    # the side plates' adhesion: the same call without c_a
    parts = []
    for n in ("loam", "clay-loam", "clay"):
        soil = backhoe.soil.load_soil(n)
        full = fig.results(n, fig.DEPTH, fig.RAKE)["balovnev"].terms["side_plates"]
        dry = backhoe.soil.soil_force("balovnev", replace(soil, c_a=0.0), fig.DEPTH, fig.WIDTH,
                                      fig.RAKE, bucket=fig.BUCKET).terms["side_plates"]  # fmt: skip
        parts.append((float(full - dry) / 1e3, float(full) / 1e3))
    (a1, t1), (a2, t2), (a3, t3) = parts
    _says(f"{a1:.2f} kN of loam's {t1:.2f} kN side-plate term, {a2:.2f} of clay-loam's {t2:.2f} "
          f"and {a3:.2f} of clay's {t3:.2f}")  # fmt: skip
    old = replace(backhoe.soil.load_soil("loam"), delta=np.radians(10.0), c_a=0.0)
    b = backhoe.soil.soil_force("balovnev", old, fig.DEPTH, fig.WIDTH, fig.RAKE, bucket=fig.BUCKET)
    m = backhoe.soil.soil_force("mckyes", old, fig.DEPTH, fig.WIDTH, fig.RAKE)
    _says(f"the cutting edge is {float(b.terms['cutting_edge']) / 1e3:.2f} kN")
    _says(f"next to the FEE's H of {float(m.horizontal) / 1e3:.2f} kN")


def test_soil_md_agreement_band_and_rake_numbers(monkeypatch):
    fig = _figure_script()
    rake = np.radians(np.linspace(20.0, 90.0, 141))
    band = []
    for n in ("dry-sand", "gravel"):
        f = fig.forces(n, fig.DEPTH, rake)
        r = f["balovnev"] / f["mckyes"]
        band.append(f"{r.min():.2f}-{r.max():.2f}")
    _says(f"Balovnev's |F| is {band[0]} times the FEE's in dry sand and {band[1]} times in gravel")
    f = fig.forces("dry-sand", 0.01)
    _says(f"at 45 deg and d = 0.01 m the ratio is {float(f['balovnev'] / f['mckyes']):.2f}")
    # "Why the range stops at 90 deg": the factors evaluated up to 110 deg, as a first version did
    with monkeypatch.context() as patch:
        patch.setattr(backhoe.soil.models, "RAKE_MAX", np.radians(110.0))
        f = fig.forces("sandy-loam", fig.DEPTH, np.radians([45.0, 90.0, 110.0]))
    _says("sandy loam at 0.2 m was {:.2f} kN at 45 deg, {:.2f} kN at 90 deg and {:.2f} kN\nat 110 deg"
          .format(*f["mckyes"] / 1e3).replace("\n", " "))  # fmt: skip
    _says("while Balovnev's stress field gave {:.2f} kN there".format(f["balovnev"][2] / 1e3))
    # rake_fade as the page writes it: continuous, 1 inside 20-90 deg, zero at 0 and 180 deg
    a = np.radians([0.0, 10.0, 20.0, 90.0, 135.0, 180.0])
    np.testing.assert_allclose(backhoe.soil.models.rake_fade(a), [0, 0.5, 1, 1, 0.5, 0], atol=1e-12)


def test_soil_md_by_hand_cli_run():
    import json

    from backhoe.cli.main import main

    cmd = "backhoe soil --model mckyes --soil loam --depth 0.2 --width 0.6 --rake 45 --json"
    assert cmd in SOIL_MD
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(argv=cmd.split()[1:]) == 0
    printed = json.loads(SOIL_MD.split(cmd, 1)[1].split("```json", 1)[1].split("```", 1)[0])
    got = json.loads(out.getvalue())
    assert printed.keys() == got.keys()
    for key in ("force", "horizontal", "vertical", "failure_angle"):
        assert printed[key] == pytest.approx(got[key], rel=1e-12), key
    assert printed["terms"] == pytest.approx(got["terms"], rel=1e-12)
    # the hand check the page writes out
    loam = backhoe.soil.load_soil("loam")
    alpha, delta = np.radians(45.0), loam.delta
    F = sum(got["terms"].values())
    ca = loam.c_a * 0.6 * 0.2 / np.sin(alpha)
    r = backhoe.soil.soil_force("mckyes", loam, 0.2, 0.6, alpha)
    assert float(r.adhesion) == pytest.approx(ca, rel=1e-12)
    H = F * np.sin(alpha + delta) + ca * np.cos(alpha)
    V = -F * np.cos(alpha + delta) + ca * np.sin(alpha)
    assert (H, V) == pytest.approx((got["horizontal"], got["vertical"]), rel=1e-12)
    _says(f"so F = {' + '.join(f'{t:.2f}' for t in got['terms'].values())} = {F:.2f} N")
    _says(f"= {ca:.2f} N")
    _says(f"= {F * np.sin(alpha + delta):.2f} + {ca * np.cos(alpha):.2f} = {H:.2f} N")
    _says(f"= {-F * np.cos(alpha + delta):.2f} + {ca * np.sin(alpha):.2f} = {V:.2f} N")
    _says(f"|F| = hypot(H, V) = {np.hypot(H, V):.2f} N")
    assert "unsourced" in r.provenance["vertical"] or "FEE" in r.provenance["vertical"]
    z = replace(loam, blow_count=6.0)
    assert (
        backhoe.soil.soil_force("zelenin", z, 0.2, 0.6, alpha)
        .provenance["vertical"]
        .startswith("unsourced")
    )


def test_soil_md_mobilisation_numbers():
    """The build-up the page quotes, from mobilisation_rate integrated over the advance (scipy)
    against the page's closed forms."""
    from scipy.integrate import solve_ivp

    from backhoe.soil.interaction import MOBILISATION_DISTANCE as XM
    from backhoe.soil.interaction import mobilisation_rate

    assert f"x_m = `MOBILISATION_DISTANCE` = {XM:g} m" in TEXT

    def rate(v):  # dm/dx at unit speed along the cut (v = +-1 m/s), in contact
        def f(x, m):
            return mobilisation_rate(m, np.array([v]), np.array([1.0]), np.array([True]))

        return f

    x = np.array([1.0, 2.0, 3.0]) * XM
    up = solve_ivp(rate(1.0), (0, x[-1]), [0.0], t_eval=x, rtol=1e-10, atol=1e-12).y[0]
    _says("reaches {:.0f} % of the limit force after 1 cm of advance (1 - e^-1), {:.0f} % after "
          "2 cm and {:.0f} % after 3 cm".format(*up * 100))  # fmt: skip
    down = solve_ivp(rate(-1.0), (0, XM), [1.0], rtol=1e-10, atol=1e-12, dense_output=True)
    x0 = XM * np.log(2.0)
    assert down.sol(x0)[0] == pytest.approx(0.0, abs=1e-7)
    _says(f"to zero after x_m ln 2 = {x0 * 1e3:.1f} mm from full mobilisation")
    at_rest = mobilisation_rate(np.array([0.4]), np.array([0.0]), np.array([0.0]), np.array([True]))
    assert at_rest[0] == 0.0  # "at rest: dm/dt = 0"


@pytest.fixture(scope="module")
def work_cycle_in_loam():
    m = backhoe.load_machine("mini-backhoe")
    return {
        "mckyes": backhoe.analyze_cycle(m, "work-cycle", soil="loam", soil_model="mckyes",
                                        terrain="flat:-0.6"),
        "balovnev": backhoe.analyze_cycle(m, "work-cycle", soil="loam", soil_model="balovnev",
                                          terrain="flat:-0.6"),
        "shallow": backhoe.analyze_cycle(m, "work-cycle", soil="loam", soil_model="mckyes",
                                         terrain="flat:-0.8"),
    }  # fmt: skip


def test_soil_md_digging_path_numbers(work_cycle_in_loam):
    r = work_cycle_in_loam["mckyes"]
    F = np.linalg.norm(r.soil_force, axis=1)
    i = int(np.argmax(F))
    assert r.trajectory.segment[i] == 0  # "at the end of penetration": segment 0, penetrate
    _says(f"peaks at {F[i] / 1e3:.2f} kN at the end of penetration (depth {r.soil.depth[i]:.2f} m, "
          f"rake {np.degrees(r.soil.rake[i]):.0f} deg)")  # fmt: skip
    k = int(np.argmax(r.soil.mobilisation > 0.95))
    assert r.trajectory.segment[k] == 0  # "during penetration"
    _says(f"the mobilisation reaches 0.95 at t = {r.t[k]:.2f} s, during penetration")
    mass, volume = r.soil.payload_mass.max(), r.soil.payload_volume.max()
    _says(f"fills with {mass:.1f} kg ({volume * 1e3:.0f} L)")
    e = {k: v[-1] / 1e3 for k, v in r.energy.items()}
    _says(f"{e['soil_work']:.2f} kJ of the {e['actuator_work']:.2f} kJ")
    _says(f"{e['payload_work']:.2f} kJ into lifting the payload")
    # "the two add up to the actuator work": the cycle ends at rest where it started
    assert e["soil_work"] + e["payload_work"] == pytest.approx(e["actuator_work"], abs=5e-3)
    _says(f"needs {r.cylinders.pressure_ratio[:, 2].max():.2f} times the bucket cylinder's relief")
    assert not r.within_relief  # "beyond the machine with either model"
    b = work_cycle_in_loam["balovnev"]
    Fb = np.linalg.norm(b.soil_force, axis=1).max()
    _says(f"Balovnev's model gives {Fb / 1e3:.1f} kN on the same path "
          f"({b.cylinders.pressure_ratio[:, 2].max():.2f} times its relief pressure)")  # fmt: skip
    assert not b.within_relief
    assert work_cycle_in_loam["shallow"].within_relief  # "at y = -0.8 m ... the machine makes it"


def test_simulation_md_convergence_rows():
    """The 1 ms and 0.2 ms rows of docs/simulation.md's convergence table (compiled kernel,
    about 3 s) and the stall it describes at flat:-0.6."""
    fig = _script("make_convergence_figure")
    work = {}
    for ground in fig.GROUNDS:
        for dt in (1e-3, 0.2e-3):
            r = fig.run(ground, dt)
            row = (f"| {ground} | {dt * 1e3:g} | {'yes' if r['success'] else 'no'} | "
                   f"{r['payload'] * 1e3:.2f} | {r['soil_work'] / 1e3:.3f} | "
                   f"{r['force'].max() / 1e3:.2f} |")  # fmt: skip
            assert row in SIMULATION_MD, row
            work[ground, dt] = r["soil_work"]
    w1, w02 = work["flat:-0.6", 1e-3], work["flat:-0.6", 0.2e-3]
    assert f"changes by {abs(w1 - w02) / w02 * 100:.0f} % between 1 and 0.2 ms" in SIMULATION_MD
    assert work["flat:-0.8", 1e-3] == pytest.approx(work["flat:-0.8", 0.2e-3], rel=1e-3)
    m = backhoe.load_machine("mini-backhoe")
    r = backhoe.simulate(m, "work-cycle", soil="loam", soil_model="mckyes", terrain="flat:-0.6")
    limited = np.abs(r.tau - r.tau_command) > 1e-6
    stop = r.q[:, 2] > backhoe.joint_limits(m)[2, 1]
    assert (
        f"bucket cylinder is at relief from t = {r.t[limited[:, 2]][0]:.2f} s, the bucket reaches "
        f"its stroke end at t = {r.t[stop][0]:.2f} s and the arm cylinder is at relief from "
        f"t = {r.t[limited[:, 1]][0]:.2f} s" in SIMULATION_MD
    )


def test_conventions_md_gravity():
    three, four = (backhoe.load_machine(n) for n in ("mini-backhoe", "mini-backhoe-swing"))
    assert "gravity is `(0, -9.81, 0)` m/s^2" in " ".join(CONVENTIONS_MD.split())
    assert "gravity is `(0, 0, -9.81)`" in " ".join(CONVENTIONS_MD.split())
    np.testing.assert_array_equal(three.gravity, [0.0, -9.81, 0.0])
    np.testing.assert_array_equal(four.gravity, [0.0, 0.0, -9.81])


def test_readme_quoted_torques():
    m = backhoe.load_machine("mini-backhoe")
    st = m.state("paper-breakout")
    tau = backhoe.inverse_dynamics(m, st.q, st.qd, st.qdd, load=st.load, conventions="paper")
    assert f"tau = {', '.join(f'{t:.2f}' for t in tau)} N m" in README


def test_readme_python_api_block():
    """The README's Python API block runs as printed (its simulation lines aside: they take
    minutes and are the simulation tests' business) and its commented shapes and numbers hold."""
    block = README.split("## Python API", 1)[1].split("```python", 1)[1].split("```", 1)[0]
    lines = [ln for ln in block.splitlines() if not re.search(r"\b(simulate|sim|mc)\b", ln)]
    ns: dict = {}
    with contextlib.redirect_stdout(io.StringIO()):
        exec(compile("\n".join(lines), "README.md", "exec"), ns)
    m, st = ns["m"], ns["st"]
    assert ns["M"].shape == (3, 3) and ns["C"].shape == (3, 3) and ns["G"].shape == (3,)
    assert ns["J"].shape == (6, 3) and ns["p"].shape == (3,) and ns["s"].shape == (3,)
    assert ns["tau"].shape == (100_000, 3) and ns["ik"].success
    np.testing.assert_allclose(ns["q_back"], st.q, atol=1e-9)
    rating = backhoe.max_digging_force(m, kind="bucket", standard="ISO 6015")
    assert f'# {rating.force:.0f} N, limited_by "{rating.limited_by}"' in block


def _hydraulic_numbers():
    return _script("hydraulic_numbers")


@pytest.fixture(scope="module")
def hydraulic_runs():
    """The runs docs/simulation.md's "Hydraulic actuation" quotes (ROS2, 1 ms, compiled)."""
    fig = _hydraulic_numbers()
    return fig, {
        "loads": fig.summary(fig.work_cycle()),
        "loam": fig.summary(fig.work_cycle(soil="loam", terrain="flat:-0.8")),
        "hold": fig.passive_hold(),
    }


def test_simulation_md_hydraulic_numbers(hydraulic_runs):
    """Every number of "Hydraulic actuation" recomputed, and the physics the prose draws from
    them: the audit balances (issue 12 sec. 5: 0.5 % of the pump energy), neither run reaches a
    relief or the pump's cut-off, the loaded run loses the bucket's tracking."""
    fig, runs = hydraulic_runs
    for text in fig.statements(runs):
        assert " ".join(text.split()) in SIMULATION_MD, text
    m = backhoe.load_machine("mini-backhoe")
    c = m.circuit
    loads, loam = runs["loads"], runs["loam"]
    for s in (loads, loam):
        assert s["closure"] < 5e-3
        assert s["pump_q"] < c.pump.max_flow * 60e3  # "flow sharing does not act"
    # "no relief acts": the loaded run fails on tracking alone (the oil spring under the load step)
    assert loads["pump_p"] < c.pump.max_pressure / 1e6 - 1.0
    assert loads["p_peak"].max() < c.reliefs.ports.min() / 1e6
    assert loads["error_deg"][2] > 1.0
    assert not loads["success"] and loam["success"]
    assert loam["p_peak"].max() < c.pump.max_pressure / 1e6
    assert f"{c.pump.max_flow * 60e3:.2f} L/min" in SIMULATION_MD
    hyd_md = " ".join((ROOT / "docs" / "hydraulics.md").read_text().split())
    assert f"closes to {max(loads['closure'], loam['closure']) * 100:.2f} %" in hyd_md


def test_simulation_md_hydraulic_step_table():
    fig = _hydraulic_numbers()
    for row in fig.step_rows():
        assert row in SIMULATION_MD, row


def test_circuit_figure_script_draws(tmp_path):
    """docs/figures/make_circuit_figure.py runs on the preset and writes its PNG."""
    mod = _script("make_circuit_figure")
    out = tmp_path / "circuit.png"
    mod.main(["--out", str(out)])
    assert out.stat().st_size > 10_000
    assert "figures/circuit-schematic.png" in (ROOT / "docs" / "hydraulics.md").read_text()
