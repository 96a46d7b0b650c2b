"""The rollout: integrate q along the path with a scheme's step, and record a Trajectory.

At each path point k = 0..N the loop evaluates the kinematics at q[k] (x_e, J_e and its
pseudo-inverse, the collidable points: :mod:`redundancy.solver.evaluate`), records them, and
moves to the next point with the step of the scheme's dynamics, which returns the joint
displacement and, for costate schemes, the next costate:

    (dq, lambda') = dynamics.step(state, lambda),    q <- q + dq.

Integrators (:data:`redundancy.settings.INTEGRATORS`):

``one-step``  one step per segment towards x_des[k+1], as the thesis' program (appendix C):
              the closed loop lags the path by up to 0.1 on the thesis' cases.
``exact``     ``substeps`` steps per segment towards the points of the segment (linear
              interpolation), then Newton on the task, ``q <- q + J_e+ (x_des[k+1] - x_e(q))``,
              until |x_des[k+1] - x_e(q)| <= TOLERANCES.projection x reach: the end-effector is
              on the path at every path point. The correction lies in the row space of J_e, so
              it leaves the null-space motion alone (to first order).

With ``sensitivities=True`` the rollout also propagates the variational equations of this
discrete system, S_q = dq/dlambda0 and S_l = dlambda/dlambda0 (S_q = 0, S_l = I at t0), with
each step's Jacobian from the dynamics (``step_jacobian``; where a step's bound comes from the
previous step, an acceleration limit, also through d(previous dq)/dlambda0) and the derivatives of
:mod:`redundancy.kinematics.derivatives`; with a list ``projections`` as well, each segment's
projection Jacobian d q(after) / d q(before) is appended to it (None where no Newton step was
taken, and with one-step), for the adjoint sweep of :mod:`redundancy.solver.adjoint`.

With ``beyond`` (model units: the clearance at and above which the dynamics leave a pair alone,
a local scheme's influence distance) a step takes witness points and Jacobians only of the pairs
nearer than both that and the smallest clearance recorded so far (Proximity.compute; the others'
witness points are NaN), and a costly pair (redundancy.model.distance_queries) whose broad-phase
lower bound exceeds both records that bound: the motion and the trajectory's minimum clearance
are those of every pair queried in full.

With ``scale_column=True`` the sensitivities get one more column, d/d(log s) of the costate
schemes' weights Q = s Q0: the costate step lambda' = lambda + h s Q0 l_x depends on log s as
d lambda'/d log s = lambda' - lambda at fixed (q, lambda), which forces the column; with a list
``along`` each path point appends (S_q, d clearance/dq per pair) there, for d(min clearance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import NonFiniteRollout
from ..kinematics.state import KinematicState
from ..model.proximity import clearance_gradients
from ..tolerances import TOLERANCES
from .evaluate import Evaluator, StepState

__all__ = ["Trajectory", "Sensitivity", "RolloutResult", "rollout", "replay", "replay_clearances", "states_along"]


@dataclass(eq=False)
class Trajectory:
    """Everything recorded at the N + 1 path points of one rollout."""

    times: np.ndarray  #: (N+1,) s
    q: np.ndarray  #: (N+1, nq)
    x: np.ndarray  #: (N+1, m) task coordinates reached
    targets: np.ndarray  #: (N+1, m) desired task coordinates
    ee_position: np.ndarray  #: (N+1, 3)
    #: (N+1, P) per pair, model units (a costly pair a local scheme had no use for: a lower bound)
    clearance: np.ndarray
    witness: np.ndarray  #: (N+1, P, 3) collidable points x_k (NaN where a local scheme took none)
    center: np.ndarray  #: (N+1, P, 3) obstacle centres c(t)
    min_singular_value: np.ndarray  #: (N+1,) of J_e
    costate: np.ndarray | None  #: (N+1, dim) for costate schemes
    #: columns of x and targets that are positions (None: all); the others are rotation vectors
    position_columns: np.ndarray | None = None
    #: (N+1, 3, 3) desired orientations of a pose task, else None
    rotations: np.ndarray | None = None
    #: (P,) what each pair's clearance counts for against a scheme's clearance target: 0 for a
    #: link-obstacle pair, the target for a self pair (held above 0 only, as the verdict asks)
    clearance_offset: np.ndarray | None = None

    @property
    def target_clearance(self) -> np.ndarray:
        """(N+1, P) the clearance as a clearance target counts it (``clearance_offset`` added)."""
        return self.clearance if self.clearance_offset is None else self.clearance + self.clearance_offset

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
        return np.array(
            [np.linalg.norm(pin.log3(R_des @ pin.exp3(r).T)) for R_des, r in zip(self.rotations, self.x[:, rot])]
        )

    @property
    def steps(self) -> int:
        return len(self.times) - 1


@dataclass(frozen=True, eq=False)
class Sensitivity:
    """d q(t1) / d lambda0 and d lambda(t1) / d lambda0 of one rollout (and d / d log s of the
    weights as a last column, with ``scale_column``)."""

    q: np.ndarray  #: (nv, dim[+1])
    costate: np.ndarray  #: (dim, dim[+1])


@dataclass(frozen=True, eq=False)
class RolloutResult:
    """A rollout's trajectory, its evaluation at the last path point, and its sensitivities."""

    trajectory: Trajectory
    final_state: StepState
    sensitivity: Sensitivity | None = None


