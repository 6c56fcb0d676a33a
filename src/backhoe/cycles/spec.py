"""Cycle files: a start pose and segments (joint, cylinder, cartesian, fourier), validated with
pydantic.

The segment kinds and profiles are described in :mod:`backhoe.cycles.sampling`, which turns a
:class:`Cycle` into sampled trajectories.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, ValidationError, model_validator

from backhoe.errors import InputError, validation_message
from backhoe.model.base import Finite, LoadSpec, StrictModel
from backhoe.model.files import names_in, preset_folder, read_toml

__all__ = ["PROFILES", "Cycle", "Segment", "load_cycle", "cycle_from_dict", "cycle_names"]

PROFILES = ("cubic", "quintic", "trapezoid")


# --- cycle files ---------------------------------------------------------------------------

PositiveF = Annotated[float, Field(gt=0, allow_inf_nan=False)]


class Segment(StrictModel):
    """One segment of a cycle (see the module docstring). Angles in degrees, lengths in m."""

    name: str
    kind: Literal["joint", "cylinder", "cartesian", "fourier"]
    profile: Literal["cubic", "quintic", "trapezoid"] = "quintic"
    accel_fraction: Annotated[float, Field(gt=0, le=0.5)] = 0.25
    duration: PositiveF | list[PositiveF] | None = Field(
        None, description="[s]; per joint for 'joint' segments; omit to use the rate limits"
    )
    # joint segments
    target_deg: list[Finite] | None = None
    rate_limit_deg_s: PositiveF | None = None
    accel_limit_deg_s2: PositiveF | None = None
    # cylinder segments
    target_length: list[PositiveF] | None = Field(None, description="(boom, arm, bucket) [m]")
    rate_limit_m_s: PositiveF | None = None
    accel_limit_m_s2: PositiveF | None = None
    # cartesian segments (in the digging plane, m)
    path: Literal["line", "arc"] | None = None
    target_tip: list[Finite] | None = Field(None, description="end of the path (x, y) [m]")
    arc_center: list[Finite] | None = None
    bucket_angle_deg: Finite | None = Field(None, description="bucket link angle at the end [deg]")
    branch: Literal["elbow-up", "elbow-down"] = "elbow-up"
    # fourier segments: qd_j(t) = sum_k a_jk cos(2 pi f k t) + b_jk sin(2 pi f k t), k = 1..H
    base_frequency_hz: PositiveF | None = Field(None, description="f [Hz]; one period is 1/f")
    periods: Annotated[int, Field(ge=1)] | None = Field(None, description="whole periods played")
    fourier_a_deg_s: list[list[Finite]] | None = Field(
        None, description="(n, H) cosine coefficients of the joint rates [deg/s]"
    )
    fourier_b_deg_s: list[list[Finite]] | None = Field(
        None, description="(n, H) sine coefficients of the joint rates [deg/s]"
    )
    load: LoadSpec | None = None
    dump: bool = Field(False, description="the bucket's payload is emptied over this segment")

    @model_validator(mode="after")
    def _fields_for_kind(self):
        need = {
            "joint": ["target_deg"],
            "cylinder": ["target_length"],
            "cartesian": ["path", "target_tip", "bucket_angle_deg"],
            "fourier": ["base_frequency_hz", "periods", "fourier_a_deg_s", "fourier_b_deg_s"],
        }[self.kind]
        for f in need:
            if getattr(self, f) is None:
                raise ValueError(f"segment '{self.name}' ({self.kind}) needs `{f}`")
        if self.kind == "cartesian" and self.path == "arc" and self.arc_center is None:
            raise ValueError(f"segment '{self.name}': an arc needs `arc_center`")
        lim_fields = (
            "rate_limit_deg_s",
            "accel_limit_deg_s2",
            "rate_limit_m_s",
            "accel_limit_m_s2",
        )
        if self.kind == "fourier":
            self._check_fourier(lim_fields)
            return self
        if self.duration is not None and any(getattr(self, f) is not None for f in lim_fields):
            raise ValueError(
                f"segment '{self.name}': give either `duration` or rate and acceleration limits, not both"
            )
        if self.duration is None:
            limits = {
                "joint": ("rate_limit_deg_s", "accel_limit_deg_s2"),
                "cylinder": ("rate_limit_m_s", "accel_limit_m_s2"),
                "cartesian": (None, None),
            }[self.kind]
            if limits[0] is None or any(getattr(self, x) is None for x in limits):
                raise ValueError(
                    f"segment '{self.name}' needs `duration` [s]"
                    + (f" or `{limits[0]}` and `{limits[1]}`" if limits[0] else "")
                )
            if self.profile != "trapezoid":
                raise ValueError(
                    f"segment '{self.name}': rate and acceleration limits plan a trapezoid; set profile = \"trapezoid\""
                )
        return self

    def _check_fourier(self, lim_fields):
        """The series' shape and its rest-to-rest constraints (Swevers et al. 1997)."""
        for f in ("duration", *lim_fields):
            if getattr(self, f) is not None:
                raise ValueError(
                    f"segment '{self.name}' (fourier) takes no `{f}`: its duration is "
                    "`periods` / `base_frequency_hz`"
                )
        a, b = self.fourier_a_deg_s, self.fourier_b_deg_s
        H = len(a[0]) if a else 0
        if not a or H == 0 or any(len(r) != H for r in (*a, *b)) or len(b) != len(a):
            raise ValueError(
                f"segment '{self.name}': `fourier_a_deg_s` and `fourier_b_deg_s` must both be "
                "(joints, harmonics) tables with the same, non-zero number of harmonics per joint"
            )
        k = np.arange(1, H + 1)
        for j, (aj, bj) in enumerate(zip(a, b, strict=True)):
            tol = 1e-9 * max(1.0, float(np.abs(aj).sum() + (k * np.abs(bj)).sum()))
            if abs(sum(aj)) > tol or abs(float(k @ np.asarray(bj))) > tol:
                raise ValueError(
                    f"segment '{self.name}', joint {j}: a Fourier segment starts and ends at rest, "
                    f"so sum_k a_k = 0 and sum_k k b_k = 0 [deg/s]; got {sum(aj):.6g} and "
                    f"{float(k @ np.asarray(bj)):.6g}"
                )


