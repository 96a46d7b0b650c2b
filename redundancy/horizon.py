"""A moving horizon: re-solve the global costate scheme over the next H seconds every period P.

At path point k0 (time t = k0 dt) with the joints at q, :meth:`Controller.step`

1. builds the sub-problem of the path's points k0 .. min(k0 + n_H, N) (the horizon ends at the
   path's end: past it nothing is planned), from q, with the obstacles as currently seen: an
   observed obstacle is placed at its observed centre and moved at its current velocity,
   c(s) = c_obs + v s for s in [0, H] (v given, or by finite difference of the last two
   observations; zero from a single one); an obstacle not observed keeps the problem's model;
2. solves it with the global costate scheme (eqs. 32, 26, 23: shooting on lambda(t0)),
   warm-started from the previous solve shifted by one period: lambda(t0) <- lambda(P) of the
   previous solve, the weights at the previous continuation's scale, and the shooting
   ``newton-broyden`` from the previous horizon's shooting Jacobian (one plain rollout per
   update; see :mod:`redundancy.solver.shooting`);
   where that does not converge within BROYDEN_UPDATES, or misses the clearance target, the
   scheme's own solve (Newton, the continuation without bisecting back down) from there; the
   weights so only go up along a run;
3. returns the joint positions at the next n_P path points (the period), where the
   end-effector is on the path (exact integrator).

:func:`run_horizon` runs the controller along a whole scene with the obstacles' motion hidden
until it happens (``reveal="positions"``: each period it sees only the obstacles' current
centres) and returns a :class:`~redundancy.solver.results.Result` replayed against the true
obstacles, as a global run's. Defaults: H = half the path's duration, P = a twentieth of it
(5 of 100 segments), both rounded to whole segments.

The problem and solver API is used only in :func:`sub_problem`, :func:`warm_settings`,
:func:`solve_once` and the warm re-solve of :meth:`Controller.step`.
"""

from __future__ import annotations

import dataclasses
import statistics
import time
from collections.abc import Callable, Mapping

import numpy as np

from .errors import ConfigError
from .model.obstacles import LinearMotion, Motion, Obstacle
from .model.paths import TaskPath
from .model.problem import Problem
from .model.proximity import Proximity
from .schemes import make_scheme
from .solver.results import Result
from .solver.rollout import replay
from .solver.sections import ClearanceTargetRecord, HorizonRecord
from .solver.shooting import ShootingReport, shoot

__all__ = [
    "Controller",
    "HorizonStep",
    "run_horizon",
    "horizon_segments",
    "sub_problem",
    "warm_settings",
    "solve_once",
    "HORIZON_FRACTION",
    "PERIOD_FRACTION",
    "REVEALS",
    "BROYDEN_UPDATES",
    "RESOLVE_TOL",
]

HORIZON_FRACTION = 0.5  #: default H, x the path's duration
PERIOD_FRACTION = 0.05  #: default P, x the path's duration (at least one segment)
#: what run_horizon shows the controller: ``positions`` (current centres only, the motion
#: hidden until it happens) or ``motion`` (the obstacles' true motion models)
REVEALS = ("positions", "motion")
#: a warm re-solve's tol, relative to |lambda(t0)|: it commands only one period and is redone
#: a period later, so a tighter tol barely moves the played joints and clearance and costs
#: rollouts at every re-solve (tests/test_horizon.py)
RESOLVE_TOL = 1e-6
BROYDEN_UPDATES = 10  #: updates a warm re-solve may make before the scheme's solve takes over


