"""The benchmark harness's commands (:mod:`redundancy.harness`), thin over it.

    redundancy bench [--quick] [--out FILE] [--scenes NAME ...] [--no-pink]
    redundancy problems generate --robot NAME --count N --seed S --out DIR [--task position|pose]
                                 [--scene sphere|clutter] [--clearance-target D] [--max-attempts A]
    redundancy sweep SET_DIR [--schemes least-norm,global-costate] [--workers N] --out DIR
                             [--timeout S] [--keep-runs] [--engine local|ray] [--address ADDR]
    redundancy scoreboard DIR... --out DIR

:func:`add_bench_command` and :func:`add_commands` register them on the ``redundancy``
command's subparsers and :func:`command` runs them (exit codes as the command's: 0 ok, 2 bad
input, 3 a problem that could not be generated within its attempts).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ..harness.engines import ENGINES
from ..harness.generate import SCENE_KINDS
from ..harness.robots import DEFAULT_TARGET, MAX_ATTEMPTS, ROBOTS

__all__ = ["add_bench_command", "add_commands", "command"]


def add_bench_command(subparsers) -> None:
    """Add ``bench`` to an argparse subparsers object."""
    bench = subparsers.add_parser(
        "bench", help="time the per-step hot path and solves (and pink) on the built-in scenes"
    )
    bench.add_argument("--quick", action="store_true", help="one call per figure: a smoke run, not figures")
    bench.add_argument("--out", type=Path, metavar="FILE", help="write the report: JSON (.json) or Markdown")
    bench.add_argument("--scenes", nargs="+", metavar="NAME", help="built-in scenes (default: the four benchmarked)")
    bench.add_argument("--no-pink", action="store_true", help="skip pink's rows")
    bench.set_defaults(harness_run=_bench)


def add_commands(subparsers) -> None:
    """Add ``problems`` (action ``generate``), ``sweep`` and ``scoreboard`` to an argparse subparsers object."""
    problems = subparsers.add_parser("problems", help="generate benchmark problem sets")
    actions = problems.add_subparsers(dest="problems_action", required=True, metavar="ACTION")
    gen = actions.add_parser("generate", help="write N reproducible, feasible-by-construction problems")
    gen.add_argument("--robot", required=True, choices=sorted(ROBOTS), help="panda, kinova or planar")
    gen.add_argument("--count", type=int, required=True, metavar="N", help="number of problems")
    gen.add_argument("--seed", type=int, required=True, metavar="S", help="the same seed gives the same files")
    gen.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for the YAML files and index.json")
    gen.add_argument(
        "--task",
        choices=["position", "pose"],
        default="position",
        help="position rows, or a full pose (7-DOF arms; one redundant DOF)",
    )
    gen.add_argument(
        "--scene",
        choices=SCENE_KINDS,
        default="sphere",
        help="sphere: one sphere on a line (default); clutter: 3-8 obstacles of mixed shapes on a "
        "line, polyline or arc (7-DOF arms)",
    )
    planar = ROBOTS["planar"].scale
    gen.add_argument(
        "--clearance-target",
        type=float,
        metavar="D",
        help=f"model units (default {DEFAULT_TARGET:g} m; {DEFAULT_TARGET * planar:g} for the planar "
        f"arm, {planar:g} times larger)",
    )
    gen.add_argument(
        "--max-attempts",
        type=int,
        default=MAX_ATTEMPTS,
        metavar="A",
        help=f"starts drawn per problem before giving up (default {MAX_ATTEMPTS})",
    )
    gen.add_argument("--quiet", action="store_true", help="print nothing on success")
    gen.set_defaults(harness_run=_generate)

    sw = subparsers.add_parser("sweep", help="run schemes over a problem set in parallel: results.csv, summary.json")
    sw.add_argument("set_dir", type=Path, metavar="SET_DIR", help="a folder of problems (index.json or *.yaml)")
    sw.add_argument("--schemes", default="least-norm,global-costate", help="comma-separated scheme names")
    sw.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="jobs run at once (default: the number of CPUs; with Ray, the cluster's)",
    )
    sw.add_argument(
        "--engine",
        choices=ENGINES,
        default="local",
        help="local: processes on this machine (default); ray: Ray tasks, on a cluster "
        "with --address (needs the ray extra)",
    )
    sw.add_argument(
        "--address",
        metavar="ADDR",
        help="the Ray cluster: auto, HOST:PORT or ray://HOST:10001 (default: RAY_ADDRESS, "
        "else a local Ray started for the sweep)",
    )
    sw.add_argument(
        "--out", type=Path, required=True, metavar="DIR", help="results folder; a rerun skips the jobs recorded there"
    )
    sw.add_argument("--timeout", type=float, metavar="S", help="seconds per job (default: none)")
    sw.add_argument(
        "--keep-runs",
        action="store_true",
        help="keep each job's outputs (trajectory.csv, summary.json, figures) in DIR/runs/",
    )
    sw.add_argument("--quiet", action="store_true", help="print nothing on success")
    sw.set_defaults(harness_run=_sweep)

    board = subparsers.add_parser("scoreboard", help="combine sweeps' summary.json into one figure and table")
    board.add_argument("dirs", type=Path, nargs="+", metavar="DIR", help="sweep folders (each with summary.json)")
    board.add_argument(
        "--out", type=Path, required=True, metavar="DIR", help="folder for scoreboard.png and scoreboard.md"
    )
    board.add_argument("--quiet", action="store_true", help="print nothing on success")
    board.set_defaults(harness_run=_scoreboard)


def command(args: argparse.Namespace) -> int:
    """Run the command parsed by a parser built with :func:`add_bench_command` or
    :func:`add_commands`; the exit code (errors are the command line's to report:
    redundancy.cli.main)."""
    return args.harness_run(args)


def _bench(args) -> int:
    """``redundancy bench``: measure (:func:`redundancy.harness.scenes.run`), print the table,
    write ``--out``."""
    from ..errors import ConfigError, ExitCode
    from ..harness.scenes import SCENES, format_table, run, write
    from ..io.build import builtin_configs

    scenes = list(args.scenes or SCENES)
    known = builtin_configs()
    for i, name in enumerate(scenes):
        if name not in known:
            raise ConfigError(f"unknown built-in scene {name!r}; scenes: {', '.join(known)}", field=f"--scenes[{i}]")
    out = args.out
    if out is not None and Path(out).is_dir():
        raise ConfigError(f"{out} is a folder; give a file name such as bench.json", field="--out")
    report = run(quick=args.quick, scenes=scenes, pink=not args.no_pink)
    m = report["machine"]
    print(
        f"{report['command']}: {m['nproc']} cores, Python {m['python']}, numpy {m['numpy']}, "
        f"pinocchio {m['pinocchio']}, pink {m['pink']}; min of medians over {report['repeats']} "
        f"rounds of {report['number']} calls"
    )
    print(format_table(report))
    if out is not None:
        try:
            write(report, Path(out))
        except OSError as exc:
            raise ConfigError(f"cannot write {out}: {exc.strerror or exc}", field="--out") from None
        print(f"wrote {out}")
    return int(ExitCode.OK)


def _generate(args) -> int:
    from tqdm import tqdm

    from ..harness.sets import generate_set

    start = time.perf_counter()
    with tqdm(
        total=args.count,
        desc=f"generate {args.robot} {args.scene} {args.task}",
        unit="problem",
        file=sys.stderr,
        disable=args.quiet or not sys.stderr.isatty(),
    ) as bar:
        problems = generate_set(
            robot=args.robot,
            count=args.count,
            seed=args.seed,
            out=args.out,
            task=args.task,
            scene=args.scene,
            clearance_target=args.clearance_target,
            max_attempts=args.max_attempts,
            progress=lambda done: bar.update(done - bar.n),
        )
    if not args.quiet:
        ln = [p.meta["least_norm_min_clearance"] for p in problems]
        w = [p.meta["witness_min_clearance"] for p in problems]
        print(
            f"wrote {len(problems)} problems and index.json to {args.out} in "
            f"{time.perf_counter() - start:.1f} s: least-norm min clearance "
            f"{min(ln):.4g} to {max(ln):.4g}, witness {min(w):.4g} to {max(w):.4g} "
            f"(target {problems[0].meta['clearance_target']:g})"
        )
    return 0


def _sweep(args) -> int:
    from ..harness.sweep import sweep

    summary = sweep(
        args.set_dir,
        schemes=args.schemes,
        workers=args.workers,
        out=args.out,
        timeout=args.timeout,
        keep_runs=args.keep_runs,
        engine=args.engine,
        address=args.address,
    )
    if not args.quiet:
        for scheme, s in summary["schemes"].items():
            median = s["median_solve_time_s"]
            ratio = s.get("median_solve_time_vs_least_norm")
            print(
                f"{scheme}: {s['successes']}/{s['jobs']} succeeded, median solve "
                + ("-" if median is None else f"{median:.3g} s")
                + ("" if ratio is None or scheme == "least-norm" else f" ({ratio:.3g} x least-norm)")
            )
        print(
            f"ran {summary['jobs_run']} job(s) in {summary['sweep_time_s']:.1f} s ({args.engine}); wrote "
            f"{args.out}/results.csv, summary.json, scoreboard.png"
        )
    return 0


def _scoreboard(args) -> int:
    from ..harness.scoreboard import write_scoreboard

    written = write_scoreboard(args.dirs, args.out)
    if not args.quiet:
        print(f"wrote {', '.join(str(p) for p in written)}")
    return 0
