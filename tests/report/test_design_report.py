"""The design report (`backhoe report`): its content against the API, and its rendering in a
real headless browser (Debian's chromium)."""

from __future__ import annotations

import dataclasses
import json
import os
import re
import shutil
import subprocess
from html.parser import HTMLParser

import numpy as np
import pytest
from helpers import preset_data

import backhoe
from backhoe.cli.main import main
from backhoe.cycles.analysis import analyze_cycle
from backhoe.design.envelope import working_range
from backhoe.design.lift import lift_chart
from backhoe.design.reactions import cycle_pin_loads
from backhoe.errors import InputError
from backhoe.hydraulics.pins import PIN_NAMES, pin_positions
from backhoe.report.common import pyplot
from backhoe.report.design_report import (
    LIFT_HEIGHTS,
    LIFT_RADII,
    SECTIONS,
    rated_pin_loads,
    rating_set,
    render_design_report,
    write_design_report,
)
from backhoe.report.drawing import draw_machine

IDS = [s.id for s in SECTIONS]


class _Page(HTMLParser):
    """Sections (id -> status), their tables (id -> [rows of cell text]), images' sources."""

    def __init__(self, text):
        super().__init__()
        self.status, self.tables, self.text, self.images = {}, {}, {}, []
        self._sec, self._row, self._cell = None, None, None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "section":
            self._sec = a["id"]
            self.status[self._sec] = a["data-status"]
            self.tables[self._sec], self.text[self._sec] = [], ""
        elif tag == "table" and self._sec:
            self.tables[self._sec].append([])
        elif tag == "tr" and self._sec:
            self._row = []
        elif tag in ("td", "th") and self._row is not None:
            self._cell = ""
        elif tag == "img":
            self.images.append(a["src"])

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self._row.append(self._cell)
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.tables[self._sec][-1].append(self._row)
            self._row = None
        elif tag == "section":
            self._sec = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data
        if self._sec:
            self.text[self._sec] += data


@pytest.fixture(scope="module")
def mini3():
    return backhoe.load_machine("mini-backhoe")


@pytest.fixture(scope="module")
def cycle3(mini3):
    return analyze_cycle(mini3, "work-cycle", dt=0.05)


@pytest.fixture(scope="module")
def page3(mini3, cycle3):
    return render_design_report(mini3, cycles=[cycle3])


@pytest.fixture(scope="module")
def parsed3(page3):
    return _Page(page3)


def test_every_section_in_order_with_its_id(page3, parsed3):
    assert list(parsed3.status) == IDS
    for sid in IDS:
        assert f'href="#{sid}"' in page3, sid  # the table of contents links every section


def test_self_contained(page3, parsed3):
    """No network and no other file: every image is an embedded PNG, no link, no script."""
    assert parsed3.images and all(s.startswith("data:image/png;base64,") for s in parsed3.images)
    assert not re.search(r"(src|href)=\"(?!data:|#)", page3)
    assert "<script" not in page3 and "<link" not in page3 and "url(" not in page3


def _table_of(parsed, section, first):
    """The rows of the table in `section` whose header starts with the cells `first`."""
    (rows,) = [t for t in parsed.tables[section] if t[0][: len(first)] == first]
    return rows[0], rows[1:]


def _rating_table(parsed):
    return _table_of(parsed, "ratings", ["#", "standard"])


@pytest.fixture(scope="module")
def rated3(mini3):
    return rating_set(mini3)


def test_ratings_match_the_api(rated3, parsed3):
    _, rows = _rating_table(parsed3)
    # 2 standards x 2 kinds x (positioned, envelope) gravity off, then positioned gravity on
    assert len(rows) == len(rated3) == 12
    for row, (rule, r) in zip(rows, rated3, strict=True):
        assert row[1] == r.standard and row[3] == rule and row[4] == ("on" if r.gravity else "off")
        assert row[5] == f"{r.force / 1e3:.2f}" and row[6] == r.limited_by
        assert row[8] == ", ".join(f"{x:.1f}" for x in np.degrees(r.q))


