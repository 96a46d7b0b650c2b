"""Motions a robot can run: where the task itself asks for more than the robot can, every scheme
says so (never exit 0), and the global scheme and dp agree on what is feasible (the same step and
speed bounds)."""

from __future__ import annotations

import pytest

import redundancy
from redundancy.errors import ExitCode, SolveError

from helpers import read_config

pytestmark = pytest.mark.slow


def _fast_turn(scene_file):
    """The planar 3R arm, link 2 collidable, q0 (28, 321, 89) deg, a ball at (6.8, 4.2) of radius
    1.1, the tip stepping (-0.3517, 0.3554) in 13 segments of 2 ms (250 model units/s, the arm's
    joints at 10 rad/s), Q 700 and a clearance target 0.1; every limit on."""
    data = read_config("thesis_horizontal")
    data.pop("limits")
    data["robot"].update(q0_deg=[28, 321, 89], collidable_links=["link2"])
    data["obstacles"] = [{"name": "ball", "shape": "sphere", "center": [6.8, 4.2, 0.0], "radius": 1.1}]
    data["path"] = {"type": "line", "step": [-0.3517, 0.3554, 0.0], "segments": 13, "dt": 0.002}
    data["scheme"] = {
        "name": "global-costate",
        "Q": [700, 700],
        "R": [1, 1, 1],
        "integrator": "exact",
        "shooting": {"method": "newton"},
        "clearance_target": 0.1,
    }
    return redundancy.load(scene_file(data))


def test_a_turn_faster_than_the_arm_is_no_success_and_dp_agrees(scene_file):
    """Before the limits held, the global scheme met the target here with joint 3 turning 118
    degrees within one 2 ms segment. Now its motion keeps the speed limits where the task leaves
    room and reports, per joint and segment, where the task itself forces a violation; it exits
    non-zero. dp, with the same step and speed bounds, finds no motion past the first point."""
    problem = _fast_turn(scene_file)
    result = redundancy.solve(problem)
    speed = result.verdict["speed"]
    assert not speed.passed and all(v["forced_by_task"] for v in speed.violations)
    assert speed.violations[0]["segment"] == 0
    assert result.status().code in (ExitCode.COLLISION, ExitCode.LIMITS_VIOLATED)
    step = result.verdict["step"]
    assert step.passed  # the largest joint step is within 7 degrees: the 118 degree turn is gone
    with pytest.raises(SolveError, match="no motion from q0 reaches path point 1") as dp:
        redundancy.solve(problem, scheme="dp")
    assert dp.value.exit_code == ExitCode.TARGET_NOT_MET
