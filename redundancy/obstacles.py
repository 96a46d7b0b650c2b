"""Obstacles: a coal shape with a name and a placement in the world.

The thesis models an obstacle with its safety zone as a sphere of radius R about a centre c
(eq. 13); ``c`` is what the thesis cost ``(x_k - c)^T Q (x_k - c)`` (eq. 19) measures from.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import coal
import numpy as np
import pinocchio as pin

__all__ = ["Obstacle", "sphere"]


@dataclass(frozen=True, eq=False)
class Obstacle:
    """A named coal shape placed at ``center`` (world coordinates, model units) with ``rotation``."""

    name: str
    shape: str
    geometry: coal.CollisionGeometry
    center: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    #: radius of the safety sphere (R of thesis eq. 16) for spheres, else None.
    radius: float | None = None

    def center_at(self, t: float) -> np.ndarray:
        """c(t): the centre at time t (s). Obstacles are static for now."""
        return self.center

    def placement(self, t: float) -> pin.SE3:
        return pin.SE3(self.rotation, self.center_at(t))


def sphere(name: str, center: np.ndarray, radius: float) -> Obstacle:
    """A sphere of ``radius`` (> 0) about ``center``."""
    return Obstacle(name=name, shape="sphere", geometry=coal.Sphere(float(radius)),
                    center=np.asarray(center, dtype=float), radius=float(radius))