def test_rating_pressures_are_force_over_area(mini3, rated3, parsed3):
    """Each cylinder's pressures are |f| / (count A) on its loaded side, computed here from the
    cylinder data (cap side when pushing, annulus when pulling), the other side at zero; the
    limiting cylinder is at its limit pressure (ratio 1)."""
    _, rows = _table_of(parsed3, "ratings", ["#", "cylinder"])
    assert len(rows) == 3 * len(rated3)
    cyl = {c.name: c for c in mini3.hydraulics.cylinders}
    for row in rows:
        c, f = cyl[row[1]], float(row[3]) * 1e3
        p_cap, p_rod = float(row[4]) * 1e6, float(row[5]) * 1e6
        loaded, idle = (p_cap, p_rod) if f >= 0 else (p_rod, p_cap)
        area = c.count * (c.cap_area if f >= 0 else c.rod_area)
        assert loaded == pytest.approx(abs(f) / area, rel=2e-3, abs=6e3) and idle == 0
        if row[9] == "yes":
            assert row[8] == "1.000" and row[4 if f >= 0 else 5] == row[7]


def test_pin_loads_at_the_ratings_close_the_statics(mini3, rated3, parsed3):
    """The pin loads at the ISO 6015 positioned ratings come from a per-body Newton-Euler
    balance; the cylinder forces it finds equal the rating's (a moment balance about each joint),
    and the table shows its pin loads."""
    at = rated_pin_loads(mini3, rated3)
    assert [r.kind for r, _ in at] == ["bucket", "arm"]
    for r, loads in at:
        np.testing.assert_allclose(loads.cylinder_force, r.cylinder_forces, rtol=1e-9, atol=1e-6)
    _, rows = _table_of(parsed3, "pin-loads", ["pin", "body", "bucket digging force: |F| [kN]"])
    assert [tuple(row[:2]) for row in rows] == list(at[0][1].connections)
    for c, row in enumerate(rows):
        assert row[2] == f"{at[0][1].magnitude[c] / 1e3:.2f}"
        assert row[4] == f"{at[1][1].magnitude[c] / 1e3:.2f}"


def test_cycle_pin_load_peaks(mini3, cycle3, parsed3):
    cpl = cycle_pin_loads(mini3, cycle3)
    _, rows = _table_of(parsed3, "pin-loads", ["pin", "body", "peak |F| [kN]"])
    peaks = cpl.pin_peaks()
    assert [r[0] for r in rows] == list(peaks)
    for row in rows:
        p = peaks[row[0]]
        assert row[1] == p.body and row[2] == f"{p.force / 1e3:.2f}" and row[5] == f"{p.t:.3f}"


def test_lift_chart_matches_the_api(mini3, parsed3):
    """Every cell is the chart's rated mass [kg] and the letter of what limits it."""
    assert parsed3.status["lift"] == "ok"
    for over, rows in zip(("front", "side"), parsed3.tables["lift"], strict=True):
        chart = lift_chart(mini3, LIFT_RADII, LIFT_HEIGHTS, over=over)
        assert rows[0][1:] == [f"{r:g} m" for r in LIFT_RADII]
        for i, row in enumerate(rows[1:]):
            for j, cell in enumerate(row[1:]):
                limit = chart.limit[i, j]
                mass = f"{chart.rated_mass[i, j]:.0f} {limit[0].upper()}"
                want = "-" if limit == "unreachable" else mass
                assert cell == want, (over, i, j)


def test_lift_without_a_carrier_says_so(mini3):
    bare = mini3.replace(carrier=None)
    parsed = _Page(render_design_report(bare, sections=[s for s in SECTIONS if s.id == "lift"]))
    assert parsed.status == {"lift": "missing"} and "[carrier]" in parsed.text["lift"]


def test_machine_tables_match_the_data(mini3, parsed3):
    tables = {t[0][0]: t for t in parsed3.tables["machine"]}
    for row, c in zip(tables["cylinder"][1:], mini3.hydraulics.cylinders, strict=True):
        assert row[0] == c.name
        assert row[2] == f"{c.bore * 1e3:.1f}" and row[7] == f"{c.relief_pressure / 1e6:.2f}"
        assert float(row[6]) == pytest.approx((c.length_max - c.length_min) * 1e3, abs=0.05)
    for row, a in zip(tables["joint"][1:], mini3.a, strict=True):
        assert row[2] == f"{a:.4f}"


def test_cycle_peaks_match_analyze_cycle(parsed3, cycle3):
    (peaks,) = parsed3.tables["cycles"]
    assert len(peaks) - 1 == len(cycle3.peaks)
    scale = {"N": 1e-3, "N m": 1e-3, "Pa": 1e-6, "m^3/s": 6e4, "W": 1e-3}
    for row, p in zip(peaks[1:], cycle3.peaks, strict=True):
        assert row[:2] == [p.quantity, p.item]
        assert row[2] == f"{p.value * scale[p.unit]:+.3f}" and row[5] == f"{p.t:.3f}"
    verdict = "within relief" if cycle3.within_relief else "EXCEEDS RELIEF"
    assert verdict in parsed3.text["cycles"]


