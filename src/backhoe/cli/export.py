"""The `export` command: a machine as URDF or MJCF for other tools (docs/export.md)."""

from __future__ import annotations

import os

from backhoe.errors import InputError, short_repr
from backhoe.export import to_mjcf, to_urdf
from backhoe.machines import load_machine

WRITERS = {"urdf": to_urdf, "mjcf": to_mjcf}


def cmd_export(args) -> int:
    machine = load_machine(args.machine)
    text = WRITERS[args.format](machine)
    try:
        with open(args.out, "w", encoding="utf-8") as fh:
            fh.write(text)
    except OSError as err:
        raise InputError(
            f"`--out` {short_repr(args.out)}: cannot be written ({err.strerror})"
        ) from None
    print(f"wrote {os.path.normpath(args.out)} ({args.format.upper()} of '{machine.name}')")
    return 0


def add_parsers(sub) -> None:
    """Add the 'export' command to the subparsers `sub`."""
    c = sub.add_parser("export", help="write a machine as URDF or MJCF (MuJoCo)")
    c.add_argument("--machine", required=True, help="a preset name or a machine file")
    c.add_argument("--format", required=True, choices=sorted(WRITERS))
    c.add_argument("--out", required=True, help="the file to write")
    c.set_defaults(func=cmd_export)
