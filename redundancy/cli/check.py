"""``redundancy check CONFIG TRAJECTORY.csv [--criteria problem|cppflow] [--json FILE] [--quiet]``:
the verdict of :mod:`redundancy.solver.checks` on any joint trajectory of a scene's path, ours
(``trajectory.csv``) or another planner's, so that peers are judged by the same rules.

The CSV has one row per path point: columns ``q1 .. qn`` (as trajectory.csv), or the robot's
joint names, or no header and exactly n numeric columns (rad). A ``t`` column, if there is one,
must give the path's times. Exit code: the verdict's (0 every check passes, 4 clearance target
not met, 5 path not followed, 7 collision, 8 a limit violated; 2 bad input).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from ..errors import ConfigError

__all__ = ["add_command", "command", "read_trajectory"]


def add_command(subparsers) -> None:
    check = subparsers.add_parser(
        "check", help="judge a joint trajectory (ours or another planner's) by every check a robot needs"
    )
    check.add_argument("config", help="the scene's YAML config, or a built-in scene name")
    check.add_argument("trajectory", type=Path, help="CSV: one row per path point, columns q1..qn or joint names")
    check.add_argument(
        "--criteria",
        choices=["problem", "cppflow"],
        default="problem",
        help="problem: the scene's limits and tolerances (default); cppflow: CppFlow's "
        "(position < 0.1 mm, rotation < 0.1 deg, steps < 7 deg, no collision)",
    )
    check.add_argument("--json", type=Path, metavar="FILE", help="also write the verdict as JSON")
    check.add_argument("--quiet", action="store_true", help="print only the verdict's line")


def read_trajectory(path: Path, joint_names: list[str], times: np.ndarray) -> np.ndarray:
    """The (N+1) x n joint values of a trajectory CSV (see the module docstring)."""
    try:
        rows = [row for row in csv.reader(path.read_text().splitlines()) if row]
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read trajectory: {exc}", field="TRAJECTORY") from None
    if not rows:
        raise ConfigError(f"{path} is empty", field="TRAJECTORY")
    n = len(joint_names)
    header = [c.strip() for c in rows[0]]
    try:
        [float(c) for c in header]
        body, header = rows, None
    except ValueError:
        body = rows[1:]
    if header is None:
        columns = list(range(n))
        if len(rows[0]) != n:
            raise ConfigError(
                f"{path}: {len(rows[0])} columns without a header; expected {n} joint values "
                "(or a header naming q1..qn or the joints)",
                field="TRAJECTORY",
            )
    else:
        for names in ([f"q{i + 1}" for i in range(n)], joint_names):
            if all(name in header for name in names):
                columns = [header.index(name) for name in names]
                break
        else:
            raise ConfigError(
                f"{path}: no columns q1..q{n} nor {', '.join(joint_names)} in the header", field="TRAJECTORY"
            )
    try:
        q = np.array([[float(row[c]) for c in columns] for row in body])
    except (ValueError, IndexError):
        raise ConfigError(f"{path}: a row is not {n} numbers in the joint columns", field="TRAJECTORY") from None
    if len(q) != len(times):
        raise ConfigError(f"{path} has {len(q)} rows; the scene's path has {len(times)} points", field="TRAJECTORY")
    if header is not None and "t" in header:
        t = np.array([float(row[header.index("t")]) for row in body])
        if not np.allclose(t, times, rtol=0.0, atol=1e-9 * max(1.0, times[-1])):
            raise ConfigError(
                f"{path}: its t column is not the path's times (dt {times[1] - times[0]:g} s)", field="TRAJECTORY"
            )
    return q


def command(args) -> int:
    from ..files import write_file
    from ..io.build import load
    from ..solver.checks import check_motion

    problem = load(args.config)
    q = read_trajectory(args.trajectory, problem.robot.joint_names, problem.path.times)
    verdict = check_motion(problem, q, criteria=args.criteria)
    status = verdict.status()
    if not args.quiet:
        for check in verdict.checks:
            print(check.line())
    word = "passes" if verdict.passed else "fails"
    print(
        f"{problem.name}: {args.trajectory} {word} every check ({args.criteria} criteria)"
        if verdict.passed
        else f"{problem.name}: {args.trajectory} {word}: {', '.join(c.name for c in verdict.failed())} "
        f"(exit {int(status.code)})"
    )
    if args.json is not None:
        try:
            write_file(args.json, json.dumps(verdict.record(), indent=2, allow_nan=False) + "\n")
        except OSError as exc:
            raise ConfigError(f"cannot write {args.json}: {exc.strerror or exc}", field="--json") from None
    return int(status.code)
