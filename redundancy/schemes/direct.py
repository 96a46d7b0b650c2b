"""``direct``: the global costate scheme's cost minimised over the whole null-space motion.

The decision variables are the alphas of ``qdot = J_e+ xdot_e + N alpha``, one nv-vector per
rollout step (``substeps`` per segment with the exact integrator, one with one-step), the
motion their rollout (direct single shooting on the rollout's own discretisation, so the
end-effector stays on the path whatever the alphas), the cost the thesis' eq. (19) summed on
that discretisation (:func:`redundancy.solver.adjoint.discrete_cost`)::

    min over alpha_0..alpha_{n-1} of  J = sum_i h [ l(q_i) + 1/2 alpha_i^T R1 alpha_i ] + w l(q_N)

The costate scheme's motion is the point ``alpha_i = R1^-1 J_k^T lambda_i`` (eq. 31) of the
same space and its cost the same function of it, so the gap ``J(global-costate) - J(direct)``
says how far the costate's extremal is from a (local) optimum of its own cost.

Why L-BFGS-B (scipy, through redundancy.solver.descent): the problem is unconstrained in alpha
(the rollout keeps the task; the joint-limit correction, when asked for, is part of the
rollout), its gradient is exact and cheap by the adjoint sweep of :mod:`redundancy.solver.adjoint`
(one rollout with derivatives,
one backward sweep), and its Hessian is dense through the rollout. ipopt (casadi or cyipopt)
would see the same callbacks (the ``pin`` wheel has no pinocchio.casadi and coal distances
are not symbolic) and brings its strength, constraints, to a problem without any; crocoddyl's
DDP would need the rollout step (and the Newton projection) as Python action models with
second derivatives we do not have. The variables are scaled as ``z = sqrt(h) alpha`` (the
control term's Hessian is then R1, whatever the step) and the cost by its value at the start,
so the tolerances are relative.

Start (``direct.init``): alpha = 0 (least norm's motion), or the costate scheme's extremal
(``global-costate``: the direct scheme then only improves on it, as an initialiser would).
With a ``clearance_target`` the weights are those the costate scheme's continuation ends at
(its solve runs first, whatever the start): the cost it minimises is the one it would report.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..solver.adjoint import step_count
from ..solver.descent import descend
from ..solver.results import Result
from ..solver.sections import ClearanceTargetRecord, CostateComparison, CostRecord, DescentRecord
from .base import Progress, Scheme
from .costate import GlobalCostate

__all__ = ["Direct"]


class Direct(Scheme):
    """The direct transcription of the module docstring, solved by L-BFGS-B (``scheme.direct``:
    max_iterations, tol, gradient_tol, memory, init)."""

    name = "direct"

    def __init__(self, settings=None, *, limits=None, chosen: list[str] | None = None) -> None:
        super().__init__(settings, limits=limits)
        if self.settings.Q is None or self.settings.cost is None:
            raise ValueError("Direct needs complete settings: build it with make_scheme(problem)")
        self.chosen = list(chosen or [])

    def record(self) -> dict:
        s, d = self.settings, self.settings.direct
        return {
            "Q": list(s.Q),
            "R": None if s.R is None else list(s.R),
            "cost": s.cost,
            "influence_distance": s.influence_distance,
            "integrator": s.integrator,
            "substeps": s.steps_per_segment,
            "terminal_weight": s.terminal_weight,
            "clearance_target": s.clearance_target,
            "optimizer": "L-BFGS-B",
            "max_iterations": d.max_iterations,
            "tol": d.tol,
            "gradient_tol": d.gradient_tol,
            "memory": d.memory,
            "init": d.init,
            "chosen": self.chosen,
        }

    def solve(self, problem, *, progress: Progress | None = None) -> Result:
        start = time.perf_counter()
        s, d = self.settings, self.settings.direct
        costate = GlobalCostate(s, limits=self.limits, chosen=self.chosen)
        problem = problem.with_self_pairs() if costate.untuned else problem  # as GlobalCostate.solve
        reference, scale = None, 1.0
        n_steps, nv = step_count(problem, integrator=s.integrator, substeps=s.steps_per_segment), problem.robot.nv
        alphas0 = np.zeros((n_steps, nv))
        if d.init == "global-costate" or s.clearance_target is not None:
            reference = costate.solve(problem, progress=progress)
            scale = reference.weight_scale
            costate = GlobalCostate(
                dataclasses.replace(s, influence_distance=reference.settings["influence_distance"]),
                limits=self.limits,
                chosen=self.chosen,
            )
            if d.init == "global-costate":
                alphas0 = costate.controls(problem, reference.shooting.lambda0, scale=scale)

        def on_iteration(iteration, evaluation):  # the bar's figure is the largest |dJ/dz|, the cost in its label
            if progress is not None:
                if hasattr(progress, "name_figure"):
                    progress.name_figure("max|dJ/dz|")
                if hasattr(progress, "describe"):
                    progress.describe(f"{problem.name} direct J={evaluation.cost:.6g}")
                progress(iteration, float(np.abs(evaluation.gradient).max()) / root_h)

        h = problem.path.dt / s.steps_per_segment
        root_h = np.sqrt(h)
        # raises NonFiniteRollout if the start's own rollout is not finite
        descent = descend(
            lambda alphas: costate.cost(problem, alphas, scale=scale, gradient=True),
            alphas0,
            step_s=h,
            max_iterations=d.max_iterations,
            tol=d.tol,
            gradient_tol=d.gradient_tol,
            memory=d.memory,
            on_iteration=on_iteration,
        )
        best, first = descent.best, descent.first
        result = Result(
            self.name,
            problem,
            best.trajectory,
            converged=descent.converged,
            path_tolerance=self.path_tolerance(problem),
            wall_time_s=time.perf_counter() - start,
            settings=self.record(),
        )
        result.cost = CostRecord(
            best.cost, running=best.running, control=best.control, terminal=best.terminal, initial=first.cost
        )
        result.descent = DescentRecord(
            descent.iterations,
            descent.evaluations,
            f"L-BFGS-B: {descent.message}",
            float(np.abs(best.gradient).max()) / root_h,
        )
        if reference is not None:
            ref = None if reference.cost is None else reference.cost.cost
            result.reference = CostateComparison(
                ref,
                bool(reference.converged),
                reference.wall_time_s,
                scale,
                reference.min_clearance,
                gap=None if ref is None else ref - best.cost,
                gap_relative=(ref - best.cost) / abs(ref) if ref else None,
            )
        if s.clearance_target is not None:
            result.target = ClearanceTargetRecord(s.clearance_target, bool(result.min_clearance >= s.clearance_target))
        return result
