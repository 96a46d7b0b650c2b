"""One-line messages from pydantic's validation errors: the field at fault (``scheme.Q``,
``obstacles[0].radius``) and what is wrong with it, read off the schema itself."""

from __future__ import annotations

import typing
from typing import Annotated, Any, Union

from pydantic import BaseModel, ValidationError

from ..errors import ConfigError
from . import schema
from .schema import TAGGED_MEMBERS, SceneConfig

__all__ = ["one_line"]

#: discriminator values pydantic inserts into error locations: the tags of the tagged unions
_TAGS = {
    typing.get_args(member.model_fields[key].annotation)[0]
    for member in TAGGED_MEMBERS
    for key in ("shape", "type")
    if key in member.model_fields
}
#: the fields that hold a tagged union: a tag follows them in a location (after a list index)
_UNION_FIELDS = {
    name
    for model in (SceneConfig, *TAGGED_MEMBERS)
    for name, info in model.model_fields.items()
    if info.discriminator or "discriminator=" in repr(info.annotation)
}


def _without_tags(raw) -> list:
    """The location without the tags pydantic inserts after a tagged union's field (a tag may
    also be a field's name: ``points`` is a shape and a waypoint motion's key)."""
    out = []
    for i, part in enumerate(raw):
        before = raw[i - 2] if i >= 2 and isinstance(raw[i - 1], int) else (raw[i - 1] if i else None)
        if not (part in _TAGS and before in _UNION_FIELDS):
            out.append(part)
    return out


#: the schema's model class names, as pydantic inserts them into the locations of plain unions
_MODELS = {name for name, obj in vars(schema).items() if isinstance(obj, type) and issubclass(obj, BaseModel)}


def one_line(exc: ValidationError, *, source: str | None = None, prefix: str | None = None) -> ConfigError:
    err = exc.errors(include_url=False)[0]
    raw = err["loc"]
    loc = _without_tags(raw)
    # pydantic names the member of a plain union it tried (``limits.LimitsConfig.margin``)
    loc = [p for p in loc if not (isinstance(p, str) and (p.startswith(("function-", "literal[")) or p in _MODELS))]
    field = ""
    for p in loc:
        field += f"[{p}]" if isinstance(p, int) else (f".{p}" if field else str(p))
    kind, ctx, value = err["type"], err.get("ctx", {}), err.get("input")
    if kind == "extra_forbidden":
        allowed = _allowed_keys(loc[:-1])
        message = f"unknown key {loc[-1]!r}" + (f"; allowed: {', '.join(allowed)}" if allowed else "")
    elif kind == "missing":
        message = "required key is missing"
    elif kind in ("too_short", "too_long"):
        expected = ctx.get("min_length") if kind == "too_short" else ctx.get("max_length")
        exact = _fixed_length(loc)
        got = ctx.get("actual_length", len(value) if hasattr(value, "__len__") else "?")
        bound = exact or ("at least " if kind == "too_short" else "at most ") + str(expected)
        message = f"expected {bound} values, got {got}"
    elif kind == "greater_than":
        message = f"must be > {ctx.get('gt')} (got {value!r})"
    elif kind == "literal_error":
        message = f"must be one of {ctx.get('expected')} (got {value!r})"
    elif kind == "union_tag_invalid":
        tag_key = str(ctx.get("discriminator", "type")).strip("'")
        message = f"unknown {tag_key} {ctx.get('tag')!r}; use one of {ctx.get('expected_tags')}"
    elif kind == "union_tag_not_found":
        tag_key = str(ctx.get("discriminator", "")).strip("'")
        message = f"missing key {tag_key}"
    elif kind == "finite_number":
        message = f"must be a finite number (got {value!r})"
    elif kind == "string_pattern_mismatch":
        message = f"must be letters, digits, '_', '-' or '.' (got {value!r})"
    elif kind in ("value_error", "assertion_error"):
        message = str(ctx.get("error", err["msg"]))
    else:
        shown = repr(value)
        message = f"{err['msg'].rstrip('.')} (got {shown[:60] + '...' if len(shown) > 60 else shown})"
    error = ConfigError(message, field=field or None, source=source)
    return error.located(prefix=prefix) if prefix else error


def _model_at(loc: list) -> type[BaseModel] | None:
    """The config model class at an error location, to list its allowed keys."""
    model: Any = SceneConfig
    for part in loc:
        if isinstance(part, int):
            continue
        if not (isinstance(model, type) and issubclass(model, BaseModel)) or part not in model.model_fields:
            return None
        model = _unwrap(model.model_fields[part].annotation)
    return model if isinstance(model, type) and issubclass(model, BaseModel) else None


def _unwrap(annotation: Any) -> Any:
    """Strip Optional, list and Annotated; pick the first BaseModel of a union."""
    for _ in range(6):
        origin = typing.get_origin(annotation)
        if origin is Annotated:
            annotation = typing.get_args(annotation)[0]
        elif origin in (list, Union) or str(origin) == "<class 'types.UnionType'>":
            args = [a for a in typing.get_args(annotation) if a is not type(None)]
            models = [a for a in args if isinstance(a, type) and issubclass(a, BaseModel)]
            annotation = models[0] if models else (args[0] if args else None)
        else:
            break
    return annotation


def _allowed_keys(loc: list) -> list[str]:
    model = _model_at(loc)
    return list(model.model_fields) if model else []


def _fixed_length(loc: list) -> str | None:
    model = _model_at(loc[:-1])
    if model is None or not isinstance(loc[-1], str):
        return None
    if loc[-1] not in model.model_fields:  # another member of a tagged union holds the field
        model = next((m for m in TAGGED_MEMBERS if loc[-1] in m.model_fields), None)
        if model is None:
            return None
    metadata = model.model_fields[loc[-1]].metadata
    lo = next((m.min_length for m in metadata if hasattr(m, "min_length")), None)
    hi = next((m.max_length for m in metadata if hasattr(m, "max_length")), None)
    return str(lo) if lo is not None and lo == hi else None
