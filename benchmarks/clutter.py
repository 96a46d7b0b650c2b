"""The cost of obstacles: one Panda scene with 1, 10 and 100 obstacles, all but one beyond the
arm's reach (left out: redundancy.model.reach), with 10 within reach but off the path, and with
10 within reach and clear of the arm. ``python benchmarks/clutter.py [--out FILE.json]
[--rounds N] [--only NAME ...]``.

The scene is configs/panda_line_sphere.yaml with only ``clearance_target: 0.02`` in the
scheme; the extra spheres (radius 0.06 m) are drawn with seed 5: the far ones 3-5 m from the
world origin, the near ones 0.45-0.8 m from the shoulder and at least 0.35 m from every path
point (one of them, near8, lies by link 6's sweep: the solve must push the arm off it too),
the clear ones as the near ones and also at least 0.25 m from every link along least norm's
motion (twice the widened influence distance: they never carry a costate, and cost only the
queries that watch them). Each scene is solved by the global scheme in this process (one
attempt after another), the scenes in turn for ``--rounds`` rounds; the table gives the median
solve time of each against the one-obstacle scene's in the same round.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent


def scenes(folder: Path) -> dict[str, Path]:
    base = yaml.safe_load((ROOT / "configs" / "panda_line_sphere.yaml").read_text())
    base["scheme"] = {"name": "global-costate", "clearance_target": 0.02}
    rng = np.random.default_rng(5)
    start, end = np.array([0.307, 0.0, 0.487]), np.array(base["path"]["end"])
    path = start + np.linspace(0.0, 1.0, 101)[:, None] * (end - start)
    shoulder = np.array([0.0, 0.0, 0.333])

    def far(i):
        d = rng.normal(size=3)
        center = d / np.linalg.norm(d) * rng.uniform(3.0, 5.0)
        return {"name": f"far{i}", "shape": "sphere", "center": center.tolist(), "radius": 0.06}

    def near(i, name="near", clear=None):
        import redundancy

        while True:
            d = rng.normal(size=3)
            c = shoulder + d / np.linalg.norm(d) * rng.uniform(0.45, 0.8)
            if c[2] < 0.1 or np.min(np.linalg.norm(path - c, axis=1)) < 0.35:
                continue
            sphere = {"name": f"{name}{i}", "shape": "sphere", "center": c.tolist(), "radius": 0.06}
            probe = folder / "probe.yaml"
            probe.write_text(yaml.safe_dump(dict(base, obstacles=[sphere])))
            try:
                problem = redundancy.load(probe)  # clear of the arm at the start
            except redundancy.RedundancyError:
                continue
            if clear is not None:  # and of every link along least norm's motion
                if redundancy.solve(problem, scheme="least-norm").verdict["clearance"].value < clear:
                    continue
            return sphere

    made = {}
    for name, extra in (
        ("1", []),
        ("10 (9 beyond reach)", [far(i) for i in range(9)]),
        ("100 (99 beyond reach)", [far(i) for i in range(99)]),
        ("10 (9 within reach, off the path)", [near(i) for i in range(9)]),
        ("10 (9 within reach, clear of the arm)", [near(i, "clear", 0.25) for i in range(9)]),
    ):
        config = dict(base, name="clutter", obstacles=base["obstacles"] + extra)
        made[name] = folder / f"clutter_{len(made)}.yaml"
        made[name].write_text(yaml.safe_dump(config, sort_keys=False))
    return made


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--only", nargs="*", help="the scenes to solve (their names; the one-obstacle scene always)")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    import redundancy

    with tempfile.TemporaryDirectory() as tmp:
        files = scenes(Path(tmp))
        if args.only:
            files = {name: path for name, path in files.items() if name == "1" or name in args.only}
        problems = {name: redundancy.load(path) for name, path in files.items()}
        times: dict[str, list[float]] = {name: [] for name in problems}
        rows = {}
        for _ in range(args.rounds):
            for name, problem in problems.items():
                start = time.perf_counter()
                result = redundancy.solve(problem)
                times[name].append(time.perf_counter() - start)
                rows[name] = {
                    "obstacles": len(problem.obstacles),
                    "pairs": problem.proximity.size,
                    "pairs_out_of_reach": len(problem.proximity.out_of_reach),
                    "passed": result.verdict.passed,
                    "min_clearance": result.min_clearance,
                    "rollouts": (result.totals.rollouts if result.totals else None),
                }
    one = np.array(times["1"])
    for name, row in rows.items():
        row["solve_s"] = float(np.median(times[name]))
        row["x_one_obstacle"] = float(np.median(np.array(times[name]) / one))
    text = json.dumps(rows, indent=2)
    if args.out:
        args.out.write_text(text + "\n")
    print(text)
    return 0


def table(rows: dict) -> list[str]:
    """The rows as a Markdown table (BENCHMARKS.md)."""
    lines = [
        "| obstacles | pairs queried | left out | passed | min clearance (m) | rollouts | solve (s) | x one obstacle |",
        "|---|---:|---:|---|---:|---:|---:|---:|",
    ]
    for name, r in rows.items():
        lines.append(
            f"| {name} | {r['pairs']} | {r['pairs_out_of_reach']} | {'yes' if r['passed'] else 'no'} | "
            f"{r['min_clearance']:.4f} | {r['rollouts']} | {r['solve_s']:.2f} | {r['x_one_obstacle']:.2f} |"
        )
    return lines


if __name__ == "__main__":
    raise SystemExit(main())
