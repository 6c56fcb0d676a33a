"""The design report: one self-contained HTML file a design review circulates (docs/design.md).

The page is built from a registry of sections (:data:`SECTIONS`), each with a stable id: the
machine (drawing and data), the ratings with pressures, the pin-load peaks, the working range,
the lift chart and the cycles' peaks. A section whose data the machine does not have (no
hydraulics, no carrier, no cycle given) says what is missing instead of failing. Figures are
embedded as base64 PNG data URIs and the CSS is inline: the file needs no network and no other
file. Numbers are in display units, each labelled (kN, MPa, mm, deg); the API's are SI.
"""

from __future__ import annotations

import base64
import html
import io
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import backhoe
from backhoe.cycles.analysis import CycleResult, analyze_cycle
from backhoe.design.envelope import working_range
from backhoe.design.lift import CHART_HEIGHTS, CHART_RADII, lift_chart
from backhoe.design.reactions import cycle_pin_loads, rating_pin_loads
from backhoe.errors import InputError
from backhoe.hydraulics import ratings
from backhoe.report import lift as lift_report
from backhoe.report import pin_loads as pin_report
from backhoe.report.common import pyplot
from backhoe.report.cycle_figures import _fig_cylinders
from backhoe.report.drawing import draw_machine
from backhoe.report.working_range import working_range_figure

__all__ = [
    "SECTIONS",
    "Section",
    "MissingData",
    "ReportInputs",
    "report_pose",
    "rating_set",
    "rated_pin_loads",
    "LIFT_RADII",
    "LIFT_HEIGHTS",
    "render_design_report",
    "write_design_report",
]

DPI = 100


class MissingData(Exception):
    """Raised by a section's builder: the machine lacks what the section needs (the message
    says what); the page shows the message instead of the section's content."""


@dataclass(frozen=True)
class ReportInputs:
    """What the sections draw from.

    Attributes
    ----------
    machine : Machine
        The machine reported on.
    q : ndarray, shape (n,)
        The pose of the machine's drawing [rad]; `pose_name` says where it comes from.
    cycles : tuple of CycleResult
        The analysed cycles (:func:`backhoe.cycles.analysis.analyze_cycle`), in the order given.
    unanalysed : tuple
        Cycles given but not analysed (the machine has no masses).
    """

    machine: object
    q: np.ndarray
    pose_name: str
    cycles: tuple[CycleResult, ...] = ()
    unanalysed: tuple = ()
    cache: dict = field(default_factory=dict, repr=False)

    def ratings(self) -> list:
        """:func:`rating_set` of the machine, computed once for the sections that use it."""
        if "ratings" not in self.cache:
            self.cache["ratings"] = rating_set(self.machine)
        return self.cache["ratings"]


@dataclass(frozen=True)
class Section:
    """One section of the report: a stable HTML id, a title, and a builder that returns the
    section's HTML body from the :class:`ReportInputs` (or raises :class:`MissingData`)."""

    id: str
    title: str
    build: Callable[[ReportInputs], str]


# --- HTML pieces ----------------------------------------------------------------------------


def _esc(x) -> str:
    return html.escape(str(x), quote=True)


def _table(header, rows, caption: str = "", cls: str = "") -> str:
    head = "".join(f"<th>{_esc(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_esc(c)}</td>" for c in r) + "</tr>" for r in rows)
    cap = f"<caption>{_esc(caption)}</caption>" if caption else ""
    return f'<table class="{cls}">{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def _figure(fig, alt: str, caption: str) -> str:
    """A matplotlib figure as an embedded PNG (a data URI) with its caption; closes it."""
    plt = pyplot()
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=DPI)
    finally:
        plt.close(fig)
    data = base64.b64encode(buf.getvalue()).decode("ascii")
    return (
        f'<figure><img alt="{_esc(alt)}" src="data:image/png;base64,{data}">'
        f"<figcaption>{_esc(caption)}</figcaption></figure>"
    )


def _embed(write, *args, alt: str, caption: str) -> str:
    """A figure another report module writes to a PNG file (``write(*args, path)``), embedded."""
    with tempfile.TemporaryDirectory() as tmp:
        path = write(*args, Path(tmp) / "figure.png")
        data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return (
        f'<figure><img alt="{_esc(alt)}" src="data:image/png;base64,{data}">'
        f"<figcaption>{_esc(caption)}</figcaption></figure>"
    )


