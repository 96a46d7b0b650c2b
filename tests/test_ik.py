"""``q0: ik``: the start posture from the path's first pose (redundancy.model.ik)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import yaml

import redundancy
from redundancy.cli import main
from redundancy.errors import ConfigError
from redundancy.harness.cppflow import cppflow_check
from redundancy.kinematics.state import KinematicState
from redundancy.model.ik import start_by_ik
from redundancy.tolerances import TOLERANCES

from helpers import CONFIGS, read_config

START = [10.0, 6.0, 0.0]  #: the planar tip's first position, inside the reach, clear of the ball


def ik_scene(tmp_path, **changes):
    config = read_config("thesis_horizontal")
    config["robot"].pop("q0_deg")
    config["robot"]["q0"] = "ik"
    config["robot"]["urdf"] = str(CONFIGS.parent / "urdf" / "planar_3r.urdf")
    config["path"]["start"] = START
    for key, value in changes.items():
        section, name = key.split("__")
        if value is None:
            config[section].pop(name, None)
        else:
            config[section][name] = value
    path = tmp_path / "ik.yaml"
    path.write_text(yaml.safe_dump(config))
    return path


def test_the_start_reaches_the_pose_inside_the_limits_and_clear(tmp_path):
    problem = redundancy.load(ik_scene(tmp_path))
    state = KinematicState(problem.robot, problem.q0)
    assert np.linalg.norm(state.ee_position()[:2] - START[:2]) <= TOLERANCES.projection * problem.reach * 10
    assert problem.path.targets[0] == pytest.approx(START[:2], abs=1e-9)
    assert np.all(problem.q0 >= problem.robot.lower_limits) and np.all(problem.q0 <= problem.robot.upper_limits)
    assert problem.proximity.compute(state, 0.0).clearance.min() > 0


def test_the_start_is_the_clearest_admissible_seed_and_reproducible(tmp_path):
    problem = redundancy.load(ik_scene(tmp_path, robot__ik={"seeds": 12, "seed": 3}))
    start = start_by_ik(problem.robot, problem.proximity, np.array(START[:2]), seeds=12, seed=3)
    assert np.array_equal(start.q0, problem.q0)  # the same rule, the same seed, the same start
    # the seeds are drawn in order, so n seeds are the first n of 12: the clearest grows with n
    clearances = []
    for n in range(1, 13):
        try:
            clearances.append(
                start_by_ik(problem.robot, problem.proximity, np.array(START[:2]), seeds=n, seed=3).clearance
            )
        except ConfigError:  # none of the first n admissible
            clearances.append(-np.inf)
    assert clearances == sorted(clearances)  # more seeds never give a less clear start
    assert clearances[-1] == start.clearance and len(set(clearances)) > 1
    assert start.admissible <= start.converged <= start.seeds == 12


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"path__start": None}, "path.start"),
        ({"path__start_orientation": [1.0, 0.0, 0.0, 0.0]}, "path.start_orientation"),
        ({"path__start": [40.0, 0.0, 0.0]}, "robot.q0"),  # out of reach: no seed converges
    ],
)
def test_ik_mistakes_are_one_line_errors(tmp_path, capsys, changes, field):
    config = ik_scene(tmp_path, **changes)
    with pytest.raises(ConfigError) as error:
        redundancy.load(config)
    assert error.value.field == field
    assert main(["run", str(config), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and field in err
    assert not (tmp_path / "out").exists()


def test_a_start_inside_an_obstacle_everywhere_is_refused(tmp_path):
    ball = {"name": "ball", "shape": "sphere", "center": START, "radius": 6.5}  # link 3 is 6 long
    path = ik_scene(tmp_path)
    config = yaml.safe_load(path.read_text())
    config["obstacles"] = [ball]
    path.write_text(yaml.safe_dump(config))
    with pytest.raises(ConfigError, match="no collision-free start") as error:
        redundancy.load(path)
    assert error.value.field == "robot.q0"


def test_path_start_without_ik_is_refused(tmp_path):
    config = read_config("thesis_horizontal")
    config["robot"]["urdf"] = str(CONFIGS.parent / "urdf" / "planar_3r.urdf")
    config["path"]["start"] = START
    path = tmp_path / "start.yaml"
    path.write_text(yaml.safe_dump(config))
    with pytest.raises(ConfigError) as error:
        redundancy.load(path)
    assert error.value.field == "path.start"


@pytest.mark.slow
def test_cppflow_start_holds_the_pose():
    """configs/cppflow/panda__1cube.yaml: the IK start is on the first pose, in the limits, clear;
    from it least norm hits the cube and gradient projection meets CppFlow's criteria."""
    problem = redundancy.load(CONFIGS / "cppflow" / "panda__1cube.yaml", scheme="least-norm")
    state = KinematicState(problem.robot, problem.q0)
    assert np.linalg.norm(state.ee_position() - [0.45, 0.5421984559194368, 0.7885155964931997]) < 1e-9
    assert np.linalg.norm(pin.log3(state.ee_rotation())) < 1e-9
    assert problem.proximity.compute(state, 0.0).clearance.min() > 0
    assert not cppflow_check(redundancy.solve(problem)).passed  # least norm: into the cube
    check = cppflow_check(redundancy.solve(problem, scheme="gradient-projection"))
    assert check.passed, check
