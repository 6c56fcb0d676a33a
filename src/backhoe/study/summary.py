"""Main effects of a study's results: the mean of each metric at each level of each axis.

A level is a value of the axis when it takes at most `bins` distinct values (names, a grid's
points), else one of `bins` equal-width bins between its smallest and largest value. The mean
skips missing values (a failed task's metrics); a boolean metric's mean is the share of true.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from backhoe.errors import BackhoeError, InputError, short_repr
from backhoe.study.run import EXTRA

__all__ = ["AxisEffect", "MainEffects", "read_results", "main_effects"]

_NOT_METRICS = ("rollout", "task", "message")


@dataclass(frozen=True)
class AxisEffect:
    """One axis's levels.

    Attributes
    ----------
    column : str
    labels : list of str
        A level's value, or its bin ``[lo, hi)`` (the last bin closed).
    centers : ndarray (L,) or None
        Numeric axes: each level's value or bin centre, in the axis's unit.
    counts : ndarray of int (L,)
        Rollouts per level.
    means : dict of str to ndarray (L,)
        Per metric column, its mean per level (NaN where no rollout of the level has it).
    """

    column: str
    labels: list
    centers: np.ndarray | None
    counts: np.ndarray
    means: dict


@dataclass(frozen=True)
class MainEffects:
    """The main effects of a results table: ``metrics`` (columns, ``success`` first),
    ``units`` (column -> unit, from the file's metadata), ``rollouts`` and per-axis effects."""

    metrics: list
    units: dict
    rollouts: int
    axes: list


def read_results(path) -> tuple[dict, list, dict]:
    """The columns of a results file ({name: list}), its axes and units (from its metadata)."""
    try:
        import pyarrow.parquet as pq
    except ImportError:
        raise BackhoeError(f"reading a study's Parquet results needs pyarrow: {EXTRA}") from None
    path = Path(path)
    if not path.is_file():
        raise InputError(f"results {short_repr(str(path))}: no such file")
    try:
        table = pq.read_table(path)
    except (OSError, ValueError) as err:
        raise InputError(f"results {short_repr(str(path))}: not a Parquet file ({err})") from None
    meta = table.schema.metadata or {}
    if b"backhoe.study.axes" not in meta:
        raise InputError(f"results {short_repr(str(path))}: not written by `backhoe study run` "
                         "(no backhoe.study.axes in its metadata)")  # fmt: skip
    axes = json.loads(meta[b"backhoe.study.axes"])
    units = json.loads(meta.get(b"backhoe.study.units", b"{}"))
    return table.to_pydict(), axes, units


def main_effects(path, *, bins: int = 5) -> MainEffects:
    """The main effects of a results file.

    Parameters
    ----------
    path : str or Path
        A results file of :func:`backhoe.study.run_study`.
    bins : int
        Levels of a numeric axis with more distinct values than this, >= 2.

    Returns
    -------
    MainEffects
    """
    if isinstance(bins, bool) or not isinstance(bins, int) or bins < 2:
        raise InputError(f"`bins` must be an integer >= 2; got {short_repr(bins)}")
    cols, axes, units = read_results(path)
    n = len(cols.get("rollout", []))
    metrics = [c for c in cols if c not in axes and c not in _NOT_METRICS and _numeric(cols[c])]
    metrics.sort(key=lambda c: c != "success")  # the summary leads with success
    values = {m: np.array([np.nan if v is None else float(v) for v in cols[m]]) for m in metrics}
    effects = [_axis(a, cols[a], values, bins) for a in axes]
    units = {m: units.get(m.split(".")[0], units.get(m, "-")) for m in metrics} | {
        a: units.get(a, "-") for a in axes
    }
    return MainEffects(metrics, units, n, effects)


def _numeric(col) -> bool:
    vals = [v for v in col if v is not None]
    return bool(vals) and all(isinstance(v, int | float | bool) for v in vals)


def _axis(column, col, values, bins) -> AxisEffect:
    numeric = _numeric(col) and not any(isinstance(v, bool) for v in col)
    distinct = sorted(set(col), key=lambda v: (v is None, v))
    if not numeric or len(distinct) <= bins:
        level = np.array([distinct.index(v) for v in col], int)
        labels = [str(v) for v in distinct]
        centers = np.array(distinct, float) if numeric else None
    else:
        x = np.array(col, float)
        edges = np.linspace(x.min(), x.max(), bins + 1)
        level = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, bins - 1)
        labels = [f"[{lo:.4g}, {hi:.4g}{']' if i == bins - 1 else ')'}"
                  for i, (lo, hi) in enumerate(zip(edges[:-1], edges[1:], strict=True))]  # fmt: skip
        centers = 0.5 * (edges[:-1] + edges[1:])
    L = len(labels)
    counts = np.bincount(level, minlength=L)
    means = {}
    with np.errstate(all="ignore"):
        for m, v in values.items():
            ok = ~np.isnan(v)
            s = np.bincount(level[ok], weights=v[ok], minlength=L)
            c = np.bincount(level[ok], minlength=L)
            means[m] = np.where(c > 0, s / np.maximum(c, 1), np.nan)
    return AxisEffect(column, labels, centers, counts, means)
