"""Commands on the rigid-body model: `torques`, `kinematics`, `ik`, `latex`."""

from __future__ import annotations

import math

import numpy as np

from backhoe import dynamics, kinematics
from backhoe.cli.common import dumps, joint_angles, pose, table, wrap_deg
from backhoe.cli.hydraulics import cylinder_dict, cylinder_table
from backhoe.errors import InputError
from backhoe.machines import load_machine
from backhoe.model.loads import LOAD_FORMS


def cmd_torques(args) -> int:
    machine = load_machine(args.machine)
    if args.cylinders and args.conventions != "physical":
        # the paper's set flips gravity's sign and maps the load by its eq. (14): not cylinder loads
        raise InputError(
            f"`--cylinders` needs physical torques; `--conventions {args.conventions}` gives the "
            "seed paper's torque signs, which no cylinder carries: drop `--conventions`"
        )
    q, qd, qdd, load, label = pose(args, machine)
    terms = dynamics.torque_terms(
        machine, q, qd, qdd, load=load, method=args.method, conventions=args.conventions
    )
    d = {k: [float(x) for x in v] for k, v in terms.as_dict().items()}
    if args.json:
        out = dict(d)
        out.update(
            machine=machine.name,
            joints=list(machine.joint_names),
            state=label,
            method=args.method,
            conventions=args.conventions,
            units={
                "tau": "N m",
                "inertia": "N m",
                "coriolis": "N m",
                "gravity": "N m",
                "load": "N m",
            },
            q=[float(x) for x in q],
            qd=[float(x) for x in qd],
            qdd=[float(x) for x in qdd],
        )
        if load is not None:
            out["resistive_force"] = {
                "force": load.force,
                "digging_angle_deg": math.degrees(load.digging_angle),
                "split_angle_deg": math.degrees(load.split_angle),
                "form": load.form or dynamics.get_conventions(args.conventions).load_form,
            }
        if args.cylinders:
            out["cylinders"] = cylinder_dict(machine, q, qd, qdd, terms.tau)
        print(dumps(out))
        return 0
    at = f"state '{label}'" if args.state else "the pose given by --q/--qd/--qdd"
    dumps(d)  # the table, too, only of finite values
    print(
        f"Joint torques of '{machine.name}' at {at}: method {args.method}, "
        f"conventions {args.conventions}"
    )
    header = ["joint", "q [deg]", "tau [N m]", "inertia", "coriolis", "gravity", "load"]
    rows = []
    for i, name in enumerate(machine.joint_names):
        rows.append(
            [name, f"{math.degrees(q[i]):.3f}"]
            + [f"{d[k][i]:.2f}" for k in ("tau", "inertia", "coriolis", "gravity", "load")]
        )
    print(table(header, rows))
    if load is not None:
        print(
            f"tip load: F_r = {load.force:g} N, digging angle {math.degrees(load.digging_angle):g} deg, "
            f"split angle {math.degrees(load.split_angle):.4g} deg"
        )
    if args.cylinders:
        print()
        print(cylinder_table(cylinder_dict(machine, q, qd, qdd, terms.tau)))
    return 0


def cmd_latex(args) -> int:
    machine = load_machine(args.machine)
    tex = dynamics.latex_terms(machine)
    for key in ("M", "H", "G"):
        print(f"{key} = {tex[key]}\n")
    return 0


def cmd_kinematics(args) -> int:
    machine = load_machine(args.machine)
    q = joint_angles("q", args.q, machine, args.deg)
    T = kinematics.frame_transforms(machine, q)
    tip = T[-1, :3, 3]
    out = {
        "machine": machine.name,
        "q": q.tolist(),
        "frame_origins": T[:, :3, 3].tolist(),
        "tip": tip.tolist(),
        # an orientation, printed in (-180, 180] as `ik --bucket-angle` takes it
        "bucket_angle_deg": wrap_deg(math.degrees(float(kinematics.bucket_angle(machine, q)))),
        "units": {"q": "rad", "frame_origins": "m", "tip": "m"},
    }
    text = dumps(out)
    if args.json:
        print(text)
    else:
        print(f"Frame origins of '{machine.name}' in the base frame [m]:")
        rows = [[f"{{{i}}}", *(f"{x:.5f}" for x in o)] for i, o in enumerate(out["frame_origins"])]
        print(table(["frame", "x", "y", "z"], rows))
        print(f"bucket angle {out['bucket_angle_deg']:.4f} deg, in (-180, 180]")
    return 0