def test_missing_data_is_said_not_failed():
    """No hydraulics: the ratings, the working range and the lift chart say what is missing;
    no cycle: the cycles section says how to give one."""
    bare = backhoe.machine_from_dict(preset_data(hydraulics=None), source="no hydraulics")
    parsed = _Page(render_design_report(bare))
    assert list(parsed.status) == IDS
    assert parsed.status["machine"] == "ok"
    for sid in ("ratings", "pin-loads", "working-range", "lift"):
        assert parsed.status[sid] == "missing" and "[hydraulics]" in parsed.text[sid], sid
    assert parsed.status["cycles"] == "missing" and "--cycle" in parsed.text["cycles"]


def _pin_table(machine, origin=(2.0, 1.0)):
    """A pin-table machine file (no masses) with `machine`'s pins at its paper-breakout pose,
    drawn with the boom foot at `origin` [m], and the preset's circuit."""
    pins = pin_positions(machine, machine.state("paper-breakout").q)
    cyl = {c.name: dict(count=c.count, bore=c.bore, rod_diameter=c.rod_diameter,
                        length_min=c.length_min, length_max=c.length_max,
                        relief_pressure_mpa=c.relief_pressure / 1e6)
           for c in machine.hydraulics.cylinders}  # fmt: skip
    return {
        "name": "pin-table",
        "gravity": preset_data()["gravity"],
        "pins": {k: (v + origin).tolist() for k, v in pins.items()},
        "cylinders": {**cyl, "tooth_length": machine.hydraulics.tooth_length},
        "circuit": preset_data()["circuit"],  # the same port reliefs hold the cylinders
    }


def test_pin_table_without_masses(mini3, parsed3, tmp_path):
    """A pin table without masses: drawn at its drawn pose, masses 'not given', ratings as for
    the DH machine it equals, and the cycle it was given is named as needing the masses."""
    m = backhoe.machine_from_dict(_pin_table(mini3), source="pin table")
    path = write_design_report(m, tmp_path, cycles=["work-cycle"])
    parsed = _Page(path.read_text())
    assert list(parsed.status) == IDS and parsed.status["machine"] == "ok"
    assert "state 'drawn'" in parsed.text["machine"]
    (links,) = [t for t in parsed.tables["machine"] if t[0][0] == "joint"]
    assert [r[6] for r in links[1:]] == ["not given"] * 3
    assert parsed.status["ratings"] == "ok"
    _, rows = _rating_table(parsed)
    _, rows_dh = _rating_table(parsed3)
    # the same geometry, the same hydraulic ratings (gravity off; no masses, no gravity on)
    assert [r[5] for r in rows] == [r[5] for r in rows_dh[: len(rows)]] and len(rows) == 8
    assert parsed.status["cycles"] == "missing"
    assert "work-cycle" in parsed.text["cycles"] and "masses" in parsed.text["cycles"]


def test_draw_machine_draws_every_pin(mini3):
    plt = pyplot()
    fig, ax = plt.subplots()
    q = mini3.state("paper-breakout").q
    try:
        drawn = draw_machine(ax, mini3, q)
        ref = pin_positions(mini3, q)
        marks = np.vstack([np.c_[ln.get_xdata(), ln.get_ydata()] for ln in ax.lines
                           if ln.get_marker() in ("o", "x")])  # fmt: skip
        for name in PIN_NAMES:
            np.testing.assert_array_equal(drawn[name], ref[name])
            assert np.min(np.linalg.norm(marks - ref[name], axis=1)) < 1e-12, name
        labels = {t.get_text() for t in ax.texts}
        assert len(labels) == len(PIN_NAMES)
        # side and connecting links too short to span A to C: the four-bar cannot close
        hyd = mini3.hydraulics
        short = dataclasses.replace(hyd.linkage, side_length=0.01, connecting_length=0.01)
        broken = mini3.replace(hydraulics=dataclasses.replace(hyd, linkage=short))
        with pytest.raises(InputError, match="four-bar cannot assemble"):
            draw_machine(ax, broken, q)
    finally:
        plt.close(fig)


