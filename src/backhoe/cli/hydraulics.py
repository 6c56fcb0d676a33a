"""Commands on the cylinders: `cylinders` (forces, pressures at a pose) and `breakout` (ratings)."""

from __future__ import annotations

import numpy as np

from backhoe import dynamics
from backhoe.cli.common import dumps, floats, joint_angles, pose, table
from backhoe.design import poses
from backhoe.design.reactions import rating_pin_loads
from backhoe.errors import InputError
from backhoe.hydraulics import api as hyd_api
from backhoe.hydraulics import ratings
from backhoe.machines import load_machine
from backhoe.model.loads import LOAD_FORMS
from backhoe.report import pin_loads as pin_report


def cylinder_dict(machine, q, qd, qdd, tau) -> dict:
    st = hyd_api.cylinder_state(machine, q, qd, qdd, tau)
    out = {k: [float(x) for x in v] for k, v in st.as_dict().items()}
    out["names"] = ["boom", "arm", "bucket"]
    out["units"] = {
        "length": "m", "velocity": "m/s", "acceleration": "m/s^2", "moment_arm": "m/rad",
        "force": "N", "cap_pressure": "Pa", "rod_pressure": "Pa", "flow": "m^3/s", "power": "W",
        "pressure_ratio": "1",
    }  # fmt: skip
    return out


def cylinder_table(cyl: dict) -> str:
    header = [
        "cylinder",
        "s [m]",
        "ds/dq [m/rad]",
        "force [kN]",
        "p_cap [MPa]",
        "p_rod [MPa]",
        "p/p_relief",
    ]
    rows = []
    for i, name in enumerate(cyl["names"]):
        rows.append(
            [
                name,
                f"{cyl['length'][i]:.4f}",
                f"{cyl['moment_arm'][i]:.4f}",
                f"{cyl['force'][i] / 1e3:.3f}",
                f"{cyl['cap_pressure'][i] / 1e6:.2f}",
                f"{cyl['rod_pressure'][i] / 1e6:.2f}",
                f"{cyl['pressure_ratio'][i]:.3f}",
            ]
        )
    return table(header, rows)


def cmd_cylinders(args) -> int:
    machine = load_machine(args.machine)
    q, qd, qdd, load, label = pose(args, machine)
    if args.tau is not None:
        tau = floats("tau", args.tau, machine.n, machine.name, machine.joint_names)
        source = "given"
    else:
        tau = dynamics.inverse_dynamics(machine, q, qd, qdd, load=load, method=args.method)
        source = "inverse dynamics (physical conventions)"
    cyl = cylinder_dict(machine, q, qd, qdd, tau)
    if args.json:
        cyl.update(
            machine=machine.name, state=label, tau=[float(x) for x in tau], tau_source=source
        )
        print(dumps(cyl))
        return 0
    print(f"Cylinders of '{machine.name}' at {label}; joint torques from {source}")
    print(cylinder_table(cyl))
    return 0


# what each rating's pose follows: the data-sheet figures come first
_POSE_RULES = {
    "bucket": "SAE J1179 3.3.1 pose: bucket cylinder at its largest moment",
    "arm": "SAE J1179 3.3.2 pose: arm, bucket cylinders at their largest moments",
    "envelope": "envelope: the largest anywhere in the joint ranges",
    "given": "the pose given (--q)",
}
_KINDS = (("bucket_digging_force", "bucket"), ("arm_crowd_force", "arm"))


def _breakout_rows(out, standard, at_pose):
    """Table rows: the data-sheet (positioned) figures, then the envelope."""
    point = "lip" if standard == "ISO 6015" else "tooth tips"
    rows = []

    def row(label, r):
        rows.append(
            [f"{standard} {label} (at the {point})", f"{r['force'] / 1e3:.2f}", r["limited_by"],
             f"{r['radius']:.3f}", ", ".join(f"{x:.1f}" for x in r["q_deg"]), r["pose_rule"]]
        )  # fmt: skip

    for key, _ in _KINDS:
        row(key.replace("_", " "), out[key] if at_pose else out[key]["positioned"])
    if not at_pose:
        for key, _ in _KINDS:
            row(key.replace("_", " "), out[key])
    return rows


