"""The robots the problem generator knows, and the rules every generated problem meets (arm
units; see redundancy.harness.generate)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RobotSpec:
    """One robot the generator knows: its YAML ``robot:`` block and its path's size."""

    name: str
    end_effector: str
    collidable_links: tuple[str, ...]
    scale: float  #: length unit of the rules against the arms' metres (planar: 15)
    path_length: float  #: model units
    segments: int
    duration: float  #: s
    tasks: tuple[str, ...]  #: position, pose
    planar: bool = False
    example_robot_data: str | None = None
    urdf: str | None = None  #: file name in the repository's urdf/ folder
    locked_joints: tuple[str, ...] = ()

    def task_rows(self, task: str) -> list[str]:
        if self.planar:
            return ["x", "y"]
        return ["x", "y", "z"] + (["rx", "ry", "rz"] if task == "pose" else [])


ROBOTS = {
    "panda": RobotSpec(
        "panda",
        "panda_hand_tcp",
        ("panda_link3", "panda_link4", "panda_link5", "panda_link6", "panda_link7", "panda_hand"),
        scale=1.0,
        path_length=0.3,
        segments=100,
        duration=1.0,
        tasks=("position", "pose"),
        example_robot_data="panda_collision",
        locked_joints=("panda_finger_joint1", "panda_finger_joint2"),
    ),
    "kinova": RobotSpec(
        "kinova",
        "end_effector_link",
        (
            "half_arm_1_link",
            "half_arm_2_link",
            "forearm_link",
            "spherical_wrist_1_link",
            "spherical_wrist_2_link",
            "bracelet_link",
        ),
        scale=1.0,
        path_length=0.3,
        segments=100,
        duration=1.0,
        tasks=("position", "pose"),
        urdf="kinova_gen3_7dof.urdf",
    ),
    "planar": RobotSpec(
        "planar",
        "tip",
        ("link2", "link3"),
        scale=15.0,
        path_length=4.5,
        segments=18,
        duration=1.0,
        tasks=("position",),
        planar=True,
        urdf="planar_3r.urdf",
    ),
}

# rules, in arm units (multiplied by the robot's scale)
START_CLEARANCE = 0.03  #: every link from the sphere at q0
PATH_CLEARANCE = 0.10  #: the hand's path from the sphere's surface
DEPTH_RANGE = (0.01, 0.04)  #: least norm's penetration of the sphere (accepted)
DEPTH_DRAW = (0.015, 0.035)  #: the penetration aimed at when placing a sphere
RADIUS_RANGE = (0.04, 0.08)  #: sphere radius
INTERIOR = (0.15, 0.85)  #: least norm's deepest point lies in this fraction of the path
FLOOR_HEIGHT = 0.1  #: arms: the hand's path stays this high above z = 0
DEFAULT_TARGET = 0.02  #: clearance target
MAX_ATTEMPTS = 200  #: starts drawn per problem before giving up
# the motions
Q0_MARGIN = 0.1  #: fraction of each joint range kept free at q0
LIMIT_MARGIN = 0.01  #: rad the witness and least norm keep from the limits
SIGMA_MIN = 0.01  #: J_e's smallest singular value, x reach, along both motions
NULL_AMPLITUDE = 1.2  #: rad: bound of each sine mode of the witness's null-space motion
MODES = 3
NEWTON_TOL = 1e-12  #: x reach
NEWTON_ITERATIONS = 50
SPHERE_TRIES = 80  #: sphere placements per witness
WITNESS_TRIES = 3  #: witnesses per start
#: a witness that leaves a speed, acceleration or step limit is tried again with its null-space
#: amplitudes times WITNESS_SHRINK, up to WITNESS_SHRINKS times
WITNESS_SHRINK = 0.5
WITNESS_SHRINKS = 3
