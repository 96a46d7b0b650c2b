"""The field types of the YAML schema (:mod:`redundancy.io.schema`): numbers that refuse
booleans, infinities and NaN, 3-vectors, names, and the strict base model (frozen, unknown keys
forbidden)."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

__all__ = [
    "Number",
    "NonNegative",
    "Positive",
    "PositiveInt",
    "AboveOne",
    "AtLeastOne",
    "Vector3",
    "Quaternion",
    "Name",
    "Strict",
    "no_bool",
]


def no_bool(value: Any) -> Any:
    if isinstance(value, bool):
        raise ValueError(f"expected a number, got {value!r}")
    return value


Number = Annotated[float, BeforeValidator(no_bool), Field(allow_inf_nan=False)]
NonNegative = Annotated[float, BeforeValidator(no_bool), Field(ge=0, allow_inf_nan=False)]
Positive = Annotated[float, BeforeValidator(no_bool), Field(gt=0, allow_inf_nan=False)]
PositiveInt = Annotated[int, BeforeValidator(no_bool), Field(gt=0)]
AboveOne = Annotated[float, BeforeValidator(no_bool), Field(gt=1, allow_inf_nan=False)]
AtLeastOne = Annotated[float, BeforeValidator(no_bool), Field(ge=1, allow_inf_nan=False)]
Vector3 = Annotated[list[Number], Field(min_length=3, max_length=3)]
Quaternion = Annotated[list[Number], Field(min_length=4, max_length=4)]
Name = Annotated[str, Field(min_length=1, pattern=r"^[A-Za-z0-9_.\-]+$")]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
