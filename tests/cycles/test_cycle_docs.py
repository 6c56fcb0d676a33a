"""The numbers docs/cycles.md quotes are the ones the code computes (each is formatted as the
page prints it and looked up in the page's text)."""

from pathlib import Path

import numpy as np
import pytest

import backhoe
from backhoe.cycles.analysis import analyze_cycle

# the page's text with every run of whitespace (line breaks included) as one space
DOC = " ".join((Path(__file__).parents[2] / "docs" / "cycles.md").read_text("utf-8").split())


def quoted(text):
    text = " ".join(text.split())
    assert text in DOC, f"docs/cycles.md should say {text!r}"


@pytest.fixture(scope="module")
def mini():
    return backhoe.load_machine("mini-backhoe")


@pytest.fixture(scope="module")
def paper(mini):
    return analyze_cycle(mini, "paper-dig", dt=0.01)


def test_durations_in_the_table(mini):
    swing = backhoe.load_machine("mini-backhoe-swing")
    for m, name in ((mini, "trench-dig"), (mini, "work-cycle"), (swing, "work-cycle-swing")):
        t = backhoe.sample_cycle(m, name).t[-1]
        quoted(f"({t:.1f} s)")


def test_trench_dig_numbers(mini):
    r = analyze_cycle(mini, "trench-dig", dt=0.01, soil="loam", terrain="flat:-0.6")
    F = np.linalg.norm(r.soil_force, axis=1)
    i = int(np.argmax(F))
    quoted(f"peak soil force is {F[i] / 1e3:.2f} kN at {r.soil.depth[i]:.3f} m depth")
    quoted(f"capacity ({r.soil.payload_mass.max():.1f} kg)")
    worst = max(r.relief, key=lambda x: x.ratio)
    quoted(f"is {worst.ratio:.2f} x relief\n({worst.cylinder} cylinder, {worst.chamber} side, "
           f"at t = {worst.t:.2f} s)")  # fmt: skip
    assert r.within_relief
    cut = r.soil.cutting
    seg = r.trajectory.segment
    rake = np.degrees(r.soil.rake)
    pen, drag, curl = (seg == k for k in range(3))
    ends = [rake[pen][0], rake[pen][-1], rake[drag][-1], rake[curl & cut].min()]
    quoted(
        "from {:.0f} deg at entry to {:.0f} deg at full depth and {:.0f} deg at the end".format(
            *ends[:3]
        )
    )
    quoted(f"falls to {ends[3]:.0f} deg as the bucket curls out")
    assert ends[3] < 20.0  # "below 20 deg the soil force fades out with the rake"
    assert np.all(rake[(pen | drag) & cut] >= ends[2] - 1e-9)  # "neither bulldozes nor scoops"
    names = {r.trajectory.segment_names[k] for k in np.unique(r.trajectory.segment[cut])}
    assert names == {"penetrate", "drag", "curl"}


def test_trench_dig_other_models_and_presets(mini):
    def run(soil, model):
        return analyze_cycle(
            mini, "trench-dig", dt=0.01, soil=soil, soil_model=model, terrain="flat:-0.6"
        )

    peak = {}
    for model in ("mckyes", "balovnev"):
        peak[model] = np.linalg.norm(run("loam", model).soil_force, axis=1).max()
    b = {x.cylinder: x for x in run("loam", "balovnev").relief}["bucket"]
    quoted(f"Balovnev's model gives {peak['balovnev'] / 1e3:.2f} kN in loam\n"
           f"({peak['balovnev'] / peak['mckyes']:.2f} times McKyes' peak")  # fmt: skip
    quoted(f"({b.ratio:.2f} x relief, above it for {b.share * 100:.1f} % of the cycle)")
    ratios = {}
    for soil in ("clay-loam", "clay", "sandy-loam"):
        for model in ("mckyes", "balovnev"):
            r = run(soil, model)
            ratios[soil, model] = (max(x.ratio for x in r.relief), r.within_relief)
    quoted(f"(clay-loam {ratios['clay-loam', 'mckyes'][0]:.2f} x, clay "
           f"{ratios['clay', 'mckyes'][0]:.2f} x relief)")  # fmt: skip
    assert not ratios["clay-loam", "mckyes"][1] and not ratios["clay", "mckyes"][1]
    assert ratios["sandy-loam", "mckyes"][1] and ratios["sandy-loam", "balovnev"][1]


