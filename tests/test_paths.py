"""Paths in 3D: line (step or end), polyline, arc, dt or duration, and held or turning
orientation for pose tasks."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import redundancy
from redundancy.io.build import build_problem
from redundancy.io.schema import SceneConfig
from redundancy.model import paths

READY = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]


def test_line_by_step_and_by_end_agree():
    a = paths.line_points(np.zeros(3), segments=4, step=[0.1, 0, 0.05])
    b = paths.line_points(np.zeros(3), segments=4, end=[0.4, 0, 0.2])
    np.testing.assert_allclose(a, b, atol=1e-15)
    assert a.shape == (5, 3)


def test_polyline_visits_every_waypoint_and_shares_segments_by_length():
    pts = paths.polyline_points(np.zeros(3), [[0.3, 0, 0], [0.3, 0.1, 0]], segments=8)
    assert len(pts) == 9
    assert any(np.allclose(p, [0.3, 0, 0]) for p in pts)
    np.testing.assert_allclose(pts[-1], [0.3, 0.1, 0])
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    np.testing.assert_allclose(steps, 0.05, atol=1e-12)  # 6 + 2 segments of 5 cm
    with pytest.raises(ValueError):
        paths.polyline_points(np.zeros(3), [[1, 0, 0], [1, 1, 0], [0, 1, 0]], segments=2)


def test_arc_keeps_its_radius_and_turns_by_its_angle():
    pts = paths.arc_points(
        np.array([1.0, 0, 0.5]), center=np.array([0, 0, 0.5]), axis=np.array([0, 0, 2.0]), angle=np.pi / 2, segments=10
    )
    np.testing.assert_allclose(np.linalg.norm(pts - [0, 0, 0.5], axis=1), 1.0)
    np.testing.assert_allclose(pts[-1], [0, 1, 0.5], atol=1e-15)


def scene(path, task=("x", "y", "z", "rx", "ry", "rz")):
    return {
        "robot": {
            "example_robot_data": "panda_collision",
            "locked_joints": ["panda_finger_joint1", "panda_finger_joint2"],
            "end_effector": "panda_hand_tcp",
            "task": list(task),
            "q0": READY,
        },
        "path": path,
        "scheme": {"name": "least-norm"},
    }


def test_pose_path_turns_the_orientation_and_least_norm_follows_it(tmp_path):
    """An arc with the hand turning 30 degrees about z: position and orientation errors are
    reported apart, both small."""
    path = {
        "type": "arc",
        "center": [0.2, 0.0, 0.487],
        "axis": [0, 0, 1],
        "angle_deg": 40,
        "segments": 60,
        "duration": 3.0,
        "rotation_deg": [0, 0, 30],
    }
    problem = build_problem(SceneConfig.model_validate(scene(path)), base_dir=tmp_path)
    R = problem.path.rotations
    np.testing.assert_allclose(pin.log3(R[-1] @ R[0].T), [0, 0, np.radians(30)], atol=1e-12)
    assert problem.path.dt == pytest.approx(0.05)
    result = redundancy.solve(problem)
    assert result.max_tracking_error < 1e-4
    assert result.max_orientation_error < 1e-4
    summary = result.summary()
    assert summary["max_orientation_error"] == pytest.approx(result.max_orientation_error)
    assert "orientation_error" in result.table()


def test_held_orientation_stays_put_along_a_polyline(tmp_path):
    path = {"type": "polyline", "waypoints": [[0.4, 0.1, 0.45], [0.4, 0.25, 0.55]], "segments": 80, "dt": 0.025}
    problem = build_problem(SceneConfig.model_validate(scene(path)), base_dir=tmp_path)
    result = redundancy.solve(problem)
    np.testing.assert_allclose(problem.path.rotations, np.broadcast_to(problem.path.rotations[0], (81, 3, 3)))
    np.testing.assert_allclose(result.trajectory.ee_position[-1], [0.4, 0.25, 0.55], atol=1e-4)
    assert result.max_orientation_error < 1e-4
