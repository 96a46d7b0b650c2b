"""Least-norm resolved rate: thesis eq. (4) with alpha = 0."""

from __future__ import annotations

import numpy as np

from ..rollout import StepState
from .base import Scheme

__all__ = ["LeastNorm"]


class LeastNorm(Scheme):
    """``qdot = J_e+ xdot_e`` (eq. 4, alpha = 0), closed loop on the step's target as the
    thesis' program does: ``dq = J_e+(q) (x_target - x_e(q))``, corrected in the null space to
    keep the joint limits when ``limits`` are set (see redundancy.limits).

    It ignores obstacles: the baseline of the thesis' tables 1, 3 and 5.
    """

    name = "least-norm"

    def __init__(self, *, integrator: str = "thesis", substeps: int = 1, limits=None) -> None:
        self.integrator, self.substeps, self.limits = integrator, substeps, limits

    def settings(self) -> dict:
        return {"integrator": self.integrator, "substeps": self.substeps,
                "joint_limits": None if self.limits is None else {"margin": self.limits.margin}}

    def step(self, state: StepState, costate: np.ndarray | None) -> tuple[np.ndarray, None]:
        dq = state.inverse.pinv @ state.error
        if self.limits is not None:
            dq = self.limits.correct(state.q, dq, state.inverse.null_projector)
        return dq, None