def _cylinder_rows(r):
    """Per-cylinder rows of one rating: force, both pressures, the limit and the ratio to it."""
    return [
        [c["name"], c["role"], f"{c['force'] / 1e3:.2f}", f"{c['cap_pressure'] / 1e6:.2f}",
         f"{c['rod_pressure'] / 1e6:.2f}", f"{c['limit_pressure'] / 1e6:.2f} {c['limit']}",
         f"{c['pressure_ratio']:.3f}", "<- limits" if c["limiting"] else ""]
        for c in r["cylinders"]
    ]  # fmt: skip


def _parse_pin_angle(text):
    """`VERTEX,FROM,TO=DEG` -> (vertex, from, to, angle [rad])."""
    pins, sep, deg = text.partition("=")
    names = [p.strip() for p in pins.split(",")]
    try:
        value = float(deg)
    except ValueError:
        value = None
    if not sep or len(names) != 3 or value is None or not np.isfinite(value):
        raise InputError(
            f"`--pin-angle` {text!r}: expected VERTEX,FROM,TO=DEG, e.g. "
            "boom_cylinder_cap,boom_foot,boom_cylinder_rod=90"
        )
    if not 0.0 <= value <= 180.0:
        raise InputError(f"`--pin-angle` {text!r}: the angle must be in [0, 180] deg")
    return (*names, float(np.radians(value)))


def _rating_pose(args, machine):
    """(q [rad] or None for the standard's pose rules, the pose rule's label)."""
    if args.state is not None and args.q is not None:
        raise InputError("give either `--state` or `--q`, not both")
    q, rule = None, None
    if args.q is not None:
        q, rule = joint_angles("q", args.q, machine, args.deg), "the pose given (--q)"
    elif args.state is not None:
        q, rule = np.array(machine.state(args.state).q), f"the state {args.state!r} (--state)"
    if args.pin_angle:
        angles = [_parse_pin_angle(t) for t in args.pin_angle]
        q = poses.pose_from_pin_angles(machine, angles, q=q)
        given = "; ".join(args.pin_angle)
        rule = f"pin angles {given}" + (f", from {rule}" if rule else "")
    if q is not None and args.state is not None:
        try:  # name the state when its pose is the one refused
            ratings.check_rating_pose(machine, q)
        except InputError as err:
            raise InputError(f"`--state {args.state}`: {err}") from None
    return q, rule


