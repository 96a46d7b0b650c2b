"""The rollout: integrate q along the path with a scheme's step, and record a Trajectory.

At each path point k = 0..N the loop evaluates the kinematics at q[k] (x_e, J_e and its
pseudo-inverse, the collidable points), records them, and moves to the next point with the
scheme's step, which returns the joint displacement and, for costate schemes, the next costate:

    (dq, lambda') = step(state, lambda),    q <- q + dq.

Integrators (``scheme.integrator``):

``thesis``  one step per segment towards x_des[k+1], as the thesis' program (appendix C):
            the closed loop lags the path by up to 0.1 on the thesis' cases.
``exact``   ``substeps`` steps per segment towards the points of the segment (linear
            interpolation), then Newton on the task, ``q <- q + J_e+ (x_des[k+1] - x_e(q))``,
            until |x_des[k+1] - x_e(q)| <= 1e-12 reach: the end-effector is on the path at every
            path point. The correction lies in the row space of J_e, so it leaves the
            null-space motion alone (to first order).

With ``sensitivities=True`` the rollout also propagates the variational equations of this
discrete system, S_q = dq/dlambda0 and S_l = dlambda/dlambda0 (S_q = 0, S_l = I at t0), with
each step's Jacobian from the scheme (``step_jacobian``) and the derivatives of
:mod:`redundancy.derivatives`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .derivatives import KinematicDerivatives, PairDerivatives, pair_derivatives, pseudo_inverse_derivatives
from .errors import ExitCode, SolveError
from .linalg import PseudoInverse, pseudo_inverse
from .proximity import ProximitySnapshot

__all__ = ["StepState", "StepDerivatives", "Trajectory", "Sensitivity", "RolloutResult", "rollout"]

#: Newton iterations allowed to put the end-effector back on a path point (integrator exact)
MAX_PROJECTION_ITERATIONS = 50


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


@dataclass(eq=False)
class Trajectory:
    """Everything recorded at the N + 1 path points of one rollout."""

    times: np.ndarray  #: (N+1,) s
    q: np.ndarray  #: (N+1, nq)
    x: np.ndarray  #: (N+1, m) task coordinates reached
    targets: np.ndarray  #: (N+1, m) desired task coordinates
    ee_position: np.ndarray  #: (N+1, 3)
    clearance: np.ndarray  #: (N+1, P) per pair, model units
    witness: np.ndarray  #: (N+1, P, 3) collidable points x_k
    center: np.ndarray  #: (N+1, P, 3) obstacle centres c(t)
    min_singular_value: np.ndarray  #: (N+1,) of J_e
    costate: np.ndarray | None  #: (N+1, dim) for costate schemes
    #: columns of x and targets that are positions (None: all); the others are rotation vectors
    position_columns: np.ndarray | None = None
    #: (N+1, 3, 3) desired orientations of a pose task, else None
    rotations: np.ndarray | None = None

    @property
    def tracking_error(self) -> np.ndarray:
        """|x_des[k] - x_e(q[k])| per path point over the position rows, model units."""
        cols = slice(None) if self.position_columns is None else self.position_columns
        return np.linalg.norm(self.targets[:, cols] - self.x[:, cols], axis=1)

    @property
    def orientation_error(self) -> np.ndarray | None:
        """|log3(R_des[k] R(q[k])^T)| per path point, rad; None without orientation rows."""
        if self.rotations is None:
            return None
        rot = np.setdiff1d(np.arange(self.x.shape[1]), self.position_columns)
        return np.array([np.linalg.norm(pin.log3(R_des @ pin.exp3(r).T))
                         for R_des, r in zip(self.rotations, self.x[:, rot])])

    @property
    def steps(self) -> int:
        return len(self.times) - 1


@dataclass(frozen=True, eq=False)
class Sensitivity:
    """d q(t1) / d lambda0 and d lambda(t1) / d lambda0 of one rollout."""

    q: np.ndarray  #: (nv, dim)
    costate: np.ndarray  #: (dim, dim)


@dataclass(frozen=True, eq=False)
class RolloutResult:
    """A rollout's trajectory, its evaluation at the last path point, and its sensitivities."""

    trajectory: Trajectory
    final_state: StepState
    sensitivity: Sensitivity | None = None


class _Evaluator:
    """Evaluates the kinematics (and, on request, their derivatives) at a configuration."""

    def __init__(self, problem, *, derivatives: bool) -> None:
        self.problem = problem
        self.robot = problem.robot
        self.kinematics = KinematicDerivatives(problem.robot.model) if derivatives else None

    def __call__(self, k, t, dt, q, target, rotation=None, *, updated: bool = False) -> StepState:
        """The state at q; ``updated``: the robot data are already at q (skip the update)."""
        problem, robot = self.problem, self.robot
        if not updated:
            robot.update(q)
        x = robot.task_position()
        snapshot = problem.proximity.compute(t)
        J = robot.task_jacobian()
        inverse = pseudo_inverse(J, singular_threshold=problem.singular_threshold,
                                 max_damping=problem.max_damping)
        derivatives = self._derivatives(J, inverse, snapshot, t) if self.kinematics else None
        error = robot.task_error(target, rotation)
        return StepState(k, t, dt, q, x, target, error, J, inverse, snapshot, derivatives)

    def task_error(self, q, target, rotation=None) -> np.ndarray:
        """The task error to ``target`` alone (the robot data are then at q)."""
        self.robot.update(q)
        return self.robot.task_error(target, rotation)

    def task_only(self, q):
        """J_e and its pseudo-inverse (no proximity) at the q of the last ``task_error``,
        for the projection onto the path; and dJ_e+/dq with derivatives on."""
        robot = self.robot
        J = robot.task_jacobian()
        inverse = pseudo_inverse(J, singular_threshold=self.problem.singular_threshold,
                                 max_damping=self.problem.max_damping)
        dpinv = None
        if self.kinematics is not None:
            dpinv, _ = pseudo_inverse_derivatives(J, self._task_jacobian_derivative(), inverse)
        return J, inverse, dpinv

    def _task_jacobian_derivative(self) -> np.ndarray:
        robot, kin = self.robot, self.kinematics
        S = robot.data.J
        self._S, self._dS = S, kin.twist_derivatives(S)
        joint = robot.model.frames[robot.ee_frame_id].parentJoint
        p = robot.data.oMf[robot.ee_frame_id].translation.reshape(1, 3)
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
        pairs = pair_derivatives(self.problem.proximity, snapshot, self.kinematics, self._S,
                                 self._dS, t)
        return StepDerivatives(dJ, dpinv, dN, pairs)


