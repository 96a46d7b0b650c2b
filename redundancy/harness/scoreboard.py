"""The scoreboard: every scheme's success rate against its median solve time, per problem set.

``redundancy sweep`` draws one set's (``scoreboard.png`` beside ``summary.json``);
``redundancy scoreboard DIR... --out DIR`` combines the summary.json of several sweeps into one
figure (a point per scheme and set: colour the scheme, marker the set) and one Markdown table
(``scoreboard.md``). A scheme with no solve time recorded (every job crashed or timed out) has
no point; the table still lists it.
"""

from __future__ import annotations

import io
import json
from collections.abc import Mapping, Sequence
from pathlib import Path

from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..errors import ConfigError
from ..files import write_file
from ..viz.figures import DPI

__all__ = ["read_summaries", "scoreboard_figure", "scoreboard_markdown", "write_scoreboard"]

_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")


def read_summaries(dirs: Sequence[str | Path]) -> dict[str, dict]:
    """Per set label (the swept set's folder name, else the sweep folder's name): the per-scheme
    entries of ``DIR/summary.json`` (:func:`redundancy.harness.sweep.summarize`)."""
    if not dirs:
        raise ConfigError("give at least one sweep folder", field="DIRS")
    sets: dict[str, dict] = {}
    for folder in map(Path, dirs):
        path = folder / "summary.json"
        try:
            summary = json.loads(path.read_text())
            schemes = summary["schemes"]
            if not isinstance(schemes, dict):
                raise TypeError("schemes is not a mapping")
        except FileNotFoundError:
            raise ConfigError(f"no summary.json in {folder} (not a sweep folder)", field="DIRS") from None
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ConfigError(f"malformed summary.json ({exc})", field="DIRS", source=str(path)) from None
        label = Path(str(summary.get("set") or folder.resolve().name)).name or folder.resolve().name
        while label in sets:  # two sweeps of the same set: tell them apart by their folder
            label = f"{label} ({folder.resolve().name})"
        sets[label] = schemes
    return sets


def scoreboard_figure(sets: Mapping[str, Mapping[str, dict]], path: Path | None = None) -> Figure:
    """Success rate (%) against median solve time (s, log scale): a point per scheme and set,
    labelled with the scheme's name (several sets: colour the scheme, marker the set, in the
    legend); writes a PNG at ``path`` (if given; whole or not at all) and returns the figure."""
    fig = Figure(figsize=(6.5, 4.2), dpi=DPI)
    ax = fig.subplots()
    schemes = sorted({s for entries in sets.values() for s in entries})
    colour = {s: f"C{i % 10}" for i, s in enumerate(schemes)}
    several = len(sets) > 1  # then colours and markers are told apart by the legend
    drawn = []
    for i, entries in enumerate(sets.values()):
        marker = _MARKERS[i % len(_MARKERS)]
        for scheme, e in sorted(entries.items()):
            median, rate = e.get("median_solve_time_s"), e.get("success_rate")
            if median is None or rate is None or not median > 0:
                continue
            ax.plot(median, 100.0 * rate, marker, color=colour[scheme], ms=7, ls="none", alpha=0.85)
            if not several:
                ax.annotate(
                    scheme,
                    (median, 100.0 * rate),
                    textcoords="offset points",
                    xytext=(5, 4),
                    fontsize=8,
                    color=colour[scheme],
                )
            drawn.append(median)
    if drawn:
        ax.set_xscale("log")
        low, high = min(drawn), max(drawn)
        ax.set_xlim(low / 2.0, high * (2.0 if several else 4.0))  # room for the labels on the right
    ax.set_ylim(-5, 108)
    ax.set_xlabel("median solve time per problem (s)")
    ax.set_ylabel("success rate (%)")
    ax.grid(True, which="both", alpha=0.3)
    if several:
        handles = [Line2D([], [], color=colour[s], lw=4, label=s) for s in schemes]
        handles += [
            Line2D([], [], marker=_MARKERS[i % len(_MARKERS)], color="0.3", ls="none", label=label)
            for i, label in enumerate(sets)
        ]
        ax.legend(handles=handles, fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    names = list(sets)
    ax.set_title("scoreboard: " + (", ".join(names) if len(names) <= 3 else f"{len(names)} problem sets"), fontsize=10)
    fig.tight_layout()
    if path is not None:
        png = io.BytesIO()
        fig.savefig(png, format="png", dpi=DPI)
        write_file(path, png.getvalue())
    return fig


def _seconds(value) -> str:
    return "-" if value is None else f"{value:.3g}"


def scoreboard_markdown(sets: Mapping[str, Mapping[str, dict]]) -> str:
    """One row per (set, scheme): successes of jobs, success rate, median and p90 solve time (s)
    and the median against least-norm's on the same problems."""
    lines = [
        "| set | scheme | successes | success rate | median solve (s) | p90 solve (s) | vs least-norm |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, entries in sets.items():
        for scheme, e in sorted(entries.items()):
            rate = e.get("success_rate")
            ratio = e.get("median_solve_time_vs_least_norm")
            lines.append(
                f"| {label} | {scheme} | {e.get('successes', '-')}/{e.get('jobs', '-')} | "
                + ("-" if rate is None else f"{100 * rate:.0f} %")
                + " | "
                + f"{_seconds(e.get('median_solve_time_s'))} | {_seconds(e.get('p90_solve_time_s'))} | "
                + ("-" if ratio is None or scheme == "least-norm" else f"{ratio:.3g} x")
                + " |"
            )
    return "\n".join(lines) + "\n"


def write_scoreboard(dirs: Sequence[str | Path], out: str | Path) -> list[Path]:
    """``out/scoreboard.png`` and ``out/scoreboard.md`` from the sweeps in ``dirs``; their paths."""
    sets = read_summaries(dirs)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{out} exists and is not a folder", field="--out")
    out.mkdir(parents=True, exist_ok=True)
    figure, table = out / "scoreboard.png", out / "scoreboard.md"
    scoreboard_figure(sets, figure)
    write_file(table, scoreboard_markdown(sets))
    return [figure, table]
