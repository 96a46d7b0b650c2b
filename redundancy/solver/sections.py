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
    "ContinuationEntry",
    "AttemptRecord",
    "FreeStartAttempt",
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


@dataclass(frozen=True, kw_only=True)
class ContinuationEntry:
    """One entry of the global scheme's continuation record (``Result.continuation``, built by
    redundancy.schemes.costate.history): a shooting at the weight scale s (the weights s Q), a
    start (its fit's rollouts and the minimum clearance of the motion it was fitted to) or a check.
    An entry that ``stopped`` past its budget has only its scale, kind and why: its rollouts are
    in its attempt's totals."""

    weight_scale: float | None  #: s; None: a start that stopped before it gave one
    converged: bool  #: its shooting converged (a start: True)
    #: "first order", "motion fit", "descended fit", "dp fit" (starts); "step", "tangent", "polish",
    #: "warm", "pairs join" (shootings); "sensitivities" (the tangent's rollout); "every pair" (the check)
    kind: str
    iterations: int | None = None  #: Newton iterations (0: a start, a check); None: stopped
    rollouts: int | None = None  #: plain and with sensitivities; None: stopped
    jacobian_rollouts: int | None = None  #: of them, those with sensitivities; None: stopped
    #: of its motion as the clearance target counts it (redundancy.schemes.costate.history), model
    #: units; None: no finite motion
    min_clearance: float | None = None
    dp_nodes: int | None = None  #: the dp fit's: the nodes of dp's graph (written where given)
    effort: float | None = None  #: the dp fit's: dp's charge, plain-rollout equivalents (written where given)
    stopped: str | None = None  #: why it stopped past its budget

    def as_dict(self) -> dict:
        """Its entry of summary.json's ``continuation``."""
        if self.stopped is not None:
            return {
                "weight_scale": self.weight_scale,
                "kind": self.kind,
                "converged": self.converged,
                "stopped": self.stopped,
            }
        out = {
            "weight_scale": self.weight_scale,
            "converged": self.converged,
            "kind": self.kind,
            "iterations": self.iterations,
            "rollouts": self.rollouts,
            "jacobian_rollouts": self.jacobian_rollouts,
            "min_clearance": self.min_clearance,
        }
        out.update({k: v for k, v in (("dp_nodes", self.dp_nodes), ("effort", self.effort)) if v is not None})
        return out


@dataclass(frozen=True, kw_only=True)
class AttemptRecord:
    """One attempt of the global scheme's race (RaceRecord.attempts, redundancy.schemes.costate.race):
    its start and settings, its answer's figures or how it ended without one, its effort, where it
    began on the race's timeline of effort and whether it won."""

    start: str  #: its start ("first order", "zero", "warm start", "lambda0 given", a fit's name)
    influence_distance: float | None = None  #: its settings' influence distance, model units
    #: its settings' substeps per segment; None: the dp phase that stopped before it chose its
    #: settings (then neither is written)
    substeps: int | None = None
    #: "done" (the next four hold its answer's figures), or as Attempt.status: "stopped",
    #: "skipped", "not finite", "not run", "error" (then ``why`` is written under that name)
    status: str = "done"
    why: str = ""  #: why it ended without an answer
    clearance_target_met: bool | None = None
    converged: bool | None = None
    min_clearance: float | None = None  #: its answer's, model units
    wall_time_s: float | None = None  #: s
    fit: str | None = None  #: the start its answer's shooting was fitted to (written where there is one)
    effort: float  #: plain-rollout equivalents (redundancy.schemes.costate.effort)
    begun_at_effort: float | None  #: the first attempt's effort when it began; None: never queued
    won: bool

    def as_dict(self) -> dict:
        """Its entry of summary.json's ``attempts``."""
        out = {"start": self.start}
        if self.substeps is not None:
            out.update(influence_distance=self.influence_distance, substeps=self.substeps)
        if self.status == "done":
            out.update(
                clearance_target_met=self.clearance_target_met,
                converged=self.converged,
                min_clearance=self.min_clearance,
                wall_time_s=self.wall_time_s,
            )
            out.update({"fit": self.fit} if self.fit is not None else {})
        else:
            out[self.status] = self.why
        out.update(effort=self.effort, begun_at_effort=self.begun_at_effort, won=self.won)
        return out


@dataclass(frozen=True, kw_only=True)
class FreeStartAttempt:
    """The solve from one free start (FreeStartRecord.attempts, redundancy.schemes.free_start)."""

    start: int  #: its place in the order, from 1
    q0: list[float]  #: rad (m for prismatic joints)
    exit: int  #: the exit code of its answer, or of the error it ended with (redundancy.errors.ExitCode)
    error: str | None = None  #: the error it ended with, no answer (then the next two are not written)
    min_clearance: float | None = None  #: its answer's, model units; None: not finite
    wall_time_s: float | None = None  #: s

    def as_dict(self) -> dict:
        """Its entry of summary.json's ``free_start.attempts``."""
        out = {"start": self.start, "q0": self.q0, "exit": self.exit}
        if self.error is not None:
            return {**out, "error": self.error}
        return {**out, "min_clearance": self.min_clearance, "wall_time_s": self.wall_time_s}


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

    attempts: list[AttemptRecord] | None = None  #: one record per attempt; None: a solve with one attempt
    attempt_won: str | None = None  #: the winner's start and settings; None: none met the target
    effort: float | None = None  #: plain-rollout equivalents; None: effort not counted
    effort_budget: float | None = None  #: the solve's effort budget; None: unbounded

    def summary(self) -> dict:
        out = {}
        if self.attempts is not None:
            out.update(attempts=[a.as_dict() for a in self.attempts], attempt_won=self.attempt_won)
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
    attempts: list[FreeStartAttempt] | None = None  #: each start's solve

    def summary(self) -> dict:
        out = {k: v for k, v in _fields(self).items() if v is not None}
        if self.attempts is not None:
            out["attempts"] = [a.as_dict() for a in self.attempts]
        return {"free_start": out}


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
#: to) and ``continuation`` (the continuation's record: a list of ContinuationEntry) are written
#: under their own names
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
