"""Design sweeps: ratings (and, as they land, working range and lift capacity) over a design space.

A design space (a TOML file, :class:`SpaceSpec`) names a base machine file, the axes to vary
(dotted paths into that file's table, each a range or a list of values), how to sample them
(a full grid or seeded random draws), the metrics to keep (names in :data:`METRICS`) and
optionally two metrics whose Pareto front is wanted. Every design is the base file with the
axes' values written in, loaded by :func:`backhoe.machines.machine_from_dict`; a design that
does not load or whose metrics cannot be computed is a row with ``success = False`` and the
error's message. Values along an axis are in the machine file's own units (the field's name
says them: ``bore`` [m], ``relief_pressure_mpa`` [MPa], ``limits_deg`` [deg]); metrics are SI.

The rows are computed in worker processes (:class:`concurrent.futures.ProcessPoolExecutor`);
each row depends only on its design, so any number of workers gives the same table.
"""

from __future__ import annotations

import copy
import itertools
import math
import os
import sys
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, ValidationError, model_validator
from tqdm import tqdm

from backhoe.design.envelope import DIMENSIONS, working_range
from backhoe.design.lift import lift_chart
from backhoe.errors import BackhoeError, InputError, short_repr, validation_message
from backhoe.hydraulics.ratings import max_digging_force, positioned_digging_force
from backhoe.machines import machine_from_dict, preset_names
from backhoe.model.base import Finite, StrictModel
from backhoe.model.files import preset_folder, read_toml, read_toml_path
from backhoe.model.tables import write_table

__all__ = [
    "Metric",
    "METRICS",
    "MAX_DESIGNS",
    "register_metric",
    "AxisSpec",
    "SamplingSpec",
    "ParetoSpec",
    "SpaceSpec",
    "Axis",
    "DesignSpace",
    "SweepResult",
    "load_space",
    "space_from_dict",
    "design_values",
    "resolve_axis",
    "grid_values",
    "sample_axes",
    "with_values",
    "evaluate_design",
    "run_sweep",
    "pareto_front",
    "write_results",
]

# a grid of 10 axes x 10 steps is 1e10 designs: refuse before building the list
MAX_DESIGNS = 100_000


# --- metrics ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Metric:
    """A quantity computed for each design.

    Attributes
    ----------
    name : str
        Its column in the results (and its name in a space's ``metrics``).
    unit : str
        Unit of the column ``name`` (SI).
    description : str
        What it is, with its source.
    compute : callable
        ``compute(machine) -> dict``: the column ``name`` (a float) and any companion columns
        (``<name>_limited_by`` and the like). A module-level function, so that worker processes
        can run it.
    """

    name: str
    unit: str
    description: str
    compute: Callable[..., dict] = field(repr=False)


#: the registered metrics by name (:func:`register_metric` adds to it)
METRICS: dict[str, Metric] = {}


def register_metric(metric: Metric) -> Metric:
    """Add a metric to :data:`METRICS` (a name already there is an InputError).

    Parameters
    ----------
    metric : Metric
        The metric; its ``compute`` must be importable by name (a module-level function) for
        the worker processes to find it.

    Returns
    -------
    Metric
        The metric, registered.
    """
    if metric.name in METRICS:
        raise InputError(f"metric `{metric.name}` is already registered")
    METRICS[metric.name] = metric
    return metric


_STANDARDS = {"iso": "ISO 6015", "sae": "SAE J1179"}
_KINDS = {
    "bucket": "bucket digging force (bucket cylinder)",
    "arm": "arm crowd force (arm cylinder)",
}


def _rating(machine, *, name: str, kind: str, standard: str, positioned: bool) -> dict:
    """The tool-force rating [N] and the cylinder that limits it (backhoe.hydraulics.ratings)."""
    rate = positioned_digging_force if positioned else max_digging_force
    r = rate(machine, kind=kind, standard=standard)
    return {name: float(r.force), f"{name}_limited_by": r.limited_by}


def _register_ratings() -> None:
    for kind, what in _KINDS.items():
        for tag, standard in _STANDARDS.items():
            for positioned in (False, True):
                name = f"{kind}_force_{tag}" + ("_positioned" if positioned else "")
                how = (
                    "at the SAE J1179 sec. 3.3 positioned pose" if positioned
                    else "envelope: the largest over the strokes' joint ranges"
                )  # fmt: skip
                register_metric(
                    Metric(
                        name=name,
                        unit="N",
                        description=f"{standard} {what}, working relief on it and holding pressures on the others, gravity off, {how}",
                        compute=partial(
                            _rating, name=name, kind=kind, standard=standard, positioned=positioned
                        ),
                    )
                )


