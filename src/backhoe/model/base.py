"""The pydantic base and field types that every file schema shares (machines, cycles, soils)."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["StrictModel", "Finite", "Vec3", "LoadSpec"]

Finite = Annotated[float, Field(allow_inf_nan=False)]
Vec3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]


class StrictModel(BaseModel):
    """Unknown keys are errors; values are frozen once read."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class LoadSpec(StrictModel):
    """A resistive force at the bucket tip (see backhoe.model.loads.ResistiveForce)."""

    force: Annotated[float, Field(ge=0, allow_inf_nan=False)] = Field(description="F_r [N]")
    digging_angle_deg: Finite
    split_angle_deg: Finite
