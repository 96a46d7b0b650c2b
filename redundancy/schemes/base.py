"""The scheme interface: every redundancy resolution solves a Problem into a Result.

Local schemes implement :meth:`Scheme.step` (one joint displacement per path step) and inherit
:meth:`Scheme.solve`, one rollout. Global schemes override :meth:`Scheme.solve` and may still
use the shared rollout with their own step.
"""

from __future__ import annotations

import time
from abc import ABC
from collections.abc import Callable
from typing import ClassVar

import numpy as np

from ..limits import JointLimitGuard
from ..results import Result
from ..rollout import StepState, rollout

__all__ = ["Scheme", "Progress"]

#: progress(iteration, residual) -> None, called by iterative solves
Progress = Callable[[int, float], None]


class Scheme(ABC):
    """A redundancy resolution scheme."""

    name: ClassVar[str]
    integrator: str = "thesis"  #: "thesis" or "exact" (see redundancy.rollout)
    substeps: int = 1  #: steps per path segment with the exact integrator
    limits: "JointLimitGuard | None" = None  #: joint-limit term added in the null space

    def step(self, state: StepState, costate: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
        """Joint displacement from path point k to k + 1 (and the next costate, if any)."""
        raise NotImplementedError(f"{type(self).__name__} has no local step")

    def settings(self) -> dict:
        """The scheme's options, recorded in summary.json."""
        return {}

    def solve(self, problem, *, progress: Progress | None = None) -> Result:
        """One rollout of :meth:`step` along the path."""
        start = time.perf_counter()
        trajectory = rollout(problem, self).trajectory
        return Result(self.name, problem, trajectory, converged=True,
                      wall_time_s=time.perf_counter() - start, settings=self.settings())
