"""The sections a scheme adds to its Result: typed records of what the solve did beyond the motion.

Each section is a frozen dataclass (None on a Result whose scheme has no such section) that
renders its own keys of ``summary.json`` (``summary()``); :meth:`Result.summary
<redundancy.solver.results.Result.summary>` writes them in the order of :data:`SECTIONS`.
Lengths are in model units (m for a URDF in metres), angles in rad, efforts in
plain-rollout equivalents (redundancy.schemes.costate.effort).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

__all__ = [
    "RolloutTotals",
    "WarmStartRecord",
    "ClearanceTargetRecord",
    "ActiveSetRecord",
    "CostRecord",
    "DescentRecord",
    "CostateComparison",
    "RaceRecord",
    "FreeStartRecord",
    "DPRecord",
    "HorizonRecord",
    "SECTIONS",
]


@dataclass(frozen=True)
class RolloutTotals:
    """The rollouts of the whole solve: every shooting's, start's and attempt's."""

    rollouts: int  #: plain and with sensitivities
    jacobian_rollouts: int  #: of them, those with sensitivities (about 4 plain ones each on a 7-DOF arm)

    def summary(self) -> dict:
        return {"rollouts_total": self.rollouts, "jacobian_rollouts_total": self.jacobian_rollouts}


@dataclass(frozen=True)
class WarmStartRecord:
    """What became of a warm start (``warm_start``); a field left None is not written. A start
    not used: ``used`` False and the ``reason``; one used: its first shooting at ``weight_scale``
    and, where the chain of warm starts began with a counted cold solve, the rollouts saved
    against it (``reference_* - *_total``)."""

    used: bool | None = None
    reason: str | None = None  #: why it was not used
    weight_scale: float | None = None  #: the weight scale its shooting ran at
    converged: bool | None = None  #: its shooting converged
    method: str | None = None  #: its shooting's method
    iterations: int | None = None
    newton_iterations: int | None = None
    rollouts: int | None = None  #: its shooting's rollouts
    jacobian_rollouts: int | None = None
    reference_rollouts: int | None = None  #: the cold solve's rollouts
    rollouts_saved: int | None = None
    reference_jacobian_rollouts: int | None = None
    jacobian_rollouts_saved: int | None = None

    def over(self, record: WarmStartRecord | None) -> WarmStartRecord:
        """This note with ``record``'s fields written over it (where ``record`` has them)."""
        if record is None:
            return self
        return dataclasses.replace(self, **{k: v for k, v in _fields(record).items() if v is not None})

    def summary(self) -> dict:
        return {"warm_start": {k: v for k, v in _fields(self).items() if v is not None}}


@dataclass(frozen=True)
class ClearanceTargetRecord:
    """The clearance target and whether the answer met it; for the global scheme, also where its
    continuation in the weight scale s (the weights s Q) ended."""

    clearance: float  #: the target: the least clearance asked for, model units
    met: bool  #: as the scheme judges it (the verdict judges again: Result.status)
    weight_scale: float | None = None  #: s of the answer
    weight_scale_tried: float | None = None  #: the largest s tried
    weights: list[float] | None = None  #: s Q of the answer

    def summary(self) -> dict:
        out = {"clearance_target": self.clearance, "clearance_target_met": self.met}
        if self.weight_scale is not None:
            out.update(weight_scale=self.weight_scale, weight_scale_tried=self.weight_scale_tried, weights=self.weights)
        return out


@dataclass(frozen=True)
class ActiveSetRecord:
    """The global scheme's active set (redundancy.schemes.costate.active_set)."""

    pairs: list[str]  #: the labels of the pairs that carried costates
    rounds: int  #: the continuations run

    def summary(self) -> dict:
        return {"active_pairs": self.pairs, "active_rounds": self.rounds}


@dataclass(frozen=True)
class CostRecord:
    """The discrete cost J of the answer's motion (redundancy.solver.adjoint): the global scheme's
    with its cheapest alphas (``cost``) and with eq. (31)'s (``eq31``); the direct scheme's with its
    terms (``running``, ``control``, ``terminal``) and the cost it started from (``initial``).
    None: l has no value (the bounded cost with unequal Q entries) or the motion went non-finite."""

    cost: float | None
    eq31: float | None = None
    running: float | None = None
    control: float | None = None
    terminal: float | None = None
    initial: float | None = None

    def summary(self) -> dict:
        if self.running is None:
            return {"cost": self.cost, "cost_eq31": self.eq31}
        return {
            "cost": self.cost,
            "cost_running": self.running,
            "cost_control": self.control,
            "cost_terminal": self.terminal,
            "cost_initial": self.initial,
        }