def rollout(problem, scheme, *, costate0: np.ndarray | None = None,
            sensitivities: bool = False) -> RolloutResult:
    """Run ``scheme.step`` along ``problem.path`` from ``problem.q0`` with the scheme's
    integrator; record the trajectory (and propagate the sensitivities to lambda0)."""
    robot, path = problem.robot, problem.path
    targets, dt, rotations = path.targets, path.dt, path.rotations
    n_points = len(targets)
    P = problem.proximity.size
    integrator = getattr(scheme, "integrator", "thesis")
    substeps = int(getattr(scheme, "substeps", 1)) if integrator == "exact" else 1
    tolerance = 1e-12 * problem.reach
    evaluate = _Evaluator(problem, derivatives=sensitivities)

    q = problem.q0.copy()
    costate = None if costate0 is None else np.array(costate0, dtype=float)
    if sensitivities:
        Sq = np.zeros((robot.nv, costate.size))
        Sl = np.eye(costate.size)

    rec_q = np.empty((n_points, robot.nq))
    rec_x = np.empty((n_points, targets.shape[1]))
    rec_ee = np.empty((n_points, 3))
    rec_clear = np.empty((n_points, P))
    rec_wit = np.empty((n_points, P, 3))
    rec_center = np.empty((n_points, P, 3))
    rec_smin = np.empty(n_points)
    rec_cost = None if costate is None else np.empty((n_points, costate.size))

    h = dt / substeps

    def rotation(k: int, fraction: float = 0.0):
        """The desired orientation at path point k + fraction (None without one)."""
        if rotations is None:
            return None
        if fraction == 0.0:
            return rotations[k]
        return rotations[k] @ pin.exp3(fraction * pin.log3(rotations[k].T @ rotations[k + 1]))

    state = evaluate(0, 0.0, h, q, targets[min(1, n_points - 1)], rotation(min(1, n_points - 1)))
    ee_placement = robot.data.oMf[robot.ee_frame_id]  # a view: updated in place with the data
    for k in range(n_points):
        rec_q[k] = q
        rec_x[k] = state.x
        rec_ee[k] = ee_placement.translation  # the robot data are at q: the state was just evaluated
        rec_clear[k] = state.proximity.clearance
        rec_wit[k] = state.proximity.witness
        rec_center[k] = state.proximity.center
        rec_smin[k] = state.inverse.min_singular_value
        if rec_cost is not None:
            rec_cost[k] = costate
        if k == n_points - 1:
            break
        start, end = targets[k], targets[k + 1]
        for s in range(substeps):
            if s > 0:
                fraction = (s + 1) / substeps
                target = start + fraction * (end - start)
                state = evaluate(k, (k + s / substeps) * dt, h, q, target, rotation(k, fraction))
            elif substeps > 1:
                target = start + (end - start) / substeps
                error = robot.task_error(target, rotation(k, 1.0 / substeps))  # data still at q
                state = StepState(k, state.t, h, q, state.x, target, error, state.jacobian,
                                  state.inverse, state.proximity, state.derivatives)
            dq, nxt = scheme.step(state, costate)
            if sensitivities:
                Fqq, Fql, Flq = scheme.step_jacobian(state, costate)
                Sq, Sl = Fqq @ Sq + Fql @ Sl, Flq @ Sq + Sl
            q = q + dq
            costate = nxt
        updated = False  # whether the robot data are at q
        if integrator == "exact":
            for _ in range(MAX_PROJECTION_ITERATIONS):
                error = evaluate.task_error(q, end, rotation(k + 1))
                if math.sqrt(error.dot(error)) <= tolerance:  # |error|, as np.linalg.norm
                    updated = True
                    break
                J, inverse, dpinv = evaluate.task_only(q)
                if sensitivities:
                    Fqq = np.eye(robot.nv) + (dpinv @ error).T + inverse.pinv @ robot.task_error_jacobian(error, J)
                    Sq = Fqq @ Sq
                q = q + inverse.pinv @ error
        if not np.isfinite(q).all():
            raise SolveError(f"the joint values became non-finite on the way to path point {k + 1}",
                             exit_code=ExitCode.PATH_NOT_FOLLOWED)
        following = min(k + 2, n_points - 1)
        state = evaluate(k + 1, (k + 1) * dt, h, q, targets[following], rotation(following),
                         updated=updated)
    trajectory = Trajectory(path.times, rec_q, rec_x, targets.copy(), rec_ee, rec_clear, rec_wit,
                            rec_center, rec_smin, rec_cost, robot.position_columns, rotations)
    return RolloutResult(trajectory, state, Sensitivity(Sq, Sl) if sensitivities else None)
