"""Helpers shared by the command groups: the one-line-error parser, value checks, tables, the
`--out` folder and the progress bar."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from backhoe.errors import InputError
from backhoe.model.loads import ResistiveForce
from backhoe.report.common import table as table_lines

__all__ = ["Parser", "floats", "pose", "table", "out_dir", "progress"]


class Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, status 2, no usage dump
        self.exit(2, f"backhoe: error: {message}\n")


def floats(name: str, values, n: int, machine_name: str, joints) -> np.ndarray:
    if len(values) != n:
        raise InputError(
            f"`--{name}` expects {n} values ({', '.join(joints)}) for machine '{machine_name}'; "
            f"got {len(values)}"
        )
    arr = np.array(values, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"`--{name}` values must be finite numbers; got {values}")
    return arr


def table(header, rows) -> str:
    """A plain-text table (report.common.table) as one string."""
    return "\n".join(table_lines(header, rows))


def out_dir(path):
    """The `--out` folder, created if need be; a one-line error if it cannot be."""
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(f"`--out` {str(out)!r} cannot be created ({err.strerror})") from None
    return out


class progress:
    """A tqdm progress bar on stderr when it is a terminal; silent otherwise."""

    def __init__(self, total, label):
        self.total, self.label, self.bar = total, label, None

    def __enter__(self):
        if sys.stderr.isatty():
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


def pose(args, machine):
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
        q = floats("q", args.q or [], n, machine.name, names) * scale
        qd = floats("qd", args.qd or [0.0] * n, n, machine.name, names) * scale
        qdd = floats("qdd", args.qdd or [0.0] * n, n, machine.name, names) * scale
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