@dataclasses.dataclass(frozen=True, eq=False)
class HorizonStep:
    """One re-solve and the motion it commands for the next period."""

    t: float  #: s, the re-solve's start time
    q: np.ndarray  #: (n_P, nq) joint positions at the next n_P path points (rad)
    costate: np.ndarray  #: (n_P + 1, dim) lambda at the period's points, from t
    converged: bool
    iterations: int  #: updates of lambda(t0) (Broyden's, then Newton's where it took over)
    rollouts: int  #: rollouts of one horizon, every shooting of the re-solve included
    wall_time_s: float
    predicted_min_clearance: float  #: over the horizon, against the obstacles as extrapolated
    report: ShootingReport  #: the last shooting of the re-solve (newton-broyden warm, or the scheme's)
    trajectory: object  #: the horizon's Trajectory
    problem: Problem  #: the horizon's sub-problem


class _Shifted(Motion):
    """A known motion seen from time t: offset(s) = c(t + s) - c(t)."""

    def __init__(self, obstacle: Obstacle, t: float) -> None:
        self.obstacle, self.t, self.c = obstacle, t, obstacle.center_at(t)

    def offset(self, s: float) -> np.ndarray:
        return self.obstacle.center_at(self.t + s) - self.c


def horizon_segments(
    problem: Problem, *, horizon_s: float | None = None, period_s: float | None = None
) -> tuple[int, int]:
    """(n_H, n_P): H and P (s) as whole path segments (defaults HORIZON_FRACTION and
    PERIOD_FRACTION of the path's duration); ConfigError naming ``horizon``/``period`` unless
    1 <= n_P <= n_H."""
    path = problem.path
    H = HORIZON_FRACTION * path.duration if horizon_s is None else horizon_s
    P = PERIOD_FRACTION * path.duration if period_s is None else period_s
    for name, value in (("horizon", H), ("period", P)):
        if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
            raise ConfigError(f"must be a positive number of seconds (got {value})", field=name)
    n_H = min(int(round(H / path.dt)), path.segments)
    n_P = max(1, int(round(P / path.dt))) if period_s is None else int(round(P / path.dt))
    if n_P < 1:
        raise ConfigError(f"{P:g} s is shorter than one path segment ({path.dt:g} s)", field="period")
    if n_H < n_P:
        raise ConfigError(
            f"{H:g} s ({n_H} segments) is shorter than the period {P:g} s ({n_P} segments)", field="horizon"
        )
    return n_H, n_P


def sub_problem(
    problem: Problem, *, start: int, end: int, q0: np.ndarray, obstacles: tuple[Obstacle, ...], settings
) -> Problem:
    """The path's points ``start``..``end`` from joints ``q0`` (rad), against ``obstacles``
    (their times from the sub-path's start, s), with ``settings``."""
    path, k0, k1 = problem.path, start, end
    rotations = None if path.rotations is None else path.rotations[k0 : k1 + 1]
    sub_path = TaskPath(targets=path.targets[k0 : k1 + 1], dt=path.dt, rotations=rotations)
    proximity = Proximity(
        problem.robot,
        obstacles,
        links=problem.proximity.links,
        self_pairs=problem.proximity.self_pairs,
        reach_margin=problem.proximity.reach_margin,
    )
    return dataclasses.replace(
        problem,
        name=f"{problem.name}@{k0}",
        obstacles=obstacles,
        proximity=proximity,
        path=sub_path,
        q0=np.array(q0, dtype=float),
        settings=settings,
        free_starts=(),
    )


def warm_settings(settings, *, lambda0: np.ndarray | None, weights: tuple | None):
    """``settings`` with the shooting started at ``lambda0`` and Q at ``weights`` (if given)."""
    shooting = dataclasses.replace(
        settings.shooting, lambda0=None if lambda0 is None else tuple(float(v) for v in lambda0)
    )
    return dataclasses.replace(settings, shooting=shooting, **({"Q": tuple(weights)} if weights else {}))


def solve_once(problem: Problem) -> tuple[Result, int, int]:
    """Solve with the global costate scheme: (result, Newton iterations, rollouts), over every
    shooting of the continuation (``continuation`` entries) or the one shooting."""
    result = make_scheme(problem, "global-costate").solve(problem)
    sh = result.shooting
    history = result.continuation
    if not history:
        return result, int(sh.iterations), int(sh.rollouts)
    return result, sum(e.iterations for e in history), sum(e.rollouts for e in history)