@dataclass(frozen=True)
class DescentRecord:
    """The direct scheme's L-BFGS-B descent (redundancy.solver.descent)."""

    iterations: int
    evaluations: int  #: rollouts, each with its adjoint sweep
    message: str  #: the optimizer's, why it stopped
    gradient_max: float  #: max |dJ/dz| at the answer (z = sqrt(h) alpha)

    def summary(self) -> dict:
        return {
            "iterations": self.iterations,
            "rollouts": self.evaluations,
            "optimizer_message": self.message,
            "gradient_max": self.gradient_max,
        }


@dataclass(frozen=True)
class CostateComparison:
    """The direct scheme's answer against the global scheme's solve of the same problem (its
    start, or the weight scale of its clearance target)."""

    cost: float | None  #: the global scheme's J
    converged: bool
    wall_time_s: float
    weight_scale: float
    min_clearance: float  #: model units
    gap: float | None = None  #: its J - the direct scheme's
    gap_relative: float | None = None  #: gap / |its J|; None where its J is 0

    def summary(self) -> dict:
        out = {
            "costate_cost": self.cost,
            "costate_converged": self.converged,
            "costate_wall_time_s": self.wall_time_s,
            "costate_weight_scale": self.weight_scale,
            "costate_min_clearance": self.min_clearance,
        }
        if self.cost is not None:
            out.update(cost_gap=self.gap, cost_gap_relative=self.gap_relative)
        return out


@dataclass(frozen=True)
class RaceRecord:
    """The global scheme's attempts (redundancy.schemes.costate.race): what each tried and gave,
    which won, and where on the race's timeline of effort the answer ended."""

    #: one record per attempt (its start, settings, outcome, effort, where it began, whether it
    #: won); None: a solve with one attempt
    attempts: list[dict] | None = None
    attempt_won: str | None = None  #: the winner's start and settings; None: none met the target
    effort: float | None = None  #: plain-rollout equivalents; None: effort not counted
    effort_budget: float | None = None  #: the solve's effort budget; None: unbounded

    def summary(self) -> dict:
        out = {} if self.attempts is None else {"attempts": self.attempts, "attempt_won": self.attempt_won}
        out.update({k: v for k, v in (("effort", self.effort), ("effort_budget", self.effort_budget)) if v is not None})
        return out


@dataclass(frozen=True)
class FreeStartRecord:
    """The start a free start (``q0: free``) took; a field left None is not written (dp's record
    has the first three)."""

    q0: list[float]  #: rad (m for prismatic joints)
    tried: int  #: starts tried (dp: its first layer's nodes)
    by: str  #: how the start was chosen
    start: int | None = None  #: its place in the order, from 1
    starts: int | None = None  #: how many there were
    passed: bool | None = None  #: it passed every check
    attempts: list[dict] | None = None  #: each start's exit code, minimum clearance and time

    def summary(self) -> dict:
        return {"free_start": {k: v for k, v in _fields(self).items() if v is not None}}


@dataclass(frozen=True)
class DPRecord:
    """dp's graph search (redundancy.schemes.dp)."""

    method: str
    parameter: str  #: the coordinate of the self-motion its grid runs over
    best_clearance: float  #: the largest minimum clearance of any motion in the graph, model units
    nodes: int
    cost: float | None

    def summary(self) -> dict:
        return {
            "dp_method": self.method,
            "dp_parameter": self.parameter,
            "dp_best_clearance": self.best_clearance,
            "dp_nodes": self.nodes,
            "dp_cost": self.cost,
        }


@dataclass(frozen=True)
class HorizonRecord:
    """The moving horizon's controller (redundancy.horizon): Newton iterations and rollouts over
    every re-solve, and its figures (``horizon``: re-solves, rollouts, times)."""

    iterations: int
    rollouts: int
    figures: dict

    def summary(self) -> dict:
        return {"iterations": self.iterations, "rollouts": self.rollouts, "horizon": self.figures}


#: the Result attributes that are sections; ``fit`` (the start the answer's shooting was fitted
#: to) and ``continuation`` (the continuation's record, redundancy.schemes.costate.history) are
#: written under their own names
SECTIONS = (
    "totals",
    "warm_start",
    "target",
    "continuation",
    "active_set",
    "cost",
    "fit",
    "descent",
    "reference",
    "race",
    "free_start",
    "dp",
    "horizon",
)


def _fields(record) -> dict:
    return {f.name: getattr(record, f.name) for f in dataclasses.fields(record)}
