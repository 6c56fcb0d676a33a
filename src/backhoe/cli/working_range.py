"""The `range` command: the ISO 7135 working range, its poses and the brochure figure."""

from __future__ import annotations

from backhoe.cli.common import dumps, out_dir, table
from backhoe.design.envelope import working_range
from backhoe.machines import load_machine
from backhoe.report.common import DPI, pyplot, save_figures, write_columns
from backhoe.report.working_range import FIGURE_NAME, working_range_figure

OUTLINE_CSV = "working-range-outline.csv"


def _rows(wr):
    rows = []
    for d in wr.dimensions.values():
        if d.value is None:
            rows.append([d.letter, d.label, "-", "-", "-", d.note])
            continue
        pose = ", ".join(f"{x:.1f}" for x in d.as_dict()["q_deg"])
        point = ", ".join(f"{x:.3f}" for x in d.point)
        where = "" if d.point_name == "tooth_tip" else d.point_name
        rows.append([d.letter, d.label, f"{d.value:.3f}", pose, point, where])
    return rows


def _frame_line(wr) -> str:
    line = "points in the plane frame {k}: origin at the boom foot, x forward, y up"
    if wr.measured_from["reach"] == "swing axis":
        x0, y0 = wr.origin
        line += f"; the swing axis is at x = {x0:.3f} m, the ground at y = {y0:.3f} m"
    return line


def cmd_range(args) -> int:
    machine = load_machine(args.machine)
    wr = working_range(machine)
    out = wr.as_dict()
    written = []
    if args.out:
        folder = out_dir(args.out)
        written = save_figures(pyplot(), [(FIGURE_NAME, working_range_figure)], folder, DPI,
                               None, machine, wr)  # fmt: skip
        cols = [("x_m", wr.outline[:, 0]), ("y_m", wr.outline[:, 1])]
        cols += [(f"q_{j}_rad", wr.outline_q[:, i]) for i, j in enumerate(machine.joint_names)]
        written.append(write_columns(folder / OUTLINE_CSV, cols))
        out["files"] = [str(p) for p in written]
    text = dumps(out)
    if args.json:
        print(text)
        return 0
    where = wr.measured_from
    print(f"Working range of '{machine.name}' ({out['standard']}) over the cylinders' strokes; "
          f"reaches from the {where['reach']}, heights from the {where['height']}:")  # fmt: skip
    joints = ", ".join(machine.joint_names)
    header = ["", "dimension", "value [m]", f"pose ({joints}) [deg]", "point x, y [m] {k}", "note"]
    print(table(header, _rows(wr)))
    # the values are from the swing axis and the ground, the points in the boom-foot frame: say so
    print(_frame_line(wr))
    for path in written:
        print(f"wrote {path}")
    return 0


def add_parsers(sub) -> None:
    """Add the 'range' command to the subparsers `sub`."""
    r = sub.add_parser(
        "range", help="ISO 7135 working range: reach, depths, heights, swing radius, envelope"
    )
    r.add_argument("--machine", required=True, help="preset name or TOML file")
    r.add_argument(
        "--json", action="store_true", help="print JSON (values in m, poses in rad and deg)"
    )
    r.add_argument("--out", help="folder for the figure and the envelope's CSV")
    r.set_defaults(func=cmd_range)
