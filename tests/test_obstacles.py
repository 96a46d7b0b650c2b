"""Obstacles: shapes, motions c(t), moving placements in the distance queries, and a moving
obstacle whose motion really changes the answer."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import redundancy
from redundancy.io.build import build_problem
from redundancy.io.schema import SceneConfig
from redundancy.model.obstacles import LinearMotion, WaypointMotion, box, capsule, sphere
from redundancy.model.proximity import Proximity
from redundancy.model.urdf import load_robot

from helpers import state_of

READY = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])


def test_linear_and_waypoint_motions():
    moving = sphere("s", [1.0, 2.0, 3.0], 0.1, motion=LinearMotion(np.array([0.2, 0.0, -0.1])))
    np.testing.assert_allclose(moving.center_at(2.0), [1.4, 2.0, 2.8])
    path = WaypointMotion(np.array([1.0, 3.0]), np.array([[1.0, 0, 0], [1.0, 2.0, 0]]))
    np.testing.assert_allclose(path.offset(0.5), [0.5, 0, 0])
    np.testing.assert_allclose(path.offset(2.0), [1.0, 1.0, 0])
    np.testing.assert_allclose(path.offset(9.0), [1.0, 2.0, 0])  # held after the last point
    assert not sphere("t", [0, 0, 0], 1.0).moving


@pytest.fixture(scope="module")
def panda():
    return load_robot(
        example_robot_data="panda_collision",
        end_effector="panda_hand_tcp",
        task=["x", "y", "z"],
        locked_joints=["panda_finger_joint1", "panda_finger_joint2"],
    )


@pytest.mark.parametrize(
    "make",
    [
        lambda m: sphere("o", [0.4, 0.3, 0.6], 0.05, motion=m),
        lambda m: box("o", [0.4, 0.3, 0.6], [0.1, 0.2, 0.05], rotation=pin.rpy.rpyToMatrix(0.2, 0.4, 0.1), motion=m),
        lambda m: capsule("o", [0.4, 0.3, 0.6], 0.03, 0.2, rotation=pin.rpy.rpyToMatrix(1.2, 0, 0), motion=m),
    ],
    ids=["sphere", "box", "capsule"],
)
def test_a_moving_obstacle_is_queried_where_it_is_at_time_t(panda, make):
    """Proximity.compute(t) of a moving obstacle equals that of a static one placed at c(t);
    the snapshot's centre is c(t)."""
    motion = LinearMotion(np.array([-0.1, 0.05, 0.2]))
    moving = Proximity(panda, [make(motion)], self_pairs=())
    state_of(panda).update(READY)
    for t in (0.0, 0.7, 1.5):
        static = Proximity(
            panda, [make(None).__class__(**{**make(None).__dict__, "center": make(motion).center_at(t)})], self_pairs=()
        )
        a, b = moving.compute(state_of(moving.robot), t), static.compute(state_of(static.robot), 0.0)
        np.testing.assert_allclose(a.clearance, b.clearance, atol=1e-9)
        np.testing.assert_allclose(a.witness, b.witness, atol=1e-7)
        np.testing.assert_allclose(a.center, np.tile(make(motion).center_at(t), (a.center.shape[0], 1)))
    assert not np.allclose(
        moving.compute(state_of(moving.robot), 0.0).clearance, moving.compute(state_of(moving.robot), 1.5).clearance
    )


MOVING = {
    "robot": {
        "example_robot_data": "panda_collision",
        "locked_joints": ["panda_finger_joint1", "panda_finger_joint2"],
        "end_effector": "panda_hand_tcp",
        "task": ["x", "y", "z"],
        "q0": READY.tolist(),
        "collidable_links": ["panda_link5", "panda_link6", "panda_link7"],
    },
    # starts beside the forearm on the -y side, goes up and over, and comes down beside the
    # wrist on the +y side at t = 1.2 s, where the least-norm wrist passes
    "obstacles": [
        {
            "name": "ball",
            "shape": "sphere",
            "center": [0.127, -0.3, 0.692],
            "radius": 0.06,
            "motion": {
                "type": "waypoints",
                "times": [0.6, 1.2, 2.0],
                "points": [[0.127, 0.321, 1.0], [0.127, 0.321, 0.692], [0.127, 0.321, 0.6]],
            },
        }
    ],
    "path": {"type": "line", "end": [0.307, 0.4, 0.487], "segments": 50, "duration": 2.0},
    "scheme": {
        "name": "global-costate",
        "Q": [1.5, 1.5, 1.5],  # a costate per capsule: links 5 and 7 have two
        "shooting": {"method": "newton", "tol": 1e-10, "max_iterations": 20},
    },
}


@pytest.mark.slow
def test_the_motion_is_used_holding_the_obstacle_static_gives_a_wrong_answer(tmp_path):
    """With c(t) in the costate the arm clears the moving ball. Held static at its start, the
    same ball yields another trajectory, which believes itself clear but runs into the real,
    moving ball."""
    moving = build_problem(SceneConfig.model_validate(MOVING), base_dir=tmp_path)
    static_data = {**MOVING, "obstacles": [{k: v for k, v in MOVING["obstacles"][0].items() if k != "motion"}]}
    static = build_problem(SceneConfig.model_validate(static_data), base_dir=tmp_path)
    right = redundancy.solve(moving)
    wrong = redundancy.solve(static)
    assert right.converged and wrong.converged
    assert right.min_clearance > 0.005
    assert np.abs(right.trajectory.q - wrong.trajectory.q).max() > 0.5  # a different answer
    assert wrong.min_clearance > 0.1  # what the static model believes
    truth = []
    for t, q in zip(wrong.trajectory.times, wrong.trajectory.q):
        state_of(moving.robot).update(q)
        truth.append(moving.proximity.compute(state_of(moving.proximity.robot), t).clearance.min())
    assert min(truth) < -0.02  # what happens: it runs into the ball
    assert right.max_tracking_error < 1e-4
