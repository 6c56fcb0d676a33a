"""The command line: parses, calls the public API, prints. No physics here.

Degrees appear only here (``--deg`` and the digging/split angles) and are converted at once.
Bad input prints one line ``backhoe: error: ...`` and exits with status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from backhoe import dynamics, kinematics
from backhoe.errors import BackhoeError, InputError
from backhoe.hydraulics import api as hyd_api
from backhoe.hydraulics import ratings
from backhoe.machines import load_machine
from backhoe.model.loads import LOAD_FORMS, ResistiveForce
from backhoe.soil.models import BucketGeometry


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, status 2, no usage dump
        self.exit(2, f"backhoe: error: {message}\n")


def _floats(name: str, values, n: int, machine_name: str, joints) -> np.ndarray:
    if len(values) != n:
        raise InputError(
            f"`--{name}` expects {n} values ({', '.join(joints)}) for machine '{machine_name}'; "
            f"got {len(values)}"
        )
    arr = np.array(values, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"`--{name}` values must be finite numbers; got {values}")
    return arr


def _pose(args, machine):
    """(q, qd, qdd [rad...], load, label) from --state or --q/--qd/--qdd."""
    by_hand = any(v is not None for v in (args.q, args.qd, args.qdd))
    if args.state and by_hand:
        raise InputError("give either `--state` or `--q/--qd/--qdd`, not both")
    load = None
    if args.state:
        st = machine.state(args.state)
        q, qd, qdd, load, label = st.q, st.qd, st.qdd, st.load, args.state
    elif by_hand:
        n, names = machine.n, machine.joint_names
        scale = math.pi / 180 if args.deg else 1.0
        q = _floats("q", args.q or [], n, machine.name, names) * scale
        qd = _floats("qd", args.qd or [0.0] * n, n, machine.name, names) * scale
        qdd = _floats("qdd", args.qdd or [0.0] * n, n, machine.name, names) * scale
        label = "by hand"
    else:
        raise InputError("state a pose: `--state NAME` or `--q ...` (see `backhoe torques --help`)")
    if args.no_load:
        load = None
    if args.force is not None:
        if args.digging_angle is None or args.split_angle is None:
            raise InputError("`--force` needs `--digging-angle` and `--split-angle` (degrees)")
        load = ResistiveForce(
            force=args.force,
            digging_angle=math.radians(args.digging_angle),
            split_angle=math.radians(args.split_angle),
        )
    if load is not None and args.load_form:
        load = ResistiveForce(load.force, load.digging_angle, load.split_angle, form=args.load_form)
    return q, qd, qdd, load, label


def _table(header, rows) -> str:
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    line = lambda r: "  ".join(str(c).rjust(w) for c, w in zip(r, widths, strict=True))  # noqa: E731
    return "\n".join([line(header), "  ".join("-" * w for w in widths), *map(line, rows)])


def cmd_torques(args) -> int:
    machine = load_machine(args.machine)
    q, qd, qdd, load, label = _pose(args, machine)
    terms = dynamics.torque_terms(
        machine, q, qd, qdd, load=load, method=args.method, conventions=args.conventions
    )
    d = terms.as_dict()
    if args.json:
        out = {k: [float(x) for x in v] for k, v in d.items()}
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
            out["cylinders"] = _cylinder_dict(machine, q, qd, qdd, terms.tau)
        print(json.dumps(out, indent=2))
        return 0
    print(
        f"Joint torques of '{machine.name}' at {label}: method {args.method}, "
        f"conventions {args.conventions}"
    )
    header = ["joint", "q [deg]", "tau [N m]", "inertia", "coriolis", "gravity", "load"]
    rows = []
    for i, name in enumerate(machine.joint_names):
        rows.append(
            [name, f"{math.degrees(q[i]):.3f}"]
            + [f"{d[k][i]:.2f}" for k in ("tau", "inertia", "coriolis", "gravity", "load")]
        )
    print(_table(header, rows))
    if load is not None:
        print(
            f"tip load: F_r = {load.force:g} N, digging angle {math.degrees(load.digging_angle):g} deg, "
            f"split angle {math.degrees(load.split_angle):.4g} deg"
        )
    if args.cylinders:
        print()
        print(_cylinder_table(_cylinder_dict(machine, q, qd, qdd, terms.tau)))
    return 0


def _cylinder_dict(machine, q, qd, qdd, tau) -> dict:
    st = hyd_api.cylinder_state(machine, q, qd, qdd, tau)
    out = {k: [float(x) for x in v] for k, v in st.as_dict().items()}
    out["names"] = ["boom", "arm", "bucket"]
    out["units"] = {
        "length": "m", "velocity": "m/s", "acceleration": "m/s^2", "moment_arm": "m/rad",
        "force": "N", "cap_pressure": "Pa", "rod_pressure": "Pa", "flow": "m^3/s", "power": "W",
        "pressure_ratio": "1",
    }  # fmt: skip
    return out


def _cylinder_table(cyl: dict) -> str:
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
    return _table(header, rows)


def cmd_cylinders(args) -> int:
    machine = load_machine(args.machine)
    q, qd, qdd, load, label = _pose(args, machine)
    if args.tau is not None:
        tau = _floats("tau", args.tau, machine.n, machine.name, machine.joint_names)
        source = "given"
    else:
        tau = dynamics.inverse_dynamics(machine, q, qd, qdd, load=load, method=args.method)
        source = "inverse dynamics (physical conventions)"
    cyl = _cylinder_dict(machine, q, qd, qdd, tau)
    if args.json:
        cyl.update(
            machine=machine.name, state=label, tau=[float(x) for x in tau], tau_source=source
        )
        print(json.dumps(cyl, indent=2))
        return 0
    print(f"Cylinders of '{machine.name}' at {label}; joint torques from {source}")
    print(_cylinder_table(cyl))
    return 0


def cmd_breakout(args) -> int:
    machine = load_machine(args.machine)
    standard = {"iso-6015": "ISO 6015", "sae-j1179": "SAE J1179"}[args.standard]
    q = None
    if args.q is not None:
        q = _floats("q", args.q, machine.n, machine.name, machine.joint_names)
        q = np.radians(q) if args.deg else q
    out = {"machine": machine.name, "standard": standard}
    for key, kind in (("bucket_digging_force", "bucket"), ("arm_crowd_force", "arm")):
        if q is None:
            r = ratings.max_digging_force(machine, kind=kind, standard=standard)
            out[key] = r.as_dict()
            pos = ratings.positioned_digging_force(machine, kind=kind, standard=standard)
            out[key]["positioned"] = pos.as_dict()
        else:
            out[key] = ratings.digging_force(machine, q, kind=kind, standard=standard).as_dict()
    out["at"] = "maximum over the joint ranges" if q is None else "the given pose"
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"{standard} tool forces of '{machine.name}' ({out['at']}):")
    rows = []
    for key in ("bucket_digging_force", "arm_crowd_force"):
        for label, r in (
            (key.replace("_", " "), out[key]),
            ("  positioned (SAE J1179 3.3)", out[key].get("positioned")),
        ):
            if r is None:
                continue
            rows.append(
                [label, f"{r['force']:.1f}", r["limited_by"], f"{r['radius']:.4f}",
                 ", ".join(f"{x:.2f}" for x in r["q_deg"])]
            )  # fmt: skip
    print(_table(["rating", "force [N]", "limited by", "radius [m]", "pose [deg]"], rows))
    return 0


def cmd_cycle(args) -> int:
    from pathlib import Path

    from backhoe.cycles import analysis as cycle_mod
    from backhoe.report import cycle as report

    machine = load_machine(args.machine)
    if not (args.dt > 0 and math.isfinite(args.dt)):
        raise InputError(f"`--dt` must be a positive number of seconds; got {args.dt}")
    if args.terrain and not args.soil:
        raise InputError("`--terrain` goes with `--soil` (a soil preset or TOML file)")
    result = cycle_mod.analyze_cycle(
        machine,
        args.cycle,
        dt=args.dt,
        method=args.method,
        conventions=args.conventions,
        soil=args.soil,
        soil_model=args.soil_model,
        terrain=args.terrain,
    )
    if args.json:
        print(json.dumps(report.result_json(result, machine)))
        return 0
    print(report.summary_table(result, machine))
    if args.out:
        from backhoe.report import cycle_figures as plot

        out = out_dir(args.out)
        steps = ["csv", "joints", "torques", "cylinders", "power", "soil", "poses"] + (
            ["gif"] if args.gif else []
        )
        with _progress(len(steps), "report") as bar:
            files = [report.write_csv(result, machine, out / "cycle.csv")]
            bar("csv")
            files += plot.write_figures(result, machine, out, gif=args.gif, progress=bar)
        print(f"\nReport written to {out.resolve()}/:")
        for f in files:
            print(f"  {Path(f).name}")
    return 0


def out_dir(path):
    """The `--out` folder, created if need be; a one-line error if it cannot be."""
    from pathlib import Path

    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(f"`--out` {str(out)!r} cannot be created ({err.strerror})") from None
    return out


class _progress:
    """A tqdm progress bar on stderr when it is a terminal; silent otherwise."""

    def __init__(self, total, label):
        self.total, self.label, self.bar = total, label, None

    def __enter__(self):
        if sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, desc=self.label, unit="step", leave=False)
        return self

    def __call__(self, step: str = ""):
        if self.bar is not None:
            self.bar.set_postfix_str(step)
            self.bar.update(1)

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.close()
        return False


def cmd_soil(args) -> int:
    from backhoe import soil as soil_mod

    rake = math.radians(args.rake)
    bucket = None
    if args.model == "constant":
        if args.force is None or args.split_angle is None:
            raise InputError("model 'constant' needs `--force` [N] and `--split-angle` [deg]")
        soil = soil_mod.ConstantResistance(args.force, math.radians(args.split_angle))
    else:
        if not args.soil:
            raise InputError(f"model '{args.model}' needs `--soil` (a preset or TOML file)")
        soil = soil_mod.load_soil(args.soil)
        if args.blow_count is not None:
            import dataclasses

            soil = dataclasses.replace(soil, blow_count=args.blow_count)
        if args.machine:
            bucket = BucketGeometry.of(load_machine(args.machine).require_bucket())
        elif args.model == "balovnev":
            raise InputError("model 'balovnev' needs the bucket's geometry: give `--machine`")
    res = soil_mod.soil_force(
        args.model, soil, args.depth, args.width, rake, surcharge=args.surcharge, bucket=bucket
    )
    beta = float(res.failure_angle)
    out = {
        "model": args.model,
        "force": float(res.force),
        "horizontal": float(res.horizontal),
        "vertical": float(res.vertical),
        "failure_angle": None if math.isnan(beta) else math.degrees(beta),
        "terms": {k: float(v) for k, v in res.terms.items()},
        "depth": args.depth,
        "width": args.width,
        "rake": args.rake,
        "surcharge": args.surcharge,
        "soil": args.soil,
        "units": {"force": "N", "horizontal": "N", "vertical": "N (up)", "failure_angle": "deg",
                  "depth": "m", "width": "m", "rake": "deg", "surcharge": "Pa"},
    }  # fmt: skip
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(
        f"{args.model} soil force at depth {args.depth} m, width {args.width} m, rake {args.rake} deg:"
    )
    rows = [["force [N]", f"{out['force']:.1f}"], ["horizontal [N]", f"{out['horizontal']:.1f}"],
            ["vertical, up [N]", f"{out['vertical']:.1f}"],
            ["failure angle [deg]", "-" if out["failure_angle"] is None else f"{out['failure_angle']:.2f}"]]  # fmt: skip
    print(_table(["quantity", "value"], rows))
    return 0


def cmd_latex(args) -> int:
    machine = load_machine(args.machine)
    tex = dynamics.latex_terms(machine)
    for key in ("M", "H", "G"):
        print(f"{key} = {tex[key]}\n")
    return 0


def cmd_kinematics(args) -> int:
    machine = load_machine(args.machine)
    q = _floats("q", args.q, machine.n, machine.name, machine.joint_names)
    if args.deg:
        q = np.radians(q)
    T = kinematics.frame_transforms(machine, q)
    tip = T[-1, :3, 3]
    out = {
        "machine": machine.name,
        "q": q.tolist(),
        "frame_origins": T[:, :3, 3].tolist(),
        "tip": tip.tolist(),
        "bucket_angle_deg": math.degrees(float(kinematics.bucket_angle(machine, q))),
        "units": {"q": "rad", "frame_origins": "m", "tip": "m"},
    }
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"Frame origins of '{machine.name}' in the base frame [m]:")
        rows = [[f"{{{i}}}", *(f"{x:.5f}" for x in o)] for i, o in enumerate(out["frame_origins"])]
        print(_table(["frame", "x", "y", "z"], rows))
        print(f"bucket angle {out['bucket_angle_deg']:.4f} deg")
    return 0


def cmd_ik(args) -> int:
    machine = load_machine(args.machine)
    if len(args.tip) not in (2, 3):
        raise InputError(f"`--tip` expects x y (3-DOF) or x y z [m]; got {len(args.tip)} values")
    tip = list(args.tip) + ([0.0] if len(args.tip) == 2 else [])
    res = kinematics.inverse_kinematics(
        machine, tip, math.radians(args.bucket_angle), branch=args.branch
    )
    out = {
        "success": bool(res.success),
        "message": res.message,
        "q": [float(x) for x in res.q],
        "q_deg": [float(math.degrees(x)) for x in res.q],
    }
    print(
        json.dumps(out, indent=2)
        if args.json
        else f"{res.message}: q = {np.round(out['q_deg'], 4).tolist()} deg"
    )
    return 0 if res.success else 1


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="backhoe", description="Dynamics of hydraulic backhoe excavators.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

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

    cy = sub.add_parser(
        "cycle", help="torques, cylinder forces, pressures, power over a work cycle"
    )
    cy.add_argument("--machine", required=True, help="preset name or TOML machine file")
    cy.add_argument(
        "--cycle", required=True, help="built-in cycle (e.g. paper-dig) or TOML cycle file"
    )
    cy.add_argument("--dt", type=float, default=0.01, help="sampling step [s] (default 0.01)")
    cy.add_argument("--method", default="newton-euler", choices=dynamics.METHODS)
    cy.add_argument("--conventions", default="physical", choices=sorted(dynamics.CONVENTIONS))
    cy.add_argument("--soil", help="soil preset (e.g. loam) or TOML file: compute the soil force")
    cy.add_argument("--soil-model", default="mckyes", choices=["mckyes", "balovnev", "zelenin"])
    cy.add_argument("--terrain", help="with --soil: 'flat:H' or 'profile:x0,y0,x1,y1,...' [m]")
    cy.add_argument("--out", help="folder for the CSV time series and the figures")
    cy.add_argument("--gif", action="store_true", help="with --out, also an animated GIF")
    cy.add_argument("--json", action="store_true", help="print the time series as one JSON object")
    cy.set_defaults(func=cmd_cycle)

    so = sub.add_parser("soil", help="soil-tool force on a cutting edge by one of the soil models")
    so.add_argument("--model", required=True, choices=["mckyes", "balovnev", "zelenin", "constant"])
    so.add_argument(
        "--soil", help="soil preset (sandy-loam, loam, clay-loam, dry-sand, gravel) or TOML file"
    )
    so.add_argument("--depth", type=float, required=True, help="cutting depth [m]")
    so.add_argument("--width", type=float, required=True, help="cutting width [m]")
    so.add_argument(
        "--rake", type=float, required=True, help="rake angle to the horizontal surface [deg]"
    )
    so.add_argument(
        "--surcharge", type=float, default=0.0, help="surcharge pressure [Pa] (default 0)"
    )
    so.add_argument(
        "--machine", help="take the bucket geometry (Balovnev, Zelenin) from this machine"
    )
    so.add_argument("--blow-count", type=float, help="DorNII blow count C (Zelenin)")
    so.add_argument("--force", type=float, help="model 'constant': F_r [N]")
    so.add_argument("--split-angle", type=float, help="model 'constant': eta [deg]")
    so.add_argument("--json", action="store_true")
    so.set_defaults(func=cmd_soil)

    from backhoe.cli.simulate import add_simulate_parser

    add_simulate_parser(sub)

    lx = sub.add_parser("latex", help="print M, H (Coriolis) and G of the machine as LaTeX")
    lx.add_argument("--machine", required=True)
    lx.set_defaults(func=cmd_latex)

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
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except BackhoeError as err:
        print(f"backhoe: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
