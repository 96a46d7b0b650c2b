"""One rollout step of the global scheme at fixed weights, and its Jacobian for the exact
sensitivities (the dynamics :class:`~redundancy.schemes.costate.scheme.GlobalCostate` shoots on)."""

from __future__ import annotations

import dataclasses

import numpy as np

from ...kinematics.state import task_error_jacobian
from ...solver.costs import CostModel
from ...solver.evaluate import StepState

__all__ = ["CostateDynamics"]


@dataclasses.dataclass(eq=False)
class CostateDynamics:
    """One rollout's step of the global scheme, at fixed weights ``Q`` (the continuation's
    current scale): eq. (32) and eq. (26) discretised as the thesis' program does::

        dq          = J_e+ (x_target - x_e(q)) + h (I - J_e+ J_e) R1^-1 sum_j J_kj^T lambda_j
        lambda_j'   = lambda_j + h dl/dx_kj

    With ``hessians`` a list, each step appends A_k = J_k R1^-1 J_k^T (eqs. 66-68) for the
    influence-matrix shooting; with ``controls`` a list, each step appends its
    (alpha = R1^-1 J_k^T lambda (eq. 31), N, proximity snapshot), for the scheme's cost
    (redundancy.schemes.costate.motion: l(q_i) from the snapshot, when asked)."""

    robot: object  #: the RobotModel (task rows, for d(task error)/dq)
    Q: np.ndarray  #: diag of Q1 in force, per row of x_k
    R_inv: np.ndarray  #: 1 / diag of R1, per joint
    cost: CostModel
    limits: object | None = None
    hessians: list | None = None
    controls: list | None = None

    def __post_init__(self) -> None:
        self.rows = self.robot.point_rows
        self.rows_whole = bool(np.array_equal(self.rows, np.arange(3)))  # x, y, z: no copy to make

    def stacked_jacobian(self, state: StepState) -> np.ndarray:
        """J_k of every pair's point rows, stacked: (P p) x nv."""
        jacobian = state.proximity.jacobian
        if self.rows_whole:
            return jacobian.reshape(-1, state.q.size)
        return jacobian[:, self.rows, :].reshape(-1, state.q.size)  # (P p) x nv

    def step(self, state: StepState, costate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        Jk = self.stacked_jacobian(state)
        inv = state.inverse
        alpha = self.R_inv * (Jk.T @ costate)
        if self.controls is not None:
            self.controls.append((alpha, inv.null_projector, state.proximity))
        dq = inv.pinv @ state.error + state.dt * (inv.null_projector @ alpha)
        if self.limits is not None:
            dq = self.limits.correct(state.q, dq, inv.null_projector, state.dt, state.previous)
        rate = self.cost.rate(state.proximity, self.rows, self.Q)
        if self.hessians is not None:
            self.hessians.append((Jk * self.R_inv) @ Jk.T)
        return dq, costate + state.dt * rate.reshape(-1)

    def step_jacobian(self, state: StepState, costate: np.ndarray):
        """d(q+, lambda')/d(q, lambda, dq-): (dq+/dq, dq+/dlambda, dlambda'/dq, dq+/d(previous step)
        or None); dlambda'/dlambda = I."""
        Jk, rows = self.stacked_jacobian(state), self.rows
        inv, der, h = state.inverse, state.derivatives, state.dt
        n = state.q.size
        z = self.R_inv * (Jk.T @ costate)
        dJk = der.pairs.jacobian  # (P, n_i, p, n)
        if not self.rows_whole:
            dJk = dJk[:, :, rows, :]
        P, p = dJk.shape[0], dJk.shape[2]
        # dz[i] = R^-1 sum_a dJk[a, i]^T lambda_a (a over the stacked pair rows)
        dz = self.R_inv[None, :] * (costate @ dJk.transpose(0, 2, 1, 3).reshape(P * p, n * n)).reshape(n, n)
        d_error = task_error_jacobian(self.robot, state.error, state.jacobian)
        Fqq = (
            np.eye(n)
            + (der.pinv @ state.error).T
            + inv.pinv @ d_error
            + h * ((der.null_projector @ z).T + inv.null_projector @ dz.T)
        )
        Fql = h * (inv.null_projector @ (self.R_inv[:, None] * Jk.T))
        Fqp = None
        if self.limits is not None:
            dq = inv.pinv @ state.error + h * (inv.null_projector @ z)
            Fqq, Fql, Fqp = self.limits.correction_jacobian(
                state.q, dq, inv.null_projector, der.null_projector, Fqq, Fql, h, state.previous
            )
        Flq = h * self.cost.rate_derivative(state.proximity, der.pairs, rows, self.Q).reshape(-1, n)
        return Fqq, Fql, Flq, Fqp

    def terminal(self, final: StepState, weight: float, size: int):
        """lambda_f = -w dl/dx_k(t1) (eq. A.1-4b with h = w l) and, when derivatives are there,
        d lambda_f / dq (size x nv); (zeros, None) without a terminal weight."""
        if weight == 0.0:
            return np.zeros(size), None
        lam_f = -weight * self.cost.rate(final.proximity, self.rows, self.Q).reshape(-1)
        if final.derivatives is None:
            return lam_f, None
        D = self.cost.rate_derivative(final.proximity, final.derivatives.pairs, self.rows, self.Q)
        return lam_f, -weight * D.reshape(size, -1)
