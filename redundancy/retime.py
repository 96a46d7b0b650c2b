"""Retiming a joint path under joint speed and acceleration limits: TOPP-RA (Pham and Pham,
IEEE T-RO 2018, time-optimal path parameterisation by reachability analysis; ``toppra``).

Only the time along the path changes. The path points are joined by a cubic spline q(s) (toppra's
``SplineInterpolator``, not-a-knot) in s = the joint distance travelled, sum |q_k+1 - q_k| (rad),
s in [0, L]: chord length rather than the index, as it follows the points' polygon more closely
where the steps are uneven, and |dq/ds| ~ 1, so that an even grid in s is even in joint distance
and ds/dt ~ the joint speed whatever L is (toppra caps ds/dt, which s in [0, 1] reaches on a
short, fast move). The motion starts and ends at rest (ds/dt = 0), q(t) = q(s(t)) with s(t)
piecewise quadratic (toppra's ``ParametrizeConstAccel``: the path is never left; the acceleration
jumps at grid points). The limits hold on the spline, which is what a controller runs, to
LIMIT_TOLERANCE: TOPP-RA enforces them at its grid points, and the grid is refined where they are
exceeded in between. The motion passes through every path point exactly (each is a grid point);
between them it strays from the straight segment by ``max_deviation_from_waypoints_rad``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError, ExitCode, SolveError

__all__ = ["Retimed", "retime", "LIMIT_TOLERANCE"]

GRID_INTERVALS = 200  #: TOPP-RA's grid intervals along the path at the least (each step its share)
#: relative excess of a limit allowed between grid points, which TOPP-RA does not see (on a curved
#: path, tens of % on the first grid): intervals beyond it are bisected, at most REFINEMENTS times
LIMIT_TOLERANCE, REFINEMENTS = 1e-3, 12
#: rad: a point this close to the last one kept merges into it (a solver's noise, which the
#: chord-length spline would turn into a loop); a path shorter in all than MIN_LENGTH (below
#: toppra's absolute tolerances) does not move
MERGE_DISTANCE, MIN_LENGTH = 1e-9, 1e-6


@dataclass(frozen=True, eq=False)
class Retimed:
    """A time-optimal motion along a joint path, sampled; arrays in rad, s."""

    times: np.ndarray  #: (K,) s, from 0 to ``duration_s`` (non-decreasing)
    q: np.ndarray  #: (K, nq) rad
    qdot: np.ndarray  #: (K, nq) rad/s
    qddot: np.ndarray  #: (K, nq) rad/s^2
    path_points_times: np.ndarray  #: (N+1,) s: when the motion passes each given path point
    gridpoints: int  #: TOPP-RA's grid points along the path
    max_speed_fraction: float  #: largest |qdot_j| / limit_j (at 9 points per grid interval)
    max_acceleration_fraction: float | None  #: the same for qddot; None without limits
    max_deviation_from_waypoints_rad: float  #: largest |spline - segment| of a joint between points
    max_waypoint_error_rad: float  #: largest |q(path_points_times) - path point|

    @property
    def duration_s(self) -> float:
        return float(self.times[-1])

    def record(self) -> dict:
        """The figures for summary.json (plain JSON types)."""
        return {
            "method": "toppra",
            "duration_s": self.duration_s,
            "samples": len(self.times),
            "gridpoints": int(self.gridpoints),
            "max_speed_fraction": self.max_speed_fraction,
            "max_acceleration_fraction": self.max_acceleration_fraction,
            "max_deviation_from_waypoints_rad": self.max_deviation_from_waypoints_rad,
            "max_waypoint_error_rad": self.max_waypoint_error_rad,
        }

    def table(self) -> dict[str, np.ndarray]:
        """write_csv's columns ``t, q1.., qdot1.., qddot1..``, a row per sample (q as in trajectory.csv)."""
        cols: dict[str, np.ndarray] = {"t": self.times}
        for name, values in (("q", self.q), ("qdot", self.qdot), ("qddot", self.qddot)):
            cols.update({f"{name}{j + 1}": values[:, j] for j in range(values.shape[1])})
        return cols