def _deg(q) -> str:
    return ", ".join(f"{x:.1f}" for x in np.degrees(q))


def _require_hydraulics(machine, what: str):
    if machine.hydraulics is None:
        raise MissingData(
            f"{what} need the cylinders: machine '{machine.name}' has no [hydraulics] section "
            "(or [pins] and [cylinders])"
        )
    return machine.hydraulics


# --- 1. the machine -------------------------------------------------------------------------


def _link_rows(machine):
    limits = machine.q_limits
    strokes = machine.hydraulics.stroke_limits if machine.hydraulics is not None else None
    mass = [f"{x:.2f}" if np.isfinite(x) else "not given" for x in machine.mass]
    rows = []
    for i, name in enumerate(machine.joint_names):
        stroke = "-" if strokes is None else f"{_deg(strokes[i])}"
        rows.append([name, machine.link_names[i], f"{machine.a[i]:.4f}",
                     f"{np.degrees(machine.alpha[i]):.1f}", f"{machine.d[i]:.4f}",
                     f"{np.degrees(machine.theta_offset[i]):.2f}", mass[i],
                     _deg(limits[i]), stroke])  # fmt: skip
    return rows


def _cylinder_rows(hyd):
    rows = []
    for c in hyd.cylinders:
        rows.append([c.name, c.count, f"{c.bore * 1e3:.1f}", f"{c.rod_diameter * 1e3:.1f}",
                     f"{c.length_min:.4f}", f"{c.length_max:.4f}",
                     f"{(c.length_max - c.length_min) * 1e3:.1f}",
                     f"{c.relief_pressure / 1e6:.2f}", f"{c.push_capacity / 1e3:.2f}",
                     f"{c.pull_capacity / 1e3:.2f}", f"{c.cap_body} / {c.rod_body}"])  # fmt: skip
    return rows


def _machine_section(inp: ReportInputs) -> str:
    m = inp.machine
    parts = [
        f"<p>{_esc(m.description or m.name)} (source: <code>{_esc(m.source)}</code>); "
        f"{m.n} joints ({', '.join(m.joint_names)}).</p>"
    ]
    if m.hydraulics is not None:
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(9, 5.6), constrained_layout=True)
        draw_machine(ax, m, inp.q)
        ax.legend(fontsize=7, loc="best")
        ax.set_title(f"{m.name} at {inp.pose_name}: q = ({_deg(inp.q)}) deg", fontsize=10)
        parts.append(_figure(fig, f"drawing of {m.name}", f"The front at {inp.pose_name}, "
                             "drawn from its pins in the digging plane (plane frame, m)."))  # fmt: skip
    else:
        parts.append('<p class="missing">No drawing: the machine has no cylinders or pins.</p>')
    header = ["joint", "link", "a [m]", "alpha [deg]", "d [m]", "theta offset [deg]",
              "mass [kg]", "joint limits [deg]", "range in the strokes [deg]"]  # fmt: skip
    parts.append(_table(header, _link_rows(m), "Links (DH parameters, frame per link)"))
    if m.hydraulics is not None:
        hyd = m.hydraulics
        header = ["cylinder", "count", "bore [mm]", "rod [mm]", "L min [m]", "L max [m]",
                  "stroke [mm]", "relief [MPa]", "push [kN]", "pull [kN]", "cap / rod body"]  # fmt: skip
        parts.append(_table(header, _cylinder_rows(hyd), "Cylinders (pin-to-pin lengths; "
                            "push and pull at relief, all cylinders of the circuit)"))  # fmt: skip
        fb = hyd.linkage
        rows = [["side link |K - A| [m]", f"{fb.side_length:.4f}"],
                ["connecting link |K - C| [m]", f"{fb.connecting_length:.4f}"],
                ["assembly", "left" if fb.assembly > 0 else "right"],
                ["tooth length (tip to lip) [m]", f"{hyd.tooth_length:.4f}"]]  # fmt: skip
        parts.append(_table(["bucket four-bar", "value"], rows, "Bucket linkage"))
    return "\n".join(parts)


