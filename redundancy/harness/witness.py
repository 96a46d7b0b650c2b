"""Geometry and motions of the problem generator: link capsules, the witness motion (least norm
plus a smooth null-space motion, back on the path at every point), singular values."""

from __future__ import annotations

import math

import coal
import numpy as np
import pinocchio as pin

from ..errors import ConfigError
from .robots import LIMIT_MARGIN, NEWTON_ITERATIONS, NEWTON_TOL

__all__ = ["segment_distance", "link_capsules", "witness_motion"]


# --- geometry ---------------------------------------------------------------------------------
def segment_distance(c: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from the point c (3,) to the segments a-b (..., 3), model units."""
    ab = b - a
    den = np.einsum("...i,...i->...", ab, ab)
    t = np.einsum("...i,...i->...", c - a, ab) / np.where(den > 0, den, 1.0)
    t = np.clip(np.where(den > 0, t, 0.0), 0.0, 1.0)
    return np.linalg.norm(a + t[..., None] * ab - c, axis=-1)


def link_capsules(model: pin.Model, geometry_model: pin.GeometryModel, qs: np.ndarray):
    """The robot's collision geometry along a joint trajectory as capsules: end points
    (K, G, 3) twice (world), radii (G,) and link names (G,). Spheres are capsules of length 0;
    any other geometry raises ConfigError (the generator measures these two exactly)."""
    geoms = list(geometry_model.geometryObjects)
    half, radius, names = [], [], []
    for g in geoms:
        shape = g.geometry
        if isinstance(shape, coal.Capsule):
            half.append(float(shape.halfLength))
        elif isinstance(shape, coal.Sphere):
            half.append(0.0)
        else:
            raise ConfigError(
                f"link geometry {g.name!r} is a {type(shape).__name__}; the generator "
                "measures capsules and spheres only",
                field="--robot",
            )
        radius.append(float(shape.radius))
        names.append(model.frames[g.parentFrame].name)
    data = model.createData()
    K, G = len(qs), len(geoms)
    a, b = np.empty((K, G, 3)), np.empty((K, G, 3))
    for k, q in enumerate(qs):
        pin.forwardKinematics(model, data, q)
        for i, g in enumerate(geoms):
            placement = data.oMi[g.parentJoint] * g.placement
            axis = placement.rotation[:, 2] * half[i]
            a[k, i] = placement.translation - axis
            b[k, i] = placement.translation + axis
    return a, b, np.array(radius), np.array(names)


# --- the witness ------------------------------------------------------------------------------
def _task(model, data, frame, rows, q, target, target_rotation):
    """J_e (task rows, world-aligned) and the task error at q towards the target."""
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    J = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[rows]
    placement = data.oMf[frame]
    position_rows = rows[rows < 3]
    n = len(position_rows)
    error = np.empty(len(rows))
    error[:n] = target[:n] - placement.translation[position_rows]
    if target_rotation is not None:
        error[n:] = pin.log3(target_rotation @ placement.rotation.T)
    return J, error


def _null_displacement(amplitudes: np.ndarray, s: float) -> float:
    """D(s) = sum_i a_i (1 - cos(i pi s)) / (i pi): the integral of sum_i a_i sin(i pi s), rad."""
    i = np.arange(1, len(amplitudes) + 1)
    return float(np.sum(amplitudes * (1.0 - np.cos(i * math.pi * s)) / (i * math.pi)))


def witness_motion(
    problem, *, q0: np.ndarray, amplitudes: np.ndarray, direction: np.ndarray, margin: float = LIMIT_MARGIN
):
    """A joint trajectory (N+1, nq) from ``q0`` on every path point of ``problem``, inside its joint limits
    (``margin`` rad), moving D(s) = sum a_i (1 - cos(i pi s)) / (i pi) rad along the null-space
    projection of ``direction`` (renormalised, carried from step to step); with J_e's smallest
    singular value along it. None if Newton fails or a limit is crossed."""
    robot = problem.robot
    model = robot.model
    data = model.createData()
    rows = np.asarray(robot.task_rows)
    targets = np.asarray(problem.path.targets, dtype=float)
    orientation = bool(np.any(rows >= 3))
    lower, upper = robot.lower_limits + margin, robot.upper_limits - margin
    tol = NEWTON_TOL * robot.reach
    K = len(targets)
    q = np.array(q0, dtype=float)
    out = [q.copy()]
    u = np.asarray(direction, dtype=float)
    sigma = math.inf
    for k in range(1, K):
        rot = pin.exp3(targets[k, -3:]) if orientation else None
        J, e = _task(model, data, robot.ee_frame_id, rows, q, targets[k], rot)
        Jp = np.linalg.pinv(J)
        u = u - Jp @ (J @ u)  # the null-space projection of the carried direction
        norm = np.linalg.norm(u)
        if not norm > 1e-9:
            return None, sigma
        u = u / norm
        dD = _null_displacement(amplitudes, k / (K - 1)) - _null_displacement(amplitudes, (k - 1) / (K - 1))
        q = q + Jp @ e + u * dD
        for _ in range(NEWTON_ITERATIONS):
            J, e = _task(model, data, robot.ee_frame_id, rows, q, targets[k], rot)
            if np.linalg.norm(e) <= tol:
                break
            q = q + np.linalg.lstsq(J, e, rcond=None)[0]
        else:
            return None, sigma
        if not np.all(np.isfinite(q)) or np.any(q < lower) or np.any(q > upper):
            return None, sigma
        sigma = min(sigma, float(np.linalg.svd(J, compute_uv=False).min()))
        out.append(q.copy())
    return np.array(out), sigma


def _min_singular_value(problem, qs: np.ndarray) -> float:
    robot = problem.robot
    model = robot.model
    data = model.createData()
    rows = np.asarray(robot.task_rows)
    smallest = math.inf
    for q in qs:
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)[rows]
        smallest = min(smallest, float(np.linalg.svd(J, compute_uv=False).min()))
    return smallest


# --- YAML -------------------------------------------------------------------------------------
