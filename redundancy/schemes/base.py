"""The scheme interface: every redundancy resolution solves a Problem into a Result.

A scheme is built from frozen :class:`~redundancy.settings.SchemeSettings` (and, when the
settings ask for joint limits, the problem's :class:`~redundancy.solver.limits.JointLimitGuard`)
and never changes afterwards; whatever a solve needs to remember lives in that solve. Local
schemes implement :meth:`Scheme.step` (one joint displacement per path step) and inherit
:meth:`Scheme.solve`, one rollout. Global schemes override :meth:`Scheme.solve` and may still
use the shared rollout with dynamics of their own.
"""

from __future__ import annotations

import time
from abc import ABC
from collections.abc import Callable
from typing import ClassVar

import numpy as np

from ..settings import SchemeSettings
from ..solver.evaluate import StepState
from ..solver.limits import JointLimitGuard
from ..solver.results import Result
from ..solver.rollout import rollout
from ..tolerances import TOLERANCES

__all__ = ["Scheme", "Progress"]

#: progress(iteration, residual) -> None, called by iterative solves
Progress = Callable[[int, float], None]


class Scheme(ABC):
    """A redundancy resolution scheme: its settings, fixed, and how it solves."""

    name: ClassVar[str]

    def __init__(self, settings: SchemeSettings | None = None, *, limits: JointLimitGuard | None = None) -> None:
        self.settings = settings if settings is not None else SchemeSettings(name=self.name)
        self.limits = limits  #: joint-limit correction in the null space, or None

    def step(self, state: StepState, costate: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
        """Joint displacement from path point k to k + 1 (and the next costate, if any)."""
        raise NotImplementedError(f"{type(self).__name__} has no local step")

    def ignores_beyond(self) -> float | None:
        """The clearance (model units) at and above which this scheme's step leaves a pair alone,
        so its rollout need not query such a pair exactly (redundancy.solver.rollout); None: a
        pair may count at any clearance."""
        return None

    def record(self) -> dict:
        """The settings this scheme used, for summary.json."""
        s = self.settings
        return {"integrator": s.integrator, "substeps": s.steps_per_segment}

    def path_tolerance(self, problem) -> float | None:
        """Tracking error accepted at a path point: TOLERANCES.path_followed x reach with the
        exact integrator; None with one-step, whose lag is part of its model."""
        return TOLERANCES.path_followed * problem.reach if self.settings.integrator == "exact" else None

    def solve(self, problem, *, progress: Progress | None = None) -> Result:
        """One rollout of :meth:`step` along the path."""
        start = time.perf_counter()
        s = self.settings
        trajectory = rollout(
            problem, self, integrator=s.integrator, substeps=s.steps_per_segment, beyond=self.ignores_beyond()
        ).trajectory
        return Result(
            self.name,
            problem,
            trajectory,
            converged=True,
            path_tolerance=self.path_tolerance(problem),
            wall_time_s=time.perf_counter() - start,
            settings=self.record(),
        )