# --- 2. ratings -----------------------------------------------------------------------------

_KIND_LABEL = {"bucket": "bucket digging force", "arm": "arm crowd force"}


def rating_set(machine) -> list[tuple[str, ratings.DiggingForce]]:
    """The ratings the report shows: for each standard and kind, positioned then envelope,
    gravity off (the hydraulic rating); with masses, then the positioned ones with gravity on.

    Parameters
    ----------
    machine : Machine
        A machine with hydraulics.

    Returns
    -------
    list of (str, DiggingForce)
        (pose rule, rating): "positioned" (SAE J1179 3.3.1-3.3.2 poses) or "envelope" (the
        largest over the joint ranges), ISO 6015 first, then SAE J1179.
    """
    out = []
    for standard in ratings.STANDARDS:
        for kind in ratings.KINDS:
            args = dict(kind=kind, standard=standard, gravity=False)
            out.append(("positioned", ratings.positioned_digging_force(machine, **args)))
            out.append(("envelope", ratings.max_digging_force(machine, **args)))
    if machine.has_mass_properties:
        for standard in ratings.STANDARDS:
            for kind in ratings.KINDS:
                out.append(("positioned", ratings.positioned_digging_force(
                    machine, kind=kind, standard=standard, gravity=True)))  # fmt: skip
    return out


def _rating_rows(rated):
    return [[i + 1, r.standard, _KIND_LABEL[r.kind], rule, "on" if r.gravity else "off",
             f"{r.force / 1e3:.2f}", r.limited_by, f"{r.radius:.3f}", _deg(r.q)]
            for i, (rule, r) in enumerate(rated)]  # fmt: skip


def _rating_cylinder_rows(rated):
    rows = []
    for i, (_, r) in enumerate(rated):
        for c in r.cylinder_rows():
            rows.append([i + 1, c["name"], c["role"], f"{c['force'] / 1e3:+.2f}",
                         f"{c['cap_pressure'] / 1e6:.2f}", f"{c['rod_pressure'] / 1e6:.2f}",
                         c["limit"], f"{c['limit_pressure'] / 1e6:.2f}",
                         f"{c['pressure_ratio']:.3f}", "yes" if c["limiting"] else "",
                         c["holding_source"]])  # fmt: skip
    return rows


def _rating_figure(machine, rated):
    plt = pyplot()
    chosen = [r for rule, r in rated
              if r.standard == "ISO 6015" and rule == "positioned" and not r.gravity]  # fmt: skip
    fig, axes = plt.subplots(1, len(chosen), figsize=(11, 4.6), constrained_layout=True)
    for ax, r in zip(np.atleast_1d(axes), chosen, strict=True):
        P = draw_machine(ax, machine, r.q, labels=False)
        tip, pivot = P["tooth_tip"], P["bucket_pivot"]
        u = (tip - pivot) / np.linalg.norm(tip - pivot)
        lip = tip - machine.hydraulics.tooth_length * u  # ISO 6015 rates at the lip
        scale = 0.25 / max(r.force, 1.0)
        ax.annotate("", lip + r.force * scale * r.direction, lip,
                    arrowprops=dict(arrowstyle="->", lw=2, color="k"))  # fmt: skip
        ax.set_title(f"ISO 6015 {_KIND_LABEL[r.kind]} {r.force / 1e3:.2f} kN, limited by "
                     f"{r.limited_by}\nq = ({_deg(r.q)}) deg", fontsize=9)  # fmt: skip
    return fig


