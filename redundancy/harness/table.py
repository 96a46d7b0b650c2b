"""A sweep's table, ``results.csv``: its columns, how a cell is written and read back, and the
per-scheme summary of its rows (``summary.json``'s ``schemes``)."""

from __future__ import annotations

import csv
import math
from io import StringIO
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..files import write_file

__all__ = ["COLUMNS", "TIME_COLUMNS", "csv_cell", "read_table", "write_table", "summarize"]

COLUMNS = (
    "problem",
    "scheme",
    "exit_code",
    "success",
    "failed_checks",
    "min_clearance",
    "clearance_target",
    "min_self_clearance",
    "max_tracking_error",
    "joint_limit_violation",
    "max_speed_ratio",
    "max_acceleration_ratio",
    "max_joint_step",
    "iterations",
    "rollouts",
    "solve_time_s",
    "wall_time_s",
    "error",
)
#: the columns that vary from run to run (s)
TIME_COLUMNS = ("solve_time_s", "wall_time_s")


def csv_cell(value) -> str:
    """A value as results.csv writes it: empty for None, true/false, repr of finite floats."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")
    return " ".join(str(value).split())


def read_table(path: Path) -> dict[tuple[str, str], dict[str, str]]:
    """The rows recorded in a results.csv (as strings) by (problem, scheme); rows cut short (a
    sweep killed while writing) are dropped, so their jobs run again."""
    if not path.is_file():
        return {}
    with path.open(newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None:
            return {}
        if tuple(header) != COLUMNS:
            raise ConfigError(
                f"{path} has other columns than a sweep's ({', '.join(COLUMNS)}); use another --out", field="--out"
            )
        rows = {}
        for values in reader:
            if len(values) != len(COLUMNS) or not values[0] or not values[1]:
                continue
            try:
                int(values[2])
            except ValueError:
                continue
            row = dict(zip(COLUMNS, values))
            rows[(row["problem"], row["scheme"])] = row
    return rows


def write_table(path: Path, rows: dict[tuple[str, str], dict]) -> None:
    """The whole table, sorted by (problem, scheme), replacing the file at once (:func:`write_file`)."""
    text = StringIO(newline="")
    writer = csv.writer(text)
    writer.writerow(COLUMNS)
    for key in sorted(rows):
        writer.writerow([csv_cell(rows[key][c]) for c in COLUMNS])
    write_file(path, text.getvalue())


def _number(text: str) -> float | None:
    try:
        return float(text) if text != "" else None
    except ValueError:
        return None


def summarize(rows: dict[tuple[str, str], dict]) -> dict:
    """Per scheme: jobs, successes, success rate, exit codes, how many failed each check of the
    verdict, median and p90 solve time (s) and, with least-norm rows, the median solve time over
    the median least-norm solve time of the same problems."""
    table = {k: {c: csv_cell(v) if not isinstance(v, str) else v for c, v in r.items()} for k, r in rows.items()}
    schemes = sorted({s for _, s in table})
    times = {s: {p: _number(r["solve_time_s"]) for (p, sc), r in table.items() if sc == s} for s in schemes}
    out = {}
    for s in schemes:
        mine = [r for (p, sc), r in table.items() if sc == s]
        successes = sum(r["success"] == "true" for r in mine)
        codes: dict[str, int] = {}
        failed: dict[str, int] = {}
        for r in mine:
            codes[r["exit_code"]] = codes.get(r["exit_code"], 0) + 1
            for check in (r.get("failed_checks") or "").split():
                failed[check] = failed.get(check, 0) + 1
        solve = [t for t in times[s].values() if t is not None]
        entry = {
            "jobs": len(mine),
            "successes": successes,
            "success_rate": successes / len(mine) if mine else None,
            "exit_codes": dict(sorted(codes.items(), key=lambda kv: int(kv[0]))),
            "failed_checks": dict(sorted(failed.items())),
            "median_solve_time_s": float(np.median(solve)) if solve else None,
            "p90_solve_time_s": float(np.percentile(solve, 90)) if solve else None,
        }
        if "least-norm" in times:
            common = [p for p, t in times[s].items() if t is not None and times["least-norm"].get(p) is not None]
            if common:
                base = float(np.median([times["least-norm"][p] for p in common]))
                mine_median = float(np.median([times[s][p] for p in common]))
                entry["median_solve_time_vs_least_norm"] = mine_median / base if base > 0 else None
                entry["problems_compared"] = len(common)
        out[s] = entry
    return out
