"""The pydantic base and field types that every file schema shares (machines, cycles, soils)."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["StrictModel", "Finite", "Vec3", "LoadSpec", "MAX_FORCE"]

Finite = Annotated[float, Field(allow_inf_nan=False)]
Vec3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]

# 1e9 N is about 500 times the largest digging forces of mining shovels (~2 MN); far below it
# no product of a force with a lever arm or a rate can overflow
MAX_FORCE = 1e9


class StrictModel(BaseModel):
    """Unknown keys are errors; values are frozen once read.

    Strict types: a boolean or a string is never taken as a number (``true`` or ``"1.5"`` for a
    mass is an error), while an integer is accepted where a float is expected.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class LoadSpec(StrictModel):
    """A resistive force at the bucket tip (see backhoe.model.loads.ResistiveForce)."""

    force: Annotated[float, Field(ge=0, le=MAX_FORCE, allow_inf_nan=False)] = Field(
        description="F_r [N]"
    )
    digging_angle_deg: Finite
    split_angle_deg: Finite
