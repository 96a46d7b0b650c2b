"""Results: a solved trajectory with its summary, as tidy data.

``Result.summary()`` is what ``summary.json`` holds; ``Result.table()`` the columns of
``trajectory.csv`` (one row per path point). Writing them is :mod:`redundancy.output`'s job.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .limits import limit_violation
from .rollout import Trajectory
from .shooting import ShootingReport

__all__ = ["Result"]


@dataclass(eq=False)
class Result:
    """One scheme's solution of one problem."""

    scheme: str
    problem: "object"  #: the Problem solved (kept for labels and drawing)
    trajectory: Trajectory
    converged: bool
    shooting: ShootingReport | None = None
    wall_time_s: float = 0.0
    settings: dict = field(default_factory=dict)  #: the scheme's settings, for the record
    extra: dict = field(default_factory=dict)  #: scheme-specific figures for summary.json

    # --- derived figures ----------------------------------------------------------------------
    @property
    def min_clearance(self) -> float:
        c = self.trajectory.clearance
        return float(c.min()) if c.size else float("inf")

    @property
    def max_tracking_error(self) -> float:
        return float(self.trajectory.tracking_error.max())

    @property
    def path_tolerance(self) -> float | None:
        """Largest tracking error accepted at a path point: 1e-9 reach with the exact
        integrator; None with the thesis' integrator, whose lag is part of its model."""
        return 1e-9 * self.problem.reach if self.settings.get("integrator") == "exact" else None

    def off_path_points(self) -> list[dict]:
        """Path points the end-effector did not reach (exact integrator): step and distance."""
        tol = self.path_tolerance
        if tol is None:
            return []
        err = self.trajectory.tracking_error
        return [{"step": int(k), "distance": float(err[k])} for k in np.flatnonzero(err > tol)]

    @property
    def joint_limit_violation(self) -> float:
        """The largest excursion (rad) of any joint beyond its position limits; 0 if none."""
        robot = self.problem.robot
        return limit_violation(self.trajectory.q, robot.lower_limits, robot.upper_limits)

    def clearance_by_obstacle(self) -> dict[str, np.ndarray]:
        """Clearance to each obstacle along the path: the minimum over its pairs."""
        problem = self.problem
        out = {}
        for oi, obstacle in enumerate(problem.obstacles):
            cols = [i for i, p in enumerate(problem.proximity.pairs) if p.obstacle_index == oi]
            out[obstacle.name] = (self.trajectory.clearance[:, cols].min(axis=1) if cols
                                  else np.full(len(self.trajectory.times), np.inf))
        return out

    def costate_labels(self) -> list[str]:
        axes = [("x", "y", "z")[i] for i in self.problem.robot.point_rows]
        return [f"lambda_{p.link}_{p.obstacle}_{a}" for p in self.problem.proximity.pairs for a in axes]

    # --- tidy data ----------------------------------------------------------------------------
    def table(self) -> dict[str, np.ndarray]:
        """Columns of trajectory.csv, in order."""
        tr = self.trajectory
        cols: dict[str, np.ndarray] = {"step": np.arange(len(tr.times)), "t": tr.times}
        for j in range(tr.q.shape[1]):
            cols[f"q{j + 1}"] = tr.q[:, j]
        for j, axis in enumerate("xyz"):
            cols[f"ee_{axis}"] = tr.ee_position[:, j]
        cols["tracking_error"] = tr.tracking_error
        cols["min_clearance"] = (tr.clearance.min(axis=1) if tr.clearance.size
                                 else np.full(len(tr.times), np.inf))
        for name, values in self.clearance_by_obstacle().items():
            cols[f"clearance_{name}"] = values
        if tr.costate is not None:
            for j, label in enumerate(self.costate_labels()):
                cols[label] = tr.costate[:, j]
        return cols

    def summary(self) -> dict:
        """The figures of summary.json (plain JSON types)."""
        tr, sh = self.trajectory, self.shooting
        smin = tr.min_singular_value
        out = {
            "scene": self.problem.name,
            "config": str(self.problem.source) if self.problem.source else None,
            "robot": self.problem.robot.name,
            "scheme": self.scheme,
            "converged": bool(self.converged),
            "iterations": int(sh.iterations) if sh else 0,
            "rollouts": int(sh.rollouts) if sh else 1,
            "shooting_method": sh.method if sh else None,
            "shooting_message": sh.message if sh else None,
            "lambda0": sh.lambda0.tolist() if sh else [],
            "terminal_costate_norm": float(sh.terminal_costate_norm) if sh else 0.0,
            "terminal_residual_norm": float(sh.residual_norm) if sh else 0.0,
            "residual_history": [float(r) for r in sh.residual_norms] if sh else [],
            "min_clearance": _finite_or_none(self.min_clearance),
            "min_clearance_by_obstacle": {k: _finite_or_none(float(v.min()))
                                          for k, v in self.clearance_by_obstacle().items()},
            "max_tracking_error": self.max_tracking_error,
            "max_tracking_error_relative": self.max_tracking_error / self.problem.reach,
            "joint_limit_violation": self.joint_limit_violation,
            "path_followed": not self.off_path_points(),
            "off_path_points": self.off_path_points()[:20],
            "min_singular_value": float(smin.min()),
            "min_singular_value_step": int(np.argmin(smin)),
            "steps": int(tr.steps),
            "pairs": list(self.problem.pair_labels),
            "settings": self.settings,
            "wall_time_s": float(self.wall_time_s),
        }
        out.update(self.extra)
        return out


def _finite_or_none(value: float):
    return float(value) if np.isfinite(value) else None
