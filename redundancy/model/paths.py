"""End-effector paths: the desired task coordinates x_des[k] at the path points k = 0..N.

A path of N segments has N + 1 points; point k is reached at t_k = k dt. As in the thesis'
program, ``dt`` may be a pseudo-time: the end-effector moves one segment per dt. Give ``dt``
or the duration ``N dt``.

Shapes, in 3D world coordinates, all starting at the end-effector's start position p0:

* ``line``:     p_k = p0 + k step, or p0 + (k / N) (end - p0);
* ``polyline``: straight legs through the waypoints, each waypoint a path point (segments are
  shared among the legs in proportion to their lengths, at least one each);
* ``arc``:      p_k = c + exp(k/N angle a) (p0 - c): a rotation by ``angle`` about the axis a
  through the centre c (right hand rule).

The orientation of a pose task is held, R_k = R0, or turned by a world-frame rotation vector r
over the path: R_k = exp(s_k r) R0, with s_k the fraction of the path's length done at point k
(k / N for a path of length 0). ``TaskPath.rotations`` holds the R_k; the orientation columns of
``TaskPath.targets`` hold log3(R_k), in rad.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

__all__ = ["TaskPath", "line", "line_points", "polyline_points", "arc_points", "path_fractions", "task_path"]


@dataclass(frozen=True, eq=False)
class TaskPath:
    """Desired task coordinates ``targets[k]`` (N+1 x m) at times ``k * dt`` (s); for a pose
    task also the desired orientations ``rotations[k]`` (N+1 x 3 x 3, world). ``timing``:
    ``fixed``, the times are the task's; ``free``, they are a nominal timing for the solve and
    the motion is retimed under the robot's speed and acceleration limits after it
    (redundancy.retime)."""

    targets: np.ndarray
    dt: float
    rotations: np.ndarray | None = None
    timing: str = "fixed"

    @property
    def segments(self) -> int:
        return len(self.targets) - 1

    @property
    def times(self) -> np.ndarray:
        return np.arange(len(self.targets)) * self.dt

    @property
    def duration(self) -> float:
        return self.segments * self.dt


def line(start: np.ndarray, step: np.ndarray, *, segments: int, dt: float) -> TaskPath:
    """A straight line from ``start`` moving ``step`` per segment: x_des[k] = start + k step."""
    start = np.asarray(start, dtype=float)
    step = np.asarray(step, dtype=float)
    k = np.arange(segments + 1)[:, None]
    return TaskPath(targets=start[None, :] + k * step[None, :], dt=float(dt))


def line_points(
    start: np.ndarray, *, segments: int, step: np.ndarray | None = None, end: np.ndarray | None = None
) -> np.ndarray:
    """(N+1, 3) points of a line from ``start``: ``step`` per segment or straight to ``end``."""
    start = np.asarray(start, dtype=float)
    if (step is None) == (end is None):
        raise ValueError("give exactly one of step and end")
    k = np.arange(segments + 1)[:, None]
    if step is not None:
        return start + k * np.asarray(step, dtype=float)
    return start + (k / segments) * (np.asarray(end, dtype=float) - start)


def polyline_points(start: np.ndarray, waypoints: Sequence[np.ndarray], *, segments: int) -> np.ndarray:
    """(N+1, 3) points along the legs start -> waypoints[0] -> ...; every waypoint is a point.

    Leg i gets n_i >= 1 segments, n_i about N L_i / L (largest remainders), sum n_i = N."""
    corners = np.vstack([np.asarray(start, dtype=float), np.asarray(waypoints, dtype=float)])
    lengths = np.linalg.norm(np.diff(corners, axis=0), axis=1)
    legs = len(lengths)
    if segments < legs:
        raise ValueError(f"{segments} segments for {legs} legs: need at least one per leg")
    total = lengths.sum()
    share = lengths / total * segments if total > 0 else np.full(legs, segments / legs)
    counts = np.maximum(1, np.floor(share).astype(int))
    while counts.sum() < segments:
        counts[int(np.argmax(share - counts))] += 1
    while counts.sum() > segments:
        candidates = np.flatnonzero(counts > 1)
        counts[candidates[int(np.argmin((share - counts)[candidates]))]] -= 1
    points = [corners[:1]]
    for i, n in enumerate(counts):
        s = (np.arange(1, n + 1) / n)[:, None]
        points.append(corners[i] + s * (corners[i + 1] - corners[i]))
    return np.vstack(points)


def arc_points(start: np.ndarray, *, center: np.ndarray, axis: np.ndarray, angle: float, segments: int) -> np.ndarray:
    """(N+1, 3) points p_k = c + exp3((k / N) angle a) (start - c), a = axis / |axis|."""
    start, center = np.asarray(start, dtype=float), np.asarray(center, dtype=float)
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    r = start - center
    return np.array([center + pin.exp3(a * (angle * k / segments)) @ r for k in range(segments + 1)])


def path_fractions(points: np.ndarray) -> np.ndarray:
    """s_k in [0, 1]: the fraction of the path's length done at point k (k / N if length 0)."""
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    total = steps.sum()
    if total <= 0.0:
        return np.linspace(0.0, 1.0, len(points))
    return np.concatenate([[0.0], np.cumsum(steps) / total])


def task_path(
    points: np.ndarray,
    *,
    position_rows: Sequence[int],
    dt: float,
    start_rotation: np.ndarray | None = None,
    rotation: np.ndarray | None = None,
) -> TaskPath:
    """The Path of a task from 3D ``points``: their ``position_rows`` and, when
    ``start_rotation`` is given (a pose task), the orientations R_k = exp3(s_k r) R0 with the
    world rotation vector ``rotation`` = r (default 0: held)."""
    positions = np.asarray(points, dtype=float)[:, list(position_rows)]
    if start_rotation is None:
        return TaskPath(targets=positions, dt=float(dt))
    r = np.zeros(3) if rotation is None else np.asarray(rotation, dtype=float)
    s = path_fractions(points)
    rotations = np.array([pin.exp3(sk * r) @ start_rotation for sk in s])
    logs = np.array([pin.log3(R) for R in rotations])
    return TaskPath(targets=np.hstack([positions, logs]), dt=float(dt), rotations=rotations)