def test_cli_writes_the_report(tmp_path, capsys):
    assert main(argv=["report", "--machine", "mini-backhoe", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "report.html").read_text().startswith("<!DOCTYPE html>")
    assert "report.html" in capsys.readouterr().out
    assert main(argv=["report", "--machine", "mini-backhoe", "--out", str(tmp_path),
                      "--state", "nope"]) == 2  # fmt: skip
    assert "state 'nope'" in capsys.readouterr().err


# --- the page in a real browser -------------------------------------------------------------

CHROMIUM = shutil.which("chromium") or (
    "/usr/bin/chromium" if os.path.exists("/usr/bin/chromium") else None
)
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--enable-logging=stderr", "--v=0", "--virtual-time-budget=20000", "--dump-dom"]  # fmt: skip
SENTINEL = "backhoe-report-check-ran"
# Runs in the page: records errors, then on load writes what rendered into the DOM.
CHECK = """<script>
window.__errors = [];
window.addEventListener('error', e => window.__errors.push(
  String(e.message || (e.target && e.target.tagName) || 'error')), true);
window.addEventListener('load', () => {
  const imgs = [...document.images];
  const verdict = {
    images: imgs.length,
    undecoded: imgs.filter(i => !(i.complete && i.naturalWidth > 0)).length,
    sections: [...document.querySelectorAll('section')]
      .filter(s => s.offsetHeight > 0).map(s => s.id),
    errors: window.__errors,
  };
  const out = document.createElement('pre');
  out.id = 'verdict';
  out.textContent = JSON.stringify(verdict);
  document.body.appendChild(out);
  console.log('SENTINEL');
});
</script>""".replace("SENTINEL", SENTINEL)


def _chromium():
    if CHROMIUM is None:
        if os.environ.get("CI"):
            pytest.fail(
                "chromium is not installed (.ci/run installs it): the browser test must run in CI"
            )
        pytest.skip("chromium not installed (apt-get install chromium); CI=1 makes this a failure")
    return CHROMIUM


def _render(page: str, tmp_path):
    """Open `page` with the check script in headless chromium: (verdict, console lines)."""
    path = tmp_path / "page.html"
    path.write_text(page.replace("<head>", "<head>" + CHECK, 1), encoding="utf-8")
    run = subprocess.run(
        [_chromium(), *FLAGS, f"--user-data-dir={tmp_path / 'profile'}", path.as_uri()],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-2000:]
    m = re.search(r'<pre id="verdict">(.*?)</pre>', run.stdout, re.S)
    assert m, f"the check script did not run:\n{run.stderr[-2000:]}"
    verdict = json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))
    console = [ln for ln in run.stderr.splitlines() if ":CONSOLE" in ln]
    return verdict, console


@pytest.mark.browser
def test_report_renders_in_chromium(page3, tmp_path):
    verdict, console = _render(page3, tmp_path)
    assert [ln for ln in console if SENTINEL not in ln] == []  # no console message but ours
    assert any(SENTINEL in ln for ln in console)  # the console capture works
    assert verdict["errors"] == []
    assert verdict["images"] == page3.count("<img ") and verdict["undecoded"] == 0
    assert verdict["sections"] == IDS


@pytest.mark.browser
def test_the_browser_check_catches_a_broken_page(tmp_path):
    """The same check on a page with an image that cannot decode, a missing section and a
    script error reports all three (so the test above can fail)."""
    page = ("<!DOCTYPE html><html><head></head><body><section id='machine'>x</section>"
            "<img src='data:image/png;base64,AAAA'><script>undefined_function()</script>"
            "</body></html>")  # fmt: skip
    verdict, console = _render(page, tmp_path)
    assert verdict["undecoded"] == 1 and verdict["sections"] == ["machine"]
    assert any("undefined_function" in e for e in verdict["errors"])
    assert any(SENTINEL not in ln for ln in console)


def test_missing_chromium_fails_under_ci(monkeypatch):
    """With CI set, a machine without chromium fails the browser tests instead of skipping."""
    monkeypatch.setitem(globals(), "CHROMIUM", None)
    monkeypatch.setenv("CI", "1")
    with pytest.raises(pytest.fail.Exception, match="chromium is not installed"):
        _chromium()
    monkeypatch.delenv("CI")
    with pytest.raises(pytest.skip.Exception):
        _chromium()


def test_working_range_matches_the_api(mini3, parsed3):
    wr = working_range(mini3)
    _, rows = _table_of(parsed3, "working-range", ["", "dimension"])
    assert [r[1] for r in rows] == [d.label for d in wr.dimensions.values()]
    for row, d in zip(rows, wr.dimensions.values(), strict=True):
        assert row[2] == ("-" if d.value is None else f"{d.value:.3f}")