def _swept_volume(machine) -> dict:
    """Cap-side oil volume of a full stroke of every cylinder [m^3]: the fluid a design moves."""
    cyl = machine.require_hydraulics().cylinders
    vol = sum(c.count * c.cap_area * (c.length_max - c.length_min) for c in cyl)
    return {"swept_volume": float(vol)}


_register_ratings()
register_metric(
    Metric(
        name="swept_volume",
        unit="m^3",
        description="cap-side volume of a full stroke of the boom, arm and bucket cylinders "
        "(count x pi bore^2 / 4 x stroke): the oil a design moves, a proxy of its size and cost",
        compute=_swept_volume,
    )
)
# Issue 13 secs. 4 and 5: the rated lift capacity and the working-range dimensions, registered
# at import as _register_ratings does, so that every worker process has them.

LIFT_POINT = (1.5, 0.0)  # m: radius from the swing axis, height above ground of the lift metrics


def _rated_lift(machine, *, name: str, over: str) -> dict:
    """ISO 10567 rated lift capacity [N] at LIFT_POINT and what limits it (design.lift)."""
    chart = lift_chart(machine, [LIFT_POINT[0]], [LIFT_POINT[1]], over=over)
    if chart.limit[0, 0] == "unreachable":
        raise InputError(
            f"`{name}`: the front cannot put the lift point at radius {LIFT_POINT[0]} m, "
            f"height {LIFT_POINT[1]} m"
        )
    return {name: float(chart.rated[0, 0]), f"{name}_limited_by": str(chart.limit[0, 0])}


for _over in ("front", "side"):
    register_metric(
        Metric(
            name=f"rated_lift_{_over}",
            unit="N",
            description=f"ISO 10567 rated lift capacity over the {_over} at radius "
            f"{LIFT_POINT[0]} m, height {LIFT_POINT[1]} m (bucket pivot, bucket removed): "
            "min(0.75 tipping load, 0.87 hydraulic lift capacity); needs a [carrier]",
            compute=partial(_rated_lift, name=f"rated_lift_{_over}", over=_over),
        )
    )


_LAST_RANGE: dict = {}  # the last design's working range: its dimensions are several metrics


def _range_dimension(machine, *, name) -> dict:
    """One ISO 7135 working-range dimension [m] (backhoe.design.working_range)."""
    if _LAST_RANGE.get("machine") is not machine:
        _LAST_RANGE.update(machine=machine, range=working_range(machine, envelope=False))
    d = _LAST_RANGE["range"].dimensions[name]
    if d.value is None:
        raise InputError(f"metric `{name}`: {d.note}")
    return {name: float(d.value)}


for _name, (_label, _letter) in DIMENSIONS.items():
    register_metric(
        Metric(
            name=_name,
            unit="m",
            description=f"ISO 7135 {_label} over the strokes (docs/design.md, Working range)",
            compute=partial(_range_dimension, name=_name),
        )
    )


# --- the design-space file ----------------------------------------------------------------

PositiveInt = Annotated[int, Field(ge=1)]
Scalar = Finite | Annotated[str, Field(min_length=1)]


class AxisSpec(StrictModel):
    """One axis: a range (``min``, ``max`` and, for a grid, ``steps``) or a list of ``values``,
    in the units of the machine file's field; ``index`` picks one element (0 = x, 1 = y) of a
    point such as ``pins.arm_cylinder_cap`` or ``hydraulics.boom.cap_end.point``."""

    min: Finite | None = None
    max: Finite | None = None
    steps: Annotated[int, Field(ge=2)] | None = None
    values: Annotated[list[Scalar], Field(min_length=1)] | None = None
    index: Annotated[int, Field(ge=0)] | None = None

    @model_validator(mode="after")
    def _one_form(self):
        ranged = self.min is not None or self.max is not None or self.steps is not None
        if ranged and self.values is not None:
            raise ValueError("give either `min`/`max` (a range) or `values`, not both")
        if self.values is None:
            if self.min is None or self.max is None:
                raise ValueError("a range needs both `min` and `max` (or give `values`)")
            if not self.min < self.max:
                raise ValueError(f"`min` {self.min} must be below `max` {self.max}")
        return self


