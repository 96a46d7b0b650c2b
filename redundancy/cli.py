"""The ``redundancy`` command: thin over the library.

    redundancy run CONFIG [--out DIR] [--scheme NAME] [--quiet]
    redundancy reproduce thesis [--out DIR] [--quiet]

Exit codes are :class:`redundancy.errors.ExitCode`: 0 ok, 2 bad input, 3 not converged,
4 clearance target not met, 5 path not followed, 6 reproduction out of tolerance, 1 a bug. User mistakes print one line, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import ExitCode, RedundancyError

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="redundancy", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = sub.add_parser("run", help="solve one scene and write trajectory.csv, summary.json, figures")
    run.add_argument("config", help="a YAML config, or a built-in scene name (e.g. thesis_horizontal)")
    run.add_argument("--out", type=Path, help="output folder (default: results/<scene>)")
    run.add_argument("--scheme", help="override the config's scheme.name")
    run.add_argument("--quiet", action="store_true", help="no progress bar, no summary on stdout")

    rep = sub.add_parser("reproduce", help="reproduce a published result through the pipeline")
    rep.add_argument("what", choices=["thesis"], help="thesis: Khadem (1988) tables 1-6")
    rep.add_argument("--out", type=Path, default=Path("results/thesis"), help="output folder")
    rep.add_argument("--quiet", action="store_true", help="print only the verdict")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "run":
            return _run(args)
        return _reproduce(args)
    except RedundancyError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return int(exc.exit_code)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


class _ProgressBar:
    """A tqdm bar on shooting iterations, shown on a terminal after one second."""

    def __init__(self, description: str, *, total: int | None, quiet: bool) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=total, desc=description, unit="it", delay=1.0, leave=False,
                        disable=quiet or not sys.stderr.isatty())

    def __call__(self, iteration: int, residual: float) -> None:
        self.bar.update(1)
        self.bar.set_postfix_str(f"|lambda(t1)|={residual:.2e}")

    def close(self) -> None:
        self.bar.close()


def _run(args) -> int:
    from . import config as config_module
    from .output import write_run
    from .schemes import make_scheme

    problem = config_module.load(args.config, scheme=args.scheme)
    scheme = make_scheme(problem)
    out = args.out or Path("results") / problem.name
    bar = _ProgressBar(f"{problem.name} {scheme.name}", total=getattr(scheme, "max_iterations", None),
                       quiet=args.quiet)
    try:
        result = scheme.solve(problem, progress=bar)
    finally:
        bar.close()
    write_run(result, out)
    s = result.summary()
    if not args.quiet:
        print(f"{problem.name}: {scheme.name}, {s['steps']} steps, "
              f"min clearance {s['min_clearance']:.6g}, max tracking error {s['max_tracking_error']:.3g}"
              + (f", shooting {s['shooting_method']}: {s['iterations']} iterations, "
                 f"|lambda(t1)| {s['terminal_costate_norm']:.3g}" if result.shooting else ""))
        print(f"wrote {out}/trajectory.csv, summary.json, arm.png, clearance.png")
    if not result.converged:
        print(f"error: {problem.name}: {scheme.name} did not converge: {result.shooting.message} "
              f"(results written to {out}, marked converged: false)", file=sys.stderr)
        return int(ExitCode.NOT_CONVERGED)
    if not s["path_followed"]:
        worst = max(s["off_path_points"], key=lambda p: p["distance"])
        print(f"error: {problem.name}: {len(result.off_path_points())} path point(s) not reached, the "
              f"worst point {worst['step']} by {worst['distance']:.4g} (singular or out of reach); "
              f"results written to {out}, marked path_followed: false", file=sys.stderr)
        return int(ExitCode.PATH_NOT_FOLLOWED)
    if s.get("clearance_target_met") is False:
        print(f"error: {problem.name}: clearance target {s['clearance_target']:g} not reached: best "
              f"min clearance {s['min_clearance']:.4g} at weight scale {s['weight_scale']:.4g} "
              f"(tried up to {s['weight_scale_tried']:.4g}); best trajectory written to {out}, "
              f"marked clearance_target_met: false", file=sys.stderr)
        return int(ExitCode.TARGET_NOT_MET)
    return int(ExitCode.OK)


def _reproduce(args) -> int:
    from . import thesis
    from .output import staged_directory, write_csv, write_json
    from .viz import figures

    rep = thesis.reproduce()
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
            if method in (None, "thesis"):
                figures.arm_figure(result, stage / f"arm_{config}_{scheme}.png")
        write_json(stage / "summary.json", {
            "ok": rep.ok,
            "tolerances": thesis.TOLERANCES,
            "tables": [{"table": t.number, "path": t.path, "scheme": t.scheme, **t.deviation,
                        "within_tolerance": t.within_tolerance} for t in rep.tables],
            "shooting": [{"path": s.path, "method": s.method, "converged": s.converged,
                          "iterations": s.iterations, "iterations_thesis": s.reported_iterations,
                          "lambda0": s.lambda0.tolist(), "lambda0_thesis": s.reported_lambda0.tolist(),
                          "lambda0_relative_error": s.lambda0_relative_error,
                          "terminal_costate_norm": s.terminal_costate_norm} for s in rep.shootings],
        })
    if not args.quiet:
        print(f"wrote {args.out}/report.txt, table_1..6.csv, summary.json, arm_*.png")
    return int(ExitCode.OK if rep.ok else ExitCode.OUT_OF_TOLERANCE)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
