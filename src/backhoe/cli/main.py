"""The command line: parses, calls the public API, prints. No physics here.

Degrees appear only here (``--deg`` and the digging/split angles) and are converted at once.
Bad input prints one line ``backhoe: error: ...`` and exits with status 2. One module per
command group adds its subcommands (``add_parsers``).
"""

from __future__ import annotations

import argparse
import logging
import os
import sys

import numpy as np

import backhoe
from backhoe.cli import (
    convert,
    cycles,
    dynamics,
    excite,
    export,
    hydraulics,
    identify,
    lift,
    report,
    simulate,
    soil,
    study,
    sweep,
    working_range,
)
from backhoe.cli.common import Parser
from backhoe.errors import BackhoeError


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="backhoe", description="Dynamics of hydraulic backhoe excavators.")
    p.add_argument("--version", action="version", version=f"backhoe {backhoe.__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    for group in (
        dynamics,
        hydraulics,
        cycles,
        soil,
        simulate,
        convert,
        sweep,
        study,
        working_range,
        lift,
        report,
        export,
        excite,
        identify,
    ):
        group.add_parsers(sub)
    return p


class _CompileNotices(logging.Handler):
    """A first run's slow builds (derivation, kernel compile) announce themselves on stderr,
    written to whatever sys.stderr is at the time (tests swap it)."""

    def emit(self, record):
        print(f"backhoe: {record.getMessage()} ...", file=sys.stderr)


# the status of a process killed by SIGPIPE, as `yes | head -1` leaves `yes`
_EXIT_BROKEN_PIPE = 128 + 13


def main(*, argv=None) -> int:
    """Run one command; bad input is one line on stderr and status 2.

    Floating-point warnings are silenced: every value a command prints is checked to be finite
    (``cli.common.dumps``, ``soil_force``) and a non-finite one is a one-line error instead.
    When the reader of stdout goes away (``backhoe ... | head``), it exits quietly.

    Parameters
    ----------
    argv : list of str or None
        The arguments after the program name; None reads ``sys.argv[1:]``. Keyword-only like
        every defaulted parameter of the API: ``main(argv=["dynamics", ...])``.

    Returns
    -------
    int
        Exit status: 0, 2 for bad input, 141 when stdout was closed.
    """
    log, notices = logging.getLogger("backhoe.compile"), _CompileNotices()
    log.addHandler(notices)
    log.setLevel(logging.INFO)
    log.propagate = False
    try:
        with np.errstate(all="ignore"):
            args = build_parser().parse_args(argv)
            return args.func(args)
    except BackhoeError as err:
        print(f"backhoe: error: {err}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        _silence_stdout()
        return _EXIT_BROKEN_PIPE
    finally:
        log.removeHandler(notices)


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so that flushing at exit does not raise again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout is not a file (captured in tests)
        pass


if __name__ == "__main__":
    sys.exit(main())
