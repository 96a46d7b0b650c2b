"""An attempt's effort on the race's one timeline (redundancy.schemes.costate.race): plain-rollout
equivalents counted rollout by rollout, the point past which an attempt cannot win, and the
solve's effort budget on the same timeline."""

from __future__ import annotations

import contextlib
import math

from .signals import Outrun, OverBudget

__all__ = ["Effort", "JACOBIAN_EFFORT", "meets_target"]

#: a rollout with sensitivities, in plain rollouts (a few on the 7-DOF arms: the "sensitivities
#: point" rows of `redundancy bench`, against a plain rollout)
JACOBIAN_EFFORT = 4


def meets_target(result) -> bool:
    """Whether an attempt's Result ends the race: it met the clearance target and its motion
    passes every check of the verdict (limits, speed, acceleration, self clearance:
    redundancy.solver.checks), so that a start whose motion the robot cannot run does not win."""
    return bool(result.target is not None and result.target.met) and result.verdict.passed


class Effort:
    """One attempt's effort, counted rollout by rollout (GlobalCostate.shoot runs its rollouts
    through :meth:`counted`), which raises Outrun once it passes ``best`` (a shared value: the
    earliest point on the timeline where an attempt met the target); before each rollout it calls
    ``on_check(effort)``, the race's clock. ``offset``: the first attempt's effort when this
    one began (0 for the first and for those that begin beside it); the race compares
    ``offset + value``, where each attempt would end on one timeline."""

    def __init__(
        self,
        best,
        on_check=None,
        *,
        unit_substeps: int = 1,
        budget: float = math.inf,
        offset: float = 0.0,
        shown=None,
        deadline: float = math.inf,
    ) -> None:
        self.best, self.on_check, self.unit_substeps = best, on_check, unit_substeps
        self.budget = budget  #: the effort after which the attempt stops (OverBudget) even unbeaten
        self.deadline = deadline  #: the solve's effort budget, on the timeline: no further step past it
        self.offset = offset
        self.shown = shown  #: a shared array of 3 where it shows (value, rollouts, jacobian rollouts)
        self.rollouts = self.jacobian_rollouts = 0
        self.value = 0.0  #: plain rollouts at ``unit_substeps`` substeps per segment

    def _check(self) -> None:
        if self.shown is not None:
            self.shown[:] = (self.value, self.rollouts, self.jacobian_rollouts)
        if self.offset + self.value > self.best.value:
            raise Outrun(
                f"stopped at effort {self.value:g}"
                + (f" (begun at {self.offset:g})" if self.offset else "")
                + f": another start met the target at {self.best.value:g}"
            )
        if self.value > self.budget:
            raise OverBudget(f"stopped at effort {self.value:g}: past its budget of {self.budget:g}")

    def spent(self) -> bool:
        """The solve's effort budget is spent where this attempt stands on the timeline."""
        return self.offset + self.value >= self.deadline

    @contextlib.contextmanager
    def phase(self, budget: float, *, alone: bool = False):
        """Within it, OverBudget once ``budget`` more effort is spent (a part of the attempt);
        ``alone``: the race's clock is not told, so no other attempt begins within it."""
        whole, clock = self.budget, self.on_check
        self.budget = min(whole, self.value + budget)
        self.on_check = None if alone else clock
        try:
            yield
        finally:
            self.budget, self.on_check = whole, clock

    def counted(self, run, *, substeps: int):
        """``run(lambda0, jacobian)`` (a shooting's rollout, ``substeps`` per segment) that
        counts each call first."""

        def counted_run(lambda0, jacobian: bool):
            self.count(jacobian=jacobian, substeps=substeps)
            return run(lambda0, jacobian)

        return counted_run

    def count(self, *, jacobian: bool, substeps: int) -> None:
        """Count one rollout (``substeps`` per segment; ``jacobian``: with sensitivities, or with
        an adjoint sweep), first telling the race's clock."""
        if self.on_check is not None:
            self.on_check(self.value)
        self.rollouts += 1
        self.jacobian_rollouts += bool(jacobian)
        self.value += (JACOBIAN_EFFORT if jacobian else 1) * substeps / self.unit_substeps
        self._check()

    def charge(self, plain: float) -> None:
        """Count work done outside the shooting's rollouts, in plain rollouts (a start's own)."""
        self.rollouts += int(plain)
        self.value += plain
        self._check()

    def settle(self, result) -> None:
        """At the end of the attempt: where it ends becomes the one to beat if it met the target."""
        # the lock only where it may lower the value: the race ends an attempt past it (Race._cull)
        if self.offset + self.value < self.best.value and meets_target(result):
            with self.best.get_lock():
                self.best.value = min(self.best.value, self.offset + self.value)


class _Unshared:
    """The best effort where no other attempt runs: a plain value, its lock a no-op."""

    value = math.inf

    def get_lock(self):
        return contextlib.nullcontext()
