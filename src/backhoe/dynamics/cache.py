"""The on-disk cache of generated code (the Lagrange-Euler derivation, the compiled kernel).

Folder: ``$BACKHOE_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/backhoe``, else
``~/.cache/backhoe``. Entries are named by a hash of everything they depend on (see
:func:`key`), so a stale entry is never read; writes go to a temporary file that is then renamed
over the entry (``os.replace``), so two processes may race; a folder that cannot be written
makes :func:`write` return None and the caller works in memory.

Compile notices go to the logger ``backhoe.compile`` (INFO); the CLI prints them on stderr.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import importlib.util
import logging
import os
import sys
import tempfile
import types
from collections.abc import Callable
from pathlib import Path

__all__ = ["cache_dir", "key", "versions", "file_hash", "read", "write", "notice", "load_module"]

_log = logging.getLogger("backhoe.compile")


def cache_dir() -> Path:
    """The cache folder (not created here)."""
    env = os.environ.get("BACKHOE_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg else Path.home() / ".cache"
    return base / "backhoe"


def versions(*packages: str) -> str:
    """'name=version' of each installed distribution ('name=absent' when not installed)."""
    out = []
    for name in packages:
        try:
            out.append(f"{name}={importlib.metadata.version(name)}")
        except importlib.metadata.PackageNotFoundError:
            out.append(f"{name}=absent")
    return ";".join(out)


def file_hash(*paths) -> str:
    """sha256 of the files' bytes (the generator's source, for instance)."""
    h = hashlib.sha256()
    for p in paths:
        h.update(Path(p).read_bytes())
    return h.hexdigest()


def key(*parts) -> str:
    """A 32-hex-digit name from str/bytes parts (machine numbers, sources, versions)."""
    h = hashlib.sha256()
    for p in parts:
        h.update(p if isinstance(p, bytes) else repr(p).encode())
        h.update(b"\0")
    return h.hexdigest()[:32]


def read(kind: str, name: str) -> bytes | None:
    """The entry kind/name, or None when absent or unreadable."""
    try:
        return (cache_dir() / kind / name).read_bytes()
    except OSError:
        return None


def write(kind: str, name: str, data: bytes) -> Path | None:
    """Write the entry kind/name atomically; its path, or None when the folder is not writable."""
    folder = cache_dir() / kind
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
            os.replace(tmp, folder / name)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError:
        return None
    return folder / name


def notice(message: str) -> None:
    """Announce a slow first build (shown by the CLI on stderr)."""
    _log.info(message)


def _import_file(modname: str, path: Path) -> types.ModuleType:
    spec = importlib.util.spec_from_file_location(modname, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[modname] = mod  # numba's cache resolves the functions' module by name
    try:
        spec.loader.exec_module(mod)
    except BaseException:
        del sys.modules[modname]
        raise
    return mod


def load_module(
    kind: str, name: str, make_source: Callable[[bool], str], names: tuple[str, ...]
) -> tuple[types.ModuleType, bool]:
    """The generated module kind/name.py and whether it came from the disk.

    On a miss (absent, or an entry that does not import or lacks one of `names`) the source is
    made with ``make_source(True)`` (on disk: numba may cache next to it) and written; when the
    folder is not writable, ``make_source(False)`` is run in memory."""
    modname = f"backhoe_generated_{kind}_{name}"
    if modname in sys.modules:
        return sys.modules[modname], True
    path = cache_dir() / kind / f"{name}.py"
    if path.is_file():
        try:
            mod = _import_file(modname, path)
            if all(hasattr(mod, n) for n in names):
                return mod, True
        except Exception:  # noqa: BLE001 - a corrupt entry is a miss and is rewritten
            pass
        sys.modules.pop(modname, None)
    written = write(kind, f"{name}.py", make_source(True).encode())
    if written is not None:
        return _import_file(modname, written), False
    mod = types.ModuleType(modname)
    exec(compile(make_source(False), f"<generated {kind}/{name}>", "exec"), mod.__dict__)
    return mod, False
