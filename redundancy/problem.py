"""A problem: the robot, the obstacles and their collidable pairs, the path, q0 and the scheme
settings. Schemes solve problems; configs build them (:func:`redundancy.load`), and so can code.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import TYPE_CHECKING

import numpy as np

from .errors import ConfigError
from .obstacles import Obstacle
from .paths import Path
from .proximity import Proximity
from .robot import RobotModel

if TYPE_CHECKING:
    from .config import SchemeConfig

__all__ = ["Problem"]


@dataclass(eq=False)
class Problem:
    """Everything a scheme needs to resolve the redundancy along one path."""

    name: str
    robot: RobotModel
    obstacles: tuple[Obstacle, ...]
    proximity: Proximity
    path: Path
    q0: np.ndarray
    scheme: "SchemeConfig"
    source: FilePath | None = None
    #: J_e singular values below this (model units per rad) switch on damping (see linalg)
    singular_threshold: float = field(default=0.0)
    #: the damping mu reached at a singular J_e (model units per rad)
    max_damping: float = field(default=0.0)
    #: length of the chain to the end-effector (model units): the scale of the defaults above
    reach: float = field(init=False)

    def __post_init__(self) -> None:
        self.reach = reach = self.robot.reach()
        if self.singular_threshold <= 0.0:
            self.singular_threshold = 1e-3 * reach
        if self.max_damping <= 0.0:
            self.max_damping = 1e-2 * reach

    @property
    def pair_labels(self) -> list[str]:
        return [p.label for p in self.proximity.pairs]

    def state(self, q: np.ndarray, target: np.ndarray, *, t: float = 0.0, dt: float | None = None,
              target_rotation: np.ndarray | None = None):
        """The :class:`~redundancy.rollout.StepState` at q towards ``target`` (task coordinates),
        for one local step from a planner: ``scheme.step(problem.state(q, target), None)``."""
        from .rollout import _Evaluator

        evaluate = _Evaluator(self, derivatives=False)
        return evaluate(0, t, self.path.dt if dt is None else dt, np.asarray(q, dtype=float),
                        np.asarray(target, dtype=float), target_rotation)

    def check_path(self) -> None:
        """Raise ConfigError for a path point farther from the base than the arm can reach
        (the chain length bounds the distance of the end-effector from the world origin)."""
        rows = self.robot.task_rows
        distance = np.linalg.norm(self.path.targets[:, rows < 3], axis=1)
        beyond = np.flatnonzero(distance > self.reach * (1 + 1e-9))
        if beyond.size:
            k = int(beyond[0])
            raise ConfigError(f"path point {k} is {distance[k] - self.reach:.4g} beyond the arm's "
                              f"reach {self.reach:.4g} ({beyond.size} point(s) out of reach)",
                              field="path")

    def check_start(self) -> None:
        """Raise ConfigError if an obstacle overlaps the robot at q0 (clearance <= 0)."""
        if not self.proximity.size:
            return
        self.robot.update(self.q0)
        snapshot = self.proximity.compute(0.0)
        worst = int(np.argmin(snapshot.clearance))
        if snapshot.clearance[worst] <= 0.0:
            pair = self.proximity.pairs[worst]
            raise ConfigError(
                f"obstacle {pair.obstacle!r} overlaps link {pair.link!r} at the start "
                f"configuration (clearance {snapshot.clearance[worst]:.4g})",
                field=f"obstacles[{pair.obstacle_index}]")