class _Recorder:
    """The arrays of a Trajectory, filled one path point at a time."""

    def __init__(self, problem, costate_size: int | None) -> None:
        n, P = len(problem.path.targets), problem.proximity.size
        self.q = np.empty((n, problem.robot.nq))
        self.x = np.empty((n, problem.path.targets.shape[1]))
        self.ee = np.empty((n, 3))
        self.clearance = np.empty((n, P))
        self.witness = np.empty((n, P, 3))
        self.center = np.empty((n, P, 3))
        self.s_min = np.empty(n)
        self.costate = None if costate_size is None else np.empty((n, costate_size))
        #: Trajectory.clearance_offset: what each pair's clearance counts for against a clearance target
        self.offset = _clearance_offset(problem)
        self._closest = self._counted = np.inf  # the least clearance recorded so far, raw and so counted

    def record(self, k: int, state: StepState, ee_position: np.ndarray, costate) -> None:
        self.q[k] = state.q
        self.x[k] = state.x
        self.ee[k] = ee_position
        self.clearance[k] = state.proximity.clearance
        self.witness[k] = state.proximity.witness
        self.center[k] = state.proximity.center
        self.s_min[k] = state.inverse.min_singular_value
        if self.costate is not None:
            self.costate[k] = costate

    def trajectory(self, problem) -> Trajectory:
        path = problem.path
        return Trajectory(
            path.times,
            self.q,
            self.x,
            path.targets.copy(),
            self.ee,
            self.clearance,
            self.witness,
            self.center,
            self.s_min,
            self.costate,
            problem.robot.position_columns,
            path.rotations,
            self.offset,
        )

    def needed(self, k: int, beyond: float | None) -> float | np.ndarray | None:
        """The clearance below which every pair must be exact after path point k, given that the
        dynamics leave pairs alone from ``beyond`` on (None: at no clearance): the trajectory's
        minimum clearance, raw and as a clearance target counts it, stays that of the pairs
        queried (None: every pair is)."""
        row = self.clearance[k]
        if beyond is None or not row.size:
            return None
        self._closest = min(self._closest, float(row.min()))
        needed = max(beyond, self._closest)
        if self.offset is None:
            return needed
        self._counted = min(self._counted, float((row + self.offset).min()))
        return np.maximum(needed, self._counted - self.offset)


def _clearance_offset(problem) -> np.ndarray | None:
    """Trajectory.clearance_offset of ``problem``: the clearance target on the self pairs, or None."""
    proximity, target = problem.proximity, problem.settings.clearance_target
    if target is not None and proximity.self_mask.any():
        return np.where(proximity.self_mask, float(target), 0.0)
    return None


def _orientations(rotations):
    """rotation(k, fraction): the desired orientation at path point k + fraction (None
    without one), interpolated on SO(3)."""

    def rotation(k: int, fraction: float = 0.0):
        if rotations is None:
            return None
        if fraction == 0.0:
            return rotations[k]
        return rotations[k] @ pin.exp3(fraction * pin.log3(rotations[k].T @ rotations[k + 1]))

    return rotation


