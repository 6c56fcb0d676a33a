"""The `cycle` command: a work cycle's torques, cylinders, power and soil, as a table, JSON or a report folder."""

from __future__ import annotations

from pathlib import Path

from backhoe import dynamics
from backhoe.cli.common import (
    add_soil_arguments,
    check_soil_arguments,
    dumps,
    out_dir,
    positive_seconds,
    progress,
)
from backhoe.cycles import analysis as cycle_mod
from backhoe.design import cycle_pin_loads, lift
from backhoe.errors import InputError
from backhoe.machines import load_machine
from backhoe.report import cycle as report
from backhoe.report import cycle_figures as plot
from backhoe.report import lift as lift_report
from backhoe.report import pin_loads as pin_report


def cmd_cycle(args) -> int:
    machine = load_machine(args.machine)
    positive_seconds("--dt", args.dt)
    if args.gif and not args.out:
        raise InputError("`--gif` writes into the report folder: give `--out DIR` with it")
    check_soil_arguments(args)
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
    margin = _stability(machine, result) if args.stability else None
    pins = cycle_pin_loads(machine, result) if args.pin_loads else None
    if args.json:
        out = report.result_json(result, machine)
        if margin is not None:  # leads: whether the machine stands
            out = {"stability": margin.as_dict(result.trajectory.q), **out}
        if pins is not None:
            out["pin_loads"] = pin_report.peaks_json(pins, machine)
        print(dumps(out))
        return 0
    if margin is not None:
        print(lift_report.stability_line(margin, result.trajectory.q) + "\n")
    print(report.summary_table(result, machine))
    if pins is not None:
        print("\n" + "\n".join(pin_report.peak_lines(pins, machine)))
    if args.out:
        out = out_dir(args.out)
        steps = ["csv", "joints", "torques", "cylinders", "power", "soil", "poses"]
        steps += (["pump-flow"] if machine.circuit is not None else []) + (
            ["gif"] if args.gif else []
        )
        with progress(len(steps), "report") as bar:
            files = [report.write_csv(result, machine, out / "cycle.csv")]
            bar("csv")
            files += plot.write_figures(result, machine, out, gif=args.gif, progress=bar)
        if margin is not None:
            files.append(lift_report.write_stability_figure(margin, out / "stability.png"))
        if pins is not None:
            files += pin_report.write_all(pins, machine, out)
        print(f"\nReport written to {out.resolve()}/:")
        for f in files:
            print(f"  {Path(f).name}")
    return 0


def _stability(machine, result):
    """The tipping margin over the cycle: the front's inertia, the soil force and payload."""
    traj = result.trajectory
    payload = None if result.soil is None else result.soil.payload_mass
    return lift.stability_margin(
        machine,
        traj.t,
        traj.q,
        traj.qd,
        traj.qdd,
        tip_force=result.soil_force,
        payload_mass=payload,
    )


def add_parsers(sub) -> None:
    """Add the 'cycle' commands to the subparsers `sub`."""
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
    add_soil_arguments(cy, "soil preset (e.g. loam) or TOML file: compute the soil force")
    cy.add_argument("--out", help="folder for the CSV time series and the figures")
    cy.add_argument("--gif", action="store_true", help="with --out, also an animated GIF")
    cy.add_argument("--json", action="store_true", help="print the time series as one JSON object")
    cy.add_argument(
        "--stability",
        action="store_true",
        help="tipping margin over the cycle (needs the machine's [carrier])",
    )
    cy.add_argument(
        "--pin-loads",
        action="store_true",
        help="every pin's load over the cycle: a printed peak table (a 'pin_loads' key with "
        "--json); with --out also pin_loads.csv, pin_loads.json and pin_loads.png",
    )
    cy.set_defaults(func=cmd_cycle)