def _ratings_section(inp: ReportInputs) -> str:
    m = inp.machine
    _require_hydraulics(m, "Ratings")
    rated = inp.ratings()
    notes = sorted({n for _, r in rated for n in r.notes})
    header = ["#", "standard", "rating", "pose", "gravity", "force [kN]", "limited by",
              "radius [m]", "pose [deg]"]  # fmt: skip
    cyl_header = ["#", "cylinder", "role", "force [kN]", "p cap [MPa]", "p rod [MPa]", "limit",
                  "limit [MPa]", "p / limit", "limits", "holding pressure from"]  # fmt: skip
    parts = [
        "<p>Tool forces with the working cylinder at its working relief and the others holding "
        "up to their holding pressures: ISO 6015 at the bucket lip, SAE J1179 at the tooth "
        "tips. <em>positioned</em>: the bucket (and for the crowd force the arm) at its "
        "cylinder's largest moment, SAE J1179 3.3.1-3.3.2; <em>envelope</em>: the largest "
        "over the joint ranges. Gravity off is the ISO 6015 hydraulic rating; gravity on holds "
        "the attachment's weight too.</p>",
        "<ul>" + "".join(f"<li>{_esc(n)}</li>" for n in notes) + "</ul>",
        _table(header, _rating_rows(rated), "Digging-force ratings"),
        _table(
            cyl_header,
            _rating_cylinder_rows(rated),
            "Every cylinder at each rating (> 0 pushes; return side at zero gauge)",
            cls="wide",
        ),  # fmt: skip
        _figure(
            _rating_figure(m, rated),
            "rating poses",
            "ISO 6015 positioned ratings "
            "(gravity off): the pose and the tool force on the soil at the lip (arrow).",
        ),  # fmt: skip
    ]
    return "\n".join(parts)


# --- 3. pin loads ---------------------------------------------------------------------------


def rated_pin_loads(machine, rated) -> list[tuple[ratings.DiggingForce, object]]:
    """Pin loads at the ISO 6015 positioned ratings without gravity, the data-sheet figures
    (:func:`backhoe.design.rating_pin_loads`: the tool force at the lip).

    Parameters
    ----------
    machine : Machine
        A machine with hydraulics.
    rated : list of (str, DiggingForce)
        The ratings (:func:`rating_set`).

    Returns
    -------
    list of (DiggingForce, PinLoads)
        The bucket digging and the arm crowd rating, each with its pin loads.
    """
    chosen = [r for rule, r in rated
              if r.standard == "ISO 6015" and rule == "positioned" and not r.gravity]  # fmt: skip
    return [(r, rating_pin_loads(machine, r)) for r in chosen]


def _kn(v) -> str:
    return ", ".join(f"{x / 1e3:+.2f}" for x in v[:2])


def _rating_pin_table(at):
    header = ["pin", "body"]
    for r, _ in at:
        header += [f"{_KIND_LABEL[r.kind]}: |F| [kN]", "(Fx, Fy) body frame [kN]"]
    rows = []
    for c, (pin, body) in enumerate(at[0][1].connections):
        row = [pin, body]
        for _, loads in at:
            row += [f"{loads.magnitude[c] / 1e3:.2f}", _kn(loads.force_body[c])]
        rows.append(row)
    return _table(header, rows, "Pin loads at the ISO 6015 positioned ratings (gravity off; "
                  "force the pin applies to the body)", cls="wide")  # fmt: skip


def _cycle_pin_table(machine, cpl):
    rows = [[pin, p.body, f"{p.force / 1e3:.2f}", _kn(p.force_body), f"{p.moment:.1f}",
             f"{p.t:.3f}", _deg(p.q)] for pin, p in cpl.pin_peaks().items()]  # fmt: skip
    header = ["pin", "body", "peak |F| [kN]", "(Fx, Fy) body frame [kN]", "|M| [N m]", "t [s]",
              "pose [deg]"]  # fmt: skip
    return _table(header, rows, "Peak per pin (its most loaded body)")


def _pin_loads_section(inp: ReportInputs) -> str:
    m = inp.machine
    _require_hydraulics(m, "Pin loads")
    parts = [_rating_pin_table(rated_pin_loads(m, inp.ratings()))]
    if not m.has_mass_properties:
        parts.append('<p class="missing">Pin loads over a cycle need the links\' masses, which '
                     "the machine does not give.</p>")  # fmt: skip
    for i, res in enumerate(inp.cycles):
        cpl = cycle_pin_loads(m, res)
        name = res.trajectory.name or i + 1
        parts.append(f"<h3>cycle {_esc(name)}</h3><p>largest balance residual: force "
                     f"{np.max(cpl.residuals.force):.1e}, moment {np.max(cpl.residuals.moment):.1e} "
                     "(relative).</p>")  # fmt: skip
        parts.append(_cycle_pin_table(m, cpl))
        parts.append(_embed(pin_report.write_figure, cpl, m, alt=f"pin loads over {name}",
                            caption="Peak force per pin and each pin's force over the cycle."))  # fmt: skip
    if not inp.cycles:
        parts.append("<p>No cycle given: pin-load peaks over a cycle come with `--cycle`.</p>")
    return "\n".join(parts)