class Controller:
    """Re-solves the global costate scheme over the next ``horizon_s`` of ``problem``'s path
    every ``period_s`` (both rounded to whole segments, see :func:`horizon_segments`); a warm
    re-solve stops at |lambda(t1) - lambda_f| <= ``tol`` (default: RESOLVE_TOL x |lambda(t0)|
    of the first, cold solve, at least the scene's shooting tol; the first solve uses the
    scene's tol)."""

    def __init__(
        self,
        problem: Problem,
        *,
        horizon_s: float | None = None,
        period_s: float | None = None,
        tol: float | None = None,
    ) -> None:
        scheme = make_scheme(problem, "global-costate")
        # the pairs its costate pushes, as GlobalCostate.solve: the self pairs too where untuned
        self.problem = problem.with_self_pairs() if scheme.untuned else problem
        #: |lambda(t1) - lambda_f| a warm re-solve stops at (None until the first solve sets
        #: the default)
        self.tol = None if tol is None else float(tol)
        self.horizon, self.period = horizon_segments(problem, horizon_s=horizon_s, period_s=period_s)
        # the weights chosen once, on the whole path (defaults scale with the path's duration)
        self.settings = scheme.settings
        self._seen: dict[str, tuple[float, np.ndarray]] = {}  # name -> last observation (t, c)
        self._previous: HorizonStep | None = None
        self._weights: tuple | None = None
        self._jacobian: np.ndarray | None = None  # the last shooting's Jacobian at its solution
        self.steps: list[HorizonStep] = []

    @property
    def dt(self) -> float:
        return self.problem.path.dt

    def obstacles_seen(
        self, t: float, *, observed: Mapping[str, np.ndarray], velocities: Mapping[str, np.ndarray] | None = None
    ) -> tuple[Obstacle, ...]:
        """The obstacles as seen at t (s): observed ones at their centre, moving at the velocity
        given or estimated by finite difference of the last two observations (model units/s)."""
        out = []
        for obstacle in self.problem.obstacles:
            name = obstacle.name
            if name not in observed:
                moving = obstacle.moving and t > 0
                out.append(
                    dataclasses.replace(
                        obstacle,
                        center=obstacle.center_at(t),
                        motion=_Shifted(obstacle, t) if moving else obstacle.motion,
                    )
                )
                continue
            c = np.asarray(observed[name], dtype=float).reshape(3)
            if velocities is not None and name in velocities:
                v = np.asarray(velocities[name], dtype=float).reshape(3)
            elif name in self._seen and t > self._seen[name][0]:
                t_prev, c_prev = self._seen[name]
                v = (c - c_prev) / (t - t_prev)
            else:
                v = np.zeros(3)
            self._seen[name] = (t, c)
            out.append(dataclasses.replace(obstacle, center=c, motion=LinearMotion(v) if np.any(v) else None))
        return tuple(out)

    def step(
        self,
        q: np.ndarray,
        *,
        t: float,
        observed: Mapping[str, np.ndarray] | None = None,
        velocities: Mapping[str, np.ndarray] | None = None,
    ) -> HorizonStep:
        """Re-solve from joints ``q`` (rad) at time ``t`` (s, a path point's time) with the
        obstacles ``observed`` now (name -> centre, model units; others as the problem models
        them); the joint positions at the next period's path points."""
        k0 = int(round(t / self.dt))
        N = self.problem.path.segments
        if not 0 <= k0 < N or abs(k0 * self.dt - t) > 1e-9 * max(1.0, abs(t)):
            raise ConfigError(
                f"t = {t:g} s is not a path point's time before the path's end ({N} segments of {self.dt:g} s)",
                field="t",
            )
        q = np.asarray(q, dtype=float)
        if q.shape != self.problem.q0.shape:
            raise ConfigError(f"expected {self.problem.q0.size} joint values, got shape {q.shape}", field="q")
        unknown = sorted(set(observed or {}) - {ob.name for ob in self.problem.obstacles})
        if unknown:
            raise ConfigError(
                f"unknown obstacle(s) {', '.join(unknown)}; the problem has "
                f"{', '.join(ob.name for ob in self.problem.obstacles)}",
                field="observed",
            )
        start = time.perf_counter()
        k1 = min(k0 + self.horizon, N)
        obstacles = self.obstacles_seen(t, observed=observed or {}, velocities=velocities)
        previous = self._previous
        lambda0 = None if previous is None else previous.costate[-1]
        problem = sub_problem(
            self.problem,
            start=k0,
            end=k1,
            q0=q,
            obstacles=obstacles,
            settings=warm_settings(self.settings, lambda0=lambda0, weights=self._weights),
        )
        iterations = rollouts = 0
        report = None
        if previous is not None:  # warm: Broyden's updates from the previous horizon's Jacobian
            sh = problem.settings.shooting
            report = shoot(
                make_scheme(problem, "global-costate").residual_map(problem),
                lambda0,
                method="newton-broyden",
                sensitivities=sh.sensitivities,
                tol=self.tol,
                max_iterations=BROYDEN_UPDATES,
                fd_step=sh.fd_step,
                line_search=sh.line_search,
                jacobian=self._jacobian,
            )
            self._jacobian = report.jacobian_at_solution
            iterations, rollouts = report.iterations, report.rollouts
            target = self.settings.clearance_target
            clearance = report.outcome.payload.clearance.min() if report.converged else -np.inf
            if not (report.converged and (target is None or clearance >= target)):
                # the scheme's solve from Broyden's best; its continuation raises the weights
                # until the target is met, without bisecting back down (refinements 0)
                settings = dataclasses.replace(problem.settings, refinements=0)
                problem = dataclasses.replace(
                    problem, settings=warm_settings(settings, lambda0=self._best(report, lambda0), weights=None)
                )
                report = None
        if report is None:  # cold, or Broyden failed: the scheme's own solve
            result, more_iterations, more_rollouts = solve_once(problem)
            iterations, rollouts = iterations + more_iterations, rollouts + more_rollouts
            # the next warm re-solve starts from a fresh exact J (one rollout with sensitivities,
            # then Broyden's updates: fewer rollouts than Broyden's updates from this solve's J)
            report, self._jacobian = result.shooting, None
            if self.tol is None:
                self.tol = max(problem.settings.shooting.tol, RESOLVE_TOL * float(np.linalg.norm(report.lambda0)))
            if result.target is not None and result.target.weights is not None:  # the continuation's scale
                self._weights = tuple(result.target.weights)
        trajectory = report.outcome.payload
        n = min(self.period, k1 - k0)
        step = HorizonStep(
            t=t,
            q=trajectory.q[1 : n + 1].copy(),
            costate=trajectory.costate[: n + 1].copy(),
            converged=report.converged,
            iterations=iterations,
            rollouts=rollouts,
            wall_time_s=time.perf_counter() - start,
            predicted_min_clearance=float(trajectory.clearance.min()),
            report=report,
            trajectory=trajectory,
            problem=problem,
        )
        self._previous = step
        self.steps.append(step)
        return step

    @staticmethod
    def _best(report: ShootingReport | None, fallback: np.ndarray) -> np.ndarray:
        return fallback if report is None or not np.isfinite(report.residual_norm) else report.lambda0


