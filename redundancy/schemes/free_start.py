"""A free start (``q0: free``): any scheme solved from each of the problem's starts in turn.

The starts (``Problem.free_starts``: IK solutions of path point 0, the clearest first, each
distinct: redundancy.model.ik) are tried one after another, each a whole solve of the scheme from
that start with the start fixed; the first whose result passes every check (exit 0: converged,
the path followed, the verdict passed, the clearance target met) is the answer. Where none does,
the best by the race's ranking (redundancy.schemes.costate.race.rank; ties: the earlier start) is, with
its non-zero exit. One after another in a fixed order, so the answer is the same on every run.
``dp`` needs no attempts: its first layer is free (redundancy.schemes.dp.oracle).

The Result's ``free_start`` (redundancy.solver.sections.FreeStartRecord): the start taken
(``q0``, rad; ``start``, its place in the order, from 1),
how many were ``tried`` of how many ``starts``, whether it ``passed``, and each attempt's start,
exit code, minimum clearance and time.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from ..errors import SolveError
from ..solver.results import Result
from ..solver.sections import FreeStartAttempt, FreeStartRecord
from .base import Progress, Scheme
from .costate.race import rank

__all__ = ["FreeStart", "BY"]

#: how the start is chosen, for the record
BY = "attempts from each start in turn, the clearest first (redundancy.model.ik)"


class FreeStart(Scheme):
    """``scheme`` from each of the problem's free starts until one passes; ``make(problem)``
    builds the scheme for the problem from one start (the settings checked against it)."""

    def __init__(self, scheme: Scheme, make: Callable[[object], Scheme]) -> None:
        super().__init__(scheme.settings, limits=scheme.limits)
        self.scheme, self.make = scheme, make
        self.name = scheme.name  #: the scheme's: results and messages name it

    def record(self) -> dict:
        return self.scheme.record()

    def path_tolerance(self, problem) -> float | None:
        return self.scheme.path_tolerance(problem)

    def solve(self, problem, *, progress: Progress | None = None) -> Result:
        begin = time.perf_counter()
        starts = problem.free_starts or (problem.q0,)
        attempts, results, failure = [], [], None
        for index, q0 in enumerate(starts):
            if progress is not None and hasattr(progress, "describe"):
                progress.describe(f"{problem.name} {self.name}: start {index + 1} of {len(starts)}")
            fixed = problem.with_start(q0)
            record = {"start": index + 1, "q0": q0.tolist()}
            try:
                result = self.make(fixed).solve(fixed, progress=progress)
            except SolveError as exc:  # no motion from this start (a step the robot cannot take, ...)
                attempts.append(FreeStartAttempt(**record, exit=int(exc.exit_code), error=str(exc)))
                failure = failure or exc
                continue
            status = result.status()
            clearance = result.min_clearance
            attempts.append(
                FreeStartAttempt(
                    **record,
                    exit=int(status.code),
                    min_clearance=clearance if math.isfinite(clearance) else None,
                    wall_time_s=result.wall_time_s,
                )
            )
            results.append((index, result))
            if status.ok:
                break
        if not results:
            raise SolveError(f"{failure} (from each of the {len(starts)} free starts)", exit_code=failure.exit_code)
        passed = [(i, r) for i, r in results if attempts[i].exit == 0]
        index, best = passed[0] if passed else max(results, key=lambda item: (rank(item[1]), -item[0]))
        best.free_start = FreeStartRecord(
            best.problem.q0.tolist(),
            len(attempts),
            BY,
            start=index + 1,
            starts=len(starts),
            passed=bool(passed),
            attempts=attempts,
        )
        best.wall_time_s = time.perf_counter() - begin  # every attempt's
        return best