# --- 4. working range ----------------------------------------------------------------------


def _range_rows(wr):
    rows = []
    for d in wr.dimensions.values():
        found = d.value is not None
        rows.append([d.letter, d.label, f"{d.value:.3f}" if found else "-",
                     d.point_name if found else "", _deg(d.q) if found else "", d.note])  # fmt: skip
    return rows


def _working_range_section(inp: ReportInputs) -> str:
    m = inp.machine
    _require_hydraulics(m, "The working range")
    wr = working_range(m)
    frm = wr.measured_from
    parts = [
        f"<p>ISO 7135 dimensions over the cylinders' strokes; reaches from the "
        f"{_esc(frm['reach'])}, heights and depths from the {_esc(frm['height'])}.</p>",
        _table(
            ["", "dimension", "value [m]", "point", "pose [deg]", "note"],
            _range_rows(wr),
            "Working range",
        ),  # fmt: skip
        _figure(
            working_range_figure(pyplot(), m, wr),
            "working range",
            "The tooth tip's envelope over the strokes with the dimensions marked.",
        ),  # fmt: skip
    ]
    return "\n".join(parts)


# --- 5. lift --------------------------------------------------------------------------------

LIFT_RADII = np.array(CHART_RADII)  # m from the swing axis, as `backhoe lift`
LIFT_HEIGHTS = np.array(CHART_HEIGHTS)  # m above the ground, as `backhoe lift`


def _lift_table(chart):
    header = ["height \\ radius"] + [f"{r:g} m" for r in chart.radii]
    rows = []
    for i, h in enumerate(chart.heights):
        cells = []
        for j in range(chart.radii.size):
            limit = chart.limit[i, j]
            cells.append("-" if limit == "unreachable" else
                         f"{chart.rated_mass[i, j]:.0f} {lift_report.LIMIT_MARKS[limit]}")  # fmt: skip
        rows.append([f"{h:g} m", *cells])
    return _table(header, rows, f"Rated lift capacity [kg] over the {chart.over} (T: tipping "
                  "limits, H: hydraulics limit, -: out of reach)")  # fmt: skip


def _lift_section(inp: ReportInputs) -> str:
    m = inp.machine
    _require_hydraulics(m, "The lift chart")
    if m.carrier is None:
        raise MissingData(f"The lift chart needs the carrier: machine '{m.name}' has no "
                          "[carrier] section (upper and undercarriage masses, tipping lines)")  # fmt: skip
    if not m.has_mass_properties:
        raise MissingData("The lift chart needs the links' masses, which the machine does not give")
    parts = [
        "<p>ISO 10567:2007: at each lift point (the bucket pivot, bucket removed) the "
        "smaller of 75 % of the tipping load and 87 % of the hydraulic lift capacity.</p>"
    ]
    for over in ("front", "side"):
        chart = lift_chart(m, LIFT_RADII, LIFT_HEIGHTS, over=over)
        parts.append(_table_and_figure(chart, m))
    return "\n".join(parts)


def _table_and_figure(chart, m):
    return _lift_table(chart) + _embed(lift_report.write_chart_figure, chart, m,
                                       alt=f"lift chart over the {chart.over}",
                                       caption=f"Load chart over the {chart.over}.")  # fmt: skip


# --- 6. cycles ------------------------------------------------------------------------------


