"""Gradient projection (Liegeois 1977): thesis eq. (4) with alpha the gradient of a clearance potential."""

from __future__ import annotations

import numpy as np

from ..solver.evaluate import StepState
from .local import LocalScheme

__all__ = ["GradientProjection"]


class GradientProjection(LocalScheme):
    """``dq = J_e+ e + (I - J_e+ J_e) alpha``,  ``alpha = -k grad_q H`` (thesis eq. 4; A. Liegeois,
    "Automatic supervisory control of the configuration and behavior of multibody mechanisms",
    IEEE Trans. SMC 7(12), 1977), with the clearance potential over every pair within the
    influence distance

        H = 1/2 sum_j ((d_i - d_j)_+ / d_i)^2,    grad_q H = -sum_j ((d_i - d_j)_+ / d_i^2) g_j^T,

    g_j = -n_j^T J_kj the clearance gradient (redundancy.schemes.local) and a constant
    k = gain h (d_i / L)^2 rad^2 per step of h seconds (gain defaults to 1000 / T; L the reach,
    T the path's duration). The thesis' eq. (6), Yoshikawa's posture criterion, is a potential
    of the same kind. Joint limits: the null-space correction.
    """

    name = "gradient-projection"
    GAIN = 1000.0

    def step(self, state: StepState, costate: np.ndarray | None) -> tuple[np.ndarray, None]:
        inv = state.inverse
        dq = inv.pinv @ state.error + inv.null_projector @ self._potential_step(state)
        return self._limited(state, dq), None