class SamplingSpec(StrictModel):
    """``method = "grid"`` (every combination; ranges need ``steps``) or ``"random"``
    (``samples`` designs drawn with numpy's generator seeded by ``seed``)."""

    method: Literal["grid", "random"] = "grid"
    samples: PositiveInt | None = None
    seed: Annotated[int, Field(ge=0)] | None = None

    @model_validator(mode="after")
    def _fields_of_method(self):
        if self.method == "random" and (self.samples is None or self.seed is None):
            raise ValueError("random sampling needs `samples` and `seed`")
        if self.method == "grid" and (self.samples is not None or self.seed is not None):
            raise ValueError("`samples` and `seed` belong to random sampling, not to a grid")
        return self


class ParetoSpec(StrictModel):
    """Two metric names and, for each, whether it is maximised (true) or minimised (false)."""

    metrics: Annotated[list[str], Field(min_length=2, max_length=2)]
    maximize: Annotated[list[bool], Field(min_length=2, max_length=2)]


class SpaceSpec(StrictModel):
    """The design-space file (docs/design.md, "Design sweeps"); unknown keys are errors."""

    machine: Annotated[str, Field(min_length=1)]
    axes: Annotated[dict[str, AxisSpec], Field(min_length=1)]
    sampling: SamplingSpec = SamplingSpec()
    metrics: Annotated[list[str], Field(min_length=1)]
    pareto: ParetoSpec | None = None


# --- the space, resolved against its base machine -----------------------------------------


@dataclass(frozen=True)
class Axis:
    """An axis resolved against the base file.

    Attributes
    ----------
    column : str
        Its column in the results: the path, with ``.<index>`` for an element of a list.
    path : tuple
        Keys (str) and list indices (int) from the file's top table to the value.
    spec : AxisSpec
        The range or values as given.
    integer : bool
        The base value is an integer (a cylinder ``count``): values must be whole numbers.
    """

    column: str
    path: tuple
    spec: AxisSpec
    integer: bool


@dataclass(frozen=True)
class DesignSpace:
    """A validated design space.

    Attributes
    ----------
    base : dict
        The base machine file's table, as read from TOML.
    base_source : str
        Where it came from (a preset name or the file's path).
    axes : tuple of Axis
        In the file's order (the first axis varies slowest on a grid).
    sampling : SamplingSpec
    metrics : tuple of str
        Names in :data:`METRICS`.
    pareto : ParetoSpec or None
    source : str
        The space file, for messages.
    """

    base: dict
    base_source: str
    axes: tuple
    sampling: SamplingSpec
    metrics: tuple
    pareto: ParetoSpec | None
    source: str


def load_space(path) -> DesignSpace:
    """Read and validate a design-space TOML file.

    Parameters
    ----------
    path : str or Path
        The file; a relative ``machine`` path in it is taken from the file's folder.

    Returns
    -------
    DesignSpace
    """
    source = str(path)
    data = read_toml_path(path, source=source, kind="design-space", error=InputError)
    return space_from_dict(data, source=source, base_dir=Path(path).parent)


def space_from_dict(data: dict, *, source: str = "<dict>", base_dir=".") -> DesignSpace:
    """Validate a parsed design-space table against the registry and its base machine file.

    Parameters
    ----------
    data : dict
        The table as read from TOML (:class:`SpaceSpec`).
    source : str
        Named in error messages.
    base_dir : str or Path
        Folder a relative ``machine`` path is taken from.

    Returns
    -------
    DesignSpace
    """
    try:
        spec = SpaceSpec.model_validate(data)
    except ValidationError as err:
        raise InputError(validation_message(err, source)) from None
    for name in [*spec.metrics, *(spec.pareto.metrics if spec.pareto else [])]:
        if name not in METRICS:
            raise InputError(f"{source}: metric `{name}` is not known; known: {', '.join(METRICS)}")
    if spec.pareto and not set(spec.pareto.metrics) <= set(spec.metrics):
        raise InputError(f"{source}: `pareto.metrics` {spec.pareto.metrics} must be in `metrics`")
    if spec.pareto and spec.pareto.metrics[0] == spec.pareto.metrics[1]:
        raise InputError(f"{source}: `pareto.metrics` must name two different metrics")
    name = spec.machine
    where = name if name in preset_names() else Path(base_dir) / name
    try:
        base, base_source = read_toml(
            where, preset_folder(), kind="machine", builtin="built-in preset", label="preset",
            error=InputError,
        )  # fmt: skip
    except InputError as err:
        raise InputError(f"{source}: `machine`: {err}") from None
    axes = tuple(resolve_axis(key, ax, base, source) for key, ax in spec.axes.items())
    columns = [a.column for a in axes]
    dup = next((c for c in columns if columns.count(c) > 1), None)
    if dup is not None:
        raise InputError(f"{source}: the axis `{dup}` is given twice")
    space = DesignSpace(
        base, base_source, axes, spec.sampling, tuple(spec.metrics), spec.pareto, source
    )
    _count(space)  # a grid without steps or too large fails here, before any work
    return space


