"""The study file (TOML, :class:`StudySpec`) and what it expands to: the rollouts and the tasks.

A study names its machine(s), cycle(s), controller and ground, the parameter axes it varies
(:data:`PARAMETERS`, and ``design.<path>`` axes into the machine file as in
:mod:`backhoe.design.sweep`) sampled on a grid or at seeded random points
(:func:`backhoe.design.sweep.sample_axes`), and the metrics it keeps
(:data:`backhoe.study.metrics.METRICS`). Every key and its unit: docs/studies.md.

The rollouts are numbered in sampling order (:func:`study_rollouts`); rollouts that share a
machine, cycle, ground kind, controller model and noise level are batched into one
:func:`backhoe.simulate` call per task (:func:`study_tasks`), at most ``batch`` at a time.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, ValidationError, model_validator

from backhoe.cycles.spec import Cycle, cycle_names, load_cycle
from backhoe.design.sweep import (
    Axis,
    AxisSpec,
    SamplingSpec,
    grid_values,
    resolve_axis,
    sample_axes,
    with_values,
)
from backhoe.errors import BackhoeError, InputError, short_repr, validation_message
from backhoe.machines import machine_from_dict, preset_names
from backhoe.model.base import Finite, StrictModel
from backhoe.model.files import preset_folder, read_toml, read_toml_path
from backhoe.model.machine import Machine
from backhoe.soil import load_soil, soil_names
from backhoe.soil.models import Soil
from backhoe.study.metrics import METRICS

__all__ = [
    "PARAMETERS",
    "MAX_ROLLOUTS",
    "GainsSpec",
    "StudySpec",
    "Study",
    "Task",
    "load_study",
    "study_from_dict",
    "study_rollouts",
    "study_tasks",
]

#: the axes a study may vary besides ``design.<path>``: name -> (unit, what it is)
PARAMETERS = {
    "machine": ("-", "a machine preset name or file (relative to the study file)"),
    "cycle": ("-", "a cycle preset name or file (relative to the study file)"),
    "soil": ("-", 'a soil preset name or file, or "none" (no soil: the cycle\'s own loads)'),
    "soil.gamma": ("N/m^3", "the soil's unit weight, replacing the preset's"),
    "soil.c": ("Pa", "the soil's cohesion, replacing the preset's"),
    "soil.c_a": ("Pa", "the soil-tool adhesion, replacing the preset's"),
    "soil.phi_deg": ("deg", "the soil's internal friction angle, replacing the preset's"),
    "soil.delta_deg": ("deg", "the soil-tool friction angle, replacing the preset's"),
    "gains.kp": ("1/s^2", "controller kp on every joint (N m/rad for pd-gravity)"),
    "gains.kd": ("1/s", "controller kd on every joint (N m s/rad for pd-gravity)"),
    "payload_error": ("kg", "mass added to the last link in the controller's model (simulate's model=)"),
    "noise": ("rad, rad/s", "standard deviation of the measurement noise on q and qd"),
}  # fmt: skip
_SOIL_FIELDS = {"soil.gamma": "gamma", "soil.c": "c", "soil.c_a": "c_a",
                "soil.phi_deg": "phi", "soil.delta_deg": "delta"}  # fmt: skip
_STRINGS = ("machine", "cycle", "soil")
# rollouts of one task differ only in these (simulate batches them)
_PER_ROLLOUT = ("soil", *_SOIL_FIELDS, "gains.kp", "gains.kd")
MAX_ROLLOUTS = 1_000_000  # a grid beyond this is refused before any list is built

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]


class GainsSpec(StrictModel):
    """Fixed controller gains: one value for every joint, or one per joint."""

    kp: PositiveFloat | list[PositiveFloat]
    kd: PositiveFloat | list[PositiveFloat]


class StudySpec(StrictModel):
    """The study file (docs/studies.md); unknown keys are errors."""

    name: str = ""
    machine: Annotated[str, Field(min_length=1)] | None = None
    cycle: Annotated[str, Field(min_length=1)] | None = None
    controller: Literal["computed-torque", "pd-gravity"] = "computed-torque"
    soil: Annotated[str, Field(min_length=1)] | None = None
    terrain: Annotated[str, Field(min_length=1)] | None = None
    soil_model: Literal["mckyes", "balovnev", "zelenin", "constant"] | None = None
    dt: PositiveFloat = 1e-3
    integrator: Literal["rk4", "semi-implicit-euler"] = "rk4"
    fast: bool | None = None
    gains: GainsSpec | None = None
    payload_error: Finite = 0.0
    noise: Annotated[float, Field(ge=0, allow_inf_nan=False)] = 0.0
    seed: Annotated[int, Field(ge=0)] = 0
    tracking_tolerance_deg: PositiveFloat = 1.0
    batch: Annotated[int, Field(ge=1, le=10_000)] = 16
    axes: Annotated[dict[str, AxisSpec], Field(min_length=1)]
    sampling: SamplingSpec = SamplingSpec()
    metrics: Annotated[list[str], Field(min_length=1)]

    @model_validator(mode="after")
    def _names(self):
        for key in self.axes:
            if key not in PARAMETERS and not key.startswith("design."):
                raise ValueError(
                    f"axis `{key}` is not known; expected one of {', '.join(PARAMETERS)} or "
                    "design.<path in the machine file>"
                )
        for key in ("machine", "cycle", "soil", "payload_error", "noise"):
            if key in self.axes and key in self.model_fields_set:
                raise ValueError(f"`{key}` is both fixed and an axis; give one")
        if self.gains is not None and {"gains.kp", "gains.kd"} & set(self.axes):
            raise ValueError("`gains` is fixed and gains.kp/gains.kd is an axis; give one")
        if ("gains.kp" in self.axes) != ("gains.kd" in self.axes):
            raise ValueError("axes `gains.kp` and `gains.kd` go together (give both)")
        for key in ("machine", "cycle"):
            if getattr(self, key) is None and key not in self.axes:
                raise ValueError(f"`{key}` is needed (fixed, or as an axis with `values`)")
        unknown = [m for m in self.metrics if m not in METRICS]
        if unknown:
            raise ValueError(f"metric(s) {unknown} not known; known: {', '.join(METRICS)}")
        return self


@dataclass(frozen=True)
class Task:
    """A batch of rollouts run by one :func:`backhoe.simulate` call.

    Attributes
    ----------
    index : int
        The task's number (its part file's name).
    rollouts : tuple of dict
        The rollouts' parameter values, each with its ``rollout`` number.
    """

    index: int
    rollouts: tuple

    @property
    def numbers(self) -> list[int]:
        """The rollouts' numbers."""
        return [r["rollout"] for r in self.rollouts]


