"""Least-norm resolved rate: thesis eq. (4) with alpha = 0."""

from __future__ import annotations

import numpy as np

from ..rollout import StepState
from .base import Scheme

__all__ = ["LeastNorm"]


class LeastNorm(Scheme):
    """``qdot = J_e+ xdot_e`` (eq. 4, alpha = 0), closed loop on the next path point as the
    thesis' program does: ``dq_k = J_e+(q_k) (x_des[k+1] - x_e(q_k))``.

    It ignores obstacles: the baseline of the thesis' tables 1, 3 and 5.
    """

    name = "least-norm"

    def step(self, state: StepState, costate: np.ndarray | None) -> tuple[np.ndarray, None]:
        return state.inverse.pinv @ state.error, None
