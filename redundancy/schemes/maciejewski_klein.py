"""Maciejewski and Klein (1985): the obstacle-avoidance point's velocity in the null space (thesis eq. 5)."""

from __future__ import annotations

import numpy as np

from ..solver.evaluate import StepState
from .local import LocalScheme, damped_inverse, ramp

__all__ = ["MaciejewskiKlein"]


class MaciejewskiKlein(LocalScheme):
    """``dq = J_e+ e + alpha_h [J_o N]# (alpha_o u - J_o J_e+ e)`` (thesis eq. 5; A. A. Maciejewski
    and C. A. Klein, "Obstacle avoidance for kinematically redundant manipulators in dynamically
    varying environments", IJRR 4(3), 1985), N = I - J_e+ J_e.

    The obstacle-avoidance point is the robot-side witness point of the closest pair, J_o its
    point Jacobian and u = -n the unit vector from the obstacle to it. Its specified step
    ``alpha_o u`` moves it away by ``alpha_o = r d_i`` per step of h seconds, r = min(gain h, 1)
    (gain defaults to 5 / T: the influence distance 5 times over the path's duration T); the term
    also cancels the point's motion that the task step causes. The homogeneous gain ``alpha_h``
    grows as the clearance d falls, as
    the paper asks (zero beyond an influence distance, full near the obstacle): 0 beyond d_i, 1
    within the stopping distance d_s, and between them a smooth step, this library's choice
    (redundancy.schemes.local.ramp). ``[J_o N]#`` is the damped inverse (per singular value,
    redundancy.schemes.local.damped_inverse): J_o N loses rank wherever the null space cannot move
    the point along some direction (always with one redundant DOF). Joint limits: the null-space
    correction.
    """

    name = "maciejewski-klein"
    GAIN = 5.0

    def step(self, state: StepState, costate: np.ndarray | None) -> tuple[np.ndarray, None]:
        sc, snapshot, inv = self._scales(), state.proximity, state.inverse
        dq = inv.pinv @ state.error
        if snapshot.clearance.size:
            j = int(np.argmin(snapshot.clearance))
            alpha_h = float(ramp(snapshot.clearance[j], sc.influence, sc.stopping))
            if alpha_h > 0.0:
                J_o = snapshot.jacobian[j]
                away = -snapshot.normal[j]
                wanted = self._rate(state) * sc.influence * away - J_o @ dq
                dq = (
                    dq
                    + alpha_h * damped_inverse(J_o @ inv.null_projector, sc.damping_threshold, sc.max_damping) @ wanted
                )
        return self._limited(state, dq), None
