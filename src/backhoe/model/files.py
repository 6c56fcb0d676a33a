"""Reading the project's TOML files: a built-in name from a presets folder, or a path.

A path is checked before it is read: it must name a regular file (not a directory, FIFO or a
character device such as /dev/zero, which never ends) of at most :data:`MAX_TOML_BYTES`, in
UTF-8. Every failure (a path the OS refuses, bad TOML, nesting too deep for the parser) is one
line naming the shortened path and the problem.
"""

from __future__ import annotations

import os
import stat
import tomllib
from importlib import resources
from pathlib import Path

from backhoe.errors import short_path, short_repr

__all__ = [
    "MAX_TOML_BYTES",
    "preset_folder",
    "names_in",
    "read_toml",
    "read_toml_path",
    "read_text_path",
]

# the largest built-in file is a few kB; 1 MiB leaves room for long commented files and keeps
# a mistaken path (a log, an image) from being parsed at all
MAX_TOML_BYTES = 1 << 20


def preset_folder(*parts: str):
    """The package's presets folder (or a subfolder of it)."""
    return resources.files("backhoe.model").joinpath("presets", *parts)


def names_in(folder) -> list[str]:
    """The .toml files directly in `folder`, without their suffix, sorted."""
    return sorted(
        p.name.removesuffix(".toml") for p in folder.iterdir() if p.name.endswith(".toml")
    )


def _read_path(
    path: Path, source: str, kind: str, missing: str, error, limit: int, form: str = "TOML"
) -> str:
    """The text of a regular UTF-8 file of at most `limit` bytes, or `error` (`missing` when
    there is no such file); `form` names the expected text format in the UTF-8 message."""
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise error(missing) from None
    except (OSError, ValueError) as err:  # ENAMETOOLONG, ELOOP, EACCES, an embedded NUL
        raise error(f"{source}: cannot be read ({_reason(err)})") from None
    if not stat.S_ISREG(info.st_mode):
        raise error(f"{source}: expected a regular {kind} file; got a {_file_type(info.st_mode)}")
    if info.st_size > limit:
        raise error(f"{source}: {info.st_size} bytes; a {kind} file must be at most {limit} bytes")
    try:
        with open(path, "rb") as fh:
            raw = fh.read(limit + 1)  # the file may grow after stat
    except OSError as err:
        raise error(f"{source}: cannot be read ({_reason(err)})") from None
    if len(raw) > limit:
        raise error(f"{source}: a {kind} file must be at most {limit} bytes")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise error(
            f"{source}: not UTF-8 text (byte {err.start}); expected a {form} file"
        ) from None


def _reason(err: Exception) -> str:
    return getattr(err, "strerror", None) or short_repr(str(err))


def _file_type(mode: int) -> str:
    kinds = [(stat.S_ISDIR, "directory"), (stat.S_ISCHR, "character device"),
             (stat.S_ISBLK, "block device"), (stat.S_ISFIFO, "FIFO"), (stat.S_ISSOCK, "socket")]  # fmt: skip
    return next((label for test, label in kinds if test(mode)), "special file")


def read_toml(name_or_path, folder, *, kind: str, builtin: str, label: str, error):
    """(data, source) for a built-in name in `folder` or a file path.

    kind names the thing in messages ("machine"), builtin the built-ins ("built-in preset"),
    label the source of a built-in ("preset"); `error` is the BackhoeError class to raise.
    """
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise error(
            f"{kind} must be a {builtin} name or a path; got {type(name_or_path).__name__} "
            f"{short_repr(name_or_path)}"
        )
    names = names_in(folder)
    if isinstance(name_or_path, str) and name_or_path in names:
        source = f"{label} '{name_or_path}'"
        raw = folder.joinpath(f"{name_or_path}.toml").read_text(encoding="utf-8")
    else:
        source = short_path(os.fspath(name_or_path)) or "''"
        missing = (
            f"{kind} '{source}' is neither a {builtin} ({', '.join(names)}) nor an existing file"
        )
        raw = _read_path(Path(name_or_path), source, kind, missing, error, MAX_TOML_BYTES)
    return _parse(raw, source, error), source


def read_toml_path(path, *, source: str, kind: str, error, limit: int = MAX_TOML_BYTES) -> dict:
    """The table of a TOML file at `path` (no built-ins), checked as :func:`read_toml` checks a
    path; `source` names it in the messages, `limit` caps its size [bytes]."""
    raw = _read_path(Path(path), source, kind, f"{source}: no such file", error, limit)
    return _parse(raw, source, error)


def read_text_path(
    path, *, source: str, kind: str, form: str, error, limit: int = MAX_TOML_BYTES
) -> str:
    """The text of the UTF-8 file at `path`, checked as :func:`read_toml` checks a path (a
    regular file of at most `limit` bytes); `form` names the format ("CSV") in messages."""
    return _read_path(Path(path), source, kind, f"{source}: no such file", error, limit, form)


def _parse(raw: str, source: str, error) -> dict:
    try:
        return tomllib.loads(raw)
    except tomllib.TOMLDecodeError as err:
        raise error(f"{source}: not valid TOML ({short_repr(str(err), 120)[1:-1]})") from None
    except RecursionError:
        raise error(f"{source}: not valid TOML (nested too deeply for the parser)") from None
