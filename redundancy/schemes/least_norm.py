"""Least-norm resolved rate: thesis eq. (4) with alpha = 0."""

from __future__ import annotations

import numpy as np

from ..solver.evaluate import StepState
from .base import Scheme

__all__ = ["LeastNorm"]


class LeastNorm(Scheme):
    """``qdot = J_e+ xdot_e`` (eq. 4, alpha = 0), closed loop on the step's target as the
    thesis' program does: ``dq = J_e+(q) (x_target - x_e(q))``, corrected in the null space to
    keep the joint limits when ``limits`` are set (see redundancy.solver.limits).

    It ignores obstacles: the baseline of the thesis' tables 1, 3 and 5.
    """

    name = "least-norm"

    def step(self, state: StepState, costate: np.ndarray | None) -> tuple[np.ndarray, None]:
        dq = state.inverse.pinv @ state.error
        if self.limits is not None:
            dq = self.limits.correct(state.q, dq, state.inverse.null_projector, state.dt, state.previous)
        return dq, None