def _split(key: str) -> list:
    parts = key.split(".")
    return [int(p) if p.isdigit() else p for p in parts]


def resolve_axis(key: str, spec: AxisSpec, base: dict, source: str) -> Axis:
    """The axis `key` (a dotted path into the base machine file's table) checked against it:
    the path exists, ends at a number or string, and the axis's values have its type."""
    path = _split(key) + ([spec.index] if spec.index is not None else [])
    node, done = base, []
    for part in path:
        done.append(str(part))
        here = ".".join(done)
        if isinstance(node, dict) and isinstance(part, str) and part in node:
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and part < len(node):
            node = node[part]
        else:
            raise InputError(f"{source}: axis `{key}`: `{here}` is not in the base machine file")
    column = ".".join(str(p) for p in path)
    if isinstance(node, list):
        raise InputError(
            f"{source}: axis `{key}` is a list of {len(node)} in the base machine file; give "
            "`index` (0 = x, 1 = y) to vary one element"
        )
    is_number = isinstance(node, int | float) and not isinstance(node, bool)
    if not (is_number or isinstance(node, str)):
        raise InputError(
            f"{source}: axis `{key}` is a {type(node).__name__} in the base machine file; an "
            "axis varies a number or a string"
        )
    values = spec.values if spec.values is not None else [spec.min, spec.max]
    if any(isinstance(v, str) != isinstance(node, str) for v in values):
        kind = "strings" if isinstance(node, str) else "numbers"
        raise InputError(
            f"{source}: axis `{key}` takes {kind} (the base file has {short_repr(node)}); "
            f"got {short_repr(values)}"
        )
    integer = isinstance(node, int) and not isinstance(node, bool)
    if integer and any(float(v) != int(v) for v in values):
        raise InputError(
            f"{source}: axis `{key}` is an integer in the base machine file; got {values}"
        )
    return Axis(column, tuple(path), spec, integer)


def grid_values(axis: Axis, source: str) -> list:
    """An axis's grid points: its ``values``, or ``steps`` points from ``min`` to ``max``."""
    s = axis.spec
    if s.values is not None:
        return [int(v) for v in s.values] if axis.integer else list(s.values)
    if s.steps is None:
        raise InputError(f"{source}: axis `{axis.column}` needs `steps` on a grid")
    vals = np.linspace(s.min, s.max, s.steps)
    if axis.integer:
        if np.any(vals != np.round(vals)):
            raise InputError(
                f"{source}: axis `{axis.column}` is an integer but min {s.min}, max {s.max}, "
                f"steps {s.steps} give fractions"
            )
        return [int(v) for v in vals]
    # linspace's rounding (0.049999999999999996 for 0.05) would show in every results table:
    # the grid's points are the decimal values a person would write, to 15 significant digits
    return [float(f"{v:.15g}") for v in vals]


def _count(space: DesignSpace) -> int:
    if space.sampling.method == "random":
        n = space.sampling.samples
    else:
        n = math.prod(len(grid_values(a, space.source)) for a in space.axes)
    if n > MAX_DESIGNS:
        raise InputError(
            f"{space.source}: the space has {n} designs; at most {MAX_DESIGNS} are run at once"
        )
    return n


def design_values(space: DesignSpace) -> list[dict]:
    """The designs of a space: for each, the axes' values by column, in the file's units
    (:func:`sample_axes` over the space's axes and sampling).

    Parameters
    ----------
    space : DesignSpace
        The space (:func:`load_space`).

    Returns
    -------
    list of dict
        One dict {column: value} per design.
    """
    return sample_axes(space.axes, space.sampling, space.source)


