"""Before/after figures of git revisions measured in one run:
``python benchmarks/compare_revisions.py BASE [REV ...] [--scenes ...] [--rounds R]``.

Each revision is exported (``git archive``, the repository is left alone) to a temporary
folder; then, round after round, a worker process per revision (``PYTHONPATH`` on that
export) times the rollouts of each scene: least-norm (integrator thesis), global costate
(thesis, exact) and the rollout with sensitivities, per path point, and the scene's solve. The
rounds alternate the revisions, so that the machine's slow phases hit them alike; each figure
is the min over rounds of medians. Ratios are to the first revision. A worker uses only
``redundancy.load``, ``make_scheme``, ``Scheme.solve`` and ``rollout``: any revision works.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

SCENES = ("panda_line_sphere", "panda_two_spheres_moving", "kinova_shelf", "thesis_horizontal")
ROWS = ("least-norm step", "costate step, one-step", "costate point, exact", "sensitivities point", "global solve")


def worker(scenes: list[str], number: int) -> None:
    """Print one JSON line of figures (us per path point; solve in ms) for this revision."""
    import copy
    import time
    from functools import partial  # each job's rollout bound to this scene's objects

    import numpy as np

    import redundancy
    from redundancy.schemes import make_scheme

    try:  # the layered layout (issue 11): a scheme's dynamics, the integrator as an argument
        from redundancy.solver.rollout import rollout

        layered = True
    except ImportError:  # before it: the scheme object carries its integrator
        from redundancy.rollout import rollout

        layered = False

    def median(fn, n):
        times = []
        for _ in range(n):
            start = time.perf_counter()
            fn()
            times.append(time.perf_counter() - start)
        return float(np.median(times))

    out = {}
    for name in scenes:
        problem = redundancy.load(name)
        segments = problem.path.targets.shape[0] - 1
        scheme = make_scheme(problem)
        start = time.perf_counter()
        lambda0 = np.asarray(scheme.solve(problem).shooting.lambda0)
        solve = time.perf_counter() - start
        least = make_scheme(problem, "least-norm")
        if layered:
            dynamics, s = scheme.dynamics(problem), problem.settings
            jobs = {
                "least-norm step": (partial(rollout, problem, least, integrator="one-step"), number),
                "costate step, one-step": (
                    partial(rollout, problem, dynamics, integrator="one-step", costate0=lambda0),
                    number,
                ),
                "costate point, exact": (
                    partial(rollout, problem, dynamics, integrator="exact", substeps=s.substeps, costate0=lambda0),
                    number,
                ),
                "sensitivities point": (
                    partial(
                        rollout,
                        problem,
                        dynamics,
                        integrator=s.integrator,
                        substeps=s.steps_per_segment,
                        costate0=lambda0,
                        sensitivities=True,
                    ),
                    max(1, number // 2),
                ),
            }
        else:
            least.integrator, least.substeps = "thesis", 1
            thesis, exact = copy.copy(scheme), copy.copy(scheme)
            thesis.integrator, thesis.substeps = "thesis", 1
            exact.integrator, exact.substeps = "exact", problem.scheme.substeps
            own = scheme
            jobs = {
                "least-norm step": (partial(rollout, problem, least), number),
                "costate step, one-step": (partial(rollout, problem, thesis, costate0=lambda0), number),
                "costate point, exact": (partial(rollout, problem, exact, costate0=lambda0), number),
                "sensitivities point": (
                    partial(rollout, problem, own, costate0=lambda0, sensitivities=True),
                    max(1, number // 2),
                ),
            }
        for fn, _ in jobs.values():
            fn()  # warm-up
        figures = {row: median(fn, n) * 1e6 / segments for row, (fn, n) in jobs.items()}
        figures["global solve"] = solve * 1e3
        out[name] = figures
    print(json.dumps(out))


def export(revision: str, folder: Path) -> Path:
    """The tree of ``revision`` in ``folder`` (git archive: the repository is not touched)."""
    folder.mkdir(parents=True)
    archive = subprocess.run(["git", "archive", "--format=tar", revision], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    return folder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("revisions", nargs="*", help="git revisions; the first is the reference")
    parser.add_argument("--scenes", nargs="+", default=list(SCENES))
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--number", type=int, default=5, help="calls per median")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.scenes, args.number)
        return
    if not args.revisions:
        parser.error("give at least one git revision")
    with tempfile.TemporaryDirectory(prefix="redundancy-revisions-") as tmp:
        trees = {rev: export(rev, Path(tmp) / f"rev{i}") for i, rev in enumerate(args.revisions)}
        best: dict[str, dict[str, dict[str, float]]] = {rev: {} for rev in trees}
        for r in range(args.rounds):
            for rev, tree in trees.items():
                done = subprocess.run(
                    [
                        sys.executable,
                        str(Path(__file__).resolve()),
                        "--worker",
                        "--number",
                        str(args.number),
                        "--scenes",
                        *args.scenes,
                    ],
                    capture_output=True,
                    text=True,
                    env={**os.environ, "PYTHONPATH": str(tree)},
                    cwd=tmp,
                )
                if done.returncode != 0:
                    sys.exit(f"worker for {rev} failed:\n{done.stderr}")
                line = done.stdout
                for scene, figures in json.loads(line.strip().splitlines()[-1]).items():
                    mine = best[rev].setdefault(scene, {})
                    for row, value in figures.items():
                        mine[row] = min(mine.get(row, float("inf")), value)
            print(f"round {r + 1}/{args.rounds} done", file=sys.stderr)
    base = args.revisions[0]
    header = " | ".join(f"{rev} | ratio" for rev in args.revisions[1:])
    print(f"| scene | row | {base} | {header} |")
    print("|---|---|---:|" + "---:|---:|" * (len(args.revisions) - 1))
    for scene in args.scenes:
        for row in ROWS:
            ref = best[base][scene][row]
            unit = "ms" if row == "global solve" else "us"
            cells = " | ".join(
                f"{best[rev][scene][row]:.4g} {unit} | {best[rev][scene][row] / ref:.3f}" for rev in args.revisions[1:]
            )
            print(f"| {scene} | {row} | {ref:.4g} {unit} | {cells} |")


if __name__ == "__main__":
    main()
