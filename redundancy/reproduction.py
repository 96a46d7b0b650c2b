"""Khadem (1988) in one place: its tables 1-6, its reported runs, and their reproduction.

The tables (80 rows, typos corrected: see the ``note`` column) and the run parameters are
package data copied from the thesis; the runs themselves are the configs
``thesis_horizontal``, ``thesis_vertical`` and ``thesis_diagonal``, solved by the same pipeline
as any other scene. G is the thesis' state constraint, eq. (16): ``G = R^2 - |x_k - c|^2``.
"""

from __future__ import annotations

import csv
import dataclasses
from dataclasses import dataclass, field
from importlib import resources

import numpy as np

from .io.build import load
from .schemes import SCHEMES, make_scheme

__all__ = [
    "CASES",
    "TOLERANCES",
    "reference_table",
    "reported_runs",
    "thesis_rows",
    "reproduce",
    "Reproduction",
    "format_report",
]

#: (thesis path name, built-in config, least-norm table, global-costate table)
CASES = (
    ("horizontal", "thesis_horizontal", 1, 2),
    ("vertical", "thesis_vertical", 3, 4),
    ("diagonal45", "thesis_diagonal", 5, 6),
)

#: largest deviations accepted from the printed tables
TOLERANCES = {"theta_deg": 2e-3, "xy": 1e-3, "G": 1e-3, "lambda0_rel": 1e-3}

COLUMNS = ("x", "y", "theta1_deg", "theta2_deg", "theta3_deg", "G")


def _data(name: str) -> list[dict]:
    text = resources.files("redundancy").joinpath("data", name).read_text()
    return list(csv.DictReader(text.splitlines()))


def reference_table(number: int) -> np.ndarray:
    """Table ``number`` (1-6) of the thesis: rows of x, y, theta1..3 (degrees), G."""
    rows = [r for r in _data("thesis_tables.csv") if int(r["table"]) == number]
    rows.sort(key=lambda r: int(r["row"]))
    return np.array([[float(r[c]) for c in COLUMNS] for r in rows])


def reported_runs() -> dict[str, dict]:
    """Per thesis path: the reported lambda(t0), iteration count and terminal costate."""
    out = {}
    for r in _data("thesis_runs.csv"):
        out[r["path"]] = {
            "lambda0": np.array([float(v) for v in r["lambda0_reported"].split()]),
            "iterations": int(r["iterations_reported"]),
            "lambda_final": np.array([float(v) for v in r["lambda_final_reported"].split()]),
        }
    return out


def thesis_rows(result) -> np.ndarray:
    """Our result in the thesis' table layout: x, y, theta1..3 (degrees), G of the first pair."""
    tr = result.trajectory
    obstacle = result.problem.obstacles[result.problem.proximity.pairs[0].obstacle_index]
    offset = tr.witness[:, 0, :] - tr.center[:, 0, :]
    G = obstacle.radius**2 - np.sum(offset**2, axis=1)
    return np.column_stack([tr.ee_position[:, 0], tr.ee_position[:, 1], np.degrees(tr.q), G])


@dataclass
class TableComparison:
    number: int
    path: str
    scheme: str
    ours: np.ndarray
    thesis: np.ndarray

    @property
    def deviation(self) -> dict[str, float]:
        d = np.abs(self.ours - self.thesis)
        return {"xy": float(d[:, :2].max()), "theta_deg": float(d[:, 2:5].max()), "G": float(d[:, 5].max())}

    @property
    def within_tolerance(self) -> bool:
        return all(v <= TOLERANCES[k] for k, v in self.deviation.items())


@dataclass
class ShootingComparison:
    path: str
    method: str
    converged: bool
    iterations: int
    lambda0: np.ndarray
    reported_lambda0: np.ndarray
    reported_iterations: int
    terminal_costate_norm: float

    @property
    def lambda0_relative_error(self) -> float:
        return float(np.max(np.abs(self.lambda0 - self.reported_lambda0) / np.abs(self.reported_lambda0)))

    @property
    def within_tolerance(self) -> bool:
        return self.converged and self.lambda0_relative_error <= TOLERANCES["lambda0_rel"]


