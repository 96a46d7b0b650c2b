"""Several starts raced over the cores: the global scheme's attempts, the first one and the others.

GlobalCostate.solve's first attempt runs in the solving process. The others
(:func:`attempt_variants`) each run in a process of their own (forked),
as many at a time as ``cores``; an attempt with a budget takes no core of its own (it is short,
and the next start need not wait for it):
- the first round: the attempts with a budget (``budgets``: the start fitted to a local scheme's
  motion, which leads straight to a good extremal, often in fewer rollouts than the first
  attempt, or not at all) begin with the first attempt; the others (the influence distance
  widened) once the first attempt has spent more than RACE_AFTER without ending, or when it
  ends short of the target;
- only where none met it, the second round (lambda0 = 0 as the start, more substeps).
Each attempt has its place on one timeline of effort: it ends at ``offset + effort``, where
``offset`` is the first attempt's effort when it began (0 for the first attempt and those beside
it from the start). The answer is the one that meets the target first on that timeline (ties:
the earlier attempt), and each stops as soon as it passes that point, since it can no longer win
("stopped when one meets the target"), or passes its own budget. The solve's effort budget
(``deadline``: SchemeSettings.effort_budget) is a point on the same timeline: past it no attempt
begins, and a running one takes no further step (Effort.spent: its continuation ends with its
best so far, after the shooting it is in), so a problem whose target is out of reach ends with
exit 4 in bounded time.

Effort is counted, not timed: plain-rollout equivalents of the shootings' rollouts (one with
sensitivities counts JACOBIAN_EFFORT, one with k times the first attempt's substeps k times), so
the answer depends neither on the cores nor on the load. With one core (the library's default,
``start_processes`` unset; the command line races on every core) the attempts run one after
another in this process, to the same answer in more wall time; an attempt's process ends with
the solving process, however that ends (redundancy.schemes.costate.attempt_process). How each
attempt ended is an :class:`Attempt` record; :meth:`Race.answer` picks the answer from them.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import multiprocessing
import multiprocessing.connection
import os
import time
import traceback

from ...errors import NonFiniteRollout
from ...settings import DEFAULT_SUBSTEPS
from ...solver.results import Result
from ...solver.sections import AttemptRecord, RaceRecord, RolloutTotals
from .attempt_process import die_with_parent
from .effort import Effort, _Unshared, meets_target
from .history import trajectory_min_clearance
from .signals import Outrun, Skipped

__all__ = ["Attempt", "Race", "RACE_AFTER", "rank", "attempt_variants", "attempt_record", "attempt_label"]

#: the first attempt's effort (plain-rollout equivalents) after which the others start beside
#: it: above what a typical solve spends, so that most end before the others begin, and far
#: below the hundreds spent by a first attempt whose continuation ends at a fold, where the
#: widened influence distance often meets the target quickly (the efforts per problem:
#: benchmarks/efforts.py)
RACE_AFTER = 40


@dataclasses.dataclass(frozen=True)
class Attempt:
    """One attempt of the race: what it started from and how it ended (sent from an attempt's
    process to the solving one)."""

    start: str  #: its start ("first order", "zero", "warm start", MOTION_START, ...)
    settings: object  #: the SchemeSettings it ran with
    #: "done" (``result`` holds its answer), "stopped" (outrun or past a budget), "skipped" (the
    #: same extremal as an earlier attempt's, or no such start), "not finite", "not run", "error"
    status: str
    why: str = ""  #: why it ended without a result (for "error": the traceback in its process)
    result: Result | None = None
    rollouts: int = 0  #: the rollouts it ran, plain and with sensitivities
    jacobian_rollouts: int = 0  #: those with sensitivities
    effort: float = 0.0  #: plain-rollout equivalents (redundancy.schemes.costate.effort)
    wall_time_s: float | None = None  #: s from its start to its end (None: the first attempt's, in its Result)


def attempt_record(result, start: str, *, effort: float, begun_at_effort: float | None, won: bool) -> AttemptRecord:
    """What one attempt of the global scheme's solve tried (from ``start``: "first order",
    "zero", "warm start", "lambda0 given") and gave, its ``result`` (RaceRecord.attempts)."""
    return AttemptRecord(
        start=start,
        influence_distance=result.settings["influence_distance"],
        substeps=result.settings["substeps"],
        clearance_target_met=result.target.met,
        converged=result.converged,
        min_clearance=result.min_clearance,
        wall_time_s=result.wall_time_s,
        fit=result.fit,
        effort=effort,
        begun_at_effort=begun_at_effort,
        won=won,
    )


def attempt_label(result, start: str) -> str:
    """RaceRecord.attempt_won: the winning attempt's start and the settings its answer used."""
    return (
        f"{start}, influence distance {result.settings['influence_distance']:.4g}, "
        f"{result.settings['substeps']} substeps"
    )


