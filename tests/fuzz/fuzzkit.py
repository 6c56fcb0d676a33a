"""Shared pieces of the fuzzers: odd values, TOML writing, mutations, and the checks every
outcome must pass (a finite result, or a one-line BackhoeError)."""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import tomllib
from importlib import resources

import numpy as np
from hypothesis import strategies as st

from backhoe.errors import BackhoeError

# messages are one line and short: a path or a value is echoed shortened (errors.short_repr)
MAX_MESSAGE = 600

EXTREME_FLOATS = [1e308, -1e308, 1e300, 1e200, 1e30, 1e-30, 1e-200, 1e-308, 5e-324, 0.0, -0.0]
ODD_SCALARS = st.one_of(
    st.booleans(),
    st.sampled_from(EXTREME_FLOATS),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.sampled_from(["1.5", "0", "-1e3", "nan", "", "\n", "é", "x" * 300]),
    st.text(max_size=12),
)
ODD_VALUES = st.recursive(
    ODD_SCALARS,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=8,
)
SCALE_FACTORS = [0.0, -1.0, 1e-300, 1e-12, 1e12, 1e300, float("inf")]


def preset_text(*parts: str) -> str:
    return resources.files("backhoe.model").joinpath("presets", *parts).read_text(encoding="utf-8")


def preset_data(*parts: str) -> dict:
    return tomllib.loads(preset_text(*parts))


# ---- TOML writing (the test extras have no TOML writer): inline tables and arrays -----------


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return (
            "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        )
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string is JSON's escaping
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return (
            "{" + ", ".join(f"{json.dumps(str(k))} = {toml_value(x)}" for k, x in v.items()) + "}"
        )
    raise TypeError(type(v))


def to_toml(data: dict) -> str:
    return "".join(f"{json.dumps(str(k))} = {toml_value(v)}\n" for k, v in data.items())


# ---- mutations of a parsed file ----------------------------------------------------------


def paths(obj, prefix=()):
    """Every path (tuple of keys and indices) into nested dicts and lists, the root excluded."""
    out = []
    items = (
        obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, list) else ()
    )
    for k, v in items:
        out.append((*prefix, k))
        out.extend(paths(v, (*prefix, k)))
    return out


def _parent(data, path):
    node = data
    for k in path[:-1]:
        node = node[k]
    return node


@st.composite
def mutated(draw, data: dict, max_mutations: int = 3) -> dict:
    """`data` with 1..max_mutations of: a value replaced by an odd one, a key deleted, a number
    scaled to an extreme, a value nested deeply, a list emptied or doubled."""
    data = copy.deepcopy(data)
    for _ in range(draw(st.integers(1, max_mutations))):
        all_paths = paths(data)
        if not all_paths:
            break
        path = draw(st.sampled_from(all_paths))
        parent, key = _parent(data, path), path[-1]
        old = parent[key]
        kind = draw(st.sampled_from(["replace", "delete", "scale", "nest", "list"]))
        if kind == "delete":
            del parent[key]
        elif kind == "scale" and isinstance(old, (int, float)) and not isinstance(old, bool):
            parent[key] = old * draw(st.sampled_from(SCALE_FACTORS))
        elif kind == "nest":
            depth = draw(st.sampled_from([2, 30, 150]))  # deeper: junk_text
            for _ in range(depth):
                old = [old]
            parent[key] = old
        elif kind == "list" and isinstance(old, list):
            parent[key] = draw(st.sampled_from([[], old + old, old[:1]]))
        else:
            parent[key] = draw(ODD_VALUES)
    return data


@st.composite
def junk_text(draw, text: str) -> bytes:
    """Byte-level damage to a file: truncation, junk bytes, deep nesting, repetition."""
    raw = text.encode()
    kind = draw(st.sampled_from(["truncate", "junk", "deep", "binary", "repeat", "nul"]))
    if kind == "truncate":
        return raw[: draw(st.integers(0, len(raw)))]
    if kind == "junk":
        at = draw(st.integers(0, len(raw)))
        return raw[:at] + draw(st.binary(min_size=1, max_size=40)) + raw[at:]
    if kind == "deep":
        n = draw(st.sampled_from([100, 1000, 100_000]))
        opener, closer = draw(st.sampled_from([("[", "]"), ("{a = ", "}")]))
        return raw + b"\nzz = " + (opener * n + "1" + closer * n).encode()
    if kind == "binary":
        return draw(st.binary(min_size=0, max_size=400))
    if kind == "repeat":
        return raw * draw(st.integers(2, 5))
    return raw.replace(b"=", b"\x00=", 1)


# ---- what every outcome must satisfy -----------------------------------------------------


def check_error(err: BaseException) -> None:
    """A BackhoeError (a ValueError) with a short one-line message."""
    assert isinstance(err, BackhoeError), f"{type(err).__name__}: {err}"
    msg = str(err)
    assert msg and "\n" not in msg and "\r" not in msg, repr(msg)
    assert len(msg) <= MAX_MESSAGE, f"{len(msg)} characters: {msg[:200]}..."


def finite_leaves(obj, where="result"):
    """Assert every number in a result (arrays, dataclasses, tuples, dicts) is finite."""
    if isinstance(obj, (bool, str, type(None))):
        return
    if isinstance(obj, (int, float, np.number)):
        assert np.isfinite(obj), f"{where} = {obj}"
    elif isinstance(obj, np.ndarray):
        if obj.dtype.kind in "fc":
            assert np.all(np.isfinite(obj)), f"{where} has non-finite values"
    elif isinstance(obj, dict):
        for k, v in obj.items():
            finite_leaves(v, f"{where}.{k}")
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            finite_leaves(v, f"{where}[{i}]")
    elif dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            finite_leaves(getattr(obj, f.name), f"{where}.{f.name}")


def outcome(fn, *args, **kwargs):
    """Call fn; return its result, or None after checking the error is a clean BackhoeError."""
    try:
        return fn(*args, **kwargs)
    except Exception as err:  # noqa: BLE001 - anything but a BackhoeError is the finding
        check_error(err)
        return None


def no_nan_json(text: str):
    """Parse JSON, refusing NaN and Infinity (which Python's json would accept)."""

    def refuse(token):
        raise AssertionError(f"JSON contains {token}")

    return json.loads(text, parse_constant=refuse)
