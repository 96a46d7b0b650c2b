"""The rollout: integrate q along the path with a scheme's step, and record a Trajectory.

At each path point k = 0..N the loop evaluates the kinematics at q[k] (x_e, J_e and its
pseudo-inverse, the collidable points), records them, and asks the scheme's step for the joint
displacement to the next point and, for costate schemes, the next costate:

    q[k+1] = q[k] + dq_k,    (dq_k, lambda[k+1]) = step(state_k, lambda[k]).

The loop is shared by every scheme so that they are compared on the same footing.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .linalg import PseudoInverse, pseudo_inverse
from .proximity import ProximitySnapshot

__all__ = ["StepState", "Trajectory", "rollout", "StepFunction"]


@dataclass(frozen=True, eq=False)
class StepState:
    """What a scheme's step sees at path point k (all world coordinates, model units)."""

    k: int
    t: float  #: s
    dt: float  #: s, to the next path point
    q: np.ndarray  #: rad (or m for prismatic joints)
    x: np.ndarray  #: task coordinates x_e(q)
    target: np.ndarray  #: x_des[k + 1], the next path point
    #: x_des[k + 1] - x_e(q[k]), the task error to close in this step; for a pose task its
    #: orientation rows are the world rotation vector log3(R_des[k + 1] R(q[k])^T), rad
    error: np.ndarray
    jacobian: np.ndarray  #: J_e, m x nv
    inverse: PseudoInverse  #: J_e+, null-space projector, s_min
    proximity: ProximitySnapshot


#: step(state, costate) -> (dq, next costate or None)
StepFunction = Callable[[StepState, "np.ndarray | None"], "tuple[np.ndarray, np.ndarray | None]"]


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


def rollout(problem, step: StepFunction, *, costate0: np.ndarray | None = None) -> Trajectory:
    """Run ``step`` along ``problem.path`` from ``problem.q0`` and record the trajectory."""
    robot, proximity, path = problem.robot, problem.proximity, problem.path
    targets, dt, rotations = path.targets, path.dt, path.rotations
    n_points = len(targets)
    P = proximity.size
    q = problem.q0.copy()
    costate = None if costate0 is None else np.array(costate0, dtype=float)

    rec_q = np.empty((n_points, robot.nq))
    rec_x = np.empty((n_points, targets.shape[1]))
    rec_ee = np.empty((n_points, 3))
    rec_clear = np.empty((n_points, P))
    rec_wit = np.empty((n_points, P, 3))
    rec_center = np.empty((n_points, P, 3))
    rec_smin = np.empty(n_points)
    rec_cost = None if costate is None else np.empty((n_points, costate.size))

    for k in range(n_points):
        t = k * dt
        robot.update(q)
        x = robot.task_position()
        snapshot = proximity.compute(t)
        J = robot.task_jacobian()
        inverse = pseudo_inverse(J, singular_threshold=problem.singular_threshold,
                                 max_damping=problem.max_damping)
        rec_q[k] = q
        rec_x[k] = x
        rec_ee[k] = robot.ee_position()
        rec_clear[k] = snapshot.clearance
        rec_wit[k] = snapshot.witness
        rec_center[k] = snapshot.center
        rec_smin[k] = inverse.min_singular_value
        if rec_cost is not None:
            rec_cost[k] = costate
        if k == n_points - 1:
            break
        error = robot.task_error(targets[k + 1], None if rotations is None else rotations[k + 1])
        state = StepState(k, t, dt, q, x, targets[k + 1], error, J, inverse, snapshot)
        dq, costate = step(state, costate)
        q = q + dq
    return Trajectory(path.times, rec_q, rec_x, targets.copy(), rec_ee, rec_clear, rec_wit,
                      rec_center, rec_smin, rec_cost, robot.position_columns, rotations)
