"""Robots in 3D: loading by example-robot-data name or URDF, locked joints, the collision
geometry used; the Panda's point Jacobians, distance gradients and pose-task Jacobian against
finite differences; one-line errors naming what is wrong."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

from redundancy.cli import main
from redundancy.errors import ModelError
from redundancy.model.obstacles import box, capsule, cylinder, sphere
from redundancy.model.proximity import Proximity
from redundancy.model.urdf import load_robot

from helpers import state_of

FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]
READY = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])


@pytest.fixture(scope="module")
def panda():
    """The Panda with its mesh collision geometry (as convex hulls, the default)."""
    return load_robot(
        example_robot_data="panda",
        end_effector="panda_hand_tcp",
        task=["x", "y", "z", "rx", "ry", "rz"],
        locked_joints=FINGERS,
    )


@pytest.fixture(scope="module")
def panda_capsules():
    return load_robot(
        example_robot_data="panda_collision", end_effector="panda_hand_tcp", task=["x", "y", "z"], locked_joints=FINGERS
    )


def test_locked_fingers_leave_seven_joints_in_model_and_geometry(panda):
    assert panda.nq == panda.nv == 7
    assert panda.joint_names == [f"panda_joint{i}" for i in range(1, 8)]
    assert panda.locked_joints == {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    # the finger geometry now hangs on joint 7, as the hand's does
    fingers = [g for g in panda.collision_model.geometryObjects if "finger" in g.name]
    assert fingers and all(g.parentJoint == 7 for g in fingers)


def test_meshes_become_convex_hulls_by_default_and_stay_raw_on_request(panda):
    assert panda.collision_geometry_kinds() == {"convex": 9, "box": 8}
    raw = load_robot(
        example_robot_data="panda",
        end_effector="panda_hand_tcp",
        task=["x", "y", "z"],
        locked_joints=FINGERS,
        meshes="raw",
    )
    assert raw.collision_geometry_kinds() == {"mesh": 9, "box": 8}


def test_panda_collision_is_rebuilt_from_its_urdf_with_full_length_capsules(panda_capsules):
    """example-robot-data's loader builds Capsule(radius, halfLength) (half as long) and drops
    the end spheres; we load the URDF: full-length capsules, end spheres dropped as redundant."""
    gm = panda_capsules.collision_model
    kinds = panda_capsules.collision_geometry_kinds()
    assert kinds == {"capsule": 13}
    link1 = gm.geometryObjects[gm.getGeometryId("panda_link1_0")].geometry
    assert isinstance(link1, coal.Capsule)
    assert link1.radius == pytest.approx(0.09) and 2 * link1.halfLength == pytest.approx(0.283)


def test_kinova_from_example_robot_data_has_one_angle_per_joint():
    """Its continuous joints are loaded as revolute ones (+-2 pi), so q + dq stays valid."""
    kinova = load_robot(example_robot_data="kinova", end_effector="j2s6s200_end_effector", task=["x", "y", "z"])
    assert kinova.nq == kinova.nv == 6
    assert kinova.lower_limits[0] == pytest.approx(-2 * np.pi)
    assert "convex" in kinova.collision_geometry_kinds()


def configurations(robot, n=6, seed=0):
    rng = np.random.default_rng(seed)
    low, high = robot.lower_limits, robot.upper_limits
    return [READY, *[low + (high - low) * rng.uniform(0.2, 0.8, size=robot.nq) for _ in range(n)]]


def test_pose_task_jacobian_matches_finite_differences(panda):
    """Position rows: d p / dq; orientation rows: the world angular velocity,
    log3(R(q + h e_i) R(q)^T) / h."""
    for q in configurations(panda):
        state_of(panda).update(q)
        J = state_of(panda).task_jacobian().copy()
        R0 = state_of(panda).ee_rotation()
        h = 1e-6
        fd = np.empty((6, 7))
        for i, e in enumerate(np.eye(7)):
            state_of(panda).update(q + h * e)
            p_plus, R_plus = state_of(panda).ee_position(), state_of(panda).ee_rotation()
            state_of(panda).update(q - h * e)
            p_minus, R_minus = state_of(panda).ee_position(), state_of(panda).ee_rotation()
            fd[:3, i] = (p_plus - p_minus) / (2 * h)
            fd[3:, i] = (pin.log3(R_plus @ R0.T) - pin.log3(R_minus @ R0.T)) / (2 * h)
        np.testing.assert_allclose(J, fd, atol=1e-7)


def test_pose_task_error_is_the_world_rotation_vector_to_the_target(panda):
    state_of(panda).update(READY)
    R = state_of(panda).ee_rotation()
    turn = np.array([0.1, -0.05, 0.2])
    target = np.concatenate([state_of(panda).ee_position() + [0.01, 0, 0], pin.log3(pin.exp3(turn) @ R)])
    error = state_of(panda).task_error(target, pin.exp3(turn) @ R)
    np.testing.assert_allclose(error[:3], [0.01, 0, 0], atol=1e-15)
    np.testing.assert_allclose(error[3:], turn, atol=1e-12)
    x = state_of(panda).task_position()
    np.testing.assert_allclose(pin.exp3(x[3:]), R, atol=1e-12)


OBSTACLES = [
    sphere("ball", [0.45, 0.25, 0.55], 0.06),
    box("crate", [0.1, -0.45, 0.5], [0.2, 0.1, 0.3], rotation=pin.rpy.rpyToMatrix(0.3, 0.2, 0.5)),
    capsule("bar", [-0.3, 0.3, 0.7], 0.03, 0.3, rotation=pin.rpy.rpyToMatrix(1.0, 0.0, 0.4)),
    cylinder("can", [0.5, -0.2, 0.2], 0.05, 0.2),
]


@pytest.mark.parametrize("which", ["panda", "panda_capsules"])
def test_point_jacobians_and_distance_gradients_match_finite_differences(which, request):
    """On every (link, obstacle) pair of the Panda: J_k is the Jacobian of the body-fixed point
    at x_k, and d clearance / dq = -normal^T J_k, for convex hulls, capsules and boxes against
    spheres, boxes, capsules and cylinders."""
    robot = request.getfixturevalue(which)
    links = ["panda_link3", "panda_link4", "panda_link5", "panda_link6", "panda_link7", "panda_hand"]
    prox = Proximity(robot, OBSTACLES, links=links, self_pairs=())
    h, h_clear = 1e-6, 1e-4
    checked = 0
    for q in configurations(robot, n=3, seed=4):
        state_of(robot).update(q)
        snap = prox.compute(state_of(prox.robot), 0.0)
        for i, pair in enumerate(prox.pairs):
            if snap.clearance[i] < 0.01:
                continue  # away from contact, where the witness point is smooth
            joint = int(snap.joint[i])
            state_of(robot).update(q)
            local = state_of(robot).data.oMi[joint].actInv(snap.witness[i])
            fd_point = np.empty((3, robot.nv))
            fd_clear = np.empty(robot.nv)
            for j, e in enumerate(np.eye(robot.nv)):
                points = []
                for sign in (1, -1):
                    state_of(robot).update(q + sign * h * e)
                    points.append(state_of(robot).data.oMi[joint].act(local))
                fd_point[:, j] = (points[0] - points[1]) / (2 * h)
                # coal's GJK solves to ~1e-9: a larger step for the distance itself
                clear = []
                for sign in (1, -1):
                    state_of(robot).update(q + sign * h_clear * e)
                    clear.append(prox.compute(state_of(prox.robot), 0.0).clearance[i])
                fd_clear[j] = (clear[0] - clear[1]) / (2 * h_clear)
            np.testing.assert_allclose(snap.jacobian[i], fd_point, atol=1e-7, err_msg=pair.label)
            gradient = -snap.normal[i] @ snap.jacobian[i]
            # flat faces (box, cylinder, hull) against flat faces: GJK witness points are not unique
            np.testing.assert_allclose(gradient, fd_clear, rtol=1e-3, atol=5e-6, err_msg=pair.label)
            checked += 1
    assert checked >= 40


PANDA_SCENE = {
    "robot": {
        "example_robot_data": "panda_collision",
        "locked_joints": FINGERS,
        "end_effector": "panda_hand_tcp",
        "task": ["x", "y", "z"],
        "q0": READY.tolist(),
        "collidable_links": ["panda_link5", "panda_link6"],
    },
    "obstacles": [{"name": "ball", "shape": "sphere", "center": [0.127, 0.321, 0.692], "radius": 0.06}],
    "path": {"type": "line", "end": [0.307, 0.4, 0.487], "segments": 10, "duration": 2.0},
    "scheme": {"name": "least-norm"},
}


def edit(path, value):
    def apply(data):
        import copy

        data = copy.deepcopy(data)
        node = data
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
        return data

    return apply


BAD_3D = {
    "unknown robot name": (edit(["robot", "example_robot_data"], "pandaa"), "robot.example_robot_data", "pandaa"),
    "unknown frame": (edit(["robot", "end_effector"], "gripper"), "robot.end_effector", "gripper"),
    "unknown locked joint": (
        edit(["robot", "locked_joints"], ["panda_finger_joint9"]),
        "robot.locked_joints[0]",
        "panda_finger_joint9",
    ),
    "locked value outside limits": (
        edit(["robot", "locked_joints"], {"panda_finger_joint1": 0.5}),
        "robot.locked_joints.panda_finger_joint1",
        "outside",
    ),
    "unknown link": (edit(["robot", "collidable_links"], ["panda_link9"]), "robot.collidable_links[0]", "panda_link9"),
    "q0 wrong length": (edit(["robot", "q0"], READY.tolist() + [0.0, 0.0]), "robot.q0", "expected 7 values"),
    "q0 outside limits": (
        edit(["robot", "q0"], [0.0, -0.785, 0.0, 0.5, 0.0, 1.571, 0.785]),
        "robot.q0",
        "panda_joint4",
    ),
    "obstacle on the start": (edit(["obstacles", 0, "center"], [0.307, 0.0, 0.6]), "obstacles[0]", "overlaps"),
    "partial orientation task": (edit(["robot", "task"], ["x", "y", "z", "rz"]), "robot.task", "rx, ry, rz"),
    "rotation without orientation rows": (edit(["path", "rotation"], [0, 0, 0.3]), "path.rotation", "no orientation"),
    "unknown mesh mode": (edit(["robot", "meshes"], "hull"), "robot.meshes", "hull"),
    "waypoint times not increasing": (
        edit(["obstacles", 0, "motion"], {"type": "waypoints", "times": [1.0, 0.5], "points": [[1, 1, 1], [1, 1, 2]]}),
        "obstacles[0].motion",
        "increase",
    ),
    "box of two sizes": (
        edit(["obstacles", 0], {"name": "b", "shape": "box", "center": [1, 1, 1], "size": [0.1, 0.2]}),
        "obstacles[0].size",
        "expected 3",
    ),
    "dt and duration": (edit(["path", "dt"], 0.1), "path", "exactly one of dt"),
}


@pytest.mark.parametrize("case", list(BAD_3D))
def test_bad_3d_input_is_one_line_naming_the_field(case, tmp_path, capsys, scene_file):
    mutate, field, words = BAD_3D[case]
    config = scene_file(mutate(PANDA_SCENE))
    code = main(["run", str(config), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and str(config) in lines[0] and field in lines[0] and words in lines[0], lines[0]
    assert not (tmp_path / "out").exists()


def test_the_unknown_robot_error_lists_the_known_names():
    with pytest.raises(ModelError, match="known: .*kinova.*panda, panda_collision"):
        load_robot(example_robot_data="nope", end_effector="x", task=["x"])
