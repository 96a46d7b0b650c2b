"""BENCHMARKS.md from a clean checkout: ``python benchmarks/report.py [--work DIR] [--render-only] [--generate]``.

Its inputs are the problem sets of ``SETS`` in ``benchmarks/sets/`` (written by ``redundancy
problems generate`` with the seeds stated there; ``--generate`` writes them anew, byte-identical,
in about 4 hours). In order, into ``--work`` (default ``results/benchmarks``; what exists there
already is kept, so an interrupted run resumes where it stopped):

1. a sweep of each set over ``SCHEMES`` (and dp on the planar arm: its labels), judged by the verdict;
2. CppFlow's two Panda problems by the global scheme and dp, with CppFlow's criteria and ours;
3. ``benchmarks/clutter.py``: one scene with 1, 10 and 100 obstacles, within reach or beyond;
4. ``redundancy bench``: the per-step figures and pink on the same Panda scene;

then BENCHMARKS.md, stamped with the commit, the machine and how long the run took (about 1.5
hours on the 2-core machine: the sweeps take most of it), and README.md's scoreboard table.
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
#: the report's inputs: the generated sets, one folder each (benchmarks/sets/README.md)
SET_ROOT = ROOT / "benchmarks" / "sets"
#: (folder, robot, task, problems, seed, scene): one sphere on a line, or clutter (3-8 obstacles of mixed
#: shapes on a line, polyline or arc; redundancy.harness.clutter)
SETS = [
    ("panda_position", "panda", "position", 50, 41, "sphere"),
    ("kinova_position", "kinova", "position", 50, 41, "sphere"),
    ("planar_position", "planar", "position", 50, 41, "sphere"),
    ("panda_pose", "panda", "pose", 20, 43, "sphere"),
    ("panda_clutter_position", "panda", "position", 50, 61, "clutter"),
    ("kinova_clutter_position", "kinova", "position", 50, 61, "clutter"),
]
SCENE_TITLES = {"sphere": "one sphere on a line", "clutter": "clutter: 3-8 obstacles, line, polyline or arc"}
SCHEMES = "least-norm,global-costate,qp-dampers,gradient-projection"
#: README's scoreboard: its columns (scheme, heading) and each set's name there
README_SCHEMES = (
    ("global-costate", "global-costate"),
    ("qp-dampers", "qp-dampers"),
    ("gradient-projection", "gradient projection"),
    ("least-norm", "least norm"),
)
ROBOT_TITLES = {"panda": "Panda", "kinova": "Kinova Gen3", "planar": "planar 3R"}
#: the lines of README.md between which report.py writes the scoreboard table
README_MARKS = ("<!-- scoreboard: written by benchmarks/report.py -->", "<!-- /scoreboard -->")
CPPFLOW = ("panda__1cube", "panda__2cubes")


def _commit() -> str:
    git = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True)
    return git.stdout.strip()


def _ran(work: Path, step: str) -> None:
    """Record the commit ``step`` ran at in ``work/commits.json`` (the report says so where it differs)."""
    path = work / "commits.json"
    commits = json.loads(path.read_text()) if path.is_file() else {}
    commits[step] = _commit()
    path.write_text(json.dumps(commits, indent=2) + "\n")


def _redundancy(*args: str) -> int:
    return subprocess.run([sys.executable, "-m", "redundancy", *args], cwd=ROOT).returncode


def generate(name: str, robot: str, task: str, count: int, seed: int, scene: str) -> None:
    """The set ``name`` of SETS written anew into SET_ROOT (problem i draws from its own seed, so
    the files are those shipped); a set that cannot be generated stops the run (SystemExit)."""
    options = f"--robot {robot} --task {task} --count {count} --seed {seed} --scene {scene} --max-attempts 1000"
    code = _redundancy("problems", "generate", *options.split(), "--out", str(SET_ROOT / name), "--quiet")
    if code != 0:
        raise SystemExit(f"generating the set {name} failed (exit {code}): no sweep of a partial set")


def sweep_sets(work: Path) -> None:
    """Each set of SETS swept, unless ``work`` holds its sweep already (its summary.json)."""
    for name, robot, *_ in SETS:
        sweep = work / "sweeps" / name
        if not (SET_ROOT / name / "index.json").is_file():
            raise SystemExit(f"no set {SET_ROOT / name}: write it with --generate")
        if not (sweep / "summary.json").is_file():
            schemes = SCHEMES + (",dp" if robot == "planar" else "")
            options = f"--schemes {schemes} --workers 2 --timeout 600 --quiet"
            _redundancy("sweep", str(SET_ROOT / name), *options.split(), "--out", str(sweep))
            _ran(work, f"sweep {name}")


def cppflow(work: Path) -> None:
    out = work / "cppflow.json"
    if out.is_file():
        return
    import redundancy
    from redundancy.solver.checks import check_motion

    rows = []
    for name in CPPFLOW:
        for scheme in ("global-costate", "dp"):
            problem = redundancy.load(ROOT / "configs" / "cppflow" / f"{name}.yaml", scheme=scheme)
            start = time.perf_counter()
            try:
                result = redundancy.solve(problem)
            except redundancy.SolveError as exc:
                rows.append(
                    {
                        "problem": name,
                        "scheme": scheme,
                        "exit_code": int(exc.exit_code),
                        "error": str(exc),
                        "wall_time_s": time.perf_counter() - start,
                    }
                )
                continue
            cpp = check_motion(problem, result.q, criteria="cppflow")
            rows.append(
                {
                    "problem": name,
                    "scheme": scheme,
                    "exit_code": int(result.status().code),
                    "wall_time_s": time.perf_counter() - start,
                    "cppflow_passed": cpp.passed,
                    "cppflow_failed": [c.name for c in cpp.failed()],
                    "failed": [c.name for c in result.verdict.failed()],
                    "min_clearance": result.verdict["clearance"].value,
                    "max_joint_step_deg": float(np.degrees(cpp["step"].value)),
                }
            )
    out.write_text(json.dumps(rows, indent=2) + "\n")
    _ran(work, "cppflow")


def clutter(work: Path) -> None:
    if not (work / "clutter.json").is_file():
        subprocess.run(
            [sys.executable, str(ROOT / "benchmarks" / "clutter.py"), "--out", str(work / "clutter.json")],
            cwd=ROOT,
            check=True,
        )
        _ran(work, "clutter")


def bench(work: Path) -> None:
    if not (work / "bench.json").is_file():
        _redundancy("bench", "--out", str(work / "bench.json"))
        _ran(work, "bench")


# --- the report ------------------------------------------------------------------------------
def _rows(sweep: Path) -> dict[str, dict[str, dict]]:
    import csv

    table: dict[str, dict[str, dict]] = {}
    with (sweep / "results.csv").open() as f:
        for row in csv.DictReader(f):
            table.setdefault(row["scheme"], {})[row["problem"]] = row
    return table


def _time(row) -> float | None:
    return float(row["solve_time_s"]) if row.get("solve_time_s") else None


def set_table(name: str, work: Path) -> list[str]:
    rows = _rows(work / "sweeps" / name)
    least = {p: _time(r) for p, r in rows.get("least-norm", {}).items()}
    lines = [
        "| scheme | passed | exit codes | failed checks | median solve (s) | x least norm: median | p90 |",
        "|---|---:|---|---|---:|---:|---:|",
    ]
    for scheme in sorted(rows, key=lambda s: (s != "global-costate", s)):
        mine = rows[scheme]
        passed, _, ratios = _passed_and_ratios(mine, least)
        codes: dict[str, int] = {}
        failed: dict[str, int] = {}
        for r in mine.values():
            codes[r["exit_code"]] = codes.get(r["exit_code"], 0) + 1
            for check in r["failed_checks"].split():
                failed[check] = failed.get(check, 0) + 1
        times = [t for t in (_time(r) for r in mine.values()) if t is not None]
        lines.append(
            f"| {scheme} | {passed}/{len(mine)} | "
            + ", ".join(f"{k}: {v}" for k, v in sorted(codes.items(), key=lambda kv: int(kv[0])))
            + " | "
            + (", ".join(f"{k} {v}" for k, v in sorted(failed.items())) or "-")
            + f" | {np.median(times):.3g} | {np.median(ratios):.3g} | {np.percentile(ratios, 90):.3g} |"
        )
    return lines


def _passed_and_ratios(rows: dict[str, dict], least: dict[str, float | None]) -> tuple[int, int, list[float]]:
    """(passed, problems, each solve time over least norm's on the same problem) of one scheme's
    rows of a sweep."""
    passed = sum(r["success"] == "true" for r in rows.values())
    ratios = [_time(r) / least[p] for p, r in rows.items() if _time(r) and least.get(p)]
    return passed, len(rows), ratios


def readme_scoreboard(work: Path) -> list[str]:
    """README's scoreboard: per set, each scheme's passed count and median x least norm."""
    heads = " | ".join(head for _, head in README_SCHEMES)
    lines = [f"| set (problems, seed) | {heads} |", "|---" * (len(README_SCHEMES) + 1) + "|"]
    for name, robot, task, count, seed, scene in SETS:
        if not (work / "sweeps" / name / "results.csv").is_file():
            continue
        rows = _rows(work / "sweeps" / name)
        least = {p: _time(r) for p, r in rows.get("least-norm", {}).items()}
        cells = []
        for scheme, _ in README_SCHEMES:
            passed, total, ratios = _passed_and_ratios(rows.get(scheme, {}), least)
            cell = f"{passed}/{total}" if scheme == "least-norm" else f"{passed}/{total}, {np.median(ratios):.2g}x"
            cells.append(f"**{cell}**" if scheme == "global-costate" else cell)
        title = f"{ROBOT_TITLES[robot]} {'clutter ' if scene == 'clutter' else ''}{task}"
        lines.append(f"| {title} ({count}, {seed}) | " + " | ".join(cells) + " |")
    return lines


def write_readme_scoreboard(work: Path) -> None:
    """README.md's lines between README_MARKS replaced by :func:`readme_scoreboard`."""
    readme = ROOT / "README.md"
    text = readme.read_text()
    begin, end = (text.index(mark) for mark in README_MARKS)
    table = "\n".join(readme_scoreboard(work))
    readme.write_text(text[: begin + len(README_MARKS[0])] + "\n" + table + "\n" + text[end:])


def dp_labels(name: str, work: Path) -> list[str]:
    """The planar set labelled by dp: a problem is feasible where dp's motion meets its target."""
    rows = _rows(work / "sweeps" / name)
    if "dp" not in rows:
        return []
    feasible = {p for p, r in rows["dp"].items() if r["success"] == "true" or "acceleration" == r["failed_checks"]}
    lines = [
        f"dp labels {len(feasible)} of {len(rows['dp'])} feasible (its motion keeps the target within the "
        "step and speed bounds; its graph cannot hold acceleration)."
    ]
    for scheme in ("global-costate", "qp-dampers", "gradient-projection"):
        mine = rows.get(scheme, {})
        on = sum(mine[p]["success"] == "true" for p in feasible if p in mine)
        off = sum(r["success"] == "true" for p, r in mine.items() if p not in feasible)
        lines.append(f"- {scheme}: passes {on} of the {len(feasible)} feasible; of the others it passes {off}.")
    return lines


def render(work: Path, seconds: float | None) -> str:
    """BENCHMARKS.md from what ``work`` holds, stamped with the commit its steps ran at (where
    they ran at several, the current one and each step's)."""
    import os

    ran = json.loads((work / "commits.json").read_text()) if (work / "commits.json").is_file() else {}
    commits = set(ran.values())
    commit = commits.pop() if len(commits) == 1 else _commit()
    machine = f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"
    out = [
        "# Benchmarks",
        "",
        f"The figures at commit `{commit}` on {machine} (`python benchmarks/report.py`"
        + (f", which ran its steps in {seconds / 3600:.1f} h" if seconds else "")
        + "). Speed is measured here, never asserted in "
        "tests; the machine has slow phases, so the figures that matter are ratios taken in one run.",
        "",
    ]
    earlier = {step: c for step, c in ran.items() if c != commit}
    if earlier:
        out += [
            "Steps run at another commit (kept in `--work`): "
            + "; ".join(f"{step} at `{c}`" for step, c in earlier.items())
            + ".",
            "",
        ]
    out += [
        "![every scheme's pass rate against its median solve time, per set](benchmarks/scoreboard.png)",
        "",
        "## Generated problem sets, judged by the verdict",
        "",
        "Each set of `benchmarks/sets/` by `redundancy problems generate` (feasible by construction: a witness "
        "motion within every limit keeps the clearance target), 1 s paths, only `clearance_target` in the scheme, "
        "every limit on (the URDF's position and speed, the datasheet's acceleration, 7 degrees a step, no "
        "self-collision). "
        "A job passes when every check of the verdict passes. Solve time against least norm's on the same "
        "problem in the same sweep (`--workers 2`).",
        "",
    ]
    for name, robot, task, count, seed, scene in SETS:
        if not (work / "sweeps" / name / "results.csv").is_file():
            continue
        out += [
            f"### {robot} {task}, {SCENE_TITLES[scene]}, {count} problems, seed {seed}",
            "",
            *set_table(name, work),
            "",
        ]
        out += [line for line in dp_labels(name, work)] + ([""] if dp_labels(name, work) else [])
    cpp = work / "cppflow.json"
    if cpp.is_file():
        out += [
            "## CppFlow's Panda problems",
            "",
            "| problem | scheme | exit | CppFlow's criteria | our verdict fails | "
            "min clearance (m) | largest step (deg) | s |",
            "|---|---|---:|---|---|---:|---:|---:|",
        ]
        for r in json.loads(cpp.read_text()):
            if "error" in r:
                out.append(
                    f"| {r['problem']} | {r['scheme']} | {r['exit_code']} | - | {r['error'][:60]} | | | "
                    f"{r['wall_time_s']:.1f} |"
                )
                continue
            out.append(
                f"| {r['problem']} | {r['scheme']} | {r['exit_code']} | "
                f"{'pass' if r['cppflow_passed'] else 'fail: ' + ', '.join(r['cppflow_failed'])} | "
                f"{', '.join(r['failed']) or '-'} | {r['min_clearance']:.4f} | {r['max_joint_step_deg']:.2f} | "
                f"{r['wall_time_s']:.1f} |"
            )
        out.append("")
    if (work / "clutter.json").is_file():
        sys.path.insert(0, str(ROOT / "benchmarks"))
        from clutter import table

        out += [
            "## Many obstacles (`benchmarks/clutter.py`)",
            "",
            "`panda_line_sphere` with only the clearance target and extra spheres: pairs that no configuration "
            "brings within the margin are left out of the queries (`redundancy/model/reach.py`); within reach, "
            "pairs with no costate are watched by their clearances alone (`redundancy/model/distance_queries.py`)."
            " The spheres off the path include one by link 6's sweep (a harder solve); those clear of the arm "
            "never come within the influence distance. Solve time against the one-obstacle scene's in the same "
            "round.",
            "",
            *table(json.loads((work / "clutter.json").read_text())),
            "",
        ]
    if (work / "bench.json").is_file():
        sys.path.insert(0, str(ROOT))
        from redundancy.harness.scenes import format_table

        out += [
            "## The hot path (`redundancy bench`)",
            "",
            format_table(json.loads((work / "bench.json").read_text())),
            "",
        ]
    return "\n".join(out).rstrip() + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--work", type=Path, default=ROOT / "results" / "benchmarks")
    parser.add_argument("--render-only", action="store_true", help="write BENCHMARKS.md from what --work holds")
    parser.add_argument("--generate", action="store_true", help="first write the sets of benchmarks/sets anew")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    if args.generate:
        for spec in SETS:
            generate(*spec)
    if not args.render_only:
        sweep_sets(args.work)
        cppflow(args.work)
        clutter(args.work)
        bench(args.work)
    sweeps = [str(work) for work in sorted((args.work / "sweeps").glob("*")) if (work / "summary.json").is_file()]
    if sweeps:  # the figure BENCHMARKS.md shows: every set's success rate against its solve time
        _redundancy("scoreboard", *sweeps, "--out", str(args.work / "scoreboard"), "--quiet")
        shutil.copyfile(args.work / "scoreboard" / "scoreboard.png", ROOT / "benchmarks" / "scoreboard.png")
    run = args.work / "run.json"  # how long the last run of the steps took, for a later --render-only
    if not args.render_only:
        run.write_text(json.dumps({"seconds": time.perf_counter() - start, "commit": _commit()}) + "\n")
    seconds = json.loads(run.read_text())["seconds"] if run.is_file() else None
    text = render(args.work, seconds)
    (ROOT / "BENCHMARKS.md").write_text(text)
    write_readme_scoreboard(args.work)
    print(f"wrote {ROOT / 'BENCHMARKS.md'} and README.md's scoreboard")
    return 0


if __name__ == "__main__":
    sys.exit(main())
