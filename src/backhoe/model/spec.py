"""The machine file's schema (pydantic): links, inertias, bucket, named states, hydraulics."""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from backhoe.model.base import Finite, LoadSpec, StrictModel, Vec3
from backhoe.model.hydraulics import HydraulicsSpec

__all__ = [
    "MachineSpec",
    "LinkSpec",
    "InertiaSpec",
    "BucketSpec",
    "StateSpec",
    "GravitySpec",
    "JOINT_NAMES",
]

JOINT_NAMES = {3: ("boom", "arm", "bucket"), 4: ("swing", "boom", "arm", "bucket")}


class InertiaSpec(StrictModel):
    """Inertia tensor [kg m^2] in the axes of DH frame {i}, about `about`."""

    about: Literal["com", "origin"]
    Ixx: Finite
    Iyy: Finite
    Izz: Finite
    Ixy: Finite = 0.0
    Ixz: Finite = 0.0
    Iyz: Finite = 0.0

    def tensor(self) -> np.ndarray:
        """The symmetric 3x3 tensor (products of inertia enter with a minus sign off the diagonal)."""
        return np.array(
            [
                [self.Ixx, -self.Ixy, -self.Ixz],
                [-self.Ixy, self.Iyy, -self.Iyz],
                [-self.Ixz, -self.Iyz, self.Izz],
            ]
        )


class LinkSpec(StrictModel):
    """One link and the joint that drives it (standard DH: Rz(theta) Tz(d) Tx(a) Rx(alpha))."""

    name: str
    a: Finite = Field(description="link length along x_i [m]")
    alpha_deg: Finite = Field(description="link twist about x_i [deg]")
    d: Finite = Field(description="link offset along z_{i-1} [m]")
    theta_offset_deg: Finite = Field(description="DH theta = q + offset [deg]")
    mass: Annotated[float, Field(gt=0, allow_inf_nan=False)] = Field(description="[kg]")
    com: Vec3 = Field(description="centre of mass in DH frame {i} [m]")
    inertia: InertiaSpec
    limits_deg: Annotated[list[float], Field(min_length=2, max_length=2)] = Field(
        description="joint range [deg], lower then upper"
    )
    friction_viscous: Annotated[float, Field(ge=0, allow_inf_nan=False)] = Field(
        0.0, description="joint viscous friction [N m s/rad] (zero unless stated)"
    )
    friction_coulomb: Annotated[float, Field(ge=0, allow_inf_nan=False)] = Field(
        0.0, description="joint Coulomb friction [N m] (zero unless stated)"
    )

    @field_validator("limits_deg")
    @classmethod
    def _ordered(cls, v):
        if any(math.isnan(x) for x in v) or not v[0] < v[1]:
            raise ValueError(f"expected [lower, upper] with lower < upper (degrees); got {v}")
        return v


class BucketSpec(StrictModel):
    """The bucket's digging geometry (docs/soil.md); lengths in m, volumes in m^3."""

    width: Annotated[float, Field(gt=0, allow_inf_nan=False)] = Field(
        description="cutting width [m]"
    )
    side_plate_length: Annotated[float, Field(ge=0, allow_inf_nan=False)]
    side_plate_thickness: Annotated[float, Field(ge=0, allow_inf_nan=False)]
    edge_thickness: Annotated[float, Field(ge=0, allow_inf_nan=False)]
    edge_angle_deg: Annotated[float, Field(gt=0, le=90, allow_inf_nan=False)]
    plate_angle_deg: Finite = Field(
        description="cutting plate's direction from the tip, relative to the tip-to-pivot line [deg]"
    )
    heaped_capacity: Annotated[float, Field(gt=0, allow_inf_nan=False)] = Field(description="[m^3]")
    payload_com: Annotated[list[Finite], Field(min_length=2, max_length=2)] = Field(
        description="centroid of the payload in the bucket's DH frame [m]"
    )
    zelenin_coefficient: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None = None


class StateSpec(StrictModel):
    """A named operating point: joint angles, rates, accelerations and an optional tip load."""

    description: str = ""
    source: str = ""
    q_deg: list[Finite]
    qd_deg_s: list[Finite]
    qdd_deg_s2: list[Finite]
    load: LoadSpec | None = None


class GravitySpec(StrictModel):
    vector: Vec3 = Field(description="gravitational acceleration in the base frame [m/s^2]")


class MachineSpec(StrictModel):
    """The whole machine file."""

    name: str
    description: str = ""
    source: str = ""
    gravity: GravitySpec
    links: list[LinkSpec]
    states: dict[str, StateSpec] = {}
    hydraulics: HydraulicsSpec | None = None
    bucket: BucketSpec | None = None

    @field_validator("links")
    @classmethod
    def _three_or_four(cls, v):
        if len(v) not in JOINT_NAMES:
            raise ValueError(
                f"expected 3 links (boom, arm, bucket) or 4 (swing, boom, arm, bucket); got {len(v)}"
            )
        return v

    @model_validator(mode="after")
    def _states_fit(self):
        n = len(self.links)
        for key, st in self.states.items():
            for fname in ("q_deg", "qd_deg_s", "qdd_deg_s2"):
                vals = getattr(st, fname)
                if len(vals) != n:
                    raise ValueError(
                        f"states.{key}.{fname}: expected {n} values (one per joint); got {len(vals)}"
                    )
        return self