def sample_axes(axes, sampling: SamplingSpec, source: str) -> list[dict]:
    """The points of some axes: a grid or seeded random draws (also the study axes of
    :mod:`backhoe.study`).

    On a grid the first axis varies slowest (:func:`itertools.product` order). Random draws
    take ``samples`` values per axis in the axes' order from
    ``numpy.random.default_rng(seed)``: uniform in [min, max) for a range (integers in
    [min, max] for an integer field), uniform among the ``values`` of a list.

    Parameters
    ----------
    axes : sequence of Axis
        The axes (:func:`resolve_axis`, or an Axis with an empty path for a value that is not
        in a machine file).
    sampling : SamplingSpec
        Grid or random.
    source : str
        Named in error messages.

    Returns
    -------
    list of dict
        One dict {column: value} per point.
    """
    cols = [a.column for a in axes]
    if sampling.method == "grid":
        grids = [grid_values(a, source) for a in axes]
        return [dict(zip(cols, combo, strict=True)) for combo in itertools.product(*grids)]
    n, rng = sampling.samples, np.random.default_rng(sampling.seed)
    drawn = []
    for a in axes:
        s = a.spec
        if s.values is not None:
            choices = grid_values(a, source)
            drawn.append([choices[i] for i in rng.integers(0, len(choices), n)])
        elif a.integer:
            drawn.append([int(v) for v in rng.integers(int(s.min), int(s.max) + 1, n)])
        else:
            drawn.append([float(v) for v in rng.uniform(s.min, s.max, n)])
    return [dict(zip(cols, row, strict=True)) for row in zip(*drawn, strict=True)]


# --- evaluation ---------------------------------------------------------------------------


def with_values(base: dict, axes, values: dict) -> dict:
    """A deep copy of the machine file's table `base` with the axes' values written in."""
    data = copy.deepcopy(base)
    for a in axes:
        node = data
        for part in a.path[:-1]:
            node = node[part]
        node[a.path[-1]] = values[a.column]
    return data


def evaluate_design(space: DesignSpace, values: dict, *, index: int = 0) -> dict:
    """One row: the design's values, whether it loaded and rated, and its metrics.

    Parameters
    ----------
    space : DesignSpace
        The space the design belongs to.
    values : dict
        {axis column: value} in the machine file's units (one of :func:`design_values`).
    index : int
        The design's number, its ``design`` column and its name in messages.

    Returns
    -------
    dict
        ``design``, the axes' columns, ``success`` (False when the design does not load or a
        metric fails: a four-bar that cannot close, a stroke that excludes a pose, ...),
        ``message`` (the error, "" on success) and every metric's columns (None on failure).
    """
    row = {"design": index, **values, "success": True, "message": ""}
    data = with_values(space.base, space.axes, values)
    out: dict = {}
    try:
        with np.errstate(all="ignore"):  # non-finite results are checked below
            machine = machine_from_dict(data, source=f"design {index}")
            for name in space.metrics:
                out.update(METRICS[name].compute(machine))
        bad = next((k for k, v in out.items() if isinstance(v, float) and not math.isfinite(v)), None)  # fmt: skip
        if bad is not None:
            raise InputError(f"design {index}: metric `{bad}` is {out[bad]}")
    except BackhoeError as err:
        row.update(success=False, message=str(err))
        out = {}
    return row | out


def _evaluate(space: DesignSpace, item) -> dict:
    index, values = item
    return evaluate_design(space, values, index=index)


@dataclass(frozen=True)
class SweepResult:
    """The rows of a sweep.

    Attributes
    ----------
    space : DesignSpace
    columns : tuple of str
        ``design``, the axes, ``success``, ``message``, then the metrics' columns.
    rows : list of dict
        One per design, in design order; a failed design's metric columns are None.
    pareto : tuple of int
        Design numbers of the non-dominated feasible designs of ``space.pareto`` (empty without
        one), in design order.
    """

    space: DesignSpace
    columns: tuple
    rows: list
    pareto: tuple

    @property
    def feasible(self) -> int:
        """How many designs loaded and rated."""
        return sum(r["success"] for r in self.rows)

    def column(self, name: str) -> np.ndarray:
        """A numeric column (N,) as floats, NaN where a design failed."""
        return np.array([np.nan if r.get(name) is None else r[name] for r in self.rows], float)


