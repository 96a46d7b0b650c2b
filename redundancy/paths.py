"""End-effector paths: the desired task coordinates x_des[k] at the path points k = 0..N.

A path of N segments has N + 1 points; point k is reached at t_k = k dt. As in the thesis'
program, ``dt`` is a pseudo-time: the end-effector moves one segment per dt.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Path", "line"]


@dataclass(frozen=True, eq=False)
class Path:
    """Desired task coordinates ``targets[k]`` (N+1 x m) at times ``k * dt`` (s)."""

    targets: np.ndarray
    dt: float

    @property
    def segments(self) -> int:
        return len(self.targets) - 1

    @property
    def times(self) -> np.ndarray:
        return np.arange(len(self.targets)) * self.dt

    @property
    def duration(self) -> float:
        return self.segments * self.dt


def line(start: np.ndarray, step: np.ndarray, *, segments: int, dt: float) -> Path:
    """A straight line from ``start`` moving ``step`` per segment: x_des[k] = start + k step."""
    start = np.asarray(start, dtype=float)
    step = np.asarray(step, dtype=float)
    k = np.arange(segments + 1)[:, None]
    return Path(targets=start[None, :] + k * step[None, :], dt=float(dt))