def _peak_rows(result, machine):
    rows = []
    relief = {c.name: c.relief_pressure for c in machine.hydraulics.cylinders} if (
        machine.hydraulics) else {}  # fmt: skip
    scale = {"N m": (1e-3, "kN m"), "N": (1e-3, "kN"), "Pa": (1e-6, "MPa"),
             "m^3/s": (6e4, "L/min"), "W": (1e-3, "kW")}  # fmt: skip
    for p in result.peaks:
        k, unit = scale.get(p.unit, (1.0, p.unit))
        ratio = f"{p.value / relief[p.item]:.2f}" if "pressure" in p.quantity else ""
        rows.append([p.quantity, p.item, f"{p.value * k:+.3f}", unit, ratio, f"{p.t:.3f}",
                     _deg(p.q)])  # fmt: skip
    return rows


def _cycles_section(inp: ReportInputs) -> str:
    if inp.unanalysed:
        raise MissingData(
            f"cycles {', '.join(map(str, inp.unanalysed))} not analysed: their torques, cylinder "
            f"forces and pressures need the links' masses, which machine '{inp.machine.name}' "
            "does not give ([bodies.<link>] mass and inertia, pins.<link>_com)"
        )
    if not inp.cycles:
        raise MissingData("No cycle given: pass `--cycle NAME_OR_FILE` (repeatable) to add one")
    m = inp.machine
    parts = []
    header = ["quantity", "item", "peak (signed)", "unit", "p/p_relief", "t [s]", "pose [deg]"]
    for i, res in enumerate(inp.cycles):
        traj = res.trajectory
        within = res.within_relief
        verdict = ("no cylinders" if within is None else
                   "within relief" if within else "EXCEEDS RELIEF")  # fmt: skip
        parts.append(
            f'<h3 id="cycle-{i + 1}">cycle {_esc(traj.name or i + 1)}: '
            f'<span class="{"ok" if within else "bad"}">{verdict}</span></h3>'
            f"<p>{traj.t.size} samples over {traj.t[-1] - traj.t[0]:.3f} s; segments "
            f"{_esc(', '.join(traj.segment_names))}; {res.method}, soil: "
            f"{_esc(res.soil_model or 'the cycle constant loads')}.</p>"
        )
        parts.append(_table(header, _peak_rows(res, m), f"Peaks of {traj.name or i + 1}"))
        if res.cylinders is not None:
            parts.append(_figure(_fig_cylinders(pyplot(), res, m), "cylinders over the cycle",
                                 "Cylinder forces, pressures and flows over the cycle."))  # fmt: skip
    return "\n".join(parts)


SECTIONS: tuple[Section, ...] = (
    Section("machine", "1. The machine", _machine_section),
    Section("ratings", "2. Ratings with pressures (ISO 6015, SAE J1179)", _ratings_section),
    Section("pin-loads", "3. Pin loads: at the ratings and the cycles' peaks", _pin_loads_section),
    Section("working-range", "4. Working range (ISO 7135)", _working_range_section),
    Section("lift", "5. Lift capacity (ISO 10567)", _lift_section),
    Section("cycles", "6. Work cycles: peaks", _cycles_section),
)