def cmd_breakout(args) -> int:
    machine = load_machine(args.machine)
    standard = {"iso-6015": "ISO 6015", "sae-j1179": "SAE J1179"}[args.standard]
    gravity = args.gravity == "on"
    q, rule = _rating_pose(args, machine)
    out = {"machine": machine.name, "standard": standard, "gravity": gravity}
    opts = {"standard": standard, "gravity": gravity}
    rated = {}  # the ratings themselves, for --pin-loads
    for key, kind in _KINDS:
        if q is None:
            r = ratings.max_digging_force(machine, kind=kind, **opts)
            out[key] = {**r.as_dict(), "pose_rule": _POSE_RULES["envelope"]}
            pos = ratings.positioned_digging_force(machine, kind=kind, **opts)
            out[key]["positioned"] = {**pos.as_dict(), "pose_rule": _POSE_RULES[kind]}
            rated[(key, "positioned")] = pos
        else:
            r = ratings.digging_force(machine, q, kind=kind, **opts)
            out[key] = {**r.as_dict(), "pose_rule": rule}
        rated[(key, None)] = r
    pins = {at: rating_pin_loads(machine, r) for at, r in rated.items()} if args.pin_loads else {}
    for (key, sub), pl in pins.items():
        (out[key] if sub is None else out[key][sub])["pin_loads"] = pin_report.state_json(pl)
    out["at"] = "maximum over the joint ranges" if q is None else "the given pose"
    out["notes"] = r.notes
    out["holding_pressures"] = {
        c.name: {"cap": c.holding_pressure_cap, "rod": c.holding_pressure_rod,
                 "source": c.holding_source, "units": "Pa"}
        for c in machine.hydraulics.cylinders
    }  # fmt: skip
    if args.json:
        print(dumps(out))
        return 0
    what = "data-sheet figures first, then the envelope" if q is None else "at the given pose"
    grav = "gravity on (attachment weight held)" if gravity else "gravity off (hydraulic rating)"
    print(f"{standard} tool forces of '{machine.name}' ({what}; working relief on the working "
          f"cylinder, holding pressures on the others; {grav}):")  # fmt: skip
    for note in r.notes[1:]:
        print(f"note: {note}")
    header = ["rating", "force [kN]", "limited by", "radius [m]", "pose [deg]", "follows"]
    print(table(header, _breakout_rows(out, standard, q is not None)))
    cyl_header = ["cylinder", "role", "force [kN]", "p_cap [MPa]", "p_rod [MPa]",
                  "limit [MPa]", "p/limit", ""]  # fmt: skip
    for key, _ in _KINDS:
        for label, r in ((key, out[key]), (f"{key} (positioned)", out[key].get("positioned"))):
            if r is not None:
                print(f"\n{label.replace('_', ' ')}: {r['force'] / 1e3:.2f} kN ({r['pose_rule']})")
                print(table(cyl_header, _cylinder_rows(r)))
    for (key, sub), pl in pins.items():
        label = key.replace("_", " ") + ("" if sub is None else f" ({sub})")
        print(f"\npin loads at the {label} (force the pin applies to the body):")
        print("\n".join(pin_report.state_lines(pl)))
    return 0


def add_parsers(sub) -> None:
    """Add the 'cylinders', 'breakout' commands to the subparsers `sub`."""
    c = sub.add_parser(
        "cylinders", help="cylinder lengths, moment arms, forces and pressures at a pose"
    )
    for flag in ("--machine",):
        c.add_argument(flag, required=True)
    c.add_argument("--state")
    c.add_argument("--q", type=float, nargs="+", help="joint angles (rad; degrees with --deg)")
    c.add_argument("--qd", type=float, nargs="+")
    c.add_argument("--qdd", type=float, nargs="+")
    c.add_argument(
        "--tau", type=float, nargs="+", help="joint torques [N m]; default: inverse dynamics"
    )
    c.add_argument("--deg", action="store_true")
    c.add_argument("--method", default="newton-euler", choices=dynamics.METHODS)
    c.add_argument("--force", type=float)
    c.add_argument("--digging-angle", type=float)
    c.add_argument("--split-angle", type=float)
    c.add_argument("--load-form", choices=LOAD_FORMS)
    c.add_argument("--no-load", action="store_true")
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=cmd_cylinders)

    b = sub.add_parser("breakout", help="ISO 6015 / SAE J1179 bucket digging and arm crowd forces")
    b.add_argument("--machine", required=True)
    b.add_argument("--standard", default="iso-6015", choices=["iso-6015", "sae-j1179"])
    b.add_argument("--q", type=float, nargs="+", help="rate at this pose instead of the maximum")
    b.add_argument("--deg", action="store_true", help="--q in degrees")
    b.add_argument("--state", help="rate at this named state of the machine")
    b.add_argument(
        "--pin-angle",
        action="append",
        metavar="VERTEX,FROM,TO=DEG",
        help="set the joint that changes this angle between pins [deg] (repeatable; see "
        "docs/design.md); other joints keep --q/--state or the middle of their strokes",
    )
    b.add_argument(
        "--gravity",
        choices=["off", "on"],
        default="off",
        help="off: the ISO 6015 hydraulic rating; on: the cylinders hold the attachment too",
    )
    b.add_argument("--json", action="store_true")
    b.add_argument(
        "--pin-loads",
        action="store_true",
        help="also every pin's load at each rating (its tool force at the lip or tips, gravity "
        "as --gravity); a 'pin_loads' key per rating with --json",
    )
    b.set_defaults(func=cmd_breakout)
