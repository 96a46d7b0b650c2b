"""The thesis' global scheme: a null-space motion driven by a costate found by shooting."""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from ..results import Result
from ..rollout import StepState, rollout
from ..shooting import RolloutOutcome, shoot
from .base import Progress, Scheme

__all__ = ["GlobalCostate"]


class GlobalCostate(Scheme):
    """Khadem's global obstacle-avoidance scheme, one costate block per collidable pair j.

    Joint velocity, eq. (32):  ``qdot = J_e+ xdot_e + (I - J_e+ J_e) R1^-1 sum_j J_kj^T lambda_j``
    Costate, eq. (26):         ``lambda_j' = -Q1 (x_kj - c_j)``,  with ``lambda(t1) = 0`` (eq. 23)

    discretised as the thesis' program does (appendix C), per path step k:

        dq_k          = J_e+ (x_des[k+1] - x_e(q_k)) + dt (I - J_e+ J_e) R1^-1 sum_j J_kj^T lambda_j[k]
        lambda_j[k+1] = lambda_j[k] - dt Q1 (x_kj(q_k) - c_j)

    and lambda(t0) is found by :func:`redundancy.shooting.shoot`. ``Q`` has one entry per row of
    x_k (the task's position rows), ``R`` one per joint. The rollout also returns, for shooting
    method ``thesis``, ``A_k = J_k R1^-1 J_k^T`` (eqs. 66-68) with the pairs' J_k stacked.
    """

    name = "global-costate"

    def __init__(self, *, Q: Sequence[float], R: Sequence[float], method: str = "newton",
                 tol: float = 1e-10, max_iterations: int = 50, fd_step: float = 1e-6,
                 lambda0: Sequence[float] | None = None) -> None:
        self.Q = np.asarray(Q, dtype=float)
        self.R_inv = 1.0 / np.asarray(R, dtype=float)
        self.method, self.tol, self.max_iterations, self.fd_step = method, tol, max_iterations, fd_step
        self.lambda0 = None if lambda0 is None else np.asarray(lambda0, dtype=float)

    def settings(self) -> dict:
        return {"Q": self.Q.tolist(), "R": (1.0 / self.R_inv).tolist(), "method": self.method,
                "tol": self.tol, "max_iterations": self.max_iterations}

    def costate_size(self, problem) -> int:
        return problem.proximity.size * len(problem.robot.point_rows)

    def solve(self, problem, *, progress: Progress | None = None) -> Result:
        start = time.perf_counter()
        rows = problem.robot.point_rows
        p = len(rows)
        Q, R_inv = self.Q, self.R_inv

        def run(lambda0: np.ndarray) -> RolloutOutcome:
            hessians = []

            def step(state: StepState, costate: np.ndarray):
                prox = state.proximity
                Jk = prox.jacobian[:, rows, :].reshape(-1, state.q.size)  # (P p) x nv
                lam = costate.reshape(-1, p)
                push = R_inv * (Jk.T @ costate)
                dq = state.inverse.pinv @ state.error \
                    + state.dt * (state.inverse.null_projector @ push)
                nxt = lam - state.dt * Q * (prox.witness[:, rows] - prox.center[:, rows])
                hessians.append((Jk * R_inv) @ Jk.T)
                return dq, nxt.reshape(-1)

            trajectory = rollout(problem, step, costate0=lambda0)
            return RolloutOutcome(trajectory.costate[-1], np.array(hessians), problem.path.dt,
                                  trajectory)

        size = self.costate_size(problem)
        guess = np.zeros(size) if self.lambda0 is None else self.lambda0
        report = shoot(run, guess, method=self.method, tol=self.tol,
                       max_iterations=self.max_iterations, fd_step=self.fd_step, progress=progress)
        return Result(self.name, problem, report.outcome.payload, converged=report.converged,
                      shooting=report, wall_time_s=time.perf_counter() - start,
                      settings=self.settings())
