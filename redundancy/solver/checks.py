"""The verdict: whether a joint trajectory is a motion the robot can run, check by check.

Any trajectory along a problem's path points, ours or another planner's, is replayed through the
kinematics (every link with collision geometry against every obstacle, and the robot's self
pairs) and judged by the same checks:

==================  ==========================================================================
tracking_position   largest |x_des - x_e(q)| over the position rows (model units)
tracking_orientation largest |log3(R_des R(q)^T)| (rad; pose tasks)
clearance           smallest link-obstacle clearance (model units) >= the clearance target
                    (strictly > 0 without one)
self_clearance      smallest clearance between the robot's self pairs, > 0
joint_limits        largest excursion beyond a position limit (rad)
speed               largest |q[k+1] - q[k]| / (dt v) over joints and segments (v the speed limit)
acceleration        largest |q[k+1] - 2 q[k] + q[k-1]| / (dt^2 a) at the inner path points
step                largest |q[k+1] - q[k]| (rad) against the joint step bound
==================  ==========================================================================

A check whose bound does not apply (no orientation rows, no self pairs, ``limits: off``, a limit
the robot has none of, a lag the integrator's model allows) is reported with ``bound`` None and
passes. Each violated speed or step check lists, per joint and segment (at most
``MAX_LISTED``), where it happens and whether the task itself forces it there: no joint step
within the bounds moves the end-effector along the segment (a QP on the linearised task, J_e dq =
x_des[k+1] - x_e(q[k]), within the speed, step and position bounds).

Criteria: ``problem`` (default) takes the bounds from the problem (its limits, the scheme's
path tolerance); ``cppflow`` takes CppFlow's (Morgan et al., ICRA 2024): position error < 1e-4
m, rotation error < 0.1 deg, joint step < 7 deg, no collision, no self-collision, joint limits;
no speed or acceleration (its paths carry no timing).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError, ExitCode
from ..tolerances import TOLERANCES
from .limits import limit_violation

__all__ = [
    "Check",
    "Verdict",
    "Status",
    "check_motion",
    "CRITERIA",
    "MAX_LISTED",
    "COLLISION_CHECKS",
    "LIMIT_CHECKS",
    "TRACKING_CHECKS",
]

CRITERIA = ("problem", "cppflow")
MAX_LISTED = 20  #: violations listed per check
#: the checks whose failure is a collision, and those whose failure is a limit violated
TRACKING_CHECKS = ("tracking_position", "tracking_orientation")
COLLISION_CHECKS = ("clearance", "self_clearance")
LIMIT_CHECKS = ("joint_limits", "speed", "acceleration", "step")

_CPPFLOW = {"position": 1e-4, "rotation": np.radians(0.1), "step": np.radians(7.0)}


@dataclass(frozen=True)
class Status:
    """The verdict on a result: the exit code and, unless OK, one line saying why."""

    code: ExitCode
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.code == ExitCode.OK


@dataclass(frozen=True)
class Check:
    """One criterion: its worst value, its bound (None: not applied) and whether it holds."""

    name: str
    value: float | None
    bound: float | None
    passed: bool
    unit: str
    where: dict | None = None  #: the worst point (path point, joint or pair)
    violations: tuple = ()  #: per joint and path point where the bound is violated (listed)
    count: int = 0  #: how many (joint, point) violate it in all

    def record(self) -> dict:
        out = {
            "value": _finite(self.value),
            "bound": _finite(self.bound),
            "passed": bool(self.passed),
            "unit": self.unit,
        }
        if self.where is not None:
            out["where"] = self.where
        if self.count:
            out["violations"] = list(self.violations)
            out["violation_count"] = self.count
        return out

    def line(self) -> str:
        """One line: ``speed 1.34 > 1 (ratio to the limit) at joint panda_joint4, segment 17``."""
        if self.bound is None:
            return f"{self.name}: not checked"
        value = "none" if self.value is None else f"{self.value:.4g}"
        relation = "ok" if self.passed else "FAILED"
        where = "" if not self.where else " at " + ", ".join(f"{k} {v}" for k, v in self.where.items())
        return f"{self.name}: {value} {self.unit} (bound {self.bound:.4g}) {relation}{where}"


@dataclass(frozen=True)
class Verdict:
    """Every check of one trajectory; it passes when all do."""

    checks: tuple[Check, ...]
    criteria: str = "problem"
    #: clearances of every pair checked (a costly pair above its obstacle's least and the target: a lower bound)
    arrays: dict = field(default_factory=dict, repr=False)

    @property
    def passed(self) -> bool:
        return bool(all(c.passed for c in self.checks))

    def __getitem__(self, name: str) -> Check:
        return next(c for c in self.checks if c.name == name)

    def failed(self, names=None) -> list[Check]:
        return [c for c in self.checks if not c.passed and (names is None or c.name in names)]

    def record(self) -> dict:
        return {
            "criteria": self.criteria,
            "passed": bool(self.passed),
            "failed": [c.name for c in self.failed()],
            **{c.name: c.record() for c in self.checks},
        }

    def message(self, names=None) -> str:
        """The failed checks (of ``names``), one clause each, on one line."""
        return "; ".join(c.line() for c in self.failed(names))

    def status(self) -> Status:
        """The exit code the checks come to, in this order: the path not followed (5), a
        collision with an obstacle or the robot itself (7), a joint limit, speed, acceleration
        or step bound violated (8), a clearance target not met (4), else OK (0)."""
        if self.failed(TRACKING_CHECKS):
            return Status(ExitCode.PATH_NOT_FOLLOWED, f"the path is not followed: {self.message(TRACKING_CHECKS)}")
        collided = [c for c in self.failed(COLLISION_CHECKS) if c.value is not None and c.value <= 0.0]
        if collided:
            return Status(ExitCode.COLLISION, f"collision: {'; '.join(c.line() for c in collided)}")
        if self.failed(LIMIT_CHECKS):
            return Status(ExitCode.LIMITS_VIOLATED, f"limits violated: {self.message(LIMIT_CHECKS)}")
        if self.failed(COLLISION_CHECKS):
            return Status(ExitCode.TARGET_NOT_MET, f"clearance target not met: {self.message(COLLISION_CHECKS)}")
        return Status(ExitCode.OK)


def check_motion(
    problem,
    q: np.ndarray,
    *,
    criteria: str = "problem",
    path_tolerance: float | None = -1.0,
    clearance_target: float | None = -1.0,
    times: np.ndarray | None = None,
) -> Verdict:
    """The verdict on joint values ``q`` ((N+1) x nq, one row per path point, rad) of ``problem``.
    ``path_tolerance`` (model units) and ``clearance_target``: the problem's (the exact
    integrator's TOLERANCES.path_followed x reach; its scheme's target) unless given (None: not
    checked, e.g. a one-step integrator's lag). ``times`` ((N+1,) s, non-decreasing): when the
    motion passes the path points, for a retimed one (``path.timing: free``); speed and
    acceleration are then measured on those times (interval averages, which a motion within
    its limits keeps within them), default the path's."""
    if criteria not in CRITERIA:
        raise ConfigError(f"unknown criteria {criteria!r}; use one of {', '.join(CRITERIA)}", field="--criteria")
    q = np.asarray(q, dtype=float)
    n_points = len(problem.path.targets)
    if q.shape != (n_points, problem.robot.nq):
        raise ConfigError(
            f"expected {n_points} rows of {problem.robot.nq} joint values (one per path point), "
            f"got {q.shape[0]} x {q.shape[1] if q.ndim == 2 else 0}",
            field="trajectory",
        )
    if not np.all(np.isfinite(q)):
        raise ConfigError("joint values must be finite", field="trajectory")
    if path_tolerance == -1.0:
        path_tolerance = TOLERANCES.path_followed * problem.reach
    if clearance_target == -1.0:
        clearance_target = problem.settings.clearance_target
    from .rollout import replay_clearances  # the replay evaluates the pairs the verdict checks

    checked = problem.checked()
    cpp = criteria == "cppflow"
    # exact: every clearance below the bound a check lists, and each obstacle's least and the self pairs' least
    # at every path point (trajectory.csv's columns); a costly pair above both may read a lower bound
    floor = 0.0 if cpp or clearance_target is None else float(clearance_target)
    proximity = checked.proximity
    trajectory = replay_clearances(
        checked, q, beyond=np.where(proximity.obstacle_mask, floor, 0.0), groups=proximity.groups
    )
    limits = problem.limits
    dt = problem.path.dt
    checks = [
        _tracking(trajectory, _CPPFLOW["position"] if cpp else path_tolerance),
        _orientation(
            trajectory, _CPPFLOW["rotation"] if cpp else (None if path_tolerance is None else TOLERANCES.path_followed)
        ),
    ]
    obstacle, self_ = _pair_columns(proximity)
    checks.append(
        _clearance("clearance", trajectory, proximity, obstacle, None if cpp else clearance_target, applies=True)
    )
    checks.append(_clearance("self_clearance", trajectory, proximity, self_, None, applies=bool(self_.size)))
    enforced = limits.enforced or cpp
    names = problem.robot.joint_names
    checks.append(_joint_limits(q, problem.robot, names, applies=enforced))
    steps = np.diff(q, axis=0)
    speed_bound = None if cpp or not limits.enforced else limits.velocity
    step_bound = _CPPFLOW["step"] if cpp else (limits.max_step if limits.enforced else np.inf)
    speed, acceleration = _rates(steps, np.full(len(steps), dt) if times is None else np.diff(times))
    checks.append(
        _ratio_check(
            "speed", speed, speed_bound, names, "segment", "x the speed limit", problem, q, forced=times is None
        )
    )
    checks.append(
        _ratio_check(
            "acceleration",
            acceleration,
            None if cpp or not limits.enforced else limits.acceleration,
            names,
            "point",
            "x the acceleration limit",
            problem,
            q,
            offset=1,
        )
    )
    checks.append(_step_check(np.abs(steps), step_bound, names, problem, q, strict=cpp))
    return Verdict(tuple(checks), criteria, {"clearance": trajectory.clearance, "pairs": proximity.pairs})


# --- the checks -------------------------------------------------------------------------------
def _rates(steps: np.ndarray, intervals: np.ndarray):
    """|speed| per segment and |acceleration| per inner point of the motion taken as linear
    between path points passed after ``intervals`` (s): ``|dq_k| / h_k`` and
    ``2 |v_k+1 - v_k| / (h_k + h_k+1)`` (zero-length intervals, a point repeated, move nothing)."""
    h = intervals[:, None]
    velocity = np.divide(steps, h, out=np.zeros_like(steps), where=h > 0)
    spans = h[1:] + h[:-1]
    acceleration = np.divide(2.0 * np.diff(velocity, axis=0), spans, out=np.zeros_like(velocity[1:]), where=spans > 0)
    return np.abs(velocity), np.abs(acceleration)


def _tracking(trajectory, bound) -> Check:
    error = trajectory.tracking_error
    k = int(np.argmax(error))
    value = float(error[k])
    return Check("tracking_position", value, bound, bound is None or value <= bound, "model units", {"point": k})


def _orientation(trajectory, bound) -> Check:
    error = trajectory.orientation_error
    if error is None:
        return Check("tracking_orientation", None, None, True, "rad")
    k = int(np.argmax(error))
    return Check(
        "tracking_orientation", float(error[k]), bound, bound is None or error[k] <= bound, "rad", {"point": k}
    )


def _pair_columns(proximity):
    kinds = np.array([getattr(p, "kind", "obstacle") for p in proximity.pairs])
    return np.flatnonzero(kinds == "obstacle"), np.flatnonzero(kinds == "self")


def _clearance(name, trajectory, proximity, columns, target, *, applies: bool) -> Check:
    if not applies or not columns.size:
        return Check(name, None, None, True, "model units")
    clearance = trajectory.clearance[:, columns]
    k, j = np.unravel_index(int(np.argmin(clearance)), clearance.shape)
    value = float(clearance[k, j])
    bound = 0.0 if target is None else float(target)
    passed = value > 0.0 and value >= bound
    bad = np.argwhere(clearance < max(bound, 0.0) if target is not None else clearance <= 0.0)
    listed = tuple(
        {"pair": proximity.pairs[columns[b]].label, "point": int(a), "value": float(clearance[a, b])}
        for a, b in bad[:MAX_LISTED]
    )
    return Check(
        name,
        value,
        bound,
        passed,
        "model units",
        {"pair": proximity.pairs[columns[j]].label, "point": int(k)},
        listed,
        len(bad),
    )


def _joint_limits(q, robot, names, *, applies: bool) -> Check:
    if not applies:
        return Check("joint_limits", None, None, True, "rad")
    low, high = robot.lower_limits, robot.upper_limits
    excess = np.maximum(low - q, q - high)
    k, i = np.unravel_index(int(np.argmax(excess)), excess.shape)
    value = limit_violation(q, low, high)
    bad = np.argwhere(excess > TOLERANCES.joint_limit)
    listed = tuple({"joint": names[b], "point": int(a), "excess": float(excess[a, b])} for a, b in bad[:MAX_LISTED])
    return Check(
        "joint_limits",
        value,
        0.0,
        value <= TOLERANCES.joint_limit,
        "rad beyond a limit",
        {"joint": names[i], "point": int(k)},
        listed,
        len(bad),
    )


def _ratio_check(
    name, values, bounds, names, label, unit, problem, q, *, offset: int = 0, forced: bool = False
) -> Check:
    """values (K x n) against per-joint bounds (n,), as ratios; inf bounds do not apply."""
    if bounds is None or not np.isfinite(bounds).any() or not len(values):
        return Check(name, None, None, True, unit)
    bounds = np.asarray(bounds, dtype=float)
    ratio = np.where(np.isfinite(bounds), values / np.where(np.isfinite(bounds), bounds, 1.0), 0.0)
    k, i = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
    value = float(ratio[k, i])
    bad = np.argwhere(ratio > 1.0 + 1e-9)
    listed = tuple(
        _violation(names, a + offset, b, float(ratio[a, b]), problem, q, forced) for a, b in bad[:MAX_LISTED]
    )
    return Check(
        name, value, 1.0, value <= 1.0 + 1e-9, unit, {"joint": names[i], label: int(k + offset)}, listed, len(bad)
    )


def _step_check(steps, bound, names, problem, q, *, strict: bool) -> Check:
    if not np.isfinite(bound) or not len(steps):
        return Check("step", None, None, True, "rad")
    k, i = np.unravel_index(int(np.argmax(steps)), steps.shape)
    value = float(steps[k, i])
    bad = np.argwhere(steps >= bound) if strict else np.argwhere(steps > bound * (1 + 1e-9))
    listed = tuple(_violation(names, a, b, float(steps[a, b]), problem, q, True) for a, b in bad[:MAX_LISTED])
    passed = value < bound if strict else value <= bound * (1 + 1e-9)
    return Check("step", value, float(bound), passed, "rad", {"joint": names[i], "segment": int(k)}, listed, len(bad))


def _violation(names, k, joint, value, problem, q, forced: bool) -> dict:
    out = {"joint": names[joint], "segment" if forced else "point": int(k), "value": value}
    if forced:
        out["forced_by_task"] = task_forces_violation(problem, q[k], k)
    return out


def task_forces_violation(problem, q: np.ndarray, k: int) -> bool:
    """Whether no joint step moves the end-effector from path point k to k + 1 (linearised:
    J_e(q) dq = x_des[k+1] - x_e(q)) within the speed, step and position bounds of the
    problem: then the task itself forces a violation there, whatever the scheme."""
    from .evaluate import step_state
    from .qp import solve_qp

    limits = problem.limits
    targets, dt = problem.path.targets, problem.path.dt
    rotation = None if problem.path.rotations is None else problem.path.rotations[k + 1]
    state = step_state(
        dataclasses.replace(problem, proximity=problem.proximity.restricted(())),
        q=q,
        target=targets[k + 1],
        t=k * dt,
        target_rotation=rotation,
    )
    speed = limits.step_speed(dt) * dt
    lb = np.maximum(np.where(np.isfinite(limits.lower), limits.lower - q, -np.inf), -speed)
    ub = np.minimum(np.where(np.isfinite(limits.upper), limits.upper - q, np.inf), speed)
    n = len(q)
    return solve_qp(np.eye(n), state.jacobian, state.error, None, None, lb, ub) is None


def _finite(value):
    return None if value is None or not np.isfinite(value) else float(value)
