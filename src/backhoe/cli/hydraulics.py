"""Commands on the cylinders: `cylinders` (forces, pressures at a pose) and `breakout` (ratings)."""

from __future__ import annotations

import numpy as np

from backhoe import dynamics
from backhoe.cli.common import dumps, floats, pose, table
from backhoe.hydraulics import api as hyd_api
from backhoe.hydraulics import ratings
from backhoe.machines import load_machine
from backhoe.model.loads import LOAD_FORMS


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

    def row(label, r, rule):
        rows.append(
            [f"{standard} {label} (at the {point})", f"{r['force'] / 1e3:.2f}", r["limited_by"],
             f"{r['radius']:.3f}", ", ".join(f"{x:.1f}" for x in r["q_deg"]), rule]
        )  # fmt: skip

    for key, kind in _KINDS:
        label = key.replace("_", " ")
        if at_pose:
            row(label, out[key], _POSE_RULES["given"])
        else:
            row(label, out[key]["positioned"], _POSE_RULES[kind])
    if not at_pose:
        for key, _ in _KINDS:
            row(key.replace("_", " "), out[key], _POSE_RULES["envelope"])
    return rows


def cmd_breakout(args) -> int:
    machine = load_machine(args.machine)
    standard = {"iso-6015": "ISO 6015", "sae-j1179": "SAE J1179"}[args.standard]
    q = None
    if args.q is not None:
        q = floats("q", args.q, machine.n, machine.name, machine.joint_names)
        q = np.radians(q) if args.deg else q
    out = {"machine": machine.name, "standard": standard}
    for key, kind in _KINDS:
        if q is None:
            r = ratings.max_digging_force(machine, kind=kind, standard=standard)
            out[key] = {**r.as_dict(), "pose_rule": _POSE_RULES["envelope"]}
            pos = ratings.positioned_digging_force(machine, kind=kind, standard=standard)
            out[key]["positioned"] = {**pos.as_dict(), "pose_rule": _POSE_RULES[kind]}
        else:
            r = ratings.digging_force(machine, q, kind=kind, standard=standard)
            out[key] = {**r.as_dict(), "pose_rule": _POSE_RULES["given"]}
    out["at"] = "maximum over the joint ranges" if q is None else "the given pose"
    if args.json:
        print(dumps(out))
        return 0
    what = "data-sheet figures first, then the envelope" if q is None else "at the given pose"
    print(f"{standard} tool forces of '{machine.name}' ({what}; relief pressure, no gravity):")
    header = ["rating", "force [kN]", "limited by", "radius [m]", "pose [deg]", "follows"]
    print(table(header, _breakout_rows(out, standard, q is not None)))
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
    b.add_argument("--deg", action="store_true")
    b.add_argument("--json", action="store_true")
    b.set_defaults(func=cmd_breakout)
