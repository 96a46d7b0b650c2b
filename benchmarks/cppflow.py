"""CppFlow's two Panda problems solved by a scheme and checked by CppFlow's criteria, in one run.

    python benchmarks/cppflow.py [--schemes global-costate,least-norm] [--out FILE.json]

For each of ``configs/cppflow/panda__1cube.yaml`` and ``panda__2cubes.yaml`` and each scheme:
the solve time (s; the problem's load and its IK start excluded), exit status, the worst value
of each criterion (redundancy.harness.cppflow) and whether all hold. One least-norm rollout of the
same path is timed too, for the ratio.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import redundancy
from redundancy.harness.cppflow import cppflow_check

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--schemes", default="global-costate")
    parser.add_argument("--out", help="the rows as JSON")
    args = parser.parse_args(argv)
    rows = []
    for name in ("panda__1cube", "panda__2cubes"):
        problem = redundancy.load(str(ROOT / "configs" / "cppflow" / f"{name}.yaml"))
        start = time.perf_counter()
        redundancy.solve(problem, scheme="least-norm")
        least_norm = time.perf_counter() - start
        for scheme in args.schemes.split(","):
            start = time.perf_counter()
            result = redundancy.solve(problem, scheme=scheme)
            solve = time.perf_counter() - start
            check = cppflow_check(result)
            row = {
                "problem": name,
                "scheme": scheme,
                "solve_time_s": solve,
                "least_norm_rollout_s": least_norm,
                "vs_least_norm": solve / least_norm,
                "exit_code": int(result.status().code),
                "clearance_target_met": (result.target.met if result.target else None),
                "rollouts": (result.totals.rollouts if result.totals else None),
                "jacobian_rollouts": (result.totals.jacobian_rollouts if result.totals else None),
                **check.record(),
            }
            rows.append(row)
            print(json.dumps(row), flush=True)
    if args.out:
        Path(args.out).write_text(json.dumps(rows, indent=1) + "\n")
    return 0 if all(r["passed"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