def cmd_ik(args) -> int:
    machine = load_machine(args.machine)
    if len(args.tip) not in (2, 3):
        raise InputError(f"`--tip` expects x y (3-DOF) or x y z [m]; got {len(args.tip)} values")
    tip = list(args.tip) + ([0.0] if len(args.tip) == 2 else [])
    res = kinematics.inverse_kinematics(
        machine, tip, math.radians(args.bucket_angle), branch=args.branch
    )
    solved = bool(res.success) and bool(np.all(np.isfinite(res.q)))
    out = {  # no answer is null, never NaN
        "success": solved,
        "message": res.message,
        "q": [float(x) for x in res.q] if solved else None,
        "q_deg": [float(math.degrees(x)) for x in res.q] if solved else None,
    }
    if args.json:
        print(dumps(out))
    elif solved:
        print(f"{res.message}: q = {np.round(out['q_deg'], 4).tolist()} deg")
    else:
        print(f"{res.message}: no joint angles")
    return 0 if solved else 1


def add_parsers(sub) -> None:
    """Add the 'torques', 'kinematics', 'ik', 'latex' commands to the subparsers `sub`."""
    t = sub.add_parser("torques", help="joint torques and their terms at a pose")
    t.add_argument("--machine", required=True, help="preset name (e.g. mini-backhoe) or TOML file")
    t.add_argument("--state", help="named operating point of the machine (e.g. paper-breakout)")
    t.add_argument("--q", type=float, nargs="+", help="joint angles (rad; degrees with --deg)")
    t.add_argument("--qd", type=float, nargs="+", help="joint rates (rad/s; deg/s with --deg)")
    t.add_argument(
        "--qdd", type=float, nargs="+", help="joint accelerations (rad/s^2; deg/s^2 with --deg)"
    )
    t.add_argument("--deg", action="store_true", help="--q/--qd/--qdd are in degrees")
    t.add_argument("--method", default="newton-euler", choices=dynamics.METHODS)
    t.add_argument("--conventions", default="physical", choices=sorted(dynamics.CONVENTIONS))
    t.add_argument("--force", type=float, help="resistive force F_r at the bucket tip [N]")
    t.add_argument("--digging-angle", type=float, help="digging angle rho [deg]")
    t.add_argument(
        "--split-angle", type=float, help="split angle eta [deg]: F_t = F_r cos, F_n = F_r sin"
    )
    t.add_argument(
        "--load-form", choices=LOAD_FORMS, help="override the convention set's load mapping"
    )
    t.add_argument("--no-load", action="store_true", help="ignore the state's tip load")
    t.add_argument(
        "--cylinders", action="store_true", help="also the cylinders' forces and pressures"
    )
    t.add_argument("--json", action="store_true", help="print one JSON object")
    t.set_defaults(func=cmd_torques)

    k = sub.add_parser("kinematics", help="frame origins and bucket tip at a pose")
    k.add_argument("--machine", required=True)
    k.add_argument("--q", type=float, nargs="+", required=True)
    k.add_argument("--deg", action="store_true")
    k.add_argument("--json", action="store_true")
    k.set_defaults(func=cmd_kinematics)

    ik = sub.add_parser("ik", help="joint angles for a bucket tip position and bucket angle")
    ik.add_argument("--machine", required=True)
    ik.add_argument("--tip", type=float, nargs="+", required=True, help="tip position [m]")
    ik.add_argument("--bucket-angle", type=float, required=True, help="bucket link angle [deg]")
    ik.add_argument("--branch", default="elbow-up", choices=kinematics.BRANCHES)
    ik.add_argument("--json", action="store_true")
    ik.set_defaults(func=cmd_ik)

    lx = sub.add_parser("latex", help="print M, H (Coriolis) and G of the machine as LaTeX")
    lx.add_argument("--machine", required=True)
    lx.set_defaults(func=cmd_latex)
