"""``redundancy compare CONFIG [--schemes a,b,...] [--out DIR] [--quiet]``: every scheme on one
scene (:mod:`redundancy.bench.compare`), one table on stdout and in DIR (compare.csv,
compare.md) and one figure (clearance.png). Exit code 0 when it ran (the table says which
schemes failed), 2 for bad input (an unknown scheme, a config that does not load)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["add_command", "command"]


def add_command(subparsers) -> None:
    cmp = subparsers.add_parser("compare", help="run every scheme on one scene: one table (csv, md) and "
                                                "one clearance figure")
    cmp.add_argument("config", help="a YAML config, or a built-in scene name (e.g. thesis_horizontal)")
    cmp.add_argument("--schemes", metavar="A,B,...",
                     help="comma-separated scheme names (default: every scheme; those that cannot run "
                          "on the scene are listed as n/a)")
    cmp.add_argument("--out", type=Path, help="output folder (default: results/<scene>/compare)")
    cmp.add_argument("--quiet", action="store_true", help="no progress bar, no table on stdout")


def command(args) -> int:
    from ..bench.compare import compare, format_table, scheme_names, write_comparison
    from .progress import ProgressBar

    names = scheme_names(args.schemes)  # an unknown name fails before any solve
    with ProgressBar("compare", total=len(names), quiet=args.quiet, unit="scheme") as bar:
        comparison = compare(args.config, schemes=names,
                             progress=lambda done, name: bar.at(done, f"compare: {name}"))
        bar.at(len(names))
    out = args.out or Path("results") / comparison.scene / "compare"
    written = write_comparison(comparison, out)
    if not args.quiet:
        print(f"{comparison.scene}: {len(names)} scheme(s) in {comparison.wall_time_s:.1f} s")
        print(format_table(comparison))
        print(f"wrote {out}/{', '.join(written)}")
    return 0
