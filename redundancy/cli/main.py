"""The ``redundancy`` command: thin over the library.

    redundancy run CONFIG [--out DIR] [--scheme NAME] [--html FILE] [--no-figures] [--quiet]
                          [--horizon H --period P] [--retime]
    redundancy view CONFIG [--scheme NAME] [--geometry KIND] [--duration S] [--open]
    redundancy reproduce thesis [--out DIR] [--quiet]
    redundancy bench [--quick] [--out FILE] [--scenes NAME ...] [--no-pink]
    redundancy problems generate --robot NAME --count N --seed S --out DIR [--task position|pose]
    redundancy sweep SET_DIR --schemes a,b --workers N --out DIR [--timeout S] [--engine local|ray]
    redundancy scoreboard DIR... --out DIR
    redundancy compare CONFIG [--schemes a,b,...] [--out DIR]
    redundancy check CONFIG TRAJECTORY.csv [--criteria problem|cppflow] [--json FILE]
    redundancy srdf URDF --out FILE [--samples N] [--seed S] [--package-dir D ...]

Exit codes are :class:`redundancy.errors.ExitCode`: 0 every check passes, 2 bad input, 3 not
converged, 4 clearance target not met, 5 path not followed, 6 reproduction out of tolerance,
7 collision (an obstacle or the robot itself), 8 a joint limit violated (position, speed,
acceleration, step), 1 a bug. User mistakes print one line, never a traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import ConfigError, ExitCode, RedundancyError

if TYPE_CHECKING:
    from ..solver.sections import FreeStartRecord

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="redundancy", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = sub.add_parser("run", help="solve one scene and write trajectory.csv, summary.json, figures")
    run.add_argument("config", help="a YAML config, or a built-in scene name (e.g. thesis_horizontal)")
    run.add_argument("--out", type=Path, help="output folder (default: results/<scene>)")
    run.add_argument("--scheme", help="override the config's scheme.name")
    run.add_argument(
        "--html",
        type=Path,
        metavar="FILE",
        help="also save the animation as one self-contained HTML page (opens offline)",
    )
    run.add_argument(
        "--horizon",
        type=float,
        metavar="H",
        help="run the moving-horizon controller: re-solve over the next H s of the path "
        "(default with --period: half the path's duration)",
    )
    run.add_argument(
        "--period",
        type=float,
        metavar="P",
        help="re-solve every P s (default with --horizon: a twentieth of the path's duration)",
    )
    run.add_argument(
        "--retime",
        action="store_true",
        help="retime the solved motion time-optimally under the speed and acceleration limits "
        "(as path.timing: free): trajectory_timed.csv, its duration in summary.json",
    )
    _view_options(run)
    run.add_argument("--no-figures", action="store_true", help="write trajectory.csv and summary.json only")
    run.add_argument("--quiet", action="store_true", help="no progress bar, no summary on stdout")

    view = sub.add_parser("view", help="solve one scene and play it in a live meshcat viewer")
    view.add_argument("config", help="a YAML config, or a built-in scene name")
    view.add_argument("--scheme", help="override the config's scheme.name")
    _view_options(view)
    view.add_argument(
        "--duration", type=float, metavar="S", help="serve for S seconds, then exit (default: until Ctrl-C)"
    )
    view.add_argument("--open", action="store_true", help="open the viewer in a web browser")
    view.add_argument("--quiet", action="store_true", help="no progress bar; print only the URL")

    rep = sub.add_parser("reproduce", help="reproduce a published result through the pipeline")
    rep.add_argument("what", choices=["thesis"], help="thesis: Khadem (1988) tables 1-6")
    rep.add_argument("--out", type=Path, default=Path("results/thesis"), help="output folder")
    rep.add_argument("--quiet", action="store_true", help="print only the verdict")

    from .check import add_command as add_check
    from .compare import add_command as add_compare
    from .harness import add_bench_command, add_commands
    from .srdf import add_command as add_srdf

    add_bench_command(sub)
    add_commands(sub)  # redundancy problems generate ..., redundancy sweep ..., redundancy scoreboard ...
    add_compare(sub)
    add_check(sub)
    add_srdf(sub)
    return parser


def _view_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--geometry",
        choices=["visual", "collision", "both"],
        default="visual",
        help="robot geometry shown in 3D (default: visual)",
    )
    parser.add_argument(
        "--playback",
        type=float,
        metavar="S",
        help="length of the animation in seconds (default: the path's duration, at least 4 s)",
    )


def _check_view_options(args) -> None:
    if args.playback is not None and not (0 < args.playback < float("inf")):
        raise ConfigError(f"must be a positive number of seconds (got {args.playback})", field="--playback")
    if getattr(args, "html", None) is not None and args.html.is_dir():
        raise ConfigError(f"{args.html} is a folder; give a file name such as run.html", field="--html")


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "run":
            return _run(args)
        if args.command == "view":
            return _view(args)
        if args.command in ("bench", "problems", "sweep", "scoreboard"):
            from .harness import command

            return command(args)
        if args.command == "compare":
            from .compare import command as compare

            return compare(args)
        if args.command == "check":
            from .check import command as check

            return check(args)
        if args.command == "srdf":
            from .srdf import command as srdf

            return srdf(args)
        return _reproduce(args)
    except RedundancyError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return int(exc.exit_code)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def _on_every_core(problem):
    """The problem with the global scheme's attempts raced on every core, unless its config says
    how many (``scheme.start_processes``; the library's default is 1, in the calling process)."""
    if problem.settings.start_processes is not None:
        return problem
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return dataclasses.replace(problem, settings=dataclasses.replace(problem.settings, start_processes=cores))


def _solve(problem, scheme, *, quiet: bool):
    """Solve with a progress bar (shown on a terminal for solves longer than about a second)."""
    from .progress import ProgressBar

    settings = scheme.settings
    continuation = settings.clearance_target is not None and scheme.name == "global-costate"
    total = None if continuation or scheme.name != "global-costate" else settings.shooting.max_iterations
    with ProgressBar(f"{problem.name} {scheme.name}", total=total, quiet=quiet) as bar:
        return scheme.solve(problem, progress=bar)


def _verdict(problem, result, where: str) -> int:
    """The result's status as the exit code, with its reason on stderr."""
    status = result.status()
    hint = ""
    if (
        status.code == ExitCode.TARGET_NOT_MET
        and result.scheme_name != "dp"
        and problem.robot.nv - len(problem.robot.task_rows) == 1
    ):  # the oracle applies
        hint = "; one redundant DOF: `--scheme dp` says whether the target is reachable at all"
    if not status.ok:
        print(f"error: {problem.name}: {status.message}{hint} ({where})", file=sys.stderr)
    return int(status.code)


def _run(args) -> int:
    from ..io.build import load
    from ..schemes import make_scheme

    _check_view_options(args)
    problem = _on_every_core(load(args.config, scheme=args.scheme))
    if args.retime:
        problem = dataclasses.replace(problem, path=dataclasses.replace(problem.path, timing="free"))
    scheme = make_scheme(problem)
    out = args.out or Path("results") / problem.name
    if args.horizon is not None or args.period is not None:
        result = _run_horizon(problem, args)
        scheme = make_scheme(problem, "global-costate")
    else:
        result = _solve(problem, scheme, quiet=args.quiet)
    names = _write_run(result, out, figures=not args.no_figures)
    if args.html is not None:
        from ..viz.static_page import save_html

        try:
            save_html(result, args.html, geometry=args.geometry, playback_s=args.playback)
        except OSError as exc:
            raise ConfigError(f"cannot write {args.html}: {exc.strerror or exc}", field="--html") from None
    s = result.summary()
    if not args.quiet:
        clearance = "no obstacles" if s["min_clearance"] is None else f"min clearance {s['min_clearance']:.6g}"
        print(
            f"{problem.name}: {scheme.name}, {s['steps']} steps, "
            f"{clearance}, max tracking error {s['max_tracking_error']:.3g}"
            + (
                f", shooting {s['shooting_method']}: {s['iterations']} iterations, "
                f"|lambda(t1)| {s['terminal_costate_norm']:.3g}"
                if result.shooting and "horizon" not in s
                else ""
            )
        )
        if result.free_start is not None:
            print(_free_start_line(result.free_start))
        if s.get("retiming"):
            print(
                f"retimed under the speed and acceleration limits: {s['retiming']['duration_s']:.4g} s "
                f"(the path's own timing: {problem.path.duration:.4g} s)"
            )
        if "horizon" in s:
            h = s["horizon"]
            print(
                f"moving horizon {h['horizon_s']:g} s every {h['period_s']:g} s: {h['resolves']} re-solves "
                f"({h['resolves_converged']} converged), median {h['median_rollouts']:g} rollouts, "
                f"{h['median_resolve_time_s']:.3g} s = {h['median_resolve_in_rollouts']:.3g} least-norm rollouts"
            )
        print(f"wrote {out}/{', '.join(names)}" + (f" and {args.html}" if args.html else ""))
    return _verdict(problem, result, f"results written to {out}")


def _free_start_line(record: FreeStartRecord) -> str:
    """The start a free start (``q0: free``) took, in a line."""
    q0 = "[" + ", ".join(f"{v:.4f}" for v in record.q0) + "]"
    if record.start is None:  # dp: every start at once
        return f"free start: q0 = {q0} rad, of {record.tried} IK solutions of the first pose in dp's graph"
    which = "passed" if record.passed else "none passed: the best"
    return f"free start: q0 = {q0} rad, start {record.start} of {record.tried} tried ({record.starts} found; {which})"


def _run_horizon(problem, args):
    """The moving-horizon controller along the whole scene (redundancy.horizon.run_horizon)."""
    from ..horizon import horizon_segments, run_horizon
    from .progress import ProgressBar

    if args.scheme is not None and args.scheme != "global-costate":
        raise ConfigError(f"the moving horizon re-solves global-costate, not {args.scheme}", field="--scheme")
    try:
        _, period = horizon_segments(problem, horizon_s=args.horizon, period_s=args.period)
    except ConfigError as exc:
        raise ConfigError(exc.message, field=f"--{exc.field}") from None
    total = -(-problem.path.segments // period)
    with ProgressBar(f"{problem.name} moving horizon", total=total, unit="re-solve", quiet=args.quiet) as bar:
        return run_horizon(
            problem,
            horizon_s=args.horizon,
            period_s=args.period,
            on_step=lambda step: bar(0, step.report.residual_norm),
        )


def _write_run(result, destination: Path, *, figures: bool = True) -> list[str]:
    """trajectory.csv, summary.json and the figures of one run (redundancy.viz.figures.run_figures)
    into ``destination``, whole or not at all; returns the file names."""
    from ..io.output import staged_directory, write_csv, write_json
    from ..viz.figures import run_figures

    with staged_directory(destination) as stage:
        write_csv(stage / "trajectory.csv", result.table())
        summary = result.summary()  # with path.timing: free, the retimed motion too
        timed = ["trajectory_timed.csv"] if result.retimed is not None else []
        if timed:
            write_csv(stage / timed[0], result.retimed.table())
        write_json(stage / "summary.json", summary)
        return ["trajectory.csv", *timed, "summary.json", *(run_figures(result, stage) if figures else [])]


def _view(args) -> int:
    from ..io.build import load
    from ..schemes import make_scheme
    from ..viz.live import LiveView

    if args.duration is not None and not args.duration >= 0:
        raise ConfigError(f"must be >= 0 seconds (got {args.duration})", field="--duration")
    _check_view_options(args)
    problem = _on_every_core(load(args.config, scheme=args.scheme))
    scheme = make_scheme(problem)
    result = _solve(problem, scheme, quiet=args.quiet)
    with LiveView(result, geometry=args.geometry, playback_s=args.playback) as live:
        print(f"meshcat: {live.url}", flush=True)
        if not args.quiet:
            print(
                f"{problem.name}: {scheme.name}, min clearance {result.min_clearance:.6g}; "
                + ("serving until Ctrl-C" if args.duration is None else f"serving for {args.duration:g} s"),
                flush=True,
            )
        if args.open:
            import webbrowser

            webbrowser.open(live.url, new=2)
        try:
            live.wait(duration_s=args.duration)
        except KeyboardInterrupt:
            pass
    return _verdict(problem, result, "shown anyway")


def _reproduce(args) -> int:
    from .. import reproduction as thesis
    from ..io.output import staged_directory, write_csv, write_json
    from ..viz import figures
    from .progress import ProgressBar

    with ProgressBar("thesis tables", quiet=args.quiet) as bar:
        rep = thesis.reproduce(progress=bar)
    report = thesis.format_report(rep)
    print(report if not args.quiet else report.splitlines()[-1])
    with staged_directory(args.out) as stage:
        (stage / "report.txt").write_text(report + "\n")
        for t in rep.tables:
            cols = {"row": range(len(t.ours))}
            for j, name in enumerate(thesis.COLUMNS):
                cols[name] = t.ours[:, j]
                cols[f"{name}_thesis"] = t.thesis[:, j]
            write_csv(stage / f"table_{t.number}.csv", {k: list(v) for k, v in cols.items()})
        for (config, scheme, method), result in rep.results.items():
            if method in (None, "influence"):
                figures.arm_figure(result, stage / f"arm_{config}_{scheme}.png")
        write_json(
            stage / "summary.json",
            {
                "ok": rep.ok,
                "tolerances": thesis.TOLERANCES,
                "tables": [
                    {
                        "table": t.number,
                        "path": t.path,
                        "scheme": t.scheme,
                        **t.deviation,
                        "within_tolerance": t.within_tolerance,
                    }
                    for t in rep.tables
                ],
                "shooting": [
                    {
                        "path": s.path,
                        "method": s.method,
                        "converged": s.converged,
                        "iterations": s.iterations,
                        "iterations_thesis": s.reported_iterations,
                        "lambda0": s.lambda0.tolist(),
                        "lambda0_thesis": s.reported_lambda0.tolist(),
                        "lambda0_relative_error": s.lambda0_relative_error,
                        "terminal_costate_norm": s.terminal_costate_norm,
                    }
                    for s in rep.shootings
                ],
            },
        )
    if not args.quiet:
        print(f"wrote {args.out}/report.txt, table_1..6.csv, summary.json, arm_*.png")
    return int(ExitCode.OK if rep.ok else ExitCode.OUT_OF_TOLERANCE)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