def rollout(
    problem,
    dynamics,
    *,
    integrator: str,
    substeps: int = 1,
    costate0: np.ndarray | None = None,
    sensitivities: bool = False,
    projections: list | None = None,
    scale_column: bool = False,
    along: list | None = None,
    beyond: float | None = None,
) -> RolloutResult:
    """Run ``dynamics.step`` along ``problem.path`` from ``problem.q0`` with ``integrator``
    (``substeps`` steps per segment with ``exact``); record the trajectory (and propagate the
    sensitivities to lambda0, with ``dynamics.step_jacobian``; ``scale_column``, ``along`` and
    ``beyond``: see the module docstring). Overflow on a wild lambda0 is not printed: non-finite
    joint values raise NonFiniteRollout, non-finite sensitivities make the shooting's update not finite."""
    if beyond is not None and sensitivities:
        raise ValueError("beyond leaves pairs unqueried, and the sensitivities need every pair's derivatives")
    with np.errstate(over="ignore", invalid="ignore"):
        return _rollout(
            problem, dynamics, integrator, substeps, costate0, sensitivities, projections, scale_column, along, beyond
        )


def _rollout(  # long: the rollout's one loop over the path points and substeps: the hot path, kept inline
    problem, dynamics, integrator, substeps, costate0, sensitivities, projections, scale_column, along, beyond
) -> RolloutResult:
    targets, dt = problem.path.targets, problem.path.dt
    n_points = len(targets)
    substeps = substeps if integrator == "exact" else 1
    evaluate = Evaluator(problem, derivatives=sensitivities)
    rotation = _orientations(problem.path.rotations)
    q = problem.q0.copy()
    costate = None if costate0 is None else np.array(costate0, dtype=float)
    S = None
    if sensitivities:
        columns = costate.size + (1 if scale_column else 0)
        S = (np.zeros((problem.robot.nv, columns)), np.eye(costate.size, columns))
        S_step = np.zeros((problem.robot.nv, columns))  # d(the previous step's dq)/d lambda0
    recorder = _Recorder(problem, None if costate is None else costate.size)
    h = dt / substeps

    needed = None  # the clearance beyond which no pair is wanted exactly (None: every pair is)
    state = evaluate(0, 0.0, h, q, targets[min(1, n_points - 1)], rotation(min(1, n_points - 1)))
    dq = None  # the previous step's displacement, for the schemes' acceleration bounds
    ee_position = evaluate.state.ee_placement.translation  # a view: updated with the state
    for k in range(n_points):
        recorder.record(k, state, ee_position, costate)  # the kinematic state is at q
        needed = recorder.needed(k, beyond)
        if along is not None and S is not None:
            along.append((S[0].copy(), clearance_gradients(state.proximity)))
        if k == n_points - 1:
            break
        start, end = targets[k], targets[k + 1]
        for s in range(substeps):
            if s > 0:
                fraction = (s + 1) / substeps
                target = start + fraction * (end - start)
                state = evaluate(
                    k, (k + s / substeps) * dt, h, q, target, rotation(k, fraction), previous=dq, beyond=needed
                )
            elif substeps > 1:
                target = start + (end - start) / substeps
                error = evaluate.state.task_error(target, rotation(k, 1.0 / substeps))  # still at q
                state = StepState(
                    k,
                    state.t,
                    h,
                    q,
                    state.x,
                    target,
                    error,
                    state.jacobian,
                    state.inverse,
                    state.proximity,
                    state.derivatives,
                    dq,
                )
            dq, nxt = dynamics.step(state, costate)
            if S is not None:
                Fqq, Fql, Flq, *previous = dynamics.step_jacobian(state, costate)
                S_q = Fqq @ S[0] + Fql @ S[1]
                if previous and previous[0] is not None:  # the step's bound from the one before
                    S_q = S_q + previous[0] @ S_step
                S_step = S_q - S[0]  # d(this step's dq)/d lambda0
                S = (S_q, Flq @ S[0] + S[1])
                if scale_column:
                    S[1][:, -1] += nxt - costate
            q = q + dq
            if not math.isfinite(q.dot(q)):  # not finite, or past any sensible joint value
                raise NonFiniteRollout(f"the joint values became non-finite on the way to path point {k + 1}")
            costate = nxt
        updated = False  # whether the kinematic state is at q
        if integrator == "exact":
            q, S, updated = _project(evaluate, q, end, rotation(k + 1), S, problem.reach, projections)
        elif projections is not None:
            projections.append(None)
        if not np.isfinite(q).all():
            raise NonFiniteRollout(f"the joint values became non-finite on the way to path point {k + 1}")
        following = min(k + 2, n_points - 1)
        state = evaluate(
            k + 1,
            (k + 1) * dt,
            h,
            q,
            targets[following],
            rotation(following),
            updated=updated,
            previous=dq,
            beyond=needed,
        )
    sensitivity = Sensitivity(*S) if S is not None else None
    return RolloutResult(recorder.trajectory(problem), state, sensitivity)