@dataclass(frozen=True)
class Study:
    """A validated study.

    Attributes
    ----------
    spec : StudySpec
        The file, validated.
    source : str
        The file's path, for messages.
    key : str
        A hash of the file's content (sha256 of its canonical JSON): part files of another
        study are not taken for this one's.
    axes : tuple of Axis
        In the file's order (the first varies slowest on a grid); a ``design.`` axis's path
        points into the machine file, the others' paths are empty.
    machines : dict
        Machine by name (without design axes), or the base machine file's table by name.
    cycles : dict
        Cycle by name.
    soils : dict
        Soil (or None for "none") by name.
    """

    spec: StudySpec
    source: str
    key: str
    axes: tuple
    machines: dict
    cycles: dict
    soils: dict

    @property
    def design_axes(self) -> tuple:
        """The ``design.`` axes."""
        return tuple(a for a in self.axes if a.column.startswith("design."))

    @property
    def columns(self) -> tuple:
        """The axes' columns in the results."""
        return tuple(a.column for a in self.axes)


def load_study(path) -> Study:
    """Read and validate a study file.

    Parameters
    ----------
    path : str or Path
        The TOML file; relative machine, cycle and soil paths in it are taken from its folder.

    Returns
    -------
    Study
    """
    source = str(path)
    data = read_toml_path(path, source=source, kind="study", error=InputError)
    return study_from_dict(data, source=source, base_dir=Path(path).parent)