@dataclass
class Reproduction:
    tables: list[TableComparison] = field(default_factory=list)
    shootings: list[ShootingComparison] = field(default_factory=list)
    results: dict = field(default_factory=dict)  #: (config, scheme, method) -> Result

    @property
    def ok(self) -> bool:
        return all(t.within_tolerance for t in self.tables) and all(s.within_tolerance for s in self.shootings)


def reproduce(*, methods: tuple[str, ...] = ("influence", "newton"), progress=None) -> Reproduction:
    """Run the three thesis paths with least-norm and global-costate (each shooting method)."""
    reported = reported_runs()
    rep = Reproduction()
    for path, config, ln_table, gc_table in CASES:
        problem = load(config)
        ln = make_scheme(problem, "least-norm").solve(problem)
        rep.results[(config, "least-norm", None)] = ln
        rep.tables.append(TableComparison(ln_table, path, "least-norm", thesis_rows(ln), reference_table(ln_table)))
        base = make_scheme(problem, "global-costate")
        for method in methods:
            settings = dataclasses.replace(
                base.settings, shooting=dataclasses.replace(base.settings.shooting, method=method)
            )
            gc = SCHEMES["global-costate"](settings, limits=base.limits).solve(problem, progress=progress)
            rep.results[(config, "global-costate", method)] = gc
            sh = gc.shooting
            rep.shootings.append(
                ShootingComparison(
                    path,
                    method,
                    sh.converged,
                    sh.iterations,
                    sh.lambda0,
                    reported[path]["lambda0"],
                    reported[path]["iterations"],
                    sh.terminal_costate_norm,
                )
            )
            if method == methods[0]:
                rep.tables.append(
                    TableComparison(gc_table, path, "global-costate", thesis_rows(gc), reference_table(gc_table))
                )
    rep.tables.sort(key=lambda t: t.number)
    return rep


def format_report(rep: Reproduction) -> str:
    """The tables beside the thesis values, each with its largest deviations, then the shooting."""
    lines = []
    header = " k " + "".join(f"{c:>12} {'thesis':>12}" for c in ("x", "y", "theta1", "theta2", "theta3", "G"))
    for t in rep.tables:
        lines.append(f"Table {t.number}: {t.path} path, {t.scheme}")
        lines.append(header)
        for k, (a, b) in enumerate(zip(t.ours, t.thesis)):
            lines.append(f"{k:2d} " + "".join(f"{u:12.6f} {v:12.6f}" for u, v in zip(a, b)))
        d = t.deviation
        flag = "ok" if t.within_tolerance else "OUT OF TOLERANCE"
        lines.append(
            f"   largest deviation: x,y {d['xy']:.2e} (tol {TOLERANCES['xy']:g}), "
            f"theta {d['theta_deg']:.2e} deg (tol {TOLERANCES['theta_deg']:g}), "
            f"G {d['G']:.2e} (tol {TOLERANCES['G']:g}): {flag}"
        )
        lines.append("")
    lines.append("Shooting on lambda(t0) (from lambda0 = 0):")
    lines.append(
        f"{'path':>11} {'method':>7} {'iterations':>10} {'thesis':>7} {'lambda0':>26} "
        f"{'thesis lambda0':>26} {'rel. error':>10} {'|lambda(t1)|':>12}"
    )
    for s in rep.shootings:
        lam = " ".join(f"{v:12.6f}" for v in s.lambda0)
        ref = " ".join(f"{v:12.5f}" for v in s.reported_lambda0)
        flag = "" if s.within_tolerance else "  OUT OF TOLERANCE"
        lines.append(
            f"{s.path:>11} {s.method:>7} {s.iterations:>10d} {s.reported_iterations:>7d} "
            f"{lam:>26} {ref:>26} {s.lambda0_relative_error:10.2e} {s.terminal_costate_norm:12.2e}{flag}"
        )
    lines.append("")
    lines.append("all within tolerance" if rep.ok else "SOME VALUES ARE OUT OF TOLERANCE")
    return "\n".join(lines)
