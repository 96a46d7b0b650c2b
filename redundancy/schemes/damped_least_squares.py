"""Damped least squares (singularity-robust inverse) with the clearance gradient in the null space."""

from __future__ import annotations

import numpy as np

from ..solver.evaluate import StepState
from .local import LocalScheme, damped_inverse

__all__ = ["DampedLeastSquares"]


class DampedLeastSquares(LocalScheme):
    """``dq = J_e# e + (I - J_e+ J_e) alpha`` with the singularity-robust inverse
    ``J_e# = J_e^T (J_e J_e^T + mu^2 I)^-1`` (Nakamura and Hanafusa, "Inverse kinematic solutions
    with singularity robustness for robot manipulator control", J. Dyn. Sys. Meas. Control
    108(3), 1986; Wampler 1986), its damping growing as a singular value s of J_e falls below the
    threshold eps: ``mu^2 = (1 - (s / eps)^2) mu_max^2`` for s < eps, else 0 (applied per singular
    value, redundancy.schemes.local.damped_inverse; eps = 0.05 L, mu_max = 0.02 L per rad by
    default, 50 and 20 times the library's own guard in redundancy.kinematics.linalg).

    alpha is gradient projection's clearance term (redundancy.schemes.gradient_projection, the
    same potential and gain), so the two differ only near singularities, where this one trades
    tracking within a step for bounded joint steps (the exact integrator still puts the
    end-effector on every path point). Joint limits: the null-space correction.
    """

    name = "damped-least-squares"
    GAIN = 1000.0

    def step(self, state: StepState, costate: np.ndarray | None) -> tuple[np.ndarray, None]:
        sc = self._scales()
        task = damped_inverse(state.jacobian, sc.damping_threshold, sc.max_damping) @ state.error
        dq = task + state.inverse.null_projector @ self._potential_step(state)
        return self._limited(state, dq), None
