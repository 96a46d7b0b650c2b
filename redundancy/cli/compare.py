"""``redundancy compare CONFIG [--schemes a,b,...] [--out DIR] [--quiet]``: every scheme on one
scene, one table on stdout and in DIR (compare.csv, compare.md) and one figure
(clearance.png). Exit code 0 when it ran (the table says which schemes failed), 2 for bad
input (an unknown scheme, a config that does not load).

Each scheme runs as ``redundancy run CONFIG --scheme NAME`` does (the config loaded with its
scheme name replaced, :func:`redundancy.schemes.make_scheme`, ``scheme.solve``), so a row's
numbers are that run's summary.json: min clearance, max tracking error, joint-limit violation,
``joint_speed_integral`` (int |qdot|^2 dt, rad^2/s), the scheme's own ``cost`` where it records
one, shooting iterations and solve time (``wall_time_s``). The exit code is the run's
(:meth:`~redundancy.solver.results.Result.status`, or the error a solve raised) and success is
a sweep's rule (:func:`redundancy.harness.sweep.succeeded`: exit 0, the clearance target of
the config's ``meta`` or ``scheme`` (else 0) kept, the path followed, no joint-limit violation
when limits are kept). A scheme that cannot run on the scene (``dp`` without exactly one
redundant DOF: a ``scheme.*`` config error) is a row marked n/a with the reason.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ConfigError, ExitCode, RedundancyError
from ..harness.sweep import clearance_target, csv_cell, scheme_list, succeeded
from ..io.build import load, resolve_config
from ..schemes import SCHEMES, make_scheme

__all__ = [
    "COLUMNS",
    "Entry",
    "Comparison",
    "scheme_names",
    "compare",
    "format_table",
    "write_comparison",
    "add_command",
    "command",
]

#: the columns of compare.csv, in order
COLUMNS = (
    "scheme",
    "success",
    "exit_code",
    "min_clearance",
    "max_tracking_error",
    "joint_limit_violation",
    "joint_speed_integral",
    "cost",
    "iterations",
    "solve_time_s",
    "note",
)
#: the summary.json key of each numeric column
SUMMARY_KEYS = {
    "min_clearance": "min_clearance",
    "max_tracking_error": "max_tracking_error",
    "joint_limit_violation": "joint_limit_violation",
    "joint_speed_integral": "joint_speed_integral",
    "cost": "cost",
    "iterations": "iterations",
    "solve_time_s": "wall_time_s",
}


@dataclass(eq=False)
class Entry:
    """One scheme's row, and its Result when it produced one."""

    scheme: str
    row: dict
    result: object | None = None  #: redundancy.solver.results.Result

    @property
    def ran(self) -> bool:
        return self.result is not None


@dataclass(eq=False)
class Comparison:
    """The schemes' rows on one scene."""

    scene: str
    config: Path
    clearance_target: float  #: model units (0 when the config gives none)
    entries: list[Entry] = field(default_factory=list)
    wall_time_s: float = 0.0

    @property
    def rows(self) -> list[dict]:
        return [e.row for e in self.entries]

    @property
    def results(self) -> list:
        return [e.result for e in self.entries if e.result is not None]


def scheme_names(schemes: str | Sequence[str] | None = None) -> list[str]:
    """The schemes asked for (comma-separated or a list; default: every registered scheme), in
    order, each once; an unknown name is a one-line error naming ``--schemes``."""
    if schemes is None:
        return list(SCHEMES)
    names = scheme_list(schemes)
    unknown = [s for s in names if s not in SCHEMES]
    if unknown:
        raise ConfigError(
            f"unknown scheme{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))}; "
            f"use any of {', '.join(SCHEMES)}",
            field="--schemes",
        )
    return names


def _row(scheme: str, **values) -> dict:
    row = {c: None for c in COLUMNS}
    row.update(scheme=scheme, success=False, note="")
    row.update(values)
    return row


def _run(config: Path, scheme: str, target: float) -> Entry:
    """One scheme as ``redundancy run --scheme`` runs it."""
    try:
        problem = load(config, scheme=scheme)
        solver = make_scheme(problem)
    except ConfigError as exc:
        if not (exc.field or "").startswith(("scheme", "--scheme")):
            raise  # the scene itself is wrong: every scheme would say so
        return Entry(scheme, _row(scheme, exit_code=int(exc.exit_code), note=f"n/a: {exc.message}"))
    try:
        result = solver.solve(problem)
    except RedundancyError as exc:
        return Entry(scheme, _row(scheme, exit_code=int(exc.exit_code), note=" ".join(str(exc).split())))
    except Exception as exc:  # a bug in one scheme: its row says so, the others still run
        return Entry(
            scheme,
            _row(
                scheme,
                exit_code=int(ExitCode.INTERNAL),
                note=f"crashed: {type(exc).__name__}: {' '.join(str(exc).split())[:200]}",
            ),
        )
    summary = result.summary()
    status = result.status()
    row = _row(
        scheme, exit_code=int(status.code), note=status.message, success=succeeded(int(status.code), summary, target)
    )
    for column, key in SUMMARY_KEYS.items():
        value = summary.get(key)
        if column == "min_clearance" and value is None:
            value = math.inf  # no obstacle (null in summary.json)
        row[column] = value if isinstance(value, (int, float)) and not isinstance(value, bool) else None
    return Entry(scheme, row, result)


