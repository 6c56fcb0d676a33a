"""The `report` command: the design report, one self-contained HTML file (docs/design.md)."""

from __future__ import annotations

from backhoe.cli.common import add_soil_arguments, check_soil_arguments, out_dir, positive_seconds
from backhoe.errors import InputError
from backhoe.machines import load_machine
from backhoe.report import design_report


def cmd_report(args) -> int:
    machine = load_machine(args.machine)
    positive_seconds("--dt", args.dt)
    check_soil_arguments(args)
    if args.soil and not args.cycle:
        raise InputError("`--soil` is the soil the cycles dig: give `--cycle` with it")
    if args.state is not None:
        machine.state(args.state)  # an unknown state is an error before any work
    out = out_dir(args.out)
    path = design_report.write_design_report(
        machine,
        out,
        cycles=args.cycle or (),
        state=args.state,
        dt=args.dt,
        soil=args.soil,
        soil_model=args.soil_model,
        terrain=args.terrain,
    )
    print(f"Design report of '{machine.name}' written to {path.resolve()}")
    return 0


def add_parsers(sub) -> None:
    """Add the 'report' command to the subparsers `sub`."""
    r = sub.add_parser(
        "report",
        help="design report: drawing, ratings, pin loads, range, lift, cycles in one HTML file",
    )
    r.add_argument("--machine", required=True, help="preset name or TOML machine file")
    r.add_argument("--cycle", action="append", help="a cycle whose peaks to report (repeatable)")
    r.add_argument("--out", required=True, help="folder for report.html")
    r.add_argument("--state", help="draw the machine at this named state (default: mid-stroke)")
    r.add_argument("--dt", type=float, default=0.01, help="cycle sampling step [s] (default 0.01)")
    add_soil_arguments(r, "with --cycle: soil preset or TOML file the cycles dig")
    r.set_defaults(func=cmd_report)
