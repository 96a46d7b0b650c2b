"""Singularity-robust task priority (Chiaverini 1997) with clearance as the second task."""

from __future__ import annotations

import numpy as np

from ..solver.evaluate import StepState
from .local import LocalScheme, clearance_gradients, damped_inverse

__all__ = ["TaskPriority"]


class TaskPriority(LocalScheme):
    """``dq = J_e+ e + (I - J_e+ J_e) J_o# dx_o`` (S. Chiaverini, "Singularity-robust task-priority
    redundancy resolution for real-time kinematic control of robot manipulators", IEEE Trans.
    Robotics and Automation 13(3), 1997): the end-effector task first, exactly; the second task
    solved on its own with a damped inverse and projected into the null space, so that a
    singular J_o N (an algorithmic singularity of the classic ``(J_o N)+`` form) cannot blow up.

    The second task is the clearance of every pair j within the influence distance d_i: J_o has
    the rows g_j = -n_j^T J_kj (clearance gradients) and its step raises each clearance towards
    d_i, ``dx_o,j = r (d_i - d_j)`` per step of h seconds, r = min(gain h, 1) (gain defaults to
    50 / T, T the path's duration). ``J_o#`` is the damped inverse of
    redundancy.schemes.local.damped_inverse (eps, mu_max). Joint limits:
    the null-space correction.
    """

    name = "task-priority"
    GAIN = 50.0

    def step(self, state: StepState, costate: np.ndarray | None) -> tuple[np.ndarray, None]:
        sc, snapshot, inv = self._scales(), state.proximity, state.inverse
        dq = inv.pinv @ state.error
        near = np.flatnonzero(snapshot.clearance < sc.influence)
        if near.size:
            J_o = clearance_gradients(snapshot)[near]
            wanted = self._rate(state) * (sc.influence - snapshot.clearance[near])
            dq = dq + inv.null_projector @ (damped_inverse(J_o, sc.damping_threshold, sc.max_damping) @ wanted)
        return self._limited(state, dq), None