def retime(  # long: one pass: the checks, the merged waypoints, TOPP-RA and its grid refinements, the samples
    q: np.ndarray,
    *,
    velocity_limits: np.ndarray,
    acceleration_limits: np.ndarray | None,
    sample_period: float | None = None,
) -> Retimed:
    """The time-optimal rest-to-rest motion along the path through ``q`` ((N+1, nq) rad) with
    |qdot_j| <= ``velocity_limits`` (nq,) rad/s and |qddot_j| <= ``acceleration_limits`` (nq,)
    rad/s^2 (None: no acceleration limit; an infinite entry: none for that joint), sampled
    every ``sample_period`` s from 0, and at the end; None: at the path points (the rows of
    trajectory.csv, at their new times ``path_points_times``).

    A path that does not move gives duration 0. Bad arguments raise ConfigError naming the
    argument; a motion toppra cannot find (or one that never ends: limits too small for floating
    point), or limits exceeded beyond LIMIT_TOLERANCE after REFINEMENTS, raise SolveError with
    exit code 5 (PATH_NOT_FOLLOWED: the path cannot be followed under these limits).
    """
    q = _array(q, "q", 2)
    if not np.all(np.isfinite(q)):
        raise ConfigError("has a non-finite value (NaN or infinity)", field="q")
    nq = q.shape[1]
    vlim = _limits(velocity_limits, "velocity_limits", nq)
    no_alim = acceleration_limits is None
    alim = np.full(nq, math.inf) if no_alim else _limits(acceleration_limits, "acceleration_limits", nq)
    if sample_period is not None and (
        isinstance(sample_period, bool) or not 0 < _array(sample_period, "sample_period", 0) < math.inf
    ):
        raise ConfigError(f"must be a positive number of seconds, not {sample_period!r}", field="sample_period")
    kept = [0]  # the points more than MERGE_DISTANCE from the last one kept; the others merge into it
    for k in range(1, len(q)):
        if np.linalg.norm(q[k] - q[kept[-1]]) > MERGE_DISTANCE:
            kept.append(k)
    waypoints = q[kept]
    ss = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(waypoints, axis=0), axis=1))])
    s_points = ss[np.searchsorted(kept, np.arange(len(q)), side="right") - 1]  # every given point's s
    if ss[-1] < MIN_LENGTH:  # no motion
        zeros = np.zeros((1, nq))
        return Retimed(
            np.zeros(1),
            q[:1].copy(),
            zeros,
            zeros.copy(),
            np.zeros(len(q)),
            0,
            0.0,
            None if no_alim else 0.0,
            0.0,
            float(np.max(np.abs(q - q[0]))),
        )
    if not np.any((np.ptp(q, axis=0) > 0) & (np.isfinite(vlim) | np.isfinite(alim))):
        raise ConfigError(
            "no joint that moves has a finite speed or acceleration limit: the motion would take no time",
            field="velocity_limits",
        )
    try:
        import toppra.algorithm
        import toppra.constraint
    except ImportError:
        raise ConfigError(
            "toppra is not installed; pip install 'redundancy[retime]' (or 'toppra>=0.6.10')", field="retime"
        ) from None

    path = toppra.SplineInterpolator(ss, waypoints)
    intervals = np.maximum(1, np.ceil(np.diff(ss) / ss[-1] * GRID_INTERVALS - 1e-9)).astype(int)
    pieces = [np.linspace(a, b, n, endpoint=False) for a, b, n in zip(ss[:-1], ss[1:], intervals)]
    grid = np.concatenate([*pieces, ss[-1:]])  # the path points are grid points
    constraints = [toppra.constraint.JointVelocityConstraint(vlim)] if np.isfinite(vlim).any() else []
    if np.isfinite(alim).any():
        constraints.append(toppra.constraint.JointAccelerationConstraint(alim))
    for refinement in range(REFINEMENTS + 1):  # TOPP-RA, then bisect the grid intervals that overshoot
        solver = toppra.algorithm.TOPPRA(constraints, path, gridpoints=grid, parametrizer="ParametrizeConstAccel")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a zero speed: an infinite duration, below
            trajectory = solver.compute_trajectory(0.0, 0.0)
        if trajectory is None or not math.isfinite(trajectory.duration):
            why = solver.problem_data.return_code.value if trajectory is None else "a grid point is never left"
            raise SolveError(
                f"TOPP-RA found no motion along the path under these limits ({why})",
                exit_code=ExitCode.PATH_NOT_FOLLOWED,
            )
        sd = np.asarray(solver.problem_data.sd_vec, dtype=float)
        speed, accel = _fractions(path, grid, sd, vlim, alim)
        over = np.maximum(speed, accel) > 1 + LIMIT_TOLERANCE
        if not over.any():
            break
        over &= np.diff(grid) > 4 * np.spacing(ss[-1])  # an interval that can still be halved
        if refinement == REFINEMENTS or not over.any():
            k = kept[np.searchsorted(ss, grid[np.argmax(np.maximum(speed, accel))], side="right") - 1]
            raise SolveError(
                f"the limits are exceeded by {max(speed.max(), accel.max()) - 1:.2%} between "
                f"TOPP-RA's grid points after {refinement} refinements: the spline turns too "
                f"sharply near path point {k}",
                exit_code=ExitCode.PATH_NOT_FOLLOWED,
            )
        grid = np.sort(np.concatenate([grid, 0.5 * (grid[:-1] + grid[1:])[over]]))

    t_grid = np.concatenate([[0.0], np.cumsum(2 * np.diff(grid) / (sd[:-1] + sd[1:]))])  # as toppra's
    duration = float(t_grid[-1])
    points_times = np.interp(s_points, grid, t_grid)  # the points are grid points; merged ones share
    times = points_times
    if sample_period is not None:  # every period from 0, and the end (a sample 1e-9 period short of it: it)
        stop = max(duration - 1e-9 * sample_period, duration / 2)
        times = np.append(np.arange(0.0, stop, sample_period), duration)
    between = (ss[:-1, None] + np.diff(ss)[:, None] * np.linspace(0, 1, 17)[1:-1]).ravel()
    segment = np.column_stack([np.interp(between, ss, waypoints[:, j]) for j in range(nq)])
    deviation = float(np.max(np.abs(path(between) - segment)))
    waypoint_error = float(np.max(np.abs(trajectory(points_times, 0) - q)))
    return Retimed(
        times,
        trajectory(times, 0),
        trajectory(times, 1),
        trajectory(times, 2),
        points_times,
        len(grid),
        float(speed.max()),
        None if no_alim else float(accel.max()),
        deviation,
        waypoint_error,
    )


