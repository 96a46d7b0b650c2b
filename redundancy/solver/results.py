"""Results: a solved trajectory with its summary, as tidy data.

``Result.summary()`` is what ``summary.json`` holds; ``Result.table()`` the columns of
``trajectory.csv`` (one row per path point); ``Result.verdict`` every check a robot needs
(redundancy.solver.checks: tracking, clearance, self clearance, joint limits, speed,
acceleration, step); ``Result.status()`` the exit code it comes to (of ``run``, ``view`` and a
sweep's row alike). Writing them is :mod:`redundancy.io.output`'s job.
For a planner: the arrays ``times``, ``q``, ``qdot``, ``clearance`` (with ``pair_labels``),
``costate``; ``to_dict()`` (JSON types, no file); :class:`WarmStart` to seed the next solve.
What a scheme did beyond the motion is in typed sections (redundancy.solver.sections), None
where the scheme has none.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError, ExitCode
from .checks import Status, Verdict, check_motion
from .limits import limit_violation
from .rollout import Trajectory
from .sections import (
    SECTIONS,
    ActiveSetRecord,
    ClearanceTargetRecord,
    ContinuationEntry,
    CostateComparison,
    CostRecord,
    DescentRecord,
    DPRecord,
    FreeStartRecord,
    HorizonRecord,
    RaceRecord,
    RolloutTotals,
    WarmStartRecord,
)
from .shooting import ShootingReport

__all__ = ["Result", "Status", "WarmStart"]


@dataclass(eq=False)
class Result:
    """One scheme's solution of one problem. The sections (``totals`` to ``horizon``) are what
    the scheme did beyond the motion, each None where it has none; ``summary()`` writes them in
    the order of ``SECTIONS``."""

    scheme_name: str
    problem: object  #: the Problem solved (kept for labels and drawing)
    trajectory: Trajectory
    converged: bool
    #: largest tracking error accepted at a path point (model units); None: the integrator's
    #: lag is part of its model (integrator one-step)
    path_tolerance: float | None = None
    shooting: ShootingReport | None = None
    wall_time_s: float = 0.0
    settings: dict = field(default_factory=dict)  #: the scheme's settings, for the record
    totals: RolloutTotals | None = None  #: the rollouts of every shooting, start and attempt
    warm_start: WarmStartRecord | None = None  #: what became of a warm start
    target: ClearanceTargetRecord | None = None  #: the clearance target, met or not (and the weight scale)
    #: the global scheme's continuation: one entry per shooting or start (redundancy.schemes.costate.history)
    continuation: list[ContinuationEntry] | None = None
    active_set: ActiveSetRecord | None = None  #: the pairs that carried costates
    cost: CostRecord | None = None  #: the discrete cost of the motion
    fit: str | None = None  #: the start the answer's shooting was fitted to (redundancy.schemes.costate.starts)
    descent: DescentRecord | None = None  #: the direct scheme's optimizer
    reference: CostateComparison | None = None  #: the direct scheme's answer against the global scheme's
    race: RaceRecord | None = None  #: the global scheme's attempts and effort
    free_start: FreeStartRecord | None = None  #: the start a free start took
    dp: DPRecord | None = None  #: dp's graph search
    horizon: HorizonRecord | None = None  #: the moving horizon's controller

    def adopt_sections(self, other: Result) -> None:
        """``other``'s sections (those it has) in place of this result's."""
        for name in SECTIONS:
            if getattr(other, name) is not None:
                setattr(self, name, getattr(other, name))

    @property
    def weight_scale(self) -> float:
        """The weight scale s of the answer (the weights s Q: the global scheme's continuation), 1 without one."""
        return 1.0 if self.target is None or self.target.weight_scale is None else float(self.target.weight_scale)

    # --- arrays, one row per path point ---------------------------------------------------------
    @property
    def times(self) -> np.ndarray:
        """(N+1,) s: the time of each path point."""
        return self.trajectory.times

    @property
    def q(self) -> np.ndarray:
        """(N+1, nq) joint values at the path points, rad (m for prismatic joints)."""
        return self.trajectory.q

    @property
    def qdot(self) -> np.ndarray:
        """(N+1, nv) joint velocities at the path points, rad/s: finite differences of q over
        the times (``np.gradient``: central inside, second-order one-sided at the ends)."""
        q, t = self.trajectory.q, self.trajectory.times
        if len(t) < 2:
            return np.zeros_like(q)
        return np.gradient(q, t, axis=0, edge_order=2 if len(t) > 2 else 1)

    @property
    def clearance(self) -> np.ndarray:
        """(N+1, P) clearance of each (link, obstacle) pair, model units; columns ``pair_labels`` (a
        costly pair a local scheme had no use for: a lower bound, redundancy.model.distance_queries)."""
        return self.trajectory.clearance

    @property
    def pair_labels(self) -> list[str]:
        """The P pairs, ``link-obstacle``, in the order of the clearance and costate columns."""
        return list(self.problem.pair_labels)

    @property
    def costate(self) -> np.ndarray | None:
        """(N+1, P p) lambda at the path points (p rows per pair, ``costate_labels()``), or None
        for a scheme without a costate."""
        return self.trajectory.costate

    @property
    def lambda0(self) -> np.ndarray | None:
        """lambda(t0) found by the shooting, or None for a scheme without one."""
        return None if self.shooting is None else np.asarray(self.shooting.lambda0, dtype=float)

    def to_dict(self) -> dict:
        """``{"summary": summary(), "arrays": {...}}`` in plain JSON types (``json.dumps`` takes
        it; floats round-trip exactly); non-finite values become None. Arrays: times, q, qdot,
        ee_position, tracking_error, clearance (with pairs), costate (with costate_labels)."""
        tr = self.trajectory
        arrays = {
            "times": self.times,
            "q": self.q,
            "qdot": self.qdot,
            "ee_position": tr.ee_position,
            "tracking_error": tr.tracking_error,
            "clearance": self.clearance,
            "costate": self.costate,
        }
        out = {k: _listed(v) for k, v in arrays.items()}
        out["pairs"] = self.pair_labels
        out["costate_labels"] = self.costate_labels() if self.costate is not None else None
        return {"summary": _plain(self.summary()), "arrays": out}

    # --- derived figures ----------------------------------------------------------------------
    @property
    def min_clearance(self) -> float:
        c = self.trajectory.clearance
        return float(c.min()) if c.size else float("inf")

    @property
    def verdict(self) -> Verdict:
        """Every check of the motion (redundancy.solver.checks), against the problem's limits,
        the scheme's path tolerance and clearance target; computed once."""
        verdict = self.__dict__.get("_verdict")
        if verdict is None:
            target = self.problem.settings.clearance_target if self.target is None else self.target.clearance
            timed = self.retimed
            verdict = check_motion(
                self.problem,
                self.trajectory.q,
                path_tolerance=self.path_tolerance,
                clearance_target=target,
                times=None if timed is None else timed.path_points_times,
            )
            self.__dict__["_verdict"] = verdict
        return verdict

    @property
    def retimed(self):
        """With ``path.timing: free``, the motion retimed time-optimally under the problem's
        speed and acceleration limits (redundancy.retime.Retimed: TOPP-RA, the path kept), else
        None; computed once."""
        if self.problem.path.timing != "free":
            return None
        retimed = self.__dict__.get("_retimed")
        if retimed is None:
            from ..retime import LIMIT_TOLERANCE, retime

            limits = self.problem.limits
            if not limits.enforced or not np.isfinite(limits.velocity).any():
                raise ConfigError(
                    "path.timing: free retimes under the speed limits, and this problem has "
                    "none (limits: off, or no velocity in the URDF)",
                    field="path.timing",
                )
            inside = 1.0 - 2.0 * LIMIT_TOLERANCE  # TOPP-RA may exceed a limit by its tolerance between grid points
            retimed = retime(
                self.trajectory.q,
                velocity_limits=inside * limits.velocity,
                acceleration_limits=inside * limits.acceleration if np.isfinite(limits.acceleration).any() else None,
            )
            self.__dict__["_retimed"] = retimed
        return retimed

    @property
    def max_tracking_error(self) -> float:
        """Largest position tracking error along the path, model units."""
        return float(self.trajectory.tracking_error.max())

    def off_path_points(self) -> list[dict]:
        """Path points the end-effector did not reach (beyond :attr:`path_tolerance`)."""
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

    @property
    def joint_speed_integral(self) -> float:
        """``int_t0^t1 |qdot|^2 dt`` (rad^2/s) of the motion taken as linear in time between path
        points: ``sum_k |q[k+1] - q[k]|^2 / (t[k+1] - t[k])``, the joint-velocity effort of a motion
        (joint coordinates as stored: rad for revolute joints)."""
        tr = self.trajectory
        if len(tr.times) < 2:
            return 0.0
        dq = np.diff(tr.q, axis=0)
        return float(np.sum(np.sum(dq * dq, axis=1) / np.diff(tr.times)))

    @property
    def max_orientation_error(self) -> float | None:
        """Largest orientation error along the path (rad), for a pose task; else None."""
        err = self.trajectory.orientation_error
        return None if err is None else float(err.max())

    def clearance_by_obstacle(self) -> dict[str, np.ndarray]:
        """Clearance to each obstacle along the path: the minimum over every link (the pairs the
        verdict checks, whatever the scheme pushed)."""
        arrays = self.verdict.arrays
        pairs, clearance = arrays["pairs"], arrays["clearance"]
        out = {}
        for oi, obstacle in enumerate(self.problem.obstacles):
            cols = [
                i
                for i, p in enumerate(pairs)
                if getattr(p, "kind", "obstacle") == "obstacle" and p.obstacle_index == oi
            ]
            out[obstacle.name] = clearance[:, cols].min(axis=1) if cols else np.full(len(self.trajectory.times), np.inf)
        return out

    def self_clearance(self) -> np.ndarray | None:
        """(N+1,) the smallest clearance between the robot's self pairs, or None without any."""
        arrays = self.verdict.arrays
        cols = [i for i, p in enumerate(arrays["pairs"]) if getattr(p, "kind", "obstacle") == "self"]
        return arrays["clearance"][:, cols].min(axis=1) if cols else None

    def costate_labels(self) -> list[str]:
        axes = [("x", "y", "z")[i] for i in self.problem.robot.point_rows]
        return [f"lambda_{p.robot_side}_{p.obstacle}_{a}" for p in self.problem.proximity.pairs for a in axes]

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
        if tr.orientation_error is not None:
            cols["orientation_error"] = tr.orientation_error
        by_obstacle = self.clearance_by_obstacle()
        cols["min_clearance"] = (
            np.min(list(by_obstacle.values()), axis=0) if by_obstacle else np.full(len(tr.times), np.inf)
        )
        for name, values in by_obstacle.items():
            cols[f"clearance_{name}"] = values
        self_clearance = self.self_clearance()
        if self_clearance is not None:
            cols["self_clearance"] = self_clearance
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
            "scheme": self.scheme_name,
            "converged": bool(self.converged),
            "iterations": int(sh.iterations) if sh else 0,
            "rollouts": int(sh.rollouts) if sh else 1,
            "shooting_method": sh.method if sh else None,
            "shooting_message": sh.message if sh else None,
            "lambda0": sh.lambda0.tolist() if sh else [],
            "terminal_costate_norm": float(sh.terminal_costate_norm) if sh else 0.0,
            "terminal_residual_norm": float(sh.residual_norm) if sh else 0.0,
            "residual_history": [float(r) for r in sh.residual_norms] if sh else [],
            "passed": self.verdict.passed,
            "checks": self.verdict.record(),
            "min_clearance": _finite_or_none(self.verdict["clearance"].value),
            "min_clearance_by_obstacle": {
                k: _finite_or_none(float(v.min())) for k, v in self.clearance_by_obstacle().items()
            },
            "min_self_clearance": _finite_or_none(self.verdict["self_clearance"].value),
            "max_tracking_error": self.max_tracking_error,
            "max_tracking_error_relative": self.max_tracking_error / self.problem.reach,
            "joint_limit_violation": self.joint_limit_violation,
            "joint_speed_integral": self.joint_speed_integral,
            "path_followed": not self.off_path_points(),
            "off_path_points": self.off_path_points()[:20],
            "max_orientation_error": self.max_orientation_error,
            "min_singular_value": float(smin.min()),
            "min_singular_value_step": int(np.argmin(smin)),
            "steps": int(tr.steps),
            "pairs": list(self.problem.pair_labels),
            # link-obstacle pairs left out, farther than the margin at every configuration (model.reach)
            "pairs_out_of_reach": len(self.problem.proximity.out_of_reach),
            "collision_geometry": self.problem.robot.collision_geometry_kinds(),
            "settings": self.settings,
            "limits": self.problem.limits.record(),
            "timing": self.problem.path.timing,
            "retiming": None if self.retimed is None else self.retimed.record(),
            "wall_time_s": float(self.wall_time_s),
        }
        for name in SECTIONS:
            section = getattr(self, name)
            if section is None:
                continue
            if hasattr(section, "summary"):
                out.update(section.summary())
            else:  # fit, continuation
                out[name] = [entry.as_dict() for entry in section] if name == "continuation" else section
        return out

    def status(self) -> Status:
        """The exit code, in this order: a shooting that did not converge (exit 3), a path
        point not reached (5), a collision with an obstacle or the robot itself (7), a joint
        limit, speed, acceleration or step bound violated (8), a clearance target not met (4),
        else OK (0): 0 only when every check of the verdict passes."""
        if not self.converged:
            message = (
                self.shooting.message
                if self.shooting is not None
                else self.descent.message
                if self.descent is not None
                else "not converged"
            )
            return Status(ExitCode.NOT_CONVERGED, f"{self.scheme_name} did not converge: {message}")
        off = self.off_path_points()
        if off:
            worst = max(off, key=lambda p: p["distance"])
            return Status(
                ExitCode.PATH_NOT_FOLLOWED,
                f"{len(off)} path point(s) not reached, the worst point {worst['step']} by "
                f"{worst['distance']:.4g} (singular or out of reach)",
            )
        status = self.verdict.status()  # the judge: not the scheme's own claim (clearance_target_met)
        if status.code == ExitCode.TARGET_NOT_MET:
            t, race = self.target, self.race
            where = (
                f" at weight scale {t.weight_scale:.4g} (tried up to {t.weight_scale_tried:.4g})"
                if t is not None and t.weight_scale is not None
                else ""
            )
            if race is not None and race.effort_budget is not None and (race.effort or 0.0) >= race.effort_budget:
                where += f"; its effort budget of {race.effort_budget:g} rollouts spent"
            clearance = self.verdict["clearance"]
            target = clearance.bound if t is None else t.clearance
            return Status(
                ExitCode.TARGET_NOT_MET,
                f"clearance target {target:g} not reached: best min clearance {clearance.value:.4g}{where}",
            )
        return status