def run_sweep(space: DesignSpace, *, workers: int | None = None, progress: bool = False):
    """Evaluate every design of a space on local worker processes.

    Parameters
    ----------
    space : DesignSpace
        The space (:func:`load_space`).
    workers : int or None
        Worker processes; None takes ``os.cpu_count()``, 1 runs in this process.
    progress : bool
        A tqdm bar on stderr (shown when stderr is a terminal).

    Returns
    -------
    SweepResult
    """
    if workers is None:
        workers = os.cpu_count() or 1
    if not (isinstance(workers, int) and not isinstance(workers, bool) and workers >= 1):
        raise InputError(f"`workers` must be an integer >= 1; got {short_repr(workers)}")
    items = list(enumerate(design_values(space)))
    bar = tqdm(total=len(items), desc="sweep", unit="design", file=sys.stderr,
               disable=None if progress else True, leave=False)  # fmt: skip
    rows = []
    with bar:
        if workers == 1 or len(items) <= 1:
            for item in items:
                rows.append(_evaluate(space, item))
                bar.update(1)
        else:
            chunk = max(1, len(items) // (8 * workers))
            with ProcessPoolExecutor(max_workers=workers) as pool:
                for row in pool.map(partial(_evaluate, space), items, chunksize=chunk):
                    rows.append(row)
                    bar.update(1)
    columns = ["design", *(a.column for a in space.axes), "success", "message"]
    for r in rows:
        columns += [k for k in r if k not in columns]
    rows = [{c: r.get(c) for c in columns} for r in rows]  # a failed design's metrics: None
    pareto: tuple = ()
    if space.pareto is not None:
        ok = [r for r in rows if r["success"]]
        pts = np.array([[r[m] for m in space.pareto.metrics] for r in ok], float).reshape(-1, 2)
        pareto = tuple(ok[i]["design"] for i in pareto_front(pts, maximize=space.pareto.maximize))
    return SweepResult(space, tuple(columns), rows, pareto)


PARETO_RTOL = 1e-9  # criteria equal to this fraction of their largest magnitude are ties


def pareto_front(values, *, maximize=(True, True)) -> np.ndarray:
    """Indices of the non-dominated points of two criteria.

    A point is dominated when another is at least as good in both criteria and better in one;
    equal points do not dominate each other. Values that agree to 1e-9 of the criterion's
    largest magnitude count as equal: two designs limited by the same cylinder give the same
    force up to rounding (1e-12), and the one that costs more must not stay on the front for
    it. Sorting by the first criterion and sweeping the second is O(N log N).

    Parameters
    ----------
    values : array_like, shape (N, 2)
        The two criteria per point [any unit], finite.
    maximize : sequence of 2 bool
        For each criterion, whether larger is better.

    Returns
    -------
    ndarray of int, shape (K,)
        The non-dominated points' indices, ascending.
    """
    v = np.asarray(values, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2 or not np.all(np.isfinite(v)):
        raise InputError(f"`values` must be finite of shape (N, 2); got shape {v.shape}")
    if len(maximize) != 2:
        raise InputError(f"`maximize` must give 2 booleans; got {short_repr(maximize)}")
    cost = v * np.where(np.asarray(maximize, bool), -1.0, 1.0)  # smaller is better
    scale = np.abs(cost).max(axis=0, initial=0.0) * PARETO_RTOL
    scale[scale == 0] = 1.0
    cost = np.round(cost / scale)  # in units of the tolerance: rounding noise compares equal
    order = np.lexsort((cost[:, 1], cost[:, 0]))
    keep, best, i = [], np.inf, 0
    while i < len(order):  # groups of equal points share one verdict
        j = i
        while j + 1 < len(order) and np.array_equal(cost[order[j + 1]], cost[order[i]]):
            j += 1
        y = cost[order[i], 1]
        if y < best:
            keep.extend(order[i : j + 1])
            best = y
        i = j + 1
    return np.sort(np.array(keep, dtype=int))


# --- output -------------------------------------------------------------------------------


def write_results(result: SweepResult, path) -> Path:
    """Write the rows as CSV (``.csv``) or Parquet (``.parquet``, needs pyarrow: the extra
    ``backhoe[parquet]``), by the path's suffix.

    Parameters
    ----------
    result : SweepResult
        From :func:`run_sweep`.
    path : str or Path
        The file; its folder is created.

    Returns
    -------
    Path
        The file written.
    """
    cols = {c: [r.get(c) for r in result.rows] for c in result.columns}
    return write_table(path, cols, field="out")
