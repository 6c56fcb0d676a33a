"""The command line: parses, calls the public API, prints. No physics here.

Degrees appear only here (``--deg`` and the digging/split angles) and are converted at once.
Bad input prints one line ``backhoe: error: ...`` and exits with status 2. One module per
command group adds its subcommands (``add_parsers``).
"""

from __future__ import annotations

import argparse
import sys

from backhoe.cli import cycles, dynamics, hydraulics, simulate, soil
from backhoe.cli.common import Parser
from backhoe.errors import BackhoeError


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="backhoe", description="Dynamics of hydraulic backhoe excavators.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    for group in (dynamics, hydraulics, cycles, soil, simulate):
        group.add_parsers(sub)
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