def _least_norm_rollout_s(problem: Problem) -> float:
    """Wall time (s) of one least-norm rollout of ``problem``: the unit of a re-solve's cost."""
    start = time.perf_counter()
    make_scheme(problem, "least-norm").solve(problem)
    return time.perf_counter() - start


def run_horizon(
    problem: Problem,
    *,
    horizon_s: float | None = None,
    period_s: float | None = None,
    reveal: str = "positions",
    measure: bool = True,
    tol: float | None = None,
    on_step: Callable[[HorizonStep], None] | None = None,
) -> Result:
    """Run a :class:`Controller` along the whole path from q0, the obstacles revealed as
    ``reveal`` says (REVEALS); the Result is the commanded motion replayed against the true
    obstacles, its ``horizon`` the controller's figures: re-solves, their rollouts
    and times and, with ``measure``, each re-solve's time over that of one least-norm rollout
    of the same horizon, timed right after it."""
    if reveal not in REVEALS:
        raise ConfigError(f"unknown reveal {reveal!r}; use one of {', '.join(REVEALS)}", field="reveal")
    if problem.free_starts:
        raise ConfigError(
            "the moving horizon runs from a fixed start: give q0 (or q0: ik), not q0: free", field="robot.q0"
        )
    start = time.perf_counter()
    controller = Controller(problem, horizon_s=horizon_s, period_s=period_s, tol=tol)
    moving = [ob for ob in problem.obstacles if ob.moving] if reveal == "positions" else []
    q, k, N, dt = problem.q0.copy(), 0, problem.path.segments, problem.path.dt
    qs, costates, ratios = [q], [], []
    while k < N:
        step = controller.step(q, t=k * dt, observed={ob.name: ob.center_at(k * dt) for ob in moving})
        if measure:
            ratios.append(step.wall_time_s / _least_norm_rollout_s(step.problem))
        if on_step is not None:
            on_step(step)
        qs.extend(step.q)
        costates.append(step.costate[:-1])
        q, k = step.q[-1], k + len(step.q)
    steps = controller.steps
    costates.append(steps[-1].costate[-1:])
    trajectory = replay(problem, np.array(qs))  # against the true obstacles
    trajectory.costate = np.vstack(costates)
    failed = [s for s in steps if not s.converged]
    # the report shown: the first re-solve's (or the first that did not converge), named
    first = (failed or steps)[0]
    report = dataclasses.replace(
        first.report, method="moving horizon", message=f"re-solve at t = {first.t:g} s: {first.report.message}"
    )
    times = [s.wall_time_s for s in steps]
    horizon = {
        "horizon_s": controller.horizon * dt,
        "period_s": controller.period * dt,
        "horizon_segments": controller.horizon,
        "period_segments": controller.period,
        "reveal": reveal,
        "tol": controller.tol,
        "resolves": len(steps),
        "resolves_converged": len(steps) - len(failed),
        "not_converged_at_s": [s.t for s in failed],
        "median_rollouts": float(statistics.median(s.rollouts for s in steps)),
        "max_rollouts": max(s.rollouts for s in steps),
        "median_iterations": float(statistics.median(s.iterations for s in steps)),
        "median_resolve_time_s": statistics.median(times),
        "max_resolve_time_s": max(times),
        "median_resolve_in_rollouts": statistics.median(ratios) if ratios else None,
        "per_resolve": [
            {
                "t": s.t,
                "converged": s.converged,
                "method": s.report.method,
                "iterations": s.iterations,
                "rollouts": s.rollouts,
                "wall_time_s": s.wall_time_s,
                "in_rollouts": ratios[i] if ratios else None,
                "predicted_min_clearance": s.predicted_min_clearance,
            }
            for i, s in enumerate(steps)
        ],
    }
    scheme = make_scheme(problem, "global-costate")
    result = Result(
        "global-costate",
        problem,
        trajectory,
        converged=not failed,
        path_tolerance=scheme.path_tolerance(problem),
        shooting=report,
        wall_time_s=time.perf_counter() - start,
        settings=scheme.record(),
    )
    result.horizon = HorizonRecord(sum(s.iterations for s in steps), sum(s.rollouts for s in steps), horizon)
    target = controller.settings.clearance_target
    if target is not None:  # judged on the played motion against the true obstacles (exit 4)
        result.target = ClearanceTargetRecord(target, bool(result.min_clearance >= target))
    return result
