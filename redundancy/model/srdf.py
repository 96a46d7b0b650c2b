"""SRDF files: the link pairs a robot never checks for self-collision, MoveIt's format.

MoveIt checks every pair of links with collision geometry except those an SRDF lists as
``<disable_collisions link1="a" link2="b" reason="..."/>`` (reasons ``Adjacent``, ``Default``,
``Always``, ``Never``, ``User``). Only these elements are read; the groups, states and
end-effectors of a MoveIt SRDF are ignored.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

from ..errors import ModelError
from ..files import write_file

__all__ = ["read_disabled", "srdf_text", "write_srdf"]


def read_disabled(path: Path | str) -> list[tuple[str, str, str]]:
    """The ``(link1, link2, reason)`` of every ``<disable_collisions>`` of the SRDF file ``path``
    (reason "" when absent). A missing, unreadable or malformed file is a ModelError."""
    from lxml import etree

    path = Path(path)
    try:
        root = etree.fromstring(path.read_bytes())
    except OSError as exc:
        raise ModelError(f"cannot read SRDF {path}: {exc.strerror or exc}", field="robot.srdf") from None
    except etree.XMLSyntaxError as exc:
        raise ModelError(f"SRDF {path} is not valid XML: {exc}", field="robot.srdf") from None
    if root.tag != "robot":
        raise ModelError(f"SRDF {path}: root element is <{root.tag}>, expected <robot>", field="robot.srdf")
    disabled = []
    for element in root.iter("disable_collisions"):
        a, b = element.get("link1"), element.get("link2")
        if not a or not b:
            raise ModelError(
                f"SRDF {path}, line {element.sourceline}: <disable_collisions> needs link1 and link2",
                field="robot.srdf",
            )
        disabled.append((a, b, element.get("reason", "")))
    return disabled


def srdf_text(robot_name: str, disabled: Sequence[tuple[str, str, str]], *, comment: str | None = None) -> str:
    """A MoveIt-style SRDF disabling ``disabled`` ((link1, link2, reason) each), with an optional
    ``comment`` (XML comment text) before the pairs."""
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', f"<robot name={quoteattr(robot_name)}>"]
    if comment:
        body = escape(comment).replace("--", "- -")
        lines.append("  <!--\n" + "\n".join(f"    {line}".rstrip() for line in body.splitlines()) + "\n  -->")
    for a, b, reason in disabled:
        lines.append(f"  <disable_collisions link1={quoteattr(a)} link2={quoteattr(b)} reason={quoteattr(reason)}/>")
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def write_srdf(
    path: Path | str, robot_name: str, disabled: Sequence[tuple[str, str, str]], *, comment: str | None = None
) -> Path:
    """Write :func:`srdf_text` to ``path``, whole or not at all (:func:`redundancy.files.write_file`)."""
    return write_file(path, srdf_text(robot_name, disabled, comment=comment))
