"""The configuration reference, read off the schema (:mod:`redundancy.io.schema`): every key of a
scene config, recursively (tagged unions by member), with its type, its default and its
description, as Markdown. The docs site's configuration page is this text, rendered at build
time, so it lists whatever fields the schema has.

A key the schema leaves unset takes the default of the frozen settings it fills
(:mod:`redundancy.settings`, or :func:`redundancy.model.limits.motion_limits` for ``limits:``):
the reference shows that value, or the settings' rule where the value is chosen per problem.
:func:`undocumented` lists the fields without a description (``tests/test_docs.py``).
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import types
import typing
from dataclasses import dataclass
from typing import Annotated, Any, Literal, Union

import annotated_types as at
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from .. import settings as _settings
from ..model import limits as _limits
from . import schema

__all__ = ["Section", "sections", "undocumented", "render", "plain"]

#: where the value of a key left unset comes from: settings dataclass, or a function's keywords
DEFAULTS_FROM = {
    schema.SchemeConfig: _settings.SchemeSettings,
    schema.ShootingConfig: _settings.ShootingSettings,
    schema.DPConfig: _settings.DPSettings,
    schema.LocalConfig: _settings.LocalSettings,
    schema.DirectConfig: _settings.DirectSettings,
    schema.LimitsConfig: _limits.motion_limits,
}
#: config key -> its name where the default lives, where the two differ
RENAMED = {
    (schema.LimitsConfig, "max_joint_step_deg"): "max_step_deg",
    (schema.DPConfig, "max_joint_step_deg"): "max_joint_step",
}


@dataclass(frozen=True)
class Section:
    """One mapping of the config: its dotted path (``robot.ik``, ``obstacles[]``), the model, and
    for a member of a tagged union its tag (``shape: sphere``)."""

    path: str
    model: type[BaseModel]
    tag: tuple[str, str] | None = None

    @property
    def anchor(self) -> str:
        parts = [self.path, self.tag[1] if self.tag else ""]
        return "-".join(re.sub(r"[^a-z0-9]+", "-", p.lower()).strip("-") for p in parts if p) or "scene"

    @property
    def title(self) -> str:
        name = self.path or "the scene"
        return f"{name} ({self.tag[0]}: {self.tag[1]})" if self.tag else name


def sections(root: type[BaseModel] = schema.SceneConfig) -> list[Section]:
    """Every mapping reachable from ``root``, depth first in field order, union members each."""
    out: list[Section] = []

    def visit(section: Section) -> None:
        if section in out:  # a union member's field shared by the members (obstacles[].motion)
            return
        out.append(section)
        for name, info in section.model.model_fields.items():
            path = f"{section.path}.{name}" if section.path else name
            if _is_list(info.annotation):
                path += "[]"
            members = _models(info.annotation)
            key = _discriminator(members)
            for member in members:
                tag = (key, _tag_value(member, key)) if key else None
                visit(Section(path, member, tag))

    visit(Section("", root))
    return out


def undocumented(root: type[BaseModel] = schema.SceneConfig) -> list[str]:
    """The fields (``robot.ik.seeds``; a union member's as ``obstacles[] (shape: box).size``)
    that have no description, in every model reachable from ``root``."""
    missing = []
    for s in sections(root):
        where = s.path + (f" ({s.tag[0]}: {s.tag[1]})" if s.tag else "")
        missing += [
            f"{where}.{name}" if where else name
            for name, info in s.model.model_fields.items()
            if not (info.description or "").strip()
        ]
    return missing


def render(root: type[BaseModel] = schema.SceneConfig, *, heading_level: int = 2) -> str:
    """The Markdown reference: one section per mapping, one table row per key."""
    found = sections(root)
    anchors = {(s.model, s.path): s.anchor for s in found}
    h = "#" * heading_level
    lines: list[str] = []
    for s in found:
        lines += [f"{h} `{s.title}` {{#{s.anchor}}}" if s.path else f"{h} Top level {{#{s.anchor}}}", ""]
        doc = inspect.getdoc(s.model) if s.model.__doc__ else None
        if doc:
            lines += [plain(doc), ""]
        lines += ["| key | type | default | description |", "|---|---|---|---|"]
        names = sorted(s.model.model_fields, key=lambda n: not (s.tag and n == s.tag[0]))  # the tag first
        for name in names:
            info = s.model.model_fields[name]
            path = f"{s.path}.{name}" if s.path else name
            if _is_list(info.annotation):
                path += "[]"
            links = {m: anchors.get((m, path)) for m in _models(info.annotation)}
            lines.append(
                "| "
                + " | ".join(
                    _cell(c)
                    for c in (
                        f"`{name}`",
                        type_text(info.annotation, info.metadata, links),
                        _default(s.model, name, info),
                        plain(info.description or ""),
                    )
                )
                + " |"
            )
        lines.append("")
    return "\n".join(lines)


# --- types ------------------------------------------------------------------------------------
def type_text(annotation: Any, metadata: list | tuple = (), links: dict | None = None) -> str:
    """A reader's name for a field's type: ``number > 0``, ``list of 3 numbers``, ``"convex"`` ..."""
    links = links or {}
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is Annotated:
        return type_text(args[0], [*metadata, *args[1:]], links)
    constraints = _constraints(metadata)
    if origin in (Union, types.UnionType):
        members = [a for a in args if a is not type(None)]
        models = [a for a in members if _is_model(a)]
        if len(models) > 1:  # a tagged union: its members are sections of their own
            key = _discriminator(models)
            shown = [f"[{_tag_value(m, key)}](#{links[m]})" if links.get(m) else _tag_value(m, key) for m in models]
            return f"mapping by `{key}`: " + ", ".join(shown)
        return " or ".join(type_text(a, (), links) for a in members)
    if origin is Literal:
        return " or ".join(f"`{_yaml(v)}`" for v in args)
    if origin is list:
        inner = type_text(args[0], (), links) if args else "any"
        lo, hi = constraints.get("min_length"), constraints.get("max_length")
        count = (
            f"{lo} "
            if lo is not None and lo == hi
            else f"{lo} or more "
            if lo
            else f"at most {hi} "
            if hi is not None
            else ""
        )
        return f"list of {count}({inner})" if " " in inner else f"list of {count}{_plural(inner)}"
    if origin is dict:
        return f"mapping of {type_text(args[0], (), links)} to {type_text(args[1], (), links)}"
    if _is_model(annotation):
        link = links.get(annotation)
        return f"[mapping](#{link})" if link else "mapping"
    base = {float: "number", int: "integer", str: "string", bool: "boolean", Any: "any"}.get(
        annotation, str(annotation)
    )
    if annotation is str and constraints.get("pattern"):
        base = "name (letters, digits, `_`, `-`, `.`)"
    elif annotation is str and constraints.get("min_length"):
        base = "non-empty string"
    for key, sign in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        if key in constraints:
            base += f" {sign} {constraints[key]:g}"
    return base


def _constraints(metadata) -> dict:
    out: dict = {}
    for item in metadata:
        if isinstance(item, FieldInfo):
            out.update(_constraints(item.metadata))
        for key in ("gt", "ge", "lt", "le", "min_length", "max_length", "pattern"):
            value = getattr(item, key, None)
            if value is not None and not isinstance(item, FieldInfo):
                out[key] = value
        if isinstance(item, at.Interval):
            out.update({k: v for k, v in dataclasses.asdict(item).items() if v is not None})
    return out


def _plural(word: str) -> str:
    return {"number": "numbers", "integer": "integers", "string": "strings", "boolean": "booleans"}.get(word, word)


def _is_model(annotation) -> bool:
    return isinstance(annotation, type) and issubclass(annotation, BaseModel)


def _is_list(annotation) -> bool:
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is Annotated:
        return _is_list(args[0])
    if origin in (Union, types.UnionType):
        return any(_is_list(a) and _models(a) for a in args)
    return origin is list


def _models(annotation) -> list[type[BaseModel]]:
    """The config models inside an annotation (through Optional, Annotated, list, dict, unions)."""
    if _is_model(annotation):
        return [annotation]
    found: list = []
    for arg in typing.get_args(annotation):
        found += [m for m in _models(arg) if m not in found]
    return found


def _discriminator(models: list) -> str | None:
    """The key whose literal value tells the members of a union apart (``shape``, ``type``)."""
    if len(models) < 2:
        return None
    common = set.intersection(*(set(m.model_fields) for m in models))
    return next(
        (
            k
            for k in sorted(common)
            if all(typing.get_origin(m.model_fields[k].annotation) is Literal for m in models)
            and len({_tag_value(m, k) for m in models}) == len(models)
        ),
        None,
    )  # one value each


def _tag_value(model, key) -> str:
    return str(typing.get_args(model.model_fields[key].annotation)[0])


# --- defaults ---------------------------------------------------------------------------------
def _default(model, name: str, info: FieldInfo) -> str:
    if info.is_required():
        return "required"
    value = info.default if info.default_factory is None else info.default_factory()
    if isinstance(value, BaseModel):
        return "every key's default"
    if value is not None:
        return f"`{_yaml(value)}`"
    source = DEFAULTS_FROM.get(model)
    if source is None:
        return "unset"
    key = RENAMED.get((model, name), name)
    found, fallback, rule = _source_default(source, key)
    if not found:
        return "unset"
    if fallback is None:
        return "unset: " + _constants(plain(rule)) if rule else "unset"
    return f"`{_yaml(fallback)}`"


def _source_default(source, key: str) -> tuple[bool, Any, str | None]:
    """(whether ``source`` has ``key``, its default, the rule its comment gives for None)."""
    if dataclasses.is_dataclass(source):
        field = next((f for f in dataclasses.fields(source) if f.name == key), None)
        if field is None or field.default is dataclasses.MISSING:
            return False, None, None
        comment = field_comments(source).get(key, "")
        rule = comment.split("None:", 1)[1].strip() if "None:" in comment else None
        return True, field.default, rule
    parameter = inspect.signature(source).parameters.get(key)
    if parameter is None or parameter.default is inspect.Parameter.empty:
        return False, None, None
    return True, parameter.default, None


def field_comments(cls) -> dict[str, str]:
    """The ``#:`` comments of a class's fields (before the field or at its end), by field name."""
    comments, pending = {}, []
    for line in inspect.getsource(cls).splitlines():
        stripped = line.strip()
        if stripped.startswith("#:"):
            pending.append(stripped[2:].strip())
            continue
        match = re.match(r"^(\w+)\s*:[^=]*(?:=.*?)?(?:#:\s?(.*))?$", stripped)
        if match and not stripped.startswith(("def ", "class ", "@", "return")):
            text = match.group(2) or " ".join(pending)
            if text:
                comments[match.group(1)] = text
        pending = []
    return comments


def _constants(text: str) -> str:
    """``EFFORT_BUDGET`` as ``EFFORT_BUDGET (1000)``: the value of a named constant in a rule."""
    from ..schemes import defaults

    def value(match: re.Match) -> str:
        name = match.group(0)
        for module in (_settings, defaults):
            if isinstance(getattr(module, name, None), (int, float)):
                return f"{name} ({_yaml(getattr(module, name))})"
        return name

    return re.sub(r"\b[A-Z][A-Z0-9]*(?:_[A-Z0-9]+)+\b", value, text)


def _yaml(value) -> str:
    if value is True or value is False:
        return "true" if value else "false"
    if value is None:
        return "null"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_yaml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_yaml(v)}" for k, v in value.items()) + "}"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


# --- text -------------------------------------------------------------------------------------
def plain(text: str) -> str:
    """Docstring text as Markdown: Sphinx roles (``:class:`~a.B```) as code, ``B`` or ``a.B``."""
    return re.sub(
        r":\w+:`(~?)([^`]+)`", lambda m: f"`{m.group(2).rsplit('.', 1)[-1] if m.group(1) else m.group(2)}`", text
    )


def _cell(text: str) -> str:
    """One table cell: one line, pipes escaped outside code spans."""
    parts = re.split(r"(`+[^`]*`+)", " ".join(text.split()))
    return "".join(p if p.startswith("`") else p.replace("|", "\\|").replace("<", "&lt;") for p in parts)