def attempt_variants(
    settings, chosen: list[str], size: int, widening: float, first: str, motion: str | None = None
) -> list[tuple]:
    """The attempts beside the first, as (settings, start), in the order they start
    (redundancy.schemes.costate.race): only what the library chose changes (GlobalCostate.solve): the
    start fitted to a local scheme's motion (named ``motion``: redundancy.schemes.costate.starts),
    the influence distance x ``widening``, lambda0 = 0 as the start, DEFAULT_SUBSTEPS where fewer
    were chosen; ``first`` names the usual start."""
    variants = []
    if motion is not None and "Q" in chosen and settings.shooting.lambda0 is None:
        variants.append((settings, motion))
    if "influence_distance" in chosen:
        wider = widening * settings.influence_distance
        variants.append((dataclasses.replace(settings, influence_distance=wider), first))
    if "Q" in chosen and settings.shooting.lambda0 is None:
        variants.append(
            (
                dataclasses.replace(settings, shooting=dataclasses.replace(settings.shooting, lambda0=(0.0,) * size)),
                "zero",
            )
        )
    if "substeps" in chosen and settings.steps_per_segment < DEFAULT_SUBSTEPS:
        variants.append((dataclasses.replace(settings, substeps=DEFAULT_SUBSTEPS), first))
    return variants


def rank(result) -> tuple:
    """The order of results where none met the target (the larger the better): converged first,
    then every check of the verdict passed, then the clearance as the target counts it."""
    return result.converged, result.verdict.passed, trajectory_min_clearance(result.trajectory)


