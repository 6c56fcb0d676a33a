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
from pathlib import Path

import numpy as np
import pytest

import backhoe

ROOT = Path(__file__).parents[1]
SOIL_MD = (ROOT / "docs" / "soil.md").read_text()
README = (ROOT / "README.md").read_text()
CONVENTIONS_MD = (ROOT / "docs" / "conventions.md").read_text()


def _figure_script():
    spec = importlib.util.spec_from_file_location(
        "make_soil_figure", ROOT / "docs" / "figures" / "make_soil_figure.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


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


@pytest.mark.parametrize(
    "heading, soil", [("Loam:", "loam"), ("Sandy loam:", "sandy-loam"), ("Clay loam:", "clay-loam")]
)
def test_soil_md_cross_model_tables(heading, soil):
    header, *rows = _md_table(SOIL_MD, heading)
    assert header == ["d [m]", "mckyes", "balovnev", "zelenin", "constant"]
    depth = np.array([float(r[0]) for r in rows])
    forces = _figure_script().forces(soil, depth)
    for i, row in enumerate(rows):
        computed = [f"{forces[m][i] / 1e3:.2f}" for m in header[1:]]
        assert row[1:] == computed, (soil, row[0])


def test_soil_md_preset_table():
    _, *rows = _md_table(SOIL_MD, "## Soil presets (`load_soil(name_or_path)`, `soil_names()`)")
    assert {r[0] for r in rows} == set(backhoe.soil.soil_names())
    for name, gamma, c, c_a, phi, delta, _ in rows:
        s = backhoe.soil.load_soil(name)
        got = [s.gamma / 1e3, s.c / 1e3, s.c_a / 1e3, np.degrees(s.phi), np.degrees(s.delta)]
        np.testing.assert_allclose(
            got, [float(x) for x in (gamma, c, c_a, phi, delta)], err_msg=name
        )


def test_soil_md_batched_soil_error_message():
    quoted = re.search(r"\(``(Soil `gamma` must be[^`]*?)``\)", SOIL_MD).group(1)
    quoted = " ".join(quoted.split())  # the page wraps it over two lines
    loam = backhoe.soil.load_soil("loam")
    with pytest.raises(backhoe.InputError) as err:
        backhoe.soil.Soil(np.array([15e3, -1.0]), loam.c, loam.c_a, loam.phi, loam.delta)
    assert str(err.value) == quoted


@pytest.fixture(scope="module")
def work_cycle_in_loam():
    m = backhoe.load_machine("mini-backhoe")
    return {
        model: backhoe.analyze_cycle(
            m, "work-cycle", soil="loam", soil_model=model, terrain="flat:-0.6"
        )
        for model in ("mckyes", "balovnev")
    }


def test_soil_md_digging_path_numbers(work_cycle_in_loam):
    r = work_cycle_in_loam["mckyes"]
    F = np.linalg.norm(r.soil_force, axis=1)
    i = int(np.argmax(F))
    assert r.trajectory.segment[i] == 0  # "at the end of penetration": segment 0, penetrate
    assert (
        f"peaks at {F[i] / 1e3:.2f} kN at the end of penetration (depth {r.soil.depth[i]:.2f} m, "
        f"rake {np.degrees(r.soil.rake[i]):.0f} deg)" in " ".join(SOIL_MD.split())
    )
    mass, volume = r.soil.payload_mass.max(), r.soil.payload_volume.max()
    assert f"fills with {mass:.1f} kg ({volume * 1e3:.0f} L)" in SOIL_MD
    e = {k: v[-1] / 1e3 for k, v in r.energy.items()}
    text = " ".join(SOIL_MD.split())
    assert f"{e['soil_work']:.2f} kJ of the {e['actuator_work']:.2f} kJ" in text
    assert f"{e['payload_work']:.2f} kJ into lifting the payload" in text
    # "the two add up to the actuator work": the cycle ends at rest where it started
    assert e["soil_work"] + e["payload_work"] == pytest.approx(e["actuator_work"], abs=5e-3)
    b = work_cycle_in_loam["balovnev"]
    Fb = np.linalg.norm(b.soil_force, axis=1).max()
    ratio = b.cylinders.pressure_ratio[:, 2].max()
    assert f"Balovnev's model gives {Fb / 1e3:.1f} kN on the same path" in text
    assert f"({ratio:.1f} times its relief pressure)" in text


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
