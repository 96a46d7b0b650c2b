"""The YAML text of a generated problem, written by hand so that the same draw gives the same
bytes."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from .robots import RobotSpec

__all__ = []


def _num(x: float, digits: int) -> str:
    """A YAML float with at most ``digits`` decimals (always with a '.', never '-0.0')."""
    s = f"{round(float(x), digits) + 0.0:.{digits}f}".rstrip("0")
    s = s + "0" if s.endswith(".") else s
    return "0.0" if s in ("-0.0", "0.0") else s


def _vec(values, digits: int) -> str:
    return "[" + ", ".join(_num(v, digits) for v in values) + "]"


def _names(values) -> str:
    return "[" + ", ".join(values) + "]"


def _repo_root() -> Path:
    """Where the shipped urdf/ folder is: inside the wheel, or the source checkout."""
    package = Path(__file__).resolve().parent.parent
    packaged = package / "_builtin"
    return packaged if (packaged / "urdf").is_dir() else package.parent


def _urdf_entry(spec: RobotSpec, out: Path) -> str | None:
    """The ``urdf:`` path as written in a YAML file of ``out``: relative to it inside the
    repository (or installed package), absolute elsewhere."""
    if spec.urdf is None:
        return None
    root = _repo_root().resolve()
    urdf = root / "urdf" / spec.urdf
    where = out.resolve()
    if where == root or root in where.parents:
        return Path(os.path.relpath(urdf, where)).as_posix()
    return urdf.as_posix()


def _robot_block(spec: RobotSpec, task: str, q0: np.ndarray, urdf: str | None) -> list[str]:
    lines = ["robot:"]
    if spec.example_robot_data:
        lines.append(f"  example_robot_data: {spec.example_robot_data}")
    else:
        lines.append(f"  urdf: {urdf}")
    if spec.locked_joints:
        lines.append(f"  locked_joints: {_names(spec.locked_joints)}")
    lines += [f"  end_effector: {spec.end_effector}", f"  task: {_names(spec.task_rows(task))}", f"  q0: {_vec(q0, 6)}"]
    return lines


def _line_block(spec: RobotSpec, step: np.ndarray) -> list[str]:
    """The ``path:`` block of a line of ``spec.segments`` segments of ``step``."""
    return ["  type: line", f"  step: {_vec(step, 9)}"] + _timing(spec)


def _timing(spec: RobotSpec) -> list[str]:
    return [f"  segments: {spec.segments}", f"  duration: {_num(spec.duration, 3)}"]


def _sphere_entry(name: str, center: np.ndarray, radius: float) -> str:
    return f"  - {{name: {name}, shape: sphere, center: {_vec(center, 4)}, radius: {_num(radius, 4)}}}"


def _scene_text(
    *,
    lines_robot: list[str],
    spec: RobotSpec,
    name: str,
    path: list[str],
    obstacles: list[str],
    target: float,
    header: list[str],
    scheme: str,
    meta: dict[str, Any] | None,
    description: str | None,
) -> str:
    """The YAML text; ``path`` the ``path:`` block's lines, ``obstacles`` the entries of
    ``obstacles:`` (one line each, none: no obstacle)."""
    lines = [f"# {h}" if h else "#" for h in header]
    lines.append(f"name: {name}")
    if description:
        lines.append(f"description: {json.dumps(description)}")
    lines += lines_robot
    lines.append(f"  collidable_links: {_names(spec.collidable_links)}")
    if obstacles:
        lines += ["obstacles:", *obstacles]
    lines += ["path:", *path, "scheme:", f"  name: {scheme}"]
    if scheme != "least-norm":
        lines.append(f"  clearance_target: {_num(target, 6)}")
    if meta:
        lines.append("meta:")
        for key, value in meta.items():
            if isinstance(value, float):
                lines.append(f"  {key}: {_num(value, 6)}")
            elif isinstance(value, (list, tuple)):
                lines.append(f"  {key}: {_vec(value, 6)}")
            else:
                lines.append(f"  {key}: {value}")
    return "\n".join(lines) + "\n"


# --- one problem ------------------------------------------------------------------------------
