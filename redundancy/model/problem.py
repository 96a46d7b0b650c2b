"""A problem: the robot, the obstacles and their collidable pairs, the path, q0, what the robot
can run (its motion limits) and the scheme settings. Schemes solve problems; configs build them
(:func:`redundancy.load`), and so can code.
"""

from __future__ import annotations

import dataclasses
import weakref
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..kinematics.state import KinematicState
from ..settings import SchemeSettings
from ..tolerances import TOLERANCES
from .limits import MotionLimits, motion_limits
from .obstacles import Obstacle
from .paths import TaskPath
from .proximity import Proximity
from .robot import RobotModel

__all__ = ["Problem"]


@dataclass(eq=False)
class Problem:
    """Everything a scheme needs to resolve the redundancy along one path."""

    name: str
    robot: RobotModel
    obstacles: tuple[Obstacle, ...]
    proximity: Proximity
    path: TaskPath
    q0: np.ndarray
    settings: SchemeSettings = field(default_factory=SchemeSettings)
    source: Path | None = None  #: the config file it came from, if any
    #: what the robot can run (redundancy.model.limits); None: the robot's, by its defaults
    limits: MotionLimits | None = None
    #: J_e singular values below this (model units per rad) switch on damping (see linalg);
    #: default TOLERANCES.singular_threshold x reach
    singular_threshold: float = 0.0
    #: the damping mu reached at a singular J_e (model units per rad); default
    #: TOLERANCES.max_damping x reach
    max_damping: float = 0.0
    #: a free start (``q0: free``): the start configurations the solve may take, each on path
    #: point 0, q0 the first (redundancy.schemes.free_start); empty: the start is q0
    free_starts: tuple[np.ndarray, ...] = ()

    def __post_init__(self) -> None:
        if self.limits is None:
            self.limits = motion_limits(self.robot)
        if self.singular_threshold <= 0.0:
            self.singular_threshold = TOLERANCES.singular_threshold * self.reach
        if self.max_damping <= 0.0:
            self.max_damping = TOLERANCES.max_damping * self.reach

    def with_start(self, q0: np.ndarray) -> Problem:
        """This problem from the start ``q0`` (one of :attr:`free_starts`), the start fixed."""
        return dataclasses.replace(self, q0=np.array(q0, dtype=float), free_starts=())

    def with_self_pairs(self) -> Problem:
        """This problem with the robot's self pairs after its link-obstacle pairs (with
        ``limits.self_collision``): for the schemes that push them apart (the local schemes; the
        global scheme where the library chooses the weights)."""
        pairs = self.robot.self_pairs if self.limits.self_collision else ()
        if not pairs or self.proximity.self_pairs:
            return self
        cached = self.__dict__.get("_with_self_pairs")
        if cached is None:
            proximity = Proximity(
                self.robot,
                self.obstacles,
                links=self.proximity.links,
                self_pairs=pairs,
                reach_margin=self.proximity.reach_margin,
                broad_phase=self.proximity.broad_phase,
            )
            cached = self.__dict__["_with_self_pairs"] = dataclasses.replace(self, proximity=proximity)
        return cached

    def checked(self) -> Problem:
        """This problem with the pairs the verdict checks (redundancy.solver.checks): every link
        with collision geometry against every obstacle, whatever ``collidable_links`` says (a
        robot cannot pass any link through an obstacle), and the robot's self pairs."""
        checked = self.__dict__.get("_checked")
        if checked is None:
            proximity = Proximity(
                self.robot,
                self.obstacles,
                self_pairs=self.robot.self_pairs if self.limits.self_collision else (),
                reach_margin=self.proximity.reach_margin,
                broad_phase=self.proximity.broad_phase,
            )
            same = [p.label for p in proximity.pairs] == [p.label for p in self.proximity.pairs]
            checked = self if same else dataclasses.replace(self, proximity=proximity)
            self.__dict__["_checked"] = checked
        return checked

    @property
    def reach(self) -> float:
        """The robot's reach (model units): the scale of the relative tolerances."""
        return self.robot.reach

    @property
    def pair_labels(self) -> list[str]:
        return [p.label for p in self.proximity.pairs]

    def check_path(self) -> None:
        """Raise ConfigError for a path point farther from the world origin than the arm can
        reach (:attr:`RobotModel.reach` bounds the end-effector's distance from it)."""
        rows = self.robot.task_rows
        distance = np.linalg.norm(self.path.targets[:, rows < 3], axis=1)
        beyond = np.flatnonzero(distance > self.reach * (1 + TOLERANCES.reach))
        if beyond.size:
            k = int(beyond[0])
            raise ConfigError(
                f"path point {k} is {distance[k] - self.reach:.4g} beyond the arm's "
                f"reach {self.reach:.4g} ({beyond.size} point(s) out of reach)",
                field="path",
            )

    def check_start(self) -> None:
        """Raise ConfigError if an obstacle overlaps the robot at q0 (clearance <= 0), or the
        two links of a self pair do (the robot's :attr:`~RobotModel.self_pairs` and the
        proximity's, whether or not the scheme avoids them)."""
        state = KinematicState(self.robot, self.q0)
        count = self.proximity.obstacle_count
        if count:
            snapshot = self.proximity.compute(state, 0.0)
            worst = int(np.argmin(snapshot.clearance[:count]))
            if snapshot.clearance[worst] <= 0.0:
                pair = self.proximity.pairs[worst]
                raise ConfigError(
                    f"obstacle {pair.obstacle!r} overlaps link {pair.link!r} at the start "
                    f"configuration (clearance {snapshot.clearance[worst]:.4g})",
                    field=f"obstacles[{pair.obstacle_index}]",
                )
        own = _self_proximity(self.robot, self.proximity.self_pairs)
        if own.size and self.limits.self_collision:
            clearance = own.compute(state, 0.0).clearance
            worst = int(np.argmin(clearance))
            if clearance[worst] <= 0.0:
                a, b = own.self_pairs[worst]
                raise ConfigError(
                    f"links {a!r} and {b!r} overlap at the start configuration "
                    f"(self-collision, clearance {clearance[worst]:.4g})",
                    field="robot.q0",
                )


#: per robot, the Proximity of its self pairs alone (keyed by the pairs), for check_start
_SELF_PROXIMITY: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _self_proximity(robot: RobotModel, extra: tuple[tuple[str, str], ...]) -> Proximity:
    """A Proximity of ``robot.self_pairs`` and ``extra`` (no obstacle), made once per robot."""
    pairs = robot.self_pairs + tuple(p for p in extra if p not in robot.self_pairs)
    cache = _SELF_PROXIMITY.setdefault(robot, {})
    if pairs not in cache:
        cache[pairs] = Proximity(robot, (), links=(), self_pairs=pairs)
    return cache[pairs]
