"""``backhoe identify``: a machine's parameters from a log (docs/identification.md).

``backhoe identify --machine M --log run.csv [--columns map.toml] --out DIR [--consistent]``
reads the log, fits the base parameters (ordinary and weighted least squares) and, with
``--consistent``, physically consistent standard parameters (SDP, extra 'identify'), and writes
DIR/machine.toml (when the result is physical), report.json, report.md and the figures.

Exit status: 0 when the identification succeeded (every base parameter identified, the
identified machine physical, the SDP solved); 3 when it ran but one of those failed (the
summary and report say which); 2 on bad input. The summary leads with the verdict.
"""

from __future__ import annotations

import os
import sys
import warnings

from backhoe.cli.common import out_dir
from backhoe.errors import InputError, MachineFileError
from backhoe.identify.api import identify
from backhoe.identify.consistent import REGULARISATION
from backhoe.identify.fit import RANK_TOL, IdentificationWarning
from backhoe.machines import machine_from_dict
from backhoe.model.files import preset_folder, read_toml
from backhoe.report.identification import write_identification

_FRICTION = {"joint": "joint", "cylinder": "cylinder", "none": None}


def cmd_identify(args) -> int:
    data, source = read_toml(
        args.machine, preset_folder(), kind="machine", builtin="built-in preset", label="preset",
        error=MachineFileError,
    )  # fmt: skip
    machine = machine_from_dict(data, source=source)
    for flag, value in (("--cutoff-hz", args.cutoff_hz), ("--regularisation", args.regularisation)):
        if value is not None and not (value > 0 and value < float("inf")):
            raise InputError(f"`{flag}` {value!r}: expected a positive number")
    if not 0 < args.rank_tol < 1:
        raise InputError(f"`--rank-tol` {args.rank_tol!r}: expected a number between 0 and 1")
    if args.min_speed is not None and not (0 <= args.min_speed < float("inf")):
        raise InputError(f"`--min-speed` {args.min_speed!r}: expected a number >= 0")
    if args.decimate is not None and args.decimate < 1:
        raise InputError(f"`--decimate` {args.decimate}: expected an integer >= 1")
    out = out_dir(args.out)
    with warnings.catch_warnings():  # the summary prints them; the report keeps them
        warnings.simplefilter("ignore", IdentificationWarning)
        result = identify(
            machine, args.log, columns=args.columns, consistent=args.consistent,
            friction=_FRICTION[args.friction], cutoff_hz=args.cutoff_hz, decimate=args.decimate,
            tol=args.rank_tol, regularisation=args.regularisation or REGULARISATION,
            min_speed=args.min_speed,
        )  # fmt: skip
    files = write_identification(result, out, data, source=source, figures=not args.no_figures)
    _print(result, files)
    return 0 if result.success else 3


def _print(r, files) -> None:
    w = r.wls
    verdict = "succeeded" if r.success else "FAILED"
    print(f"identification of {r.machine.name}: {verdict}")
    print(
        f"  rank {w.rank} of {len(r.base.names)} base parameters"
        + ("" if r.full_rank else " (some held at the machine file's values)")
    )
    print(
        "  identified machine: "
        + ("physical" if not r.violations else "NOT physical: " + "; ".join(r.violations))
    )
    if r.consistent is not None:
        print(
            f"  consistent fit: {r.consistent.solver} {r.consistent.status}, base parameters within {r.consistency_sigma():.2g} sigma of the weighted fit"
        )
    rms = ", ".join(
        f"{j} {x:.3g}" for j, x in zip(r.machine.joint_names, r.residual_rms, strict=True)
    )
    print(f"  residual RMS [N m]: {rms}")
    print(
        f"  condition number {w.condition:.3g} (scaled columns {w.condition_scaled:.3g}), {w.samples} samples, cut-off {r.settings.get('cutoff_hz', float('nan')):.3g} Hz"
    )
    if r.settings.get("min_speed"):
        used, total = r.settings["equations_used"], r.tau.size
        print(f"  {used} of {total} equations used (friction speed >= {r.settings['min_speed']:g})")
    for msg in r.messages:
        print(f"  warning: {msg}", file=sys.stderr)
    for path in files:
        print(f"wrote {os.path.normpath(path)}")


def add_parsers(sub) -> None:
    """Add the 'identify' command to the subparsers `sub`."""
    p = sub.add_parser(
        "identify", help="identify a machine's inertial and friction parameters from a log"
    )
    p.add_argument("--machine", required=True, help="the prior machine: a preset or a machine file")
    p.add_argument(
        "--log",
        required=True,
        help="the log: .csv or .parquet (time, angles or lengths, pressures)",
    )
    p.add_argument(
        "--columns", help="TOML column map of the log (default: backhoe's own column names)"
    )
    p.add_argument(
        "--out", required=True, help="folder for machine.toml, report.json, report.md, figures"
    )
    p.add_argument(
        "--consistent",
        action="store_true",
        help="also fit physically consistent parameters (SDP; needs cvxpy)",
    )
    p.add_argument(
        "--friction",
        choices=list(_FRICTION),
        default="joint",
        help="friction fitted with the inertia (default joint)",
    )
    p.add_argument(
        "--cutoff-hz", type=float, help="low-pass cut-off [Hz] (default: 5 x the angles' bandwidth)"
    )
    p.add_argument(
        "--decimate", type=int, help="keep every k-th filtered sample (default: fs / (2 cut-off))"
    )
    p.add_argument(
        "--rank-tol",
        type=float,
        default=RANK_TOL,
        help=f"relative pivot tolerance of the rank (default {RANK_TOL:g})",
    )
    p.add_argument(
        "--regularisation",
        type=float,
        help=f"weight of the consistent fit's prior term (default {REGULARISATION:g})",
    )
    p.add_argument(
        "--min-speed",
        type=float,
        help="leave out each joint's equations where its friction's speed is below this "
        "[rad/s for --friction joint, m/s for cylinder] (default: use all)",
    )
    p.add_argument("--no-figures", action="store_true", help="write no figures")
    p.set_defaults(func=cmd_identify)