def _fractions(path, grid: np.ndarray, sd: np.ndarray, vlim: np.ndarray, alim: np.ndarray):
    """(intervals,) each grid interval's largest |qdot_j| / vlim_j and |qddot_j| / alim_j at 9
    points across it: qdot = q'(s) sd, qddot = q''(s) sd^2 + q'(s) u with sd^2 linear in s and
    u = d(sd^2)/ds / 2 constant on the interval (ParametrizeConstAccel's motion)."""
    x, ds = sd * sd, np.diff(grid)
    f = np.linspace(0.0, 1.0, 9)
    s = (grid[:-1, None] + ds[:, None] * f).ravel()
    xs = (x[:-1, None] + np.diff(x)[:, None] * f).ravel()[:, None]
    u = np.repeat(np.diff(x) / (2 * ds), len(f))[:, None]
    d1, shape = path(s, 1), (len(ds), -1)
    speed = np.max((np.abs(d1) * np.sqrt(xs) / vlim).reshape(shape), axis=1)
    return speed, np.max((np.abs(path(s, 2) * xs + d1 * u) / alim).reshape(shape), axis=1)


def _array(value, name: str, ndim: int) -> np.ndarray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"must be numbers, not {type(value).__name__}", field=name) from None
    if array.ndim != ndim or 0 in array.shape:
        want = ("a number", "shape (nq,)", "shape (N+1, nq)")[ndim]
        raise ConfigError(f"must be {want}, not of shape {array.shape}", field=name)
    return array


def _limits(value, name: str, nq: int) -> np.ndarray:
    """(nq,) positive limits; infinity allowed (no limit for that joint)."""
    if (limits := _array(value, name, 1)).shape != (nq,):
        raise ConfigError(f"must have one value per joint ({nq}), not {limits.shape[0]}", field=name)
    if not np.all(limits > 0):  # NaN too
        raise ConfigError(f"must be positive (infinity: no limit), not {limits.tolist()}", field=name)
    return limits
