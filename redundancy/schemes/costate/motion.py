"""The global scheme's motion as a null-space motion (redundancy.solver.adjoint): its controls,
eq. (31)'s ``alpha = R1^-1 J_k^T lambda`` per rollout step, and its discrete cost, from one
rollout whose dynamics record them (what the direct scheme starts from and what a solve reports)."""

from __future__ import annotations

import numpy as np

from ...errors import NonFiniteRollout
from ...solver.adjoint import discrete_cost, least_cost_control
from ...solver.rollout import rollout

__all__ = ["recorded_motion", "motion_controls", "own_cost"]


def recorded_motion(scheme, problem, lambda0: np.ndarray, scale: float) -> tuple:
    """(RolloutResult, CostateDynamics) of the rollout from ``lambda0`` at ``scale`` x Q, the
    dynamics having recorded each step's (alpha, N, proximity snapshot)."""
    s = scheme.settings
    dynamics = scheme.dynamics(problem, scale=scale)
    dynamics.controls = []
    out = rollout(
        problem,
        dynamics,
        integrator=s.integrator,
        substeps=s.steps_per_segment,
        costate0=np.asarray(lambda0, dtype=float),
    )
    return out, dynamics


def motion_controls(dynamics, nv: int) -> tuple[np.ndarray, np.ndarray]:
    """(cheapest, eq. 31's) alphas (steps x nv) of a recorded motion: the cheapest with the same
    N alpha (redundancy.solver.adjoint.least_cost_control), and eq. (31)'s own."""
    alphas = np.array([a for a, _, _ in dynamics.controls]).reshape(-1, nv)
    if not len(alphas):
        return alphas, alphas
    nulls = np.array([N for _, N, _ in dynamics.controls])
    return least_cost_control(nulls, dynamics.R_inv, alphas), alphas


def own_cost(scheme, problem, lambda0: np.ndarray, scale: float, motion: tuple | None = None) -> tuple:
    """The discrete cost (redundancy.solver.adjoint.discrete_cost) of the extremal from
    ``lambda0``, with its cheapest alphas and with eq. (31)'s: the same motion (N alpha is the
    same), so the same running and terminal terms. From one rollout (``motion``, of
    :func:`recorded_motion`, if already run); (None, None) where l has no value (the bounded cost
    with unequal Q entries) or the motion goes non-finite."""
    try:
        out, dynamics = motion or recorded_motion(scheme, problem, lambda0, scale)
        h, w = problem.path.dt / scheme.settings.steps_per_segment, scheme.settings.terminal_weight
        values = [dynamics.cost.value(snapshot, dynamics.rows, dynamics.Q) for _, _, snapshot in dynamics.controls]
        terminal = w * dynamics.cost.value(out.final_state.proximity, dynamics.rows, dynamics.Q) if w else 0.0
        return tuple(
            discrete_cost(values, alphas, 1.0 / dynamics.R_inv, h, terminal)
            for alphas in motion_controls(dynamics, problem.robot.nv)
        )
    except (ValueError, NonFiniteRollout):
        return None, None