def _project(evaluate: Evaluator, q, target, rotation, S, reach: float, projections: list | None = None):
    """Newton onto the path point, ``q <- q + J_e+ error`` until |error| <= the projection
    tolerance (at most TOLERANCES.projection_iterations); (q, S, whether the kinematic state is
    at q). The sensitivities S = (S_q, S_l) move with the step's Jacobian (and, with a list
    ``projections``, the product of the steps' Jacobians is appended to it)."""
    tolerance = TOLERANCES.projection * reach
    product = None
    for _ in range(TOLERANCES.projection_iterations):
        error = evaluate.task_error(q, target, rotation)
        if math.sqrt(error.dot(error)) <= tolerance:  # |error|, as np.linalg.norm
            break
        J, inverse, dpinv = evaluate.task_only()
        if S is not None:
            Fqq = np.eye(len(q)) + (dpinv @ error).T + inverse.pinv @ evaluate.error_jacobian(error, J)
            S = (Fqq @ S[0], S[1])
            if projections is not None:
                product = Fqq if product is None else Fqq @ product
        q = q + inverse.pinv @ error
    else:
        error = None
    if projections is not None:
        projections.append(product)
    return q, S, error is not None


def states_along(problem, qs: np.ndarray, evaluate: Evaluator | None = None):
    """The StepState at each of given configurations ``qs`` ((N+1) x nq, one per path point, its
    target that point's), in order (``evaluate``'s kinematic state is at each q as it is yielded)."""
    evaluate = evaluate or Evaluator(problem, derivatives=False)
    rotation, dt = _orientations(problem.path.rotations), problem.path.dt
    for k, q in enumerate(np.asarray(qs, dtype=float)):
        yield evaluate(k, k * dt, dt, q, problem.path.targets[k], rotation(k))


def replay(problem, qs: np.ndarray) -> Trajectory:
    """The Trajectory of given configurations ``qs`` ((N+1) x nq, one per path point), recorded
    as a rollout records its own: for schemes that find the motion otherwise (``dp``)."""
    evaluate = Evaluator(problem, derivatives=False)
    recorder = _Recorder(problem, None)
    ee_position = evaluate.state.ee_placement.translation
    for state in states_along(problem, qs, evaluate):
        recorder.record(state.k, state, ee_position, None)
    return recorder.trajectory(problem)


def replay_clearances(
    problem, qs: np.ndarray, *, beyond: float | np.ndarray | None = None, groups: np.ndarray | None = None
) -> Trajectory:
    """The Trajectory of ``qs`` ((N+1) x nq) as :func:`replay` records it, for a check of its
    tracking and clearances alone: the task coordinates and every pair's clearance
    (Proximity.clearances with ``beyond`` and ``groups``), no witness points, centres or
    singular values of J_e (NaN)."""
    qs = np.asarray(qs, dtype=float)
    path, proximity = problem.path, problem.proximity
    state = KinematicState(problem.robot)
    n = len(qs)
    x, ee, clearance = np.empty((n, path.targets.shape[1])), np.empty((n, 3)), np.empty((n, proximity.size))
    for k, q in enumerate(qs):
        state.update(q)
        x[k], ee[k] = state.task_position(), state.ee_placement.translation
        clearance[k] = proximity.clearances(state, k * path.dt, beyond=beyond, groups=groups)
    unknown = np.full((n, proximity.size, 3), np.nan)
    return Trajectory(
        path.times,
        qs.copy(),
        x,
        path.targets.copy(),
        ee,
        clearance,
        unknown,
        unknown.copy(),
        np.full(n, np.nan),
        None,
        problem.robot.position_columns,
        path.rotations,
        _clearance_offset(problem),
    )
