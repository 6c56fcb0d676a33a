"""Soil presets and soil files (TOML), validated with pydantic into a :class:`Soil`.

A soil file names its quantities with their units (``unit_weight_N_m3``, ``cohesion_Pa``,
``adhesion_Pa``) and its angles in degrees (``phi_deg``, ``delta_deg``); they are converted to
SI on load. An optional ``[sources]`` table gives the source of each value. The built-in
presets live in ``backhoe/model/presets/soils/*.toml``.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Annotated

from pydantic import Field, ValidationError

from backhoe.errors import InputError, validation_message
from backhoe.model.base import StrictModel
from backhoe.model.files import names_in, preset_folder, read_toml
from backhoe.soil.models import Soil

__all__ = ["load_soil", "soil_from_dict", "soil_names", "SoilSpec"]


# Plausible ranges: rock weighs ~27 kN/m^3 and strong rock has a strength ~1e8 Pa; soils have
# friction angles up to ~45 deg (dense gravel), and above ~60 deg Balovnev's coefficient
# A(phi) grows without bound (5e82 N for a 0.2 m cut at 89 deg), so files stop at 60 deg.
MAX_UNIT_WEIGHT = 1e6  # N/m^3
MAX_STRESS = 1e9  # Pa, cohesion and adhesion
MAX_FRICTION_DEG = 60.0
MAX_BLOW_COUNT = 1e4


class SoilSpec(StrictModel):
    """The fields of a soil file (units in the names; angles in degrees)."""

    name: str
    description: str = ""
    unit_weight_N_m3: Annotated[float, Field(gt=0, le=MAX_UNIT_WEIGHT, allow_inf_nan=False)] = (
        Field(description="unit weight gamma [N/m^3]")
    )
    cohesion_Pa: Annotated[float, Field(ge=0, le=MAX_STRESS, allow_inf_nan=False)] = Field(
        description="cohesion c [Pa]"
    )
    adhesion_Pa: Annotated[float, Field(ge=0, le=MAX_STRESS, allow_inf_nan=False)] = Field(
        description="soil-tool adhesion c_a [Pa]"
    )
    phi_deg: Annotated[float, Field(ge=0, le=MAX_FRICTION_DEG, allow_inf_nan=False)] = Field(
        description="internal friction angle [deg]"
    )
    delta_deg: Annotated[float, Field(ge=0, le=MAX_FRICTION_DEG, allow_inf_nan=False)] = Field(
        description="soil-tool friction angle [deg]"
    )
    dornii_blow_count: (
        Annotated[float, Field(gt=0, le=MAX_BLOW_COUNT, allow_inf_nan=False)] | None
    ) = Field(default=None, description="DorNII blow count C [-] (Zelenin model)")
    sources: dict[str, str] = {}


def soil_from_dict(data: dict, *, source: str = "<dict>") -> Soil:
    """Validate a parsed soil file (a dict as read from TOML) into a :class:`Soil`.

    Parameters
    ----------
    data : dict
        The soil's fields as read from TOML (:class:`SoilSpec`: units in the names, angles in
        degrees).
    source : str
        Where the data came from, named in error messages.

    Returns
    -------
    Soil
        In SI units, angles in radians.
    """
    try:
        spec = SoilSpec.model_validate(data)
    except ValidationError as err:
        raise InputError(validation_message(err, source)) from None
    return Soil(
        gamma=spec.unit_weight_N_m3,
        c=spec.cohesion_Pa,
        c_a=spec.adhesion_Pa,
        phi=math.radians(spec.phi_deg),
        delta=math.radians(spec.delta_deg),
        blow_count=spec.dornii_blow_count,
        name=spec.name,
    )


def _folder():
    return preset_folder("soils")


def soil_names() -> list[str]:
    """Names of the built-in soils.

    >>> soil_names()
    ['clay', 'clay-loam', 'dry-sand', 'gravel', 'loam', 'sandy-loam']
    """
    return list(_names())


@functools.lru_cache(maxsize=1)
def _names() -> tuple[str, ...]:
    return tuple(names_in(_folder()))  # the package's files: listed once per process


def load_soil(name_or_path: str | Path) -> Soil:
    """Load a built-in soil by name (e.g. ``"loam"``) or a soil file by path.

    Parameters
    ----------
    name_or_path : str or Path
        A name in :func:`soil_names` or a TOML soil file.

    Returns
    -------
    Soil

    Examples
    --------
    >>> s = load_soil("loam")
    >>> s.gamma, s.c, round(float(s.phi), 4)
    (15000.0, 20000.0, 0.3491)
    """
    if isinstance(name_or_path, str) and name_or_path in _names():
        return _builtin(name_or_path)  # a Soil is frozen, so one per preset can be shared
    return _read(name_or_path)


@functools.cache
def _builtin(name: str) -> Soil:
    # the package's own files: parsed once per process (0.45 ms each, once per simulate() call)
    return _read(name)


def _read(name_or_path) -> Soil:
    data, source = read_toml(
        name_or_path, _folder(), kind="soil", builtin="built-in preset", label="soil preset",
        error=InputError,
    )  # fmt: skip
    return soil_from_dict(data, source=source)
