"""The schedule schema's building blocks: a finite number, a range, and the strict, frozen base of every
section's model (an unknown field is an error)."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

Number = Annotated[float, Field(allow_inf_nan=False)]
Range = tuple[Number, Number]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
