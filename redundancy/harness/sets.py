"""A problem set written: ``count`` problems of one robot, task and scene into a folder, with
``index.json`` (the one-sphere problems: redundancy.harness.generate; clutter:
redundancy.harness.clutter)."""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

from ..errors import ConfigError
from .clutter import ClutterGenerator
from .generate import SCENE_KINDS, GeneratedProblem, _Generator
from .robots import DEFAULT_TARGET, MAX_ATTEMPTS, PATH_CLEARANCE, ROBOTS

__all__ = ["generate_set"]


def generate_set(
    *,
    robot: str,
    count: int,
    seed: int,
    out: str | Path,
    task: str = "position",
    scene: str = "sphere",
    clearance_target: float | None = None,
    max_attempts: int = MAX_ATTEMPTS,
    progress=None,
) -> list[GeneratedProblem]:
    """Write ``count`` problems of ``robot`` ('panda', 'kinova', 'planar') and ``task``
    ('position', 'pose': the 7-DOF arms only) into ``out`` with ``index.json``. ``scene``:
    ``sphere``, one sphere on a straight path (redundancy.harness.generate), or ``clutter``, 3-8 obstacles of
    mixed shapes on a line, polyline or arc path (redundancy.harness.clutter; 7-DOF arms).

    ``clearance_target``: model units (default 0.02 m for the arms, 0.3 for the planar arm:
    0.02 times its scale). ``max_attempts``: starts drawn per problem before giving up
    (SolveError, exit code 3). ``progress``: called with the number of problems done."""
    if robot not in ROBOTS:
        raise ConfigError(f"unknown robot {robot!r}; use one of {', '.join(ROBOTS)}", field="--robot")
    spec = ROBOTS[robot]
    if task not in spec.tasks:
        raise ConfigError(f"task {task!r} is not available for {robot} (use {', '.join(spec.tasks)})", field="--task")
    if scene not in SCENE_KINDS:
        raise ConfigError(f"unknown scene {scene!r}; use one of {', '.join(SCENE_KINDS)}", field="--scene")
    if scene == "clutter" and spec.planar:
        raise ConfigError(f"clutter scenes are for the 7-DOF arms, not {robot}", field="--scene")
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ConfigError(f"must be a positive integer (got {count!r})", field="--count")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"must be a non-negative integer (got {seed!r})", field="--seed")
    if isinstance(max_attempts, bool) or not isinstance(max_attempts, int) or max_attempts < 1:
        raise ConfigError(f"must be a positive integer (got {max_attempts!r})", field="--max-attempts")
    target = DEFAULT_TARGET * spec.scale if clearance_target is None else float(clearance_target)
    if not (0.0 < target < math.inf):
        raise ConfigError(
            f"must be a positive number of model units (got {clearance_target!r})", field="--clearance-target"
        )
    if target > 0.5 * PATH_CLEARANCE * spec.scale:
        raise ConfigError(
            f"{target:g} is above {0.5 * PATH_CLEARANCE * spec.scale:g}, half the hand "
            "path's clearance: the witness could not keep it",
            field="--clearance-target",
        )
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{out} exists and is not a folder", field="--out")
    out.mkdir(parents=True, exist_ok=True)
    problems = []
    with tempfile.TemporaryDirectory(prefix="redundancy-generate-") as scratch:
        kind = ClutterGenerator if scene == "clutter" else _Generator
        generator = kind(
            spec, task, seed=seed, target=target, out=out, max_attempts=max_attempts, scratch=Path(scratch)
        )
        for index in range(count):
            problems.append(generator.problem(index))
            if progress is not None:
                progress(index + 1)
    index_doc = {
        "generator": "redundancy problems generate",
        "robot": robot,
        "task": task,
        **({} if scene == "sphere" else {"scene": scene}),
        "seed": seed,
        "count": count,
        "clearance_target": target,
        "units": "m" if spec.scale == 1.0 else "model units",
        "problems": [
            {"name": p.name, "file": p.yaml_path.name, "witness": p.witness_path.name, "meta": p.meta} for p in problems
        ],
    }
    (out / "index.json").write_text(json.dumps(_rounded(index_doc), indent=2) + "\n")
    return problems


def _rounded(value):
    """Floats rounded to 1e-6 as in the YAML files (so index.json and meta agree)."""
    if isinstance(value, float):
        return round(value, 6) + 0.0
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_rounded(v) for v in value]
    return value
