"""The ``backhoe`` command line: one module per command group, shared helpers in :mod:`.common`."""

from backhoe.cli.main import main

__all__ = ["main"]
