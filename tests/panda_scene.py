"""A small Panda scene built in code, straight from example-robot-data (not through a config):
the hand moves 0.3 m along y past a ball near links 4-5."""

from __future__ import annotations

import numpy as np

from redundancy.model import paths
from redundancy.model.obstacles import sphere
from redundancy.model.problem import Problem
from redundancy.model.proximity import Proximity
from redundancy.model.urdf import load_robot
from redundancy.settings import SchemeSettings

from helpers import forward

Q0 = np.array([0.0, -0.4, 0.0, -2.2, 0.0, 1.8, 0.8, 0.02, 0.02])


def panda_problem(*, segments: int = 15) -> Problem:
    robot = load_robot(example_robot_data="panda", end_effector="panda_hand", task=["x", "y", "z"])
    start = forward(robot, Q0)
    obstacles = (sphere("ball", start + np.array([0.0, 0.2, 0.25]), 0.06),)
    proximity = Proximity(robot, obstacles, links=["panda_link4", "panda_link5"], self_pairs=())
    path = paths.line(start, np.array([0.0, 0.3 / segments, 0.0]), segments=segments, dt=0.02)
    return Problem(
        name="panda_demo",
        robot=robot,
        obstacles=obstacles,
        proximity=proximity,
        path=path,
        q0=Q0.copy(),
        settings=SchemeSettings(name="least-norm"),
    )
