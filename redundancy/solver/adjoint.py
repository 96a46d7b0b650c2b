"""The discrete cost of a null-space motion and its exact gradient, by an adjoint sweep.

The motion is the rollout's own discretisation (redundancy.solver.rollout) of
``qdot = J_e+ xdot_e + N alpha``: one nv-vector ``alpha_i`` per rollout step i (``substeps``
per segment with the exact integrator, one with one-step), each step

    q_{i+1} = f_i(q_i, alpha_i) = q_i + J_e+(q_i) e_i(q_i) + h N(q_i) alpha_i

(then the joint-limit correction, if any, and at the end of a segment the exact integrator's
Newton projection onto the path point, q <- P_k(q)). Its cost is the thesis' eq. (19) (with
l from redundancy.solver.costs, eq. 19 for ``quadratic``) summed as the costate scheme's Euler
steps integrate it (a left Riemann sum), plus the terminal cost of eq. (A.1-4b):

    J = sum_i h [ l(q_i) + 1/2 alpha_i^T R1 alpha_i ] + w l(q_N)        (:func:`discrete_cost`)

Only ``N alpha`` moves the arm, so a motion's cost is that of its cheapest alphas,
``alpha* = R1^-1 N (N R1^-1 N)^+ N alpha`` per step (:func:`least_cost_control`; for R1 = I
just N alpha): any other part of alpha adds to J and not to the motion, and the optimum has
none. The global costate scheme is one such motion, with ``alpha_i = R1^-1 J_k(q_i)^T lambda_i``
(eq. 31), whose part in the row space of J_e the projection removes: its cost is
:func:`evaluate_cost` of those alphas made cheapest, the same function as the direct scheme's
(eq. 31's own alphas cost more for the same motion: reported beside it). The gradient is the
discrete adjoint (Bryson and Ho 1975, sec. 2.2), backwards from
``p_N = w dl/dq(q_N)``:

    p <- P_k^T p                                         (each projection, last first)
    dJ/dalpha_i = h R1 alpha_i + (dq_{i+1}/dalpha_i)^T p,   p <- h dl/dq(q_i) + (dq_{i+1}/dq_i)^T p

with the step Jacobians of the same analytic derivatives the shooting's sensitivities use
(redundancy.kinematics.derivatives): one rollout with derivatives and one backward sweep of
matrix-vector products, whatever the number of alphas.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics.state import task_error_jacobian
from .costs import CostModel
from .evaluate import StepState
from .rollout import Trajectory, rollout

__all__ = ["NullSpaceDynamics", "CostEvaluation", "discrete_cost", "evaluate_cost", "step_count", "least_cost_control"]


def step_count(problem, *, integrator: str, substeps: int) -> int:
    """Rollout steps along ``problem``'s path: the number of alphas."""
    return problem.path.segments * (substeps if integrator == "exact" else 1)