class Race:
    """The attempts after the first: ``run_attempt(settings, start, effort, seen) -> Result`` runs
    one (its continuation over the problem); ``variants``: (settings, start name) in order;
    ``budgets``: {start name: the effort after which that attempt stops; these begin with the
    first attempt (:meth:`begin`)}; ``seen``: the solve's FirstSolutions (each attempt gets the
    first attempt's, as they were when it began, so that one repeating it stops at its first
    solution)."""

    def __init__(
        self,
        run_attempt,
        variants: list[tuple],
        seen,
        *,
        cores: int | None = None,
        unit_substeps: int = 1,
        first_round: int = 1,
        budgets: dict | None = None,
        deadline: float | None = None,
    ) -> None:
        self.run_attempt, self.variants, self.seen = run_attempt, variants, seen
        self.budgets = budgets or {}
        self.deadline = math.inf if deadline is None else deadline  #: the solve's effort budget (Effort.deadline)
        self.context = (
            multiprocessing.get_context("fork") if "fork" in multiprocessing.get_all_start_methods() else None
        )
        # where on the timeline an attempt met the target first, shared with the attempts' processes (a shared
        # value takes a lock and shared memory to make: not for a solve with no other attempts)
        self.best = multiprocessing.Value("d", math.inf) if variants else _Unshared()
        self.cores = 1 if cores is None else cores  # the library's default: in the calling process
        # a daemonic process (a multiprocessing pool's worker) may not have children
        self.parallel = (
            self.context is not None
            and self.cores > 1
            and len(variants) > 0
            and not multiprocessing.current_process().daemon
        )
        self.queue, self.running = [], {}  # index; {connection: (index, process)}
        self.ended: dict[int, Attempt] = {}  #: index: how that attempt ended
        self.offsets: dict[int, float] = {}  #: index: the first attempt's effort when that attempt began
        self.seen_for: dict[int, object] = {}  #: index: the FirstSolutions it is told
        # each running attempt's effort so far (Effort.shown), where the race can end it
        self.shown = [self.context.Array("d", 3, lock=False) for _ in variants] if self.parallel else None
        self.began: dict[int, float] = {}  #: index: when its process started (time.perf_counter)
        self.first_round = first_round  #: the variants raced beside the first attempt; the others after
        self.started = False
        self.unit_substeps = unit_substeps  #: the first attempt's: effort's unit
        self.first_effort = Effort(self.best, on_check=self._clock, unit_substeps=unit_substeps, deadline=self.deadline)
        self.after = RACE_AFTER  #: the first attempt's effort past which the rest of the first round begins
        self.parent = os.getpid()  #: the solving process: an attempt's process ends when it does

    def _clock(self, effort: float) -> None:
        if not self.started and effort > self.after:
            self.start()  # it polls
        elif self.running or self.queue:
            self.poll()

    def _queue(self, indices: list[int], offset: float) -> None:
        """Queue the attempts ``indices``, begun at the first attempt's effort ``offset`` (each told
        the first attempt's first solutions recorded so far); one that can no longer win is not run."""
        seen = copy.deepcopy(self.seen)
        seen.next_attempt()
        for index in indices:
            self.offsets[index] = offset
            if not self._too_late(index):
                self.seen_for[index] = seen
                self.queue.append(index)

    def begin(self) -> None:
        """The budgeted attempts of the first round begin beside the first attempt, at its effort
        now (0 at its start; after a phase of its own: redundancy.schemes.costate.starts), and the
        rest of the round RACE_AFTER later."""
        self.after = self.first_effort.value + RACE_AFTER
        self._queue(
            [i for i in range(min(self.first_round, len(self.variants))) if self._budgeted(i)], self.first_effort.value
        )
        self.poll()

    def start(self) -> None:
        """The rest of the first round begins, at the first attempt's effort now."""
        if self.started:
            return
        self.started = True
        self._queue(
            [i for i in range(min(self.first_round, len(self.variants))) if i not in self.offsets],
            self.first_effort.value,
        )
        self.poll()

    def poll(self, first_running: bool = True) -> None:
        """Collect the attempts that ended; start queued ones where cores are free. An attempt
        with a budget takes no core of its own: it is short, and starts at once beside the
        others (the next start need not wait for it)."""
        if not self.parallel:
            return
        for connection in multiprocessing.connection.wait(list(self.running), timeout=0):
            self._collect(connection)
        budgeted = sum(self._budgeted(index) for index, _ in self.running.values())
        free = self.cores - (len(self.running) - budgeted) - (1 if first_running else 0)
        while self.queue and (free > 0 or self._budgeted(self.queue[0])):
            index = self.queue.pop(0)
            if self._too_late(index):
                continue
            free -= not self._budgeted(index)
            receive, send = self.context.Pipe(duplex=False)
            process = self.context.Process(target=self._child, args=(index, send), daemon=True)
            self.began[index] = time.perf_counter()
            process.start()
            send.close()
            self.running[receive] = (index, process)

    def _budgeted(self, index: int) -> bool:
        return self.variants[index][1] in self.budgets

    def _too_late(self, index: int) -> bool:
        """Marks attempt ``index`` not run if another met the target before it began, or the
        solve's effort budget was spent."""
        if self.offsets[index] < min(self.best.value, self.deadline):
            return False
        why = (
            "another start met the target"
            if self.offsets[index] >= self.best.value
            else f"the effort budget ({self.deadline:g}) was spent"
        )
        self.ended[index] = self._outcome(index, "not run", why=f"{why} before it began")
        return True

    def _collect(self, connection) -> None:
        index, process = self.running.pop(connection)
        try:
            self.ended[index] = connection.recv()
        except EOFError:
            self.ended[index] = self._outcome(
                index,
                "error",
                why=f"the process of attempt {index + 2} ended without a result (exit code {process.exitcode})",
            )
        process.join()
        connection.close()

    def _outcome(self, index: int, status: str, **fields) -> Attempt:
        """Attempt ``index``'s record (its start and settings), ended with ``status`` and ``fields``."""
        settings, start = self.variants[index]
        return Attempt(start, settings, status, **fields)

    def _attempt(self, index: int) -> Attempt:
        """Run one attempt, in this process or its own."""
        settings, start = self.variants[index]
        effort = Effort(
            self.best,
            unit_substeps=self.unit_substeps,
            budget=self.budgets.get(start, math.inf),
            offset=self.offsets[index],
            shown=self.shown[index] if self.parallel else None,
            deadline=self.deadline,
        )
        begin = time.perf_counter()
        rollouts = None  # the effort's counts, or (skipped) the attempt's own, its first-order rollout among them
        try:
            result = self.run_attempt(settings, start, effort, copy.deepcopy(self.seen_for[index]))
            effort.settle(result)
            status, ended = "done", {"result": result}
        except Outrun as exc:
            status, ended = "stopped", {"why": str(exc)}
        except Skipped as exc:  # the same extremal as an earlier attempt's, or no such start
            status, ended, rollouts = "skipped", {"why": str(exc)}, (exc.rollouts, exc.jacobian_rollouts)
        except NonFiniteRollout as exc:
            status, ended = "not finite", {"why": str(exc)}
        rollouts = rollouts or (effort.rollouts, effort.jacobian_rollouts)
        return self._outcome(
            index,
            status,
            **ended,
            rollouts=rollouts[0],
            jacobian_rollouts=rollouts[1],
            effort=effort.value,
            wall_time_s=time.perf_counter() - begin,
        )

    def _child(self, index: int, connection) -> None:
        die_with_parent(self.parent)
        try:
            outcome = self._attempt(index)
            if outcome.result is not None:
                outcome.result.problem = None  # not sent back (the parent has it)
        except BaseException:  # a bug: the parent raises it with this traceback
            outcome = self._outcome(index, "error", why=traceback.format_exc())
        connection.send(outcome)
        connection.close()

    def _cull(self) -> None:
        """End the running attempts already past the point where one met the target: each would
        stop at its next rollout (Effort._check), and ending them now spares the rest of it."""
        for connection, (index, process) in list(self.running.items()):
            value, rollouts, jacobian_rollouts = self.shown[index][:]
            if self.offsets[index] + value > self.best.value:
                process.terminate()
                process.join()
                connection.close()
                del self.running[connection]
                begun = f" (begun at {self.offsets[index]:g})" if self.offsets[index] else ""
                self.ended[index] = self._outcome(
                    index,
                    "stopped",
                    why=f"stopped at effort {value:g}{begun}: another start met the target at {self.best.value:g}",
                    rollouts=int(rollouts),
                    jacobian_rollouts=int(jacobian_rollouts),
                    effort=value,
                    wall_time_s=time.perf_counter() - self.began[index],
                )

    def stop(self) -> None:
        """End the attempts still running (after an error or an interrupt in the solving process)."""
        for connection, (_, process) in list(self.running.items()):
            process.terminate()
            process.join()
            connection.close()
        self.running, self.queue = {}, []

    def finish(self, problem, progress=None) -> list[Attempt]:
        """Every attempt's outcome, in order (after the first attempt ended): waits for those running."""
        self.start()
        if progress is not None and hasattr(progress, "describe"):
            progress.describe(f"{problem.name} global-costate: {len(self.variants)} more starts")
        for round_ in (1, 2):  # the first round's, then (where none of them met the target) the others
            if round_ == 2:
                if math.isfinite(self.best.value):
                    break
                ends = [self.first_effort.value] + [self.offsets[i] + self.ended[i].effort for i in self.offsets]
                self._queue(list(range(self.first_round, len(self.variants))), max(ends))
            if not self.parallel:
                for index in self.queue:
                    if not self._too_late(index):
                        self.ended[index] = self._attempt(index)
                self.queue = []
            while self.queue or self.running:
                self._cull()
                self.poll(first_running=False)
                if self.running:
                    for connection in multiprocessing.connection.wait(list(self.running), timeout=1.0):
                        self._collect(connection)
        outcomes = [
            self.ended.get(index) or self._outcome(index, "not run", why="a start of the first round met the target")
            for index in range(len(self.variants))
        ]
        for outcome in outcomes:
            if outcome.status == "error":
                raise RuntimeError(f"an attempt of the global scheme failed in its process:\n{outcome.why}")
            if outcome.status == "done" and outcome.result.problem is None:
                outcome.result.problem = problem
        return outcomes

    @property
    def counted_effort(self) -> Effort | None:
        """The first attempt's effort where effort is counted (other attempts, or a budget), else None."""
        return self.first_effort if self.variants or math.isfinite(self.deadline) else None

    def stamp(self, result):
        """``result`` with ``effort`` (plain rollouts): where on the timeline the answer ended, the
        point where an attempt met the target first (the same on any cores and load), else the
        furthest an attempt reached; and ``effort_budget`` where it is finite. Where effort is not
        counted (a config that gives Q and no budget), ``result`` as it is."""
        if self.counted_effort is not None:
            ends = [self.offsets[i] + o.effort for i, o in self.ended.items() if o.status != "not run"]
            met = self.best.value
            effort = met if math.isfinite(met) else max([self.first_effort.value] + ends)
            result.race = dataclasses.replace(
                result.race or RaceRecord(),
                effort=effort,
                effort_budget=self.deadline if math.isfinite(self.deadline) else None,
            )
        return result

    def first_attempt(self, outcome, start: str, settings) -> Attempt:
        """The first attempt's record: ``outcome`` its Result, or the Outrun message where it
        stopped; its counts are the first attempt's effort's."""
        effort, done = self.first_effort, isinstance(outcome, Result)
        return Attempt(
            start,
            settings,
            "done" if done else "stopped",
            why="" if done else outcome,
            result=outcome if done else None,
            rollouts=effort.rollouts,
            jacobian_rollouts=effort.jacobian_rollouts,
            effort=effort.value,
        )

    def answer(self, attempts: list[Attempt], *, missed=None):
        """The Result that won (or, where none met the target, the best: converged, then the
        largest clearance) of ``attempts`` (the first attempt's, :meth:`first_attempt`, then the
        others' from :meth:`finish`), and ``missed`` (the dp phase's Result, short of the target:
        redundancy.schemes.costate.starts). Its ``race``: ``attempts`` (what each tried and gave,
        its effort and where it began, whether it won) and ``attempt_won``; its ``totals``: the
        rollouts of every attempt."""
        offsets = [0.0] + [self.offsets.get(i) for i in range(len(attempts) - 1)]  # None: never queued
        done = {i: a.result for i, a in enumerate(attempts) if a.status == "done"}
        met = [(offsets[i] + attempts[i].effort, i) for i, result in done.items() if meets_target(result)]
        won = min(met)[1] if met else max(done, key=lambda i: rank(done[i]))
        best, records = done[won], []
        if not met and missed is not None and rank(missed) > rank(best):
            best = missed
        for i, a in enumerate(attempts):
            timeline = {"effort": a.effort, "begun_at_effort": offsets[i], "won": i == won and bool(met)}
            records.append(
                attempt_record(a.result, a.start, **timeline)
                if a.status == "done"
                else AttemptRecord(
                    start=a.start,
                    influence_distance=a.settings.influence_distance,
                    substeps=a.settings.steps_per_segment,
                    status=a.status,
                    why=a.why,
                    **timeline,
                )
            )
        best.totals = RolloutTotals(
            *(
                sum(getattr(a.result.totals, kind) if a.status == "done" else getattr(a, kind) for a in attempts)
                for kind in ("rollouts", "jacobian_rollouts")
            )
        )
        best.race = dataclasses.replace(
            best.race or RaceRecord(),
            attempts=records,
            attempt_won=attempt_label(best, attempts[won].start) if met else None,
        )
        return best
