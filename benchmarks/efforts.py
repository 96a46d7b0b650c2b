"""The effort each solve of a problem set spends with no effort budget: where to set the default.

The global scheme's effort (plain rollouts of the path on the race's one timeline, a rollout with
sensitivities counted as 4: redundancy.schemes.costate.race) is counted, not timed, so it is the same on
any machine and under any load. This solves every problem of a set with ``effort_budget`` lifted
(1e12) and writes one row per problem: exit code, whether the target was met, min clearance,
``effort`` (summary.json's: the furthest point an attempt reached) and the attempt that won.
A problem whose effort is below the chosen budget (redundancy.schemes.defaults.EFFORT_BUDGET)
gets the same answer with the budget.

    python benchmarks/efforts.py SET_DIR --out FILE.csv
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import statistics
import time
from pathlib import Path

import redundancy

COLUMNS = ("problem", "exit_code", "clearance_target_met", "min_clearance", "effort", "attempt_won", "solve_time_s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("set_dir", type=Path)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    rows = []
    with args.out.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(COLUMNS)
        for path in sorted(args.set_dir.glob("*.yaml")):
            problem = redundancy.load(path)
            settings = dataclasses.replace(problem.settings, effort_budget=1e12)
            start = time.perf_counter()
            result = redundancy.solve(dataclasses.replace(problem, settings=settings))
            met, race = result.target is not None and result.target.met, result.race
            row = (
                problem.name,
                int(result.status().code),
                str(bool(met)).lower(),
                result.min_clearance,
                race.effort if race else None,
                race.attempt_won if race else None,
                round(time.perf_counter() - start, 3),
            )
            writer.writerow(row)
            handle.flush()
            rows.append(row)
            print(*row, sep="\t", flush=True)
    efforts = sorted(row[4] for row in rows)
    print(
        f"{sum(row[1] == 0 for row in rows)}/{len(rows)} exit 0; effort median {statistics.median(efforts):.0f}, "
        f"largest {efforts[-1]:.0f}"
    )


if __name__ == "__main__":
    main()
