"""``q0: free``: the solve chooses the start among IK solutions of the path's first pose
(redundancy.model.ik.starts_by_ik, redundancy.schemes.free_start, dp's free first layer)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import yaml

import redundancy
from redundancy.cli import main
from redundancy.errors import ConfigError, ExitCode, SolveError
from redundancy.harness.cppflow import cppflow_check
from redundancy.kinematics.state import KinematicState
from redundancy.model.ik import DISTINCT, start_by_ik
from redundancy.schemes.dp.oracle import node_clearance, solve_dp

from helpers import CONFIGS, read_config

START = [10.0, 6.0, 0.0]  #: the planar tip's first position
#: a ball the clearest start's links run into under least norm while the second start's pass it
BALL = {"name": "ball", "shape": "sphere", "center": [3.7, 2.4, 0.0], "radius": 2.3}


def free_scene(tmp_path, *, obstacles=(BALL,), step=-0.25, scheme="least-norm", ik=None, dp=None, **robot) -> str:
    """The planar 3R arm with every link collidable, its tip from START along -x, the start free."""
    config = read_config("thesis_horizontal")
    config["robot"].pop("q0_deg")
    config["robot"].update(
        q0="free", collidable_links=["link1", "link2", "link3"], ik=ik or {"seeds": 16, "starts": 4}, **robot
    )
    config["path"] = {"type": "line", "start": START, "step": [step, 0.0, 0.0], "segments": 19, "dt": 0.001}
    config["obstacles"] = list(obstacles)
    config["scheme"] = {"name": scheme, "dp": {"resolution": 72, **(dp or {})}}
    path = tmp_path / "free.yaml"
    path.write_text(yaml.safe_dump(config))
    return str(path)


def on_first_pose(problem, q) -> float:
    """|x_e(q) - path point 0| (model units)."""
    return float(np.linalg.norm(KinematicState(problem.robot, q).ee_position()[:2] - problem.path.targets[0]))


def test_the_starts_are_distinct_clear_ik_solutions_of_the_first_pose_the_clearest_first(tmp_path):
    problem = redundancy.load(free_scene(tmp_path))
    starts = problem.free_starts
    assert len(starts) == 4 and np.array_equal(starts[0], problem.q0)
    ik = start_by_ik(problem.robot, problem.proximity, np.array(START[:2]), seeds=16, seed=0)
    assert np.array_equal(starts[0], ik.q0)  # the first is q0: ik's start
    clearances = []
    for q in starts:
        assert on_first_pose(problem, q) < 1e-9 * problem.reach
        assert np.all(q >= problem.robot.lower_limits + 0.01 - 1e-12)
        assert np.all(q <= problem.robot.upper_limits - 0.01 + 1e-12)
        clearances.append(node_clearance(problem, q))
    assert clearances == sorted(clearances, reverse=True) and clearances[-1] > 0
    for i in range(len(starts)):  # the joints span 4 turns: apart modulo 2 pi
        for j in range(i):
            d = (starts[i] - starts[j] + np.pi) % (2 * np.pi) - np.pi
            assert np.abs(d).max() > DISTINCT


def test_the_first_start_collides_and_the_second_passes(tmp_path, capsys):
    """Least norm from the clearest start swings a link into the ball (exit 7); from the second
    it passes every check, and that is the answer, the same motion as a solve fixed at it."""
    config = free_scene(tmp_path)
    problem = redundancy.load(config)
    first, second = (redundancy.solve(problem.with_start(q)) for q in problem.free_starts[:2])
    assert first.status().code == ExitCode.COLLISION and second.status().ok
    result = redundancy.solve(problem)
    record = result.free_start
    assert [a.exit for a in record.attempts] == [7, 0]
    assert record.start == 2 and record.tried == 2 and record.starts == 4 and record.passed
    assert result.status().ok and np.array_equal(result.q, second.q)
    assert np.array_equal(result.problem.q0, problem.free_starts[1]) and record.q0 == result.q[0].tolist()
    assert on_first_pose(problem, result.q[0]) < 1e-9 * problem.reach

    assert main(["run", config, "--out", str(tmp_path / "out"), "--no-figures"]) == 0
    out = capsys.readouterr().out
    assert "free start: q0 = [" in out and "start 2 of 2 tried (4 found; passed)" in out
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["free_start"]["start"] == 2 and summary["free_start"]["q0"] == record.q0


def test_a_free_start_is_deterministic(tmp_path):
    config = free_scene(tmp_path)
    one, two = (redundancy.solve(redundancy.load(config)) for _ in range(2))
    assert np.array_equal(one.q, two.q)
    strip = [dataclasses.replace(a, wall_time_s=None) for a in one.free_start.attempts]
    assert strip == [dataclasses.replace(a, wall_time_s=None) for a in two.free_start.attempts]


def test_where_no_start_passes_the_best_is_the_answer_with_its_exit(tmp_path, capsys):
    """The tip's path runs through a ball: every start collides; the answer is the attempt with
    the largest minimum clearance (all converged, none passed), with exit 7."""
    ball = {"name": "ball", "shape": "sphere", "center": [6.0, 5.5, 0.0], "radius": 1.5}
    config = free_scene(tmp_path, obstacles=[ball], step=-0.5)
    result = redundancy.solve(redundancy.load(config))
    record = result.free_start
    clearances = [a.min_clearance for a in record.attempts]
    assert record.tried == record.starts == 4 and not record.passed
    assert all(a.exit == 7 for a in record.attempts)
    assert record.start == 1 + int(np.argmax(clearances)) and result.min_clearance == max(clearances)
    assert result.status().code == ExitCode.COLLISION
    assert main(["run", config, "--out", str(tmp_path / "out"), "--no-figures"]) == 7
    assert f"start {record.start} of 4 tried (4 found; none passed: the best)" in capsys.readouterr().out


def test_dp_takes_its_first_layer_free(tmp_path):
    """dp's first layer is every IK solution of path point 0 in its graph: on the planar arm's
    closed form it keeps at least what it keeps from q0 (the same grid, q0 among the nodes), and
    the start it took is on the first pose; its clearance is the verdict's."""
    problem = redundancy.load(free_scene(tmp_path), scheme="dp")
    fixed = solve_dp(problem.with_start(problem.q0), resolution=72)
    result = redundancy.solve(problem)
    record = result.free_start
    assert record.tried > 1 and record.tried == solve_dp(problem, resolution=72, starts=()).grid_sizes[0]
    assert result.dp.best_clearance >= fixed.best_clearance - 1e-9
    assert np.array_equal(result.problem.q0, result.q[0]) and record.q0 == result.q[0].tolist()
    assert on_first_pose(problem, result.q[0]) < 1e-9 * problem.reach
    assert result.verdict["clearance"].value == pytest.approx(result.dp.best_clearance, abs=1e-9)
    assert result.status().ok