def study_from_dict(data: dict, *, source: str = "<dict>", base_dir=".") -> Study:
    """Validate a parsed study table; loads its machines, cycles and soils (so that a bad name
    fails here, before any work) and checks the number of rollouts.

    Parameters
    ----------
    data : dict
        The table as read from TOML (:class:`StudySpec`).
    source : str
        Named in error messages.
    base_dir : str or Path
        Folder that relative machine, cycle and soil paths are taken from.

    Returns
    -------
    Study
    """
    try:
        spec = StudySpec.model_validate(data)
    except ValidationError as err:
        raise InputError(validation_message(err, source)) from None
    key = hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()
    base = Path(base_dir)
    names = {k: _names(spec, k) for k in _STRINGS}
    design = [k for k in spec.axes if k.startswith("design.")]
    if design and "machine" in spec.axes:
        raise InputError(f"{source}: `design.` axes vary one machine file; `machine` is an axis")
    machines = {m: _machine(m, base, source, raw=bool(design)) for m in names["machine"]}
    cycles = {c: _load(load_cycle, cycle_names(), c, base, source, "cycle") for c in names["cycle"]}
    soils = {s: None if s == "none" else _load(load_soil, soil_names(), s, base, source, "soil")
             for s in names["soil"] if s is not None}  # fmt: skip
    axes = []
    for k, ax in spec.axes.items():
        if k.startswith("design."):
            a = resolve_axis(k.removeprefix("design."), ax, machines[spec.machine], source)
            axes.append(dataclasses.replace(a, column=f"design.{a.column}"))
        else:
            axes.append(_parameter_axis(k, ax, source))
    _check_ground(spec, soils, source)
    study = Study(spec, source, key, tuple(axes), machines, cycles, soils)
    _count(study)
    return study


def _names(spec: StudySpec, key: str) -> list:
    if key in spec.axes:
        ax = spec.axes[key]
        if ax.values is None or not all(isinstance(v, str) for v in ax.values):
            raise InputError(f"axis `{key}` takes `values`: a list of names; got {short_repr(ax)}")
        return list(dict.fromkeys(ax.values))
    return [getattr(spec, key)]


def _where(name: str, builtins, base: Path):
    return name if name in builtins else base / name


def _machine(name, base, source, *, raw):
    where = _where(name, preset_names(), base)
    try:
        data, where_from = read_toml(
            where, preset_folder(), kind="machine", builtin="built-in preset", label="preset",
            error=InputError,
        )  # fmt: skip
        return data if raw else machine_from_dict(data, source=where_from)
    except BackhoeError as err:
        raise InputError(f"{source}: machine {name!r}: {err}") from None


def _load(loader, builtins, name, base, source, what):
    try:
        return loader(_where(name, builtins, base))
    except BackhoeError as err:
        raise InputError(f"{source}: {what} {name!r}: {err}") from None


def _parameter_axis(key: str, ax: AxisSpec, source: str) -> Axis:
    if ax.index is not None:
        raise InputError(f"{source}: axis `{key}`: `index` is for design.<path> axes")
    strings = key in _STRINGS
    values = ax.values if ax.values is not None else [ax.min, ax.max]
    if any(isinstance(v, str) != strings for v in values):
        kind = "names (strings)" if strings else "numbers"
        raise InputError(f"{source}: axis `{key}` takes {kind}; got {short_repr(values)}")
    lo = 0.0 if key in ("noise", "soil.c", "soil.c_a") else None
    if not strings and key != "payload_error":
        bad = [v for v in values if (v < 0 if lo == 0.0 else v <= 0)]
        if bad:
            need = ">= 0" if lo == 0.0 else "> 0"
            raise InputError(f"{source}: axis `{key}` must be {need} [{PARAMETERS[key][0]}]; "
                             f"got {bad[0]}")  # fmt: skip
    return Axis(key, (), ax, False)