def test_paper_dig_relief_numbers(paper):
    r = {x.cylinder: x for x in paper.relief}
    arm, bucket = r["arm"], r["bucket"]
    quoted(f"above relief for {arm.share * 100:.1f} % of the {paper.t[-1]:.1f} s (worst "
           f"{arm.ratio:.2f} x relief at\nt = {arm.t:.2f} s)")  # fmt: skip
    quoted(f"bucket cylinder for {bucket.share * 100:.1f} % (worst {bucket.ratio:.2f} x relief at "
           f"t = {bucket.t:.2f} s)")  # fmt: skip
    assert not r["boom"].exceeded


def test_paper_dig_tip_against_the_ground(mini, paper):
    breakout_tip = backhoe.tip_position(mini, mini.state("paper-breakout").q)
    quoted(f"the tip is at y = {breakout_tip[1]:.3f} m (base frame)")
    y = paper.tip[:, 1]
    k = int(np.argmin(y))
    quoted(f"lowest point is y = {y[k]:.3f} m at t = {paper.t[k]:.2f} s")
    quoted(f"ends {y[-1]:.3f} m above the foot pin")
    assert not np.any(y < breakout_tip[1])  # "would never act"
    below = y < y[0]
    quoted(f"(y = {y[0]:.3f} m) the tip is\nbelow it only from t = {paper.t[below][0]:.2f} to "
           f"{paper.t[below][-1]:.2f} s")  # fmt: skip
    x = paper.tip[below, 0]
    quoted(
        f"(x = {x.min():.2f}-{x.max():.2f} m; the breakout tip is at x = {breakout_tip[0]:.3f} m)"
    )


def test_trench_dig_geometry(mini):
    tr = backhoe.sample_cycle(mini, "trench-dig")
    tip = backhoe.tip_position(mini, tr.q)
    seg = tr.segment
    quoted(f"The tip enters at ({tip[0, 0]:.2f}, {tip[0, 1]:.2f}) m")
    pen_end = tip[seg == 0][-1]
    drag_end = tip[seg == 1][-1]
    quoted(f"goes {tip[0, 1] - pen_end[1]:.2f} m down")
    quoted(f"is dragged {pen_end[0] - drag_end[0]:.2f} m toward the machine at that depth")
    phi = np.degrees(backhoe.bucket_angle(mini, tr.q))
    quoted(f"the bucket turns {phi[0] - phi[seg == 0][-1]:.0f} deg toward the machine")


def test_pump_numbers(mini):
    for name in ("work-cycle", "paper-dig"):
        d = backhoe.pump_demand(mini, name, dt=0.01)
        quoted(
            f"`{name}` needs up to {d.peak_flow * 6e4:.2f} L/min at t = {d.peak_flow_time:.2f} s"
        )
        quoted(f"{d.shortest_cycle_time:.2f} s (limited by {d.limited_by})")
        quoted(f"instead of its {d.duration:.2f} s")
        assert d.deliverable == (name == "work-cycle")
        if name == "paper-dig":
            quoted(f"reaches {d.peak_power / 1e3:.2f} kW at t = {d.peak_power_time:.2f} s")
            quoted(f"pump pressures up to {d.pump_pressure.max() / 1e6:.2f} MPa")
        else:
            quoted(f"of {d.flow_available * 6e4:.2f} L/min available (deliverable: yes)")
            quoted(f"up to {d.peak_power / 1e3:.2f} kW of shaft power")
    quoted(f"x 0.95 = {mini.circuit.pump.max_flow * 6e4:.2f} L/min, "
           f"{mini.circuit.pump.power_limit / 1e3:.2f} kW")  # fmt: skip