class CycleSpec(StrictModel):
    name: str
    description: str = ""
    source: str = ""
    machine_dof: Annotated[int, Field(ge=3, le=4)] | None = None
    start_deg: list[Finite]
    segments: Annotated[list[Segment], Field(min_length=1)]


@dataclass(frozen=True)
class Cycle:
    """A validated cycle: start pose [rad] and its segments."""

    name: str
    start: np.ndarray
    segments: tuple[Segment, ...]
    machine_dof: int | None = None
    description: str = ""
    source: str = ""
    extra: dict = field(default_factory=dict)


def cycle_from_dict(data: dict, *, source: str = "<dict>") -> Cycle:
    """Validate a parsed cycle file into a :class:`Cycle`.

    Parameters
    ----------
    data : dict
        The cycle's fields as read from TOML (angles in degrees, lengths in metres).
    source : str
        Where the data came from, named in error messages.

    Returns
    -------
    Cycle
        Start pose in radians and the validated segments.
    """
    try:
        spec = CycleSpec.model_validate(data)
    except ValidationError as err:
        raise InputError(validation_message(err, source)) from None
    return Cycle(
        name=spec.name,
        machine_dof=spec.machine_dof,
        start=np.radians(spec.start_deg),
        segments=tuple(spec.segments),
        description=spec.description,
        source=spec.source,
    )


def cycle_names() -> list[str]:
    """Names of the built-in cycles."""
    return names_in(preset_folder("cycles"))


def load_cycle(name_or_path) -> Cycle:
    """A built-in cycle by name (e.g. ``"paper-dig"``), a cycle file by path, or a Cycle.

    Parameters
    ----------
    name_or_path : str, path or Cycle
        A name in :func:`cycle_names`, a TOML cycle file, or a Cycle (returned as it is).

    Returns
    -------
    Cycle
    """
    if isinstance(name_or_path, Cycle):
        return name_or_path
    if isinstance(name_or_path, str) and name_or_path in _builtin_names():
        return _builtin_cycle(name_or_path)  # package data: read once
    return _read_cycle(name_or_path)


def _read_cycle(name_or_path) -> Cycle:
    data, source = read_toml(
        name_or_path, preset_folder("cycles"), kind="cycle", builtin="built-in cycle",
        label="cycle", error=InputError,
    )  # fmt: skip
    return cycle_from_dict(data, source=source)


@functools.lru_cache(maxsize=1)
def _builtin_names() -> frozenset:
    return frozenset(cycle_names())  # package data: listed once


@functools.lru_cache(maxsize=32)
def _builtin_cycle(name: str) -> Cycle:
    cycle = _read_cycle(name)
    cycle.start.flags.writeable = False  # shared by every caller
    return cycle


# --- sampling ------------------------------------------------------------------------------
