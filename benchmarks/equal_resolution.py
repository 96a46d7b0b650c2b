"""The global scheme's solve time against least norm at the *same* resolution, in one run.

``redundancy sweep`` compares each scheme with least norm as least norm runs by default
(DEFAULT_SUBSTEPS = 4 rollout steps per segment), while the global scheme, where it chooses its
settings, may choose fewer (1 on the generated 100-segment paths). This measures, per problem
and in one process: the global scheme's solve (one run), and least norm's rollout both at the
global scheme's chosen substeps and at its own default (the best of ``--repeats`` timings each).

    python benchmarks/equal_resolution.py SET_DIR [--out FILE.csv] [--repeats 3]

It prints per-problem rows and the medians; the ratio "vs LN same resolution" is the median
over problems of solve time / least-norm time at the same substeps.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

import redundancy
from redundancy.schemes import LeastNorm, make_scheme


def least_norm_time(problem, substeps: int, repeats: int) -> float:
    """The best of ``repeats`` least-norm solves at ``substeps`` steps per segment (s)."""
    scheme = LeastNorm(dataclasses.replace(problem.settings, name="least-norm", substeps=substeps))
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        scheme.solve(problem)
        best = min(best, time.perf_counter() - start)
    return float(best)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("set_dir")
    parser.add_argument("--out", help="per-problem rows as csv")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    configs = sorted(Path(args.set_dir).glob("*.yaml"))
    rows = []
    for config in configs:
        problem = redundancy.load(str(config))
        scheme = make_scheme(problem)
        substeps = scheme.settings.steps_per_segment
        start = time.perf_counter()
        result = scheme.solve(problem)
        solve = time.perf_counter() - start
        same = least_norm_time(problem, substeps, args.repeats)
        default = least_norm_time(problem, problem.settings.steps_per_segment, args.repeats)  # as configured
        met = result.target.met if result.target else None
        row = {
            "problem": problem.name,
            "substeps": substeps,
            "met": met,
            "solve_s": solve,
            "rollouts": (result.totals.rollouts if result.totals else None),
            "jacobian_rollouts": (result.totals.jacobian_rollouts if result.totals else None),
            "least_norm_same_s": same,
            "least_norm_default_s": default,
            "vs_least_norm_same": solve / same,
            "vs_least_norm_default": solve / default,
        }
        rows.append(row)
        print(
            f"{problem.name}: met {met}, {solve:.2f} s, {row['rollouts']} rollouts "
            f"({row['jacobian_rollouts']} with sensitivities); least norm {same * 1e3:.1f} ms at "
            f"{substeps} substeps, {default * 1e3:.1f} ms at its default: x{row['vs_least_norm_same']:.1f} "
            f"and x{row['vs_least_norm_default']:.1f}",
            flush=True,
        )
    if not rows:
        print(f"no *.yaml in {args.set_dir}", file=sys.stderr)
        return 2
    if args.out:
        with open(args.out, "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    median = {
        key: float(np.median([r[key] for r in rows]))
        for key in (
            "solve_s",
            "least_norm_same_s",
            "least_norm_default_s",
            "vs_least_norm_same",
            "vs_least_norm_default",
        )
    }
    p90 = float(np.percentile([r["vs_least_norm_same"] for r in rows], 90))
    print(
        f"{len(rows)} problems, {sum(bool(r['met']) for r in rows)} met; median solve {median['solve_s']:.3f} s; "
        f"least norm {median['least_norm_same_s'] * 1e3:.1f} ms at the same substeps, "
        f"{median['least_norm_default_s'] * 1e3:.1f} ms at its default; median ratio "
        f"x{median['vs_least_norm_same']:.1f} (same resolution, p90 x{p90:.1f}), "
        f"x{median['vs_least_norm_default']:.1f} (least norm's default)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
