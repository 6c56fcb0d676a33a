"""The `study` commands: `study run` (a study file on Dask, one Parquet row per rollout) and
`study summary` (its main effects, printed and plotted)."""

from __future__ import annotations

import os
from pathlib import Path

from backhoe.cli.common import Parser, dumps, table
from backhoe.report.study import effects_rows, main_effects_figure
from backhoe.study import load_study, main_effects, run_study


def cmd_run(args) -> int:
    study = load_study(args.study)
    r = run_study(study, scheduler=args.scheduler, workers=args.workers, out=args.out,
                  resume=args.resume, progress=True)  # fmt: skip
    ok = "" if r.succeeded is None else f", {r.succeeded} succeeded"
    rate = f" ({r.rollouts / r.seconds:.1f} rollouts/s)" if not r.tasks_skipped else ""
    print(f"{r.rollouts} rollouts{ok}; {r.tasks_run} tasks run, {r.tasks_skipped} resumed, in "
          f"{r.seconds:.1f} s{rate}")  # fmt: skip
    print(f"wrote {r.out}")
    return 0


def cmd_summary(args) -> int:
    effects = main_effects(args.results, bins=args.bins)
    figure = Path(args.out) if args.out else Path(args.results).with_suffix(".main-effects.png")
    if args.json:
        print(dumps({"rollouts": effects.rollouts, "units": effects.units, "axes": [
            {"axis": a.column, "levels": a.labels, "rollouts": a.counts.tolist(),
             "means": {m: [None if v != v else float(v) for v in a.means[m]]
                       for m in effects.metrics}} for a in effects.axes]}))  # fmt: skip
    else:
        print(f"main effects over {effects.rollouts} rollouts (mean per level; booleans: share)")
        print(table(*effects_rows(effects)))
    if not args.no_figure:
        path = main_effects_figure(effects, figure)
        if not args.json:
            print(f"wrote {path}")
    return 0


def add_parsers(sub) -> None:
    """Add the 'study' command (run, summary) to the subparsers `sub`."""
    s = sub.add_parser("study", help="studies on Dask: many rollouts over parameter axes")
    ss = s.add_subparsers(dest="study_command", required=True, parser_class=Parser)
    r = ss.add_parser("run", help="run a study file; one Parquet row per rollout")
    r.add_argument("study", help="study TOML file (docs/studies.md)")
    r.add_argument("--out", required=True, help="results file (.parquet); parts in <out>.parts")
    r.add_argument("--scheduler", help="address of a running Dask scheduler (tcp://HOST:PORT); "
                   "'serial' runs in this process; default: a local cluster")  # fmt: skip
    r.add_argument("--workers", type=int,
                   help=f"local cluster's worker processes (default: {os.cpu_count()}, one per core)")  # fmt: skip
    r.add_argument("--resume", action="store_true", help="skip the tasks already written")
    r.set_defaults(func=cmd_run)
    m = ss.add_parser("summary", help="main effects of a results file: a table and a figure")
    m.add_argument("results", help="results file of `backhoe study run`")
    m.add_argument("--out", help="figure file (default: <results>.main-effects.png beside it)")
    m.add_argument("--bins", type=int, default=5, help="levels of a continuous axis (default 5)")
    m.add_argument("--json", action="store_true", help="print the effects as JSON")
    m.add_argument("--no-figure", action="store_true", help="print only")
    m.set_defaults(func=cmd_summary)