def compare(
    config: str | Path,
    *,
    schemes: str | Sequence[str] | None = None,
    progress: Callable[[int, str], None] | None = None,
) -> Comparison:
    """Run ``schemes`` (default: every registered one) on the scene ``config`` (a YAML file or
    a built-in scene's name); ``progress(done, name)`` is called as each scheme starts, ``done``
    schemes before it."""
    names = scheme_names(schemes)
    path = resolve_config(config)
    problem = load(path, scheme="least-norm")  # the scene, checked once whatever the schemes
    target = clearance_target(path)
    comparison = Comparison(problem.name, path, target)
    start = time.perf_counter()
    for done, name in enumerate(names):
        if progress is not None:
            progress(done, name)
        comparison.entries.append(_run(path, name, target))
    comparison.wall_time_s = time.perf_counter() - start
    return comparison


# --- the table --------------------------------------------------------------------------------
_HEADERS = {
    "scheme": "scheme",
    "success": "success",
    "exit_code": "exit",
    "min_clearance": "min clearance",
    "max_tracking_error": "max tracking error",
    "joint_limit_violation": "limit violation (rad)",
    "joint_speed_integral": "int qdot^2 dt (rad^2/s)",
    "cost": "cost",
    "iterations": "iterations",
    "solve_time_s": "solve (s)",
    "note": "note",
}


def _shown(column: str, value) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if not math.isfinite(value):
            return "inf" if value > 0 else "-inf"
        return f"{value:.3g}" if column == "solve_time_s" else f"{value:.4g}"
    return " ".join(str(value).replace("|", "/").split())


def format_table(comparison: Comparison) -> str:
    """The rows as an aligned Markdown table (readable as text too)."""
    cells = [[_HEADERS[c] for c in COLUMNS]]
    for r in comparison.rows:
        na = str(r["note"] or "").startswith("n/a")
        cells.append(["n/a" if na and c == "success" else _shown(c, r[c]) for c in COLUMNS])
    widths = [max(len(row[j]) for row in cells) for j in range(len(COLUMNS))]
    lines = ["| " + " | ".join(v.ljust(w) for v, w in zip(row, widths)) + " |" for row in cells]
    lines.insert(1, "|" + "|".join("-" * (w + 2) for w in widths) + "|")
    return "\n".join(lines)


def write_comparison(comparison: Comparison, out: str | Path) -> list[str]:
    """``compare.csv`` (full precision), ``compare.md`` and ``clearance.png`` (the minimum
    clearance of every scheme that ran, along the path) into ``out``, whole or not at all;
    their names."""
    import csv

    from ..io.output import staged_directory
    from ..viz.figures import min_clearance_figure

    with staged_directory(Path(out)) as stage:
        with (stage / "compare.csv").open("w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(COLUMNS)
            for row in comparison.rows:
                writer.writerow([csv_cell(row[c]) for c in COLUMNS])
        target = f", clearance target {comparison.clearance_target:g}" if comparison.clearance_target else ""
        (stage / "compare.md").write_text(
            f"# {comparison.scene}: every scheme\n\n`redundancy compare {comparison.config.name}`{target}; "
            "the numbers are each `redundancy run --scheme NAME`'s summary.json (solve time: "
            "`wall_time_s`, s).\n\n" + format_table(comparison) + "\n"
        )
        names = ["compare.csv", "compare.md"]
        if comparison.results:
            min_clearance_figure(
                comparison.results, stage / "clearance.png", target=comparison.clearance_target or None
            )
            names.append("clearance.png")
    return names


# --- the command line ------------------------------------------------------------------------
def add_command(subparsers) -> None:
    cmp = subparsers.add_parser(
        "compare", help="run every scheme on one scene: one table (csv, md) and one clearance figure"
    )
    cmp.add_argument("config", help="a YAML config, or a built-in scene name (e.g. thesis_horizontal)")
    cmp.add_argument(
        "--schemes",
        metavar="A,B,...",
        help="comma-separated scheme names (default: every scheme; those that cannot run "
        "on the scene are listed as n/a)",
    )
    cmp.add_argument("--out", type=Path, help="output folder (default: results/<scene>/compare)")
    cmp.add_argument("--quiet", action="store_true", help="no progress bar, no table on stdout")


def command(args) -> int:
    from .progress import ProgressBar

    names = scheme_names(args.schemes)  # an unknown name fails before any solve
    with ProgressBar("compare", total=len(names), quiet=args.quiet, unit="scheme") as bar:
        comparison = compare(args.config, schemes=names, progress=lambda done, name: bar.at(done, f"compare: {name}"))
        bar.at(len(names))
    out = args.out or Path("results") / comparison.scene / "compare"
    written = write_comparison(comparison, out)
    if not args.quiet:
        print(f"{comparison.scene}: {len(names)} scheme(s) in {comparison.wall_time_s:.1f} s")
        print(format_table(comparison))
        print(f"wrote {out}/{', '.join(written)}")
    return 0