def least_cost_control(null_projector: np.ndarray, R_inv: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """The alpha of least ``alpha^T R1 alpha`` with the same ``N alpha``:
    ``R1^-1 N (N R1^-1 N)^+ N alpha`` (R_inv the diagonal of R1^-1); N (..., nv, nv) and alpha
    (..., nv) may be stacked, one per step."""
    N, alpha = np.asarray(null_projector, dtype=float), np.asarray(alpha, dtype=float)
    v = N @ alpha[..., None]
    M = N @ (R_inv[:, None] * N)
    return R_inv * (N @ (np.linalg.pinv(M, rcond=1e-10, hermitian=True) @ v))[..., 0]


def discrete_cost(values: np.ndarray, alphas: np.ndarray, R: np.ndarray, h: float, terminal: float = 0.0) -> float:
    """``J = sum_i h [l_i + 1/2 alpha_i^T R1 alpha_i] + terminal`` (values l_i per step,
    alphas (steps x nv), R the diagonal of R1, h the step length in s, terminal = w l(q_N))."""
    values, alphas = np.asarray(values, dtype=float), np.asarray(alphas, dtype=float)
    return float(h * (values.sum() + 0.5 * np.einsum("in,n,in->", alphas, R, alphas)) + terminal)


@dataclass(eq=False)
class NullSpaceDynamics:
    """The rollout's step with given alphas (one per step, in order), recording l(q_i) and,
    when the rollout propagates derivatives, the tape of the adjoint sweep. One per rollout."""

    robot: object
    alphas: np.ndarray  #: (steps, nv)
    Q: np.ndarray
    cost: CostModel
    limits: object | None = None

    def __post_init__(self) -> None:
        self.rows = self.robot.point_rows
        self.index = 0
        self.values: list[float] = []
        self.gradients: list[np.ndarray] = []  #: dl/dq(q_i)
        self.jacobians: list[np.ndarray] = []  #: dq_{i+1}/dq_i
        self.controls: list[np.ndarray] = []  #: dq_{i+1}/dalpha_i

    def _dq(self, state: StepState, alpha: np.ndarray) -> np.ndarray:
        inv = state.inverse
        dq = inv.pinv @ state.error + state.dt * (inv.null_projector @ alpha)
        return dq if self.limits is None else self.limits.correct(state.q, dq, inv.null_projector, state.dt)

    def step(self, state: StepState, costate):
        self.values.append(self.cost.value(state.proximity, self.rows, self.Q))
        alpha = self.alphas[self.index]
        self.index += 1
        return self._dq(state, alpha), costate

    def step_jacobian(self, state: StepState, costate):
        """Records the step's Jacobians; the rollout's own sensitivities are of size 0."""
        alpha = self.alphas[self.index - 1]
        inv, der, h, n = state.inverse, state.derivatives, state.dt, state.q.size
        d_error = task_error_jacobian(self.robot, state.error, state.jacobian)
        Fqq = np.eye(n) + (der.pinv @ state.error).T + inv.pinv @ d_error + h * (der.null_projector @ alpha).T
        Fqa = h * inv.null_projector
        if self.limits is not None:
            dq = inv.pinv @ state.error + h * (inv.null_projector @ alpha)
            Fqq, Fqa, _ = self.limits.correction_jacobian(
                state.q, dq, inv.null_projector, der.null_projector, Fqq, Fqa, state.dt
            )  # its steps keep no bound from the last
        self.jacobians.append(Fqq)
        self.controls.append(Fqa)
        self.gradients.append(self.cost.gradient(state.proximity, der.pairs, self.rows, self.Q))
        empty = np.zeros((n, 0))
        return Fqq, empty, empty.T


@dataclass(frozen=True, eq=False)
class CostEvaluation:
    """The cost of one motion, its trajectory, and (on request) dJ/dalpha."""

    cost: float
    trajectory: Trajectory
    running: float  #: sum_i h l(q_i)
    control: float  #: sum_i h 1/2 alpha_i^T R1 alpha_i
    terminal: float  #: w l(q_N)
    gradient: np.ndarray | None = None  #: (steps, nv)


def evaluate_cost(
    problem,
    alphas: np.ndarray,
    *,
    Q,
    R,
    cost: CostModel,
    integrator: str,
    substeps: int,
    terminal_weight: float = 0.0,
    limits=None,
    gradient: bool = False,
) -> CostEvaluation:
    """J of the motion with ``alphas`` (steps x nv, see :func:`step_count`) along ``problem``'s
    path from its q0 (module docstring), and with ``gradient`` dJ/dalpha by the adjoint sweep.
    Raises NonFiniteRollout when the motion goes non-finite."""
    robot = problem.robot
    Q, R = np.asarray(Q, dtype=float), np.asarray(R, dtype=float)
    alphas = np.asarray(alphas, dtype=float)
    steps = step_count(problem, integrator=integrator, substeps=substeps)
    if alphas.shape != (steps, robot.nv):
        raise ValueError(f"expected alphas of shape {(steps, robot.nv)}, got {alphas.shape}")
    h = problem.path.dt / (substeps if integrator == "exact" else 1)
    dynamics = NullSpaceDynamics(robot, alphas, Q, cost, limits)
    projections: list | None = [] if gradient else None
    out = rollout(
        problem,
        dynamics,
        integrator=integrator,
        substeps=substeps,
        costate0=np.zeros(0) if gradient else None,
        sensitivities=gradient,
        projections=projections,
    )
    trajectory = out.trajectory
    trajectory.costate = None  # the size-0 placeholder
    final = out.final_state
    terminal = terminal_weight * cost.value(final.proximity, robot.point_rows, Q) if terminal_weight else 0.0
    running = h * float(np.sum(dynamics.values))
    control = 0.5 * h * float(np.einsum("in,n,in->", alphas, R, alphas))
    total = discrete_cost(dynamics.values, alphas, R, h, terminal)
    grad = None
    if gradient:
        grad = _sweep(
            dynamics,
            projections,
            alphas,
            R,
            h,
            substeps if integrator == "exact" else 1,
            terminal_weight * cost.gradient(final.proximity, final.derivatives.pairs, robot.point_rows, Q)
            if terminal_weight
            else np.zeros(robot.nv),
        )
    return CostEvaluation(total, trajectory, running, control, terminal, grad)


def _sweep(
    tape: NullSpaceDynamics,
    projections: list,
    alphas: np.ndarray,
    R: np.ndarray,
    h: float,
    per_segment: int,
    p: np.ndarray,
) -> np.ndarray:
    """The backward sweep of the module docstring, from p = dJ/dq(q_N)."""
    grad = np.empty_like(alphas)
    for k in range(len(projections) - 1, -1, -1):
        if projections[k] is not None:
            p = projections[k].T @ p
        for i in range((k + 1) * per_segment - 1, k * per_segment - 1, -1):
            grad[i] = h * R * alphas[i] + tape.controls[i].T @ p
            p = h * tape.gradients[i] + tape.jacobians[i].T @ p
    return grad
