"""Reading the project's TOML files: a built-in name from a presets folder, or a path."""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path


def preset_folder(*parts: str):
    """The package's presets folder (or a subfolder of it)."""
    return resources.files("backhoe.model").joinpath("presets", *parts)


def names_in(folder) -> list[str]:
    """The .toml files directly in `folder`, without their suffix, sorted."""
    return sorted(
        p.name.removesuffix(".toml") for p in folder.iterdir() if p.name.endswith(".toml")
    )


def read_toml(name_or_path, folder, *, kind: str, builtin: str, label: str, error):
    """(data, source) for a built-in name in `folder` or a file path.

    kind names the thing in messages ("machine"), builtin the built-ins ("built-in preset"),
    label the source of a built-in ("preset"); `error` is the BackhoeError class to raise.
    """
    text = str(name_or_path)
    names = names_in(folder)
    if isinstance(name_or_path, str) and text in names:
        source = f"{label} '{text}'"
        raw = folder.joinpath(f"{text}.toml").read_text(encoding="utf-8")
    else:
        path = Path(text)
        if not path.is_file():
            raise error(
                f"{kind} '{text}' is neither a {builtin} ({', '.join(names)}) nor a readable file"
            )
        source = str(path)
        try:
            raw = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as err:
            raise error(f"{source}: cannot be read ({err})") from None
    try:
        return tomllib.loads(raw), source
    except tomllib.TOMLDecodeError as err:
        raise error(f"{source}: not valid TOML ({err})") from None
