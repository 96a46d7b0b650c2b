"""What a step sees: the kinematics at one configuration, evaluated once (and, on request, their
derivatives with respect to q).

:class:`Evaluator` owns a :class:`~redundancy.kinematics.state.KinematicState` (its own Pinocchio
data) and turns (q, target) into a :class:`StepState`: x_e, J_e with its pseudo-inverse and
null-space projector (redundancy.kinematics.linalg), the collidable pairs (the problem's
Proximity) and the task error to close. :func:`step_state` does it once, for a planner's loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics.derivatives import KinematicDerivatives, PairDerivatives, pair_derivatives, pseudo_inverse_derivatives
from ..kinematics.linalg import PseudoInverse, pseudo_inverse
from ..kinematics.state import KinematicState, task_error_jacobian
from ..model.proximity import ProximitySnapshot

__all__ = ["StepState", "StepDerivatives", "Evaluator", "step_state"]


@dataclass(frozen=True, eq=False)
class StepDerivatives:
    """d/dq (first axis i = dq_i) of the step's kinematic quantities."""

    jacobian: np.ndarray  #: (nv, m, nv) dJ_e/dq_i
    pinv: np.ndarray  #: (nv, nv, m) dJ_e+/dq_i
    null_projector: np.ndarray  #: (nv, nv, nv) dN/dq_i
    pairs: PairDerivatives


@dataclass(frozen=True, eq=False)
class StepState:
    """What a scheme's step sees at one point (all world coordinates, model units)."""

    k: int  #: path segment
    t: float  #: s
    dt: float  #: s, length of this step
    q: np.ndarray  #: rad (or m for prismatic joints)
    x: np.ndarray  #: task coordinates x_e(q)
    target: np.ndarray  #: task coordinates to reach at the end of the step
    #: target - x_e(q), the task error to close in this step; for a pose task its orientation
    #: rows are the world rotation vector log3(R_target R(q)^T), rad
    error: np.ndarray
    jacobian: np.ndarray  #: J_e, m x nv
    inverse: PseudoInverse  #: J_e+, null-space projector, s_min
    proximity: ProximitySnapshot
    derivatives: StepDerivatives | None = None  #: only when sensitivities are propagated
    #: the joint displacement of the rollout's previous step (None at the first): what a
    #: scheme's acceleration bound measures from
    previous: np.ndarray | None = None


class Evaluator:
    """Evaluates ``problem``'s kinematics at configurations, with its own kinematic state."""

    def __init__(self, problem, *, derivatives: bool) -> None:
        self.problem = problem
        self.robot = problem.robot
        self.state = KinematicState(problem.robot)
        self.kinematics = KinematicDerivatives(problem.robot.model) if derivatives else None

    def __call__(
        self,
        k,
        t,
        dt,
        q,
        target,
        rotation=None,
        *,
        updated: bool = False,
        previous: np.ndarray | None = None,
        beyond: float | None = None,
    ) -> StepState:
        """The state at q; ``updated``: the kinematic state is already at q (skip the update);
        ``previous``: the rollout's previous joint displacement; ``beyond``: the clearance above
        which the step has no use for a pair (Proximity.compute: it may read a lower bound)."""
        problem, state = self.problem, self.state
        if not updated:
            state.update(q)
        x = state.task_position()
        snapshot = problem.proximity.compute(state, t, beyond=beyond)
        J = state.task_jacobian()
        inverse = pseudo_inverse(J, singular_threshold=problem.singular_threshold, max_damping=problem.max_damping)
        derivatives = self._derivatives(J, inverse, snapshot, t) if self.kinematics else None
        error = state.task_error(target, rotation)
        return StepState(k, t, dt, q, x, target, error, J, inverse, snapshot, derivatives, previous)

    def task_error(self, q, target, rotation=None) -> np.ndarray:
        """The task error to ``target`` alone (the kinematic state is then at q)."""
        return self.state.update(q).task_error(target, rotation)

    def task_only(self):
        """J_e and its pseudo-inverse (no proximity) at the q of the last :meth:`task_error`,
        for the projection onto the path; and dJ_e+/dq with derivatives on."""
        J = self.state.task_jacobian()
        inverse = pseudo_inverse(
            J, singular_threshold=self.problem.singular_threshold, max_damping=self.problem.max_damping
        )
        dpinv = None
        if self.kinematics is not None:
            dpinv, _ = pseudo_inverse_derivatives(J, self._task_jacobian_derivative(), inverse)
        return J, inverse, dpinv

    def error_jacobian(self, error: np.ndarray, jacobian: np.ndarray) -> np.ndarray:
        """d(task error)/dq at a fixed target (see kinematics.state.task_error_jacobian)."""
        return task_error_jacobian(self.robot, error, jacobian)

    def _task_jacobian_derivative(self) -> np.ndarray:
        robot, kin, data = self.robot, self.kinematics, self.state.data
        S = data.J
        self._S, self._dS = S, kin.twist_derivatives(S)
        joint = robot.model.frames[robot.ee_frame_id].parentJoint
        p = data.oMf[robot.ee_frame_id].translation.reshape(1, 3)
        masks = kin.supports((joint,))
        Jp = kin.point_jacobians(S, masks, p)
        dJp = kin.point_jacobian_derivatives(S, self._dS, masks, p, Jp)[0]  # the end-effector is body-fixed
        if not robot.has_orientation:
            return dJp.take(robot.task_rows, axis=1)
        d6 = np.concatenate([dJp, kin.angular_derivative(self._dS, joint)], axis=1)
        return d6[:, robot.task_rows, :]

    def _derivatives(self, J, inverse, snapshot, t) -> StepDerivatives:
        dJ = self._task_jacobian_derivative()
        dpinv, dN = pseudo_inverse_derivatives(J, dJ, inverse)
        pairs = pair_derivatives(self.problem.proximity, snapshot, self.kinematics, self._S, self._dS, t)
        return StepDerivatives(dJ, dpinv, dN, pairs)


def step_state(
    problem,
    *,
    q: np.ndarray,
    target: np.ndarray,
    t: float = 0.0,
    dt: float | None = None,
    target_rotation: np.ndarray | None = None,
) -> StepState:
    """The :class:`StepState` at ``q`` ((nq,), rad) towards ``target`` (task coordinates, model
    units; a pose task's rotation as ``target_rotation``, 3 x 3) at time ``t`` (s), for one local
    step from a planner: ``LeastNorm().step(step_state(problem, q=q, target=target), None)``.
    ``dt`` (s) defaults to the path's."""
    evaluate = Evaluator(problem, derivatives=False)
    return evaluate(
        0,
        t,
        problem.path.dt if dt is None else dt,
        np.asarray(q, dtype=float),
        np.asarray(target, dtype=float),
        target_rotation,
    )