@dataclass(frozen=True, kw_only=True)
class WarmStart:
    """Where the next shooting starts: ``lambda0`` (lambda(t0), P p values in the order of
    ``pairs``), the continuation's ``weight_scale`` (with a clearance target) and the bounded
    cost's ``influence_distance`` it was found with (model units; None: the scheme's)."""

    lambda0: np.ndarray
    weight_scale: float = 1.0
    pairs: tuple[str, ...] | None = None  #: the pair labels lambda0 belongs to; None: not checked
    influence_distance: float | None = None
    #: rollouts of the cold solve this warm start descends from (what ``rollouts_saved`` is
    #: counted against); None: not counted
    rollouts: int | None = None
    #: of ``rollouts``, those run with sensitivities
    jacobian_rollouts: int | None = None
    #: d residual / d lambda0 (P x P) at ``lambda0`` in the previous scene (the previous solve's
    #: exact Jacobian at its solution, or its Broyden estimate there): the warm start then
    #: shoots by Broyden's updates from it; None: by the scheme's own shooting method
    jacobian: np.ndarray | None = None

    @classmethod
    def from_result(cls, result: Result, *, time: float = 0.0) -> WarmStart:
        """From a solved ``result``: its costate at ``time`` (s) (linear between path points;
        default t0, its lambda(t0)), weight scale and influence distance. A planner re-solving
        from a later point of the same motion passes that point's time."""
        tr = result.trajectory
        if tr.costate is None:
            raise ValueError(f"a {result.scheme_name} result has no costate to warm-start from")
        jacobian = None
        if time == 0.0 and result.shooting is not None:
            lam = np.asarray(result.shooting.lambda0, dtype=float)
            jacobian = result.shooting.jacobian_at_solution  # exact, or Broyden's estimate
            jacobian = None if jacobian is None else np.array(jacobian, dtype=float)
        else:
            lam = np.array([np.interp(time, tr.times, column) for column in tr.costate.T])
        chain = result.warm_start or WarmStartRecord()  # a chain's first solve is the reference
        cold, cold_jacobian = chain.reference_rollouts, chain.reference_jacobian_rollouts
        if result.totals is not None:
            total, total_jacobian = result.totals.rollouts, result.totals.jacobian_rollouts
        else:
            total, total_jacobian = (
                (result.shooting.rollouts, result.shooting.jacobian_rollouts) if result.shooting else (1, 0)
            )
        return cls(
            lambda0=lam,
            weight_scale=result.weight_scale,
            pairs=tuple(result.pair_labels),
            influence_distance=result.settings.get("influence_distance"),
            rollouts=int(cold or total),
            jacobian_rollouts=int(cold_jacobian or total_jacobian),
            jacobian=jacobian,
        )


def _listed(value):
    return None if value is None else _plain(np.asarray(value).tolist())


def _plain(value):
    """``value`` in JSON types: numpy scalars to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (np.floating, float)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def _finite_or_none(value: float | None):
    return float(value) if value is not None and np.isfinite(value) else None