_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;margin:2em auto;
max-width:1200px;padding:0 1em;color:#222;line-height:1.4}
h1{border-bottom:2px solid #444}h2{border-bottom:1px solid #aaa;margin-top:2em}
table{border-collapse:collapse;margin:1em 0;font-size:0.85em}
caption{text-align:left;font-weight:bold;padding:0.3em 0}
th,td{border:1px solid #bbb;padding:0.2em 0.5em;text-align:right}
th:first-child,td:first-child{text-align:left}th{background:#eee}
table.wide{font-size:0.75em}figure{margin:1em 0}img{max-width:100%;height:auto}
figcaption{font-size:0.85em;color:#555}.missing{color:#8a5a00;background:#fff6e0;
padding:0.5em;border-left:4px solid #e0a000}.ok{color:#1a7f37}.bad{color:#b00020}
nav ol{columns:2}code{font-size:0.9em}
"""


def report_pose(machine, *, state: str | None = None) -> tuple[np.ndarray, str]:
    """The pose the report draws the machine at, and what it is.

    Parameters
    ----------
    machine : Machine
        The machine.
    state : str or None
        A named state of the machine; None takes the state "drawn" (a pin table's pose) if
        there is one, else the middle of every joint's range in the strokes.

    Returns
    -------
    q : ndarray, shape (n,)
        Joint angles [rad].
    name : str
        Where the pose comes from ("state NAME" or "mid-stroke").
    """
    if state is None and "drawn" in machine.states:
        state = "drawn"
    if state is not None:
        return machine.state(state).q.copy(), f"state '{state}'"
    if machine.hydraulics is None:
        return np.mean(machine.q_limits, axis=1), "mid-range of the joint limits"
    q = machine.hydraulics.stroke_limits.mean(axis=1)
    if machine.has_swing:
        q[0] = 0.0
    return q, "mid-stroke"


def _section_html(sec: Section, inp: ReportInputs) -> str:
    try:
        body, status = sec.build(inp), "ok"
    except MissingData as why:
        body, status = f'<p class="missing">Missing: {_esc(why)}</p>', "missing"
    return (
        f'<section id="{sec.id}" data-status="{status}">'
        f"<h2>{_esc(sec.title)}</h2>\n{body}\n</section>"
    )


def render_design_report(
    machine, *, cycles=(), state: str | None = None, unanalysed=(), sections=SECTIONS
) -> str:
    """The design report as one self-contained HTML page.

    Parameters
    ----------
    machine : Machine
        The machine reported on.
    cycles : sequence of CycleResult
        Analysed cycles (:func:`backhoe.cycles.analysis.analyze_cycle`) whose peaks to show.
    state : str or None
        The named state to draw the machine at (:func:`report_pose`).
    unanalysed : sequence
        Cycles given but not analysed (a machine without masses): the cycles section says so.
    sections : sequence of Section
        The sections, in order (default :data:`SECTIONS`).

    Returns
    -------
    str
        The HTML document (UTF-8 text; figures embedded as PNG data URIs, no external file).
    """
    q, pose_name = report_pose(machine, state=state)
    inp = ReportInputs(machine=machine, q=q, pose_name=pose_name, cycles=tuple(cycles),
                       unanalysed=tuple(unanalysed))  # fmt: skip
    toc = "".join(f'<li><a href="#{s.id}">{_esc(s.title)}</a></li>' for s in sections)
    body = "\n".join(_section_html(s, inp) for s in sections)
    title = f"Design report: {machine.name}"
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{_esc(title)}</title><style>{_CSS}</style></head><body>"
        f"<h1>{_esc(title)}</h1><p>backhoe {backhoe.__version__}; SI inside, display "
        f"units labelled.</p><nav><ol>{toc}</ol></nav>\n{body}\n</body></html>\n"
    )


def write_design_report(
    machine,
    out,
    *,
    cycles=(),
    state: str | None = None,
    soil=None,
    soil_model: str | None = None,
    terrain=None,
    dt: float = 0.01,
) -> Path:
    """Analyse the cycles and write the design report to ``out/report.html``.

    Parameters
    ----------
    machine : Machine
        The machine reported on.
    out : str or Path
        The folder to write into (created if need be).
    cycles : sequence of str, Path, Cycle or CycleResult
        Cycles to analyse (names or files as :func:`analyze_cycle` takes them) or results.
    state : str or None
        The named state to draw the machine at (:func:`report_pose`).
    soil : Ground, Soil, str or None
        The soil the cycles dig, as :func:`analyze_cycle` takes it; None uses the cycles' loads.
    soil_model : str or None
        Beside a bare soil: the soil-force model (:func:`analyze_cycle`).
    terrain : Terrain, str or None
        Beside a bare soil: the ground surface (:func:`analyze_cycle`).
    dt : float
        Sampling step of the cycles [s].

    Returns
    -------
    Path
        The path of the report (``out/report.html``).
    """
    results, unanalysed = [], []
    for c in cycles:
        if isinstance(c, CycleResult):
            results.append(c)
        elif not machine.has_mass_properties:
            unanalysed.append(c)
        else:
            results.append(analyze_cycle(machine, c, dt=dt, soil=soil, soil_model=soil_model,
                                         terrain=terrain))  # fmt: skip
    page = render_design_report(machine, cycles=results, state=state, unanalysed=unanalysed)
    path = Path(out) / "report.html"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(page, encoding="utf-8")
    except OSError as err:
        raise InputError(f"`out` {str(out)!r}: cannot write the report ({err.strerror})") from None
    return path
