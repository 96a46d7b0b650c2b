"""One QP per step with NEO's velocity dampers (Haviland and Corke 2021)."""

from __future__ import annotations

import numpy as np

from ..errors import InfeasibleStep
from ..solver.evaluate import StepState
from ..solver.qp import SOLVER, solve_qp
from .local import LocalScheme, clearance_gradients

__all__ = ["QPDampers", "SOLVER"]


class QPDampers(LocalScheme):
    """Per step of h seconds (J. Haviland and P. Corke, "NEO: A novel expeditious optimisation
    algorithm for reactive motion control of manipulators", IEEE RA-L 6(2), 2021: its velocity
    dampers in a minimum-norm QP without NEO's task slack and manipulability term)::

        min_dq  1/2 |dq|^2
        s.t.    J_e dq = e                                      (the task, exactly)
                -g_j dq <= r (d_j - d_s)                        every pair with d_j < d_i
                lower + m - q <= dq <= upper - m - q            (joint position limits)
                |dq_i| <= v_i h                                 (speed and step limits)
                |dq_i - dq-_i| <= a_i h^2                       (acceleration, from the previous step dq-)
                |dq_i| <= max_step                              (a trust region, 0.3 rad)

    g_j = -n_j^T J_kj is pair j's clearance gradient and r = min(gain h, 1), so a damper row lets
    the clearance fall by at most the fraction r of its excess over the stopping distance d_s per step (and
    demands it rise when d_j < d_s): NEO's ``xi = gain (d_i - d_s)``, model units per second, with
    gain defaulting to 10 / T. The limits are the problem's (redundancy.model.limits: margin m,
    v the speed bound with the step bound at the path's timing, a the acceleration limit, each
    (1 - SPEED_MARGIN) of its value, as the other schemes keep them); with ``limits: off`` only the
    trust region bounds a step. The trust region keeps the dampers' linearisation honest:
    without it a QP can take a step far beyond the linearisation and swing a link through an
    obstacle between two path points, where no clearance is checked. An acceleration bound that
    the others exclude is dropped for that step (the verdict reports it).

    Solved with daqp through qpsolvers. A QP without a solution raises
    :class:`~redundancy.errors.InfeasibleStep` naming the path segment, the time and which
    constraints exclude the task (the bounds, the dampers or only both together), never relaxed.
    """

    name = "qp-dampers"
    GAIN = 10.0

    def _bounds(self, state: StepState, previous) -> tuple[np.ndarray, np.ndarray]:
        """(lb, ub) of dq: the problem's limits (its guard's box; with the acceleration bound
        from ``previous``) within the trust region."""
        sc, n = self._scales(), len(state.q)
        lb, ub = np.full(n, -sc.max_step), np.full(n, sc.max_step)
        if self.limits is not None:
            low, high, _, _ = self.limits.box(state.q, state.dt, previous)
            lb, ub = np.maximum(lb, low - state.q), np.minimum(ub, high - state.q)
        return lb, ub

    def step(self, state: StepState, costate: np.ndarray | None) -> tuple[np.ndarray, None]:
        sc, snapshot = self._scales(), state.proximity
        n = len(state.q)
        near = np.flatnonzero(snapshot.clearance < sc.influence)
        G = h = None
        if near.size:
            G = -clearance_gradients(snapshot)[near]
            h = self._rate(state) * (snapshot.clearance[near] - sc.stopping)
        # with the acceleration bound, then (where the others exclude it) without
        for previous in (state.previous, None) if state.previous is not None else (None,):
            lb, ub = self._bounds(state, previous)
            dq = solve_qp(np.eye(n), state.jacobian, state.error, G, h, lb, ub)
            if dq is not None:
                return dq, None
        raise InfeasibleStep(self._diagnosis(state, G, h, lb, ub, near))

    def _diagnosis(self, state, G, h, lb, ub, near) -> str:
        n = len(state.q)
        bounds_alone = solve_qp(np.eye(n), state.jacobian, state.error, None, None, lb, ub) is not None
        dampers_alone = G is None or solve_qp(np.eye(n), state.jacobian, state.error, G, h, None, None) is not None
        if not bounds_alone:
            why = "the joint bounds (position, speed, step and acceleration limits, max_step) exclude the task step" + (
                "" if dampers_alone else " (and so do the dampers)"
            )
        elif not dampers_alone:
            why = f"the velocity dampers of {near.size} pair(s) exclude the task step"
        else:
            why = "the joint bounds and the velocity dampers together exclude the task step"
        return f"{self.name}: the QP of the step from path point {state.k} (t = {state.t:.6g} s) is infeasible: {why}"
