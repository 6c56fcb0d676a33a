"""Helpers shared by the command groups: the one-line-error parser, value checks, tables, the
`--out` folder and the progress bar."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from backhoe.errors import InputError, one_line, short_repr
from backhoe.model.base import MAX_FORCE
from backhoe.model.loads import ResistiveForce
from backhoe.report.common import table as table_lines
from backhoe.soil import MODELS as SOIL_MODELS
from backhoe.soil.ground import DEFAULT_MODEL as DEFAULT_SOIL_MODEL

__all__ = [
    "Parser",
    "floats",
    "joint_angles",
    "wrap_deg",
    "dumps",
    "pose",
    "table",
    "out_dir",
    "progress",
    "positive_seconds",
    "add_soil_arguments",
    "check_soil_arguments",
]

#: the soil models a cycle digs with (the constant resistance takes its own force: `backhoe soil`)
CYCLE_SOIL_MODELS = tuple(m for m in SOIL_MODELS if m != "constant")


class Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, status 2, no usage dump, no echo of a huge argument
        self.exit(2, f"backhoe: error: {one_line(message, 300)}\n")


def dumps(obj) -> str:
    """`obj` as indented JSON; InputError naming the first value that is NaN or infinite, so
    that the output is always valid JSON (no NaN, no Infinity)."""
    _check_finite(obj, "")
    return json.dumps(obj, indent=2, allow_nan=False)


def _check_finite(obj, where: str) -> None:
    if isinstance(obj, dict):
        for k, v in obj.items():
            _check_finite(v, f"{where}.{k}" if where else str(k))
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            _check_finite(v, f"{where}[{i}]")
    elif isinstance(obj, float) and not math.isfinite(obj):
        raise InputError(
            f"result `{where}` is {obj}: the inputs are outside the range where it is finite"
        )


def wrap_deg(angle_deg: float) -> float:
    """An orientation angle [deg] wrapped into (-180, 180], the one rule for printed angles
    (joint coordinates are printed as they are: their range is set by the joint's limits)."""
    wrapped = math.remainder(angle_deg, 360.0)  # in [-180, 180]
    return 180.0 if wrapped == -180.0 else wrapped


def joint_angles(name: str, values, machine, deg: bool) -> np.ndarray:
    """`--q` values as joint angles [rad]. Without `--deg`, a value beyond both a full turn and
    the joint's limits is taken for degrees given by mistake: an error naming `--deg`."""
    q = floats(name, values, machine.n, machine.name, machine.joint_names)
    if deg:
        return np.radians(q)
    reach = np.maximum(2 * np.pi, np.abs(machine.q_limits).max(axis=1)) + 1e-9
    far = np.flatnonzero(np.abs(q) > reach)
    if far.size:
        i = far[0]
        raise InputError(
            f"`--{name}` value {values[i]:g} for the {machine.joint_names[i]} is more than a turn "
            f"(2 pi rad) and outside its limits {np.round(machine.q_limits[i], 4).tolist()} rad; "
            "angles are in radians: add `--deg` if they are in degrees"
        )
    return q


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
        raise InputError(
            f"`--out` {short_repr(str(out))} cannot be created ({err.strerror})"
        ) from None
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
        q = joint_angles("q", args.q or [], machine, args.deg)
        qd = floats("qd", args.qd or [0.0] * n, n, machine.name, names) * scale
        qdd = floats("qdd", args.qdd or [0.0] * n, n, machine.name, names) * scale
        label = "by hand"  # the JSON `state`; the table's header says "the pose given by --q"
    else:
        raise InputError("state a pose: `--state NAME` or `--q ...` (see `backhoe torques --help`)")
    if args.no_load:
        load = None
    if args.force is not None:
        if args.digging_angle is None or args.split_angle is None:
            raise InputError("`--force` needs `--digging-angle` and `--split-angle` (degrees)")
        if not 0 <= args.force <= MAX_FORCE:
            raise InputError(f"`--force` must be in [0, {MAX_FORCE:g}] N; got {args.force}")
        for flag, v in (("digging-angle", args.digging_angle), ("split-angle", args.split_angle)):
            if not abs(v) <= 720:
                raise InputError(f"`--{flag}` must be in [-720, 720] deg; got {v}")
        load = ResistiveForce(
            force=args.force,
            digging_angle=math.radians(args.digging_angle),
            split_angle=math.radians(args.split_angle),
        )
    if load is not None and args.load_form:
        load = ResistiveForce(load.force, load.digging_angle, load.split_angle, form=args.load_form)
    return q, qd, qdd, load, label


def positive_seconds(flag: str, value: float) -> float:
    """`value` [s] when it is a positive finite number, else the one-line error naming `flag`."""
    if not (value > 0 and math.isfinite(value)):
        raise InputError(f"`{flag}` must be a positive number of seconds; got {value}")
    return value


def add_soil_arguments(parser, soil_help: str) -> None:
    """Add `--soil`, `--soil-model` and `--terrain`, the soil a cycle digs, to `parser`."""
    parser.add_argument("--soil", help=soil_help)
    parser.add_argument(
        "--soil-model",
        default=None,
        choices=CYCLE_SOIL_MODELS,
        help=f"with --soil (default {DEFAULT_SOIL_MODEL})",
    )
    parser.add_argument("--terrain", help="with --soil: 'flat:H' or 'profile:x0,y0,x1,y1,...' [m]")


def check_soil_arguments(args, *, terrain_required: bool = False) -> None:
    """The soil flags go together: `--terrain` (and `--soil-model`) only with `--soil`, and
    `--soil` with `--terrain` where the run has no ground of its own (`terrain_required`)."""
    if args.terrain and not args.soil:
        raise InputError("`--terrain` goes with `--soil` (a soil preset or TOML file)")
    if args.soil_model and not args.soil:
        raise InputError("`--soil-model` goes with `--soil` (a soil preset or TOML file)")
    if terrain_required and args.soil and not args.terrain:
        raise InputError("`--soil` needs `--terrain` (e.g. 'flat:-0.6')")