def test_dp_continuation_finds_a_start_where_q0_has_no_motion(tmp_path):
    """dp by continuation over joint 1: from q0 (near joint 3's limit) its graph has no motion
    along the path (exit 4); with the first layer free it has one, from a start on the first pose."""
    problem = redundancy.load(free_scene(tmp_path, dp={"parameter_joint": "joint1"}), scheme="dp")
    with pytest.raises(SolveError, match="no motion from q0") as error:
        redundancy.solve(problem.with_start(problem.q0))
    assert error.value.exit_code == ExitCode.TARGET_NOT_MET
    result = redundancy.solve(problem)
    assert result.dp.method == "continuation" and result.free_start.tried > 1
    assert result.min_clearance > 0 and result.status().ok
    assert on_first_pose(problem, result.q[0]) < 1e-9 * problem.reach


@pytest.mark.parametrize(
    "change, field",
    [
        ({"path": {"start": [40.0, 0.0, 0.0]}}, "robot.q0"),  # out of reach: no seed reaches the first pose
        ({"path": {"start": None}}, "path.start"),
        ({"robot": {"q0": "ik"}}, "robot"),  # ik.starts goes with q0: free
        ({"robot": {"ik": {"starts": 0}}}, "robot.ik.starts"),
    ],
)
def test_free_start_mistakes_are_one_line_errors(tmp_path, capsys, change, field):
    config = yaml.safe_load(open(free_scene(tmp_path)))
    for section, values in change.items():
        for key, value in values.items():
            if value is None:
                config[section].pop(key)
            else:
                config[section][key] = value
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(config))
    with pytest.raises(ConfigError) as error:
        redundancy.load(path)
    assert error.value.field == field
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and field in err


def test_the_ik_block_goes_with_free_and_the_moving_horizon_refuses_it(tmp_path, capsys):
    config = free_scene(tmp_path, ik={"seeds": 8, "seed": 2, "margin": 0.05})
    problem = redundancy.load(config)
    assert len(problem.free_starts) == 4  # the default count
    assert all(np.all(q >= problem.robot.lower_limits + 0.05 - 1e-12) for q in problem.free_starts)
    assert main(["run", config, "--out", str(tmp_path / "out"), "--horizon", "0.01"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "robot.q0" in err and "q0: free" in err


def test_a_planner_gives_the_starts(tmp_path):
    """redundancy.problem(starts=...): the starts after q0, each checked like q0."""
    problem = redundancy.load(free_scene(tmp_path))
    common = dict(
        robot=problem.robot,
        q0=problem.q0,
        path=problem.path,
        obstacles=problem.obstacles,
        collidable_links=["link1", "link2", "link3"],
        settings=problem.settings,
        motion_limits="off",
    )
    built = redundancy.problem(**common, starts=problem.free_starts[1:])
    assert all(np.array_equal(a, b) for a, b in zip(built.free_starts, problem.free_starts, strict=True))
    off_path = problem.free_starts[1] + 0.1
    with pytest.raises(ConfigError) as error:
        redundancy.problem(**common, starts=[off_path])
    assert error.value.field == "starts[0]" and "path point 0" in error.value.message
    assert not redundancy.problem(**common).free_starts  # no starts: the start is q0


@pytest.mark.slow
@pytest.mark.parametrize("name, clearance", [("panda__1cube_free", 0.0626), ("panda__2cubes_free", 0.0203)])
def test_dp_with_a_free_start_meets_cppflows_criteria(name, clearance):
    """configs/cppflow/*_free.yaml with ``--scheme dp``: from the start its first layer takes, the
    motion meets CppFlow's criteria and the clearance target (at least what it keeps from q0: ik's
    start, 0.0594 and 0.0203 m: tests/test_dp.py)."""
    problem = redundancy.load(CONFIGS / "cppflow" / f"{name}.yaml", scheme="dp")
    result = redundancy.solve(problem)
    check = cppflow_check(result)
    assert check.passed, check
    assert result.target.met and result.status().code in (0, 8)  # 8: acceleration alone
    assert check.min_clearance_m == pytest.approx(clearance, abs=1e-4)
    pose = KinematicState(problem.robot, result.q[0])
    assert np.linalg.norm(pose.ee_position() - problem.path.targets[0, :3]) < 1e-9