def _check_ground(spec: StudySpec, soils: dict, source: str) -> None:
    if any(s is not None for s in soils.values()) and spec.terrain is None:
        raise InputError(f"{source}: `terrain` is needed with a soil (e.g. 'flat:-0.6' [m])")
    soil_axes = [k for k in spec.axes if k in _SOIL_FIELDS]
    if soil_axes and not soils:
        raise InputError(f"{source}: axis `{soil_axes[0]}` needs a `soil` (fixed or an axis)")
    if soil_axes and None in soils.values():
        raise InputError(f'{source}: axis `{soil_axes[0]}` cannot apply to soil "none"')


def _count(study: Study) -> int:
    s = study.spec.sampling
    if s.method == "random":
        n = s.samples
    else:
        n = math.prod(len(grid_values(a, study.source)) for a in study.axes)
    if n > MAX_ROLLOUTS:
        raise InputError(f"{study.source}: the study has {n} rollouts; at most {MAX_ROLLOUTS}")
    return n


def study_rollouts(study: Study) -> list[dict]:
    """The rollouts: each a dict with its number ``rollout`` (0, 1, ... in sampling order:
    stable for a given file) and the axes' values by column, in the file's units.

    Parameters
    ----------
    study : Study
        From :func:`load_study`.

    Returns
    -------
    list of dict
    """
    points = sample_axes(study.axes, study.spec.sampling, study.source)
    return [{"rollout": i, **p} for i, p in enumerate(points)]


def study_tasks(study: Study) -> list[Task]:
    """The rollouts grouped into tasks: those that share everything but the soil and the gains
    (one simulate call batches them), at most ``batch`` per task, in rollout order.

    Parameters
    ----------
    study : Study
        From :func:`load_study`.

    Returns
    -------
    list of Task
    """
    groups: dict = {}
    for r in study_rollouts(study):
        shared = tuple((k, v) for k, v in r.items() if k != "rollout" and k not in _PER_ROLLOUT)
        soil = r.get("soil", study.spec.soil)
        groups.setdefault((shared, soil in (None, "none")), []).append(r)
    size = study.spec.batch
    chunks = [g[i : i + size] for g in groups.values() for i in range(0, len(g), size)]
    chunks.sort(key=lambda c: c[0]["rollout"])
    return [Task(i, tuple(c)) for i, c in enumerate(chunks)]


# --- a rollout's inputs --------------------------------------------------------------------


def value(study: Study, rollout: dict, key: str):
    """A parameter's value for a rollout: its axis's, else the file's fixed one."""
    return rollout[key] if key in rollout else getattr(study.spec, key, None)


def machine_of(study: Study, rollout: dict) -> Machine:
    """The plant of a rollout (a design's machine is built from the base file here)."""
    name = value(study, rollout, "machine")
    if not study.design_axes:
        return study.machines[name]
    data = with_values(study.machines[name], study.design_axes,
                       {a.column: rollout[a.column] for a in study.design_axes})  # fmt: skip
    return machine_from_dict(data, source=f"rollout {rollout['rollout']}")


def cycle_of(study: Study, rollout: dict) -> Cycle:
    """The reference cycle of a rollout."""
    return study.cycles[value(study, rollout, "cycle")]


def soil_of(study: Study, rollout: dict) -> Soil | None:
    """The soil of a rollout (its preset with the soil axes' values written in), or None."""
    name = value(study, rollout, "soil")
    soil = study.soils.get(name) if name is not None else None
    if soil is None:
        return None
    changes = {}
    for key, field in _SOIL_FIELDS.items():
        if key in rollout:
            v = float(rollout[key])
            changes[field] = np.radians(v) if key.endswith("_deg") else v
    return dataclasses.replace(soil, **changes) if changes else soil
