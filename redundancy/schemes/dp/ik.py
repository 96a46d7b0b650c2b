"""The inverse kinematics of the dp oracle's continuation (redundancy.schemes.dp.oracle): on
path point k, the configuration with one joint held at a grid value that puts the end-effector
on the path, by damped Newton on the task error (position error and world rotation vector
``log3(R_des R^T)``, the LOCAL_WORLD_ALIGNED frame Jacobian, the exact ``Jlog3`` correction).

A batch of seeds is iterated together (one Pinocchio call per row, the linear algebra stacked):
a layer's nodes are seeded from the previous path point's, so the continuation's solves come in
batches of hundreds; one solve at a time, numpy's per-call overhead on 6 x 6 systems would cost
more than the kinematics.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["HeldJointIK"]


class HeldJointIK:
    """The task error of a problem's path points and its batched Newton solve with one joint
    held (its own pinocchio Data)."""

    def __init__(self, problem) -> None:
        robot = problem.robot
        self.model = robot.model
        self.data = self.model.createData()
        self.frame = robot.ee_frame_id
        rows = np.asarray(robot.task_rows)
        self.pos_rows = rows[rows < 3]
        self.pose = bool(np.any(rows >= 3))
        self.rows = rows
        targets = problem.path.targets
        self.positions = targets[:, : len(self.pos_rows)]
        self.rotations = problem.path.rotations
        self.scale = max(problem.reach, 1e-12)
        self._limits: dict[float, np.ndarray] = {}
        nv = self.model.nv
        self._free = [np.array([i for i in range(nv) if i != j]) for j in range(nv)]
        self._eye = np.eye(nv - 1)

    def errors(self, qs: np.ndarray, k: int, *, jacobian: bool = False):
        """(e, de/dq) at each row of ``qs`` (B, nv): e = x_des - x on the position rows,
        log3(R_des R^T) on the rotation rows, (B, m); de/dq (B, m, nv) or None."""
        model, data, frame = self.model, self.data, self.frame
        B, n = len(qs), len(self.pos_rows)
        positions = np.empty((B, 3))
        rotation_error = np.empty((B, 3))
        J = np.empty((B, 6, model.nv))
        Jlog = np.empty((B, 3, 3))
        R_des = self.rotations[k] if self.pose else None
        for b, q in enumerate(qs):
            J[b] = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
            M = data.oMf[frame]
            positions[b] = M.translation
            if self.pose:
                R = R_des @ M.rotation.T
                rotation_error[b] = pin.log3(R)
                if jacobian:
                    Jlog[b] = pin.Jlog3(R)
        e = self.positions[k] - positions[:, self.pos_rows]
        if self.pose:
            e = np.concatenate([e, rotation_error], axis=1)
        if not jacobian:
            return e, None
        D = -J[:, self.rows]
        if self.pose:
            D[:, n:] = -Jlog @ J[:, 3:]
        return e, D

    def converged(self, e: np.ndarray, tol: float) -> np.ndarray:
        """Per row of e (B, m): |position error| <= tol reach and |rotation error| <= tol (rad)."""
        limit = self._limits.get(tol)
        if limit is None:
            n = len(self.pos_rows)
            limit = self._limits[tol] = np.r_[np.full(n, tol * self.scale), np.full(e.shape[1] - n, tol)]
        return (np.abs(e) <= limit).all(axis=1)

    def newton(
        self,
        seeds: np.ndarray,
        k: int,
        joint: int,
        values: np.ndarray,
        *,
        tol: float = 1e-10,
        iterations: int = 40,
        max_step: float = 0.3,
    ) -> np.ndarray:
        """Per row b, the configuration with q[joint] = values[b] on path point k nearest (by
        damped Newton) to seeds[b]: (B, nv), NaN rows where it does not converge. Each row's
        step: ``dq_free = -(A^T A + mu I)^-1 A^T e``, A = de/dq_free, mu = 1e-12 + 1e-3 |e|^2,
        clipped to ``max_step`` (rad, max norm); the rows are iterated together, each until its
        own error is within ``tol``."""
        q = np.array(seeds, dtype=float).reshape(-1, self.model.nv)
        q[:, joint] = values
        free, eye = self._free[joint], self._eye
        solved = np.full_like(q, np.nan)
        live = np.arange(len(q))
        for iteration in range(iterations + 1):
            e, D = self.errors(q[live], k, jacobian=iteration < iterations)
            done = self.converged(e, tol)
            solved[live[done]] = q[live[done]]
            live, e = live[~done], e[~done]
            if iteration == iterations or not len(live):
                break
            A = D[~done][:, :, free]
            mu = 1e-12 + 1e-3 * np.einsum("bi,bi->b", e, e)
            AtA = np.einsum("bij,bik->bjk", A, A) + mu[:, None, None] * eye
            dx = np.linalg.solve(AtA, -np.einsum("bij,bi->bj", A, e)[..., None])[..., 0]
            big = np.abs(dx).max(axis=1)
            finite = np.isfinite(big)
            live, dx, big = live[finite], dx[finite], big[finite]
            q[live[:, None], free] += dx * np.where(big > max_step, max_step / big, 1.0)[:, None]
        return solved

    def best_conditioned_joint(self, q0: np.ndarray) -> int:
        """The joint whose Jacobian column, removed, leaves the m x m task Jacobian at q0 (path
        point 0) best conditioned: dp's default parameter joint."""
        D = self.errors(q0[None, :], 0, jacobian=True)[1][0]
        return int(np.argmin([np.linalg.cond(np.delete(D, j, axis=1)) for j in range(D.shape[1])]))
