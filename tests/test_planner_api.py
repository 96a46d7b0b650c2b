"""The planner's API (issue 12, points 1-3): problems built in code from models and arrays, results
as arrays and JSON, warm starts.

The in-code problems are built from what a planner holds (a URDF path or text, an
example-robot-data name, a Pinocchio model, arrays of points with a dt), with the start point of
the path computed by plain Pinocchio, not by redundancy: the YAML scene and the code give the
same trajectories bit for bit."""

from __future__ import annotations

import dataclasses
import inspect
import json
import typing

import numpy as np
import pinocchio as pin
import pytest

import redundancy
from redundancy.io.build import _builtin_root
from redundancy.model import build

ROOT = _builtin_root()
PLANAR_URDF = ROOT / "urdf" / "planar_3r.urdf"
PANDA_Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]


def pin_position(model: pin.Model, q: np.ndarray, frame: str) -> np.ndarray:
    """The frame's world position at q, by plain Pinocchio (the planner's own kinematics)."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(frame)].translation.copy()


def planar_start(q0: np.ndarray) -> np.ndarray:
    return pin_position(pin.buildModelFromUrdf(str(PLANAR_URDF)), q0, "tip")


def panda_start() -> np.ndarray:
    import example_robot_data

    model = example_robot_data.load("panda_collision").model  # 7 arm joints + 2 fingers at 0
    return pin_position(model, np.concatenate([PANDA_Q0, [0.0, 0.0]]), "panda_hand_tcp")


def thesis_in_code(center=(6.0, 5.5, 0.0), **settings) -> redundancy.Problem:
    """configs/thesis_horizontal.yaml, in code."""
    q0 = np.radians([35, 325, 68])
    points = planar_start(q0) + np.arange(20)[:, None] * np.array([-0.5, 0.0, 0.0])
    scheme = dict(
        Q=(650, 650),
        R=(1, 1, 1),
        integrator="one-step",
        shooting=redundancy.ShootingSettings(method="influence", tol=1e-10, max_iterations=300),
    )
    scheme.update(settings)
    return redundancy.problem(
        robot=PLANAR_URDF,
        end_effector="tip",
        task=["x", "y"],
        q0=q0,
        path=points,
        dt=0.001,
        collidable_links=["link2"],
        obstacles=[redundancy.obstacle("sphere", name="ball", center=center, radius=1.5)],
        settings=redundancy.SchemeSettings(**scheme),
        motion_limits="off",
    )


def panda_in_code(shift=(0.0, 0.0, 0.0), *, robot="panda_collision") -> redundancy.Problem:
    """The built-in panda_line_sphere, in code (its sphere moved by ``shift``, m)."""
    start = panda_start()
    points = start + (np.arange(101) / 100)[:, None] * (np.array([0.307, 0.4, 0.487]) - start)
    ball = redundancy.obstacle("sphere", name="ball", center=np.array([0.127, 0.321, 0.692]) + shift, radius=0.06)
    return redundancy.problem(
        robot=robot,
        end_effector="panda_hand_tcp",
        locked_joints=FINGERS,
        q0=PANDA_Q0,
        path=points,
        times=np.linspace(0.0, 2.0, 101),
        obstacles=[ball],
        collidable_links=["panda_link5", "panda_link6", "panda_link7"],
        settings=redundancy.SchemeSettings(
            Q=(4, 4, 4), shooting=redundancy.ShootingSettings(method="newton", max_iterations=30)
        ),
    )


def moved(problem: redundancy.Problem, shift) -> redundancy.Problem:
    """The same problem, every obstacle moved by ``shift`` (model units), robot reused."""
    obstacles = [dataclasses.replace(o, center=o.center + np.asarray(shift)) for o in problem.obstacles]
    return redundancy.problem(
        robot=problem.robot,
        q0=problem.q0,
        path=problem.path,
        obstacles=obstacles,
        collidable_links=list(problem.proximity.links),
        settings=problem.settings,
    )


@pytest.fixture(scope="module")
def panda_yaml():
    """panda_line_sphere from its YAML, solved once (cold) for the module."""
    problem = redundancy.load("panda_line_sphere")
    return problem, redundancy.solve(problem)


def same_trajectory(a: redundancy.Result, b: redundancy.Result) -> None:
    for name in ("times", "q", "clearance", "costate"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert np.array_equal(a.trajectory.center, b.trajectory.center)
    assert np.array_equal(a.trajectory.x, b.trajectory.x)


# --- 1. problems in code ------------------------------------------------------------------------
@pytest.mark.slow
def test_thesis_in_code_equals_its_yaml():
    from_yaml = redundancy.solve(redundancy.load("thesis_horizontal"))
    in_code = redundancy.solve(thesis_in_code())
    same_trajectory(in_code, from_yaml)
    assert in_code.converged and from_yaml.shooting.iterations == in_code.shooting.iterations


@pytest.mark.slow
def test_panda_in_code_equals_its_yaml(panda_yaml):
    """The same settings, path, obstacles and q0; the global scheme's rollouts from the YAML's
    converged lambda(t0) (no Newton step needed) are the same bit for bit."""
    problem, from_yaml = panda_yaml
    code = panda_in_code()
    assert code.settings == problem.settings
    assert np.array_equal(code.path.targets, problem.path.targets) and code.path.dt == problem.path.dt
    assert np.array_equal(code.q0, problem.q0) and code.pair_labels == problem.pair_labels
    at = dict(shooting=dataclasses.replace(problem.settings.shooting, lambda0=tuple(from_yaml.lambda0)))
    results = [
        redundancy.solve(dataclasses.replace(p, settings=dataclasses.replace(p.settings, **at)))
        for p in (code, problem)
    ]
    assert results[0].shooting.iterations == 0 and results[0].converged
    same_trajectory(*results)
    same_trajectory(results[1], from_yaml)


@pytest.mark.slow
def test_moving_spheres_in_code_equal_their_yaml():
    """panda_two_spheres_moving's spheres as mappings with the config's keys: the same scene (least
    norm's rollout, bit for bit)."""
    from_yaml = redundancy.load("panda_two_spheres_moving")
    start = panda_start()
    points = start + (np.arange(101) / 100)[:, None] * (np.array([0.307, 0.4, 0.487]) - start)
    spheres = [
        {
            "shape": "sphere",
            "name": name,
            "center": [0.127, 0.321, z],
            "radius": 0.05,
            "motion": {"type": "linear", "velocity": [0.0, 0.0, v]},
        }
        for name, z, v in (("falling", 0.872, -0.2), ("rising", 0.412, 0.2))
    ]
    code = redundancy.problem(
        robot=from_yaml.robot,
        q0=PANDA_Q0,
        path=points,
        dt=0.02,
        obstacles=spheres,
        collidable_links=["panda_link5", "panda_link6", "panda_link7"],
        settings=from_yaml.settings,
    )
    assert code.settings == from_yaml.settings
    same_trajectory(*(redundancy.solve(p, scheme="least-norm") for p in (code, from_yaml)))


def test_every_robot_source_gives_the_same_model():
    """A URDF path, its text and the (pin.Model, pin.GeometryModel) pair load the same arm."""
    q0 = np.radians([35, 325, 68])
    points = planar_start(q0) + np.arange(6)[:, None] * np.array([-0.5, 0.0, 0.0])
    model = pin.buildModelFromUrdf(str(PLANAR_URDF))
    geometry = pin.buildGeomFromUrdf(model, str(PLANAR_URDF), pin.COLLISION)
    for g in geometry.geometryObjects:  # the pair is used as given: hand it capsules
        if isinstance(g.geometry, __import__("coal").Cylinder):
            g.geometry = __import__("coal").Capsule(g.geometry.radius, 2 * g.geometry.halfLength)
    results = []
    for source in (PLANAR_URDF, PLANAR_URDF.read_text(), (model, geometry)):
        problem = redundancy.problem(
            robot=source,
            end_effector="tip",
            task=["x", "y"],
            q0=q0,
            path=points,
            dt=0.001,
            obstacles=[{"shape": "sphere", "name": "ball", "center": [6.0, 5.5, 0.0], "radius": 1.5}],
            settings=redundancy.SchemeSettings(name="least-norm"),
        )
        results.append(redundancy.solve(problem))
    for other in results[1:]:
        assert np.array_equal(other.q, results[0].q)
        assert np.allclose(other.clearance, results[0].clearance, rtol=0, atol=1e-12)
    assert results[0].clearance.shape == (6, 3)  # links 1-3 x the ball


def test_poses_arrays_and_se3_lists_make_the_same_path():
    """(N+1, 7) rows x, y, z, qw, qx, qy, qz (CppFlow's order) and pin.SE3 lists agree; the task
    defaults to the full pose."""
    q0 = PANDA_Q0
    import example_robot_data

    model = example_robot_data.load("panda_collision").model
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.concatenate([q0, [0.0, 0.0]]))
    start = data.oMf[model.getFrameId("panda_hand_tcp")]
    poses = [
        start * pin.SE3(pin.exp3(np.array([0.0, 0.0, 0.01 * k])), np.array([0.0, 0.002 * k, 0.0])) for k in range(11)
    ]
    rows = np.array([[*p.translation, *pin.Quaternion(p.rotation).coeffs()[[3, 0, 1, 2]]] for p in poses])
    a = redundancy.problem(
        robot="panda_collision",
        end_effector="panda_hand_tcp",
        locked_joints=FINGERS,
        q0=q0,
        path=poses,
        dt=0.05,
        settings=redundancy.SchemeSettings(name="least-norm"),
    )
    b = redundancy.problem(robot=a.robot, q0=q0, path=rows, dt=0.05, settings=a.settings)
    assert a.robot.task == ("x", "y", "z", "rx", "ry", "rz")
    assert np.allclose(a.path.targets, b.path.targets, rtol=0, atol=1e-12)
    assert np.allclose(a.path.rotations[5], poses[5].rotation, rtol=0, atol=1e-15)
    result = redundancy.solve(b, scheme="least-norm")
    assert result.max_tracking_error < 1e-9 and result.max_orientation_error < 1e-9


def test_a_callable_motion_is_the_motion_it_describes():
    """c(t) given as a function moves the obstacle as the same linear motion does."""
    q0 = np.radians([35, 325, 68])
    points = planar_start(q0) + np.arange(20)[:, None] * np.array([-0.5, 0.0, 0.0])
    c0, v = np.array([6.0, 5.5, 0.0]), np.array([-40.0, 30.0, 0.0])
    results = []
    for motion in (lambda t: c0 + v * t, {"type": "linear", "velocity": v}):
        ball = redundancy.obstacle(
            "sphere", name="ball", center=None if callable(motion) else c0, radius=1.5, motion=motion
        )
        problem = redundancy.problem(
            robot=PLANAR_URDF,
            end_effector="tip",
            task=["x", "y"],
            q0=q0,
            path=points,
            dt=0.001,
            obstacles=[ball],
            settings=redundancy.SchemeSettings(name="least-norm"),
        )
        assert np.allclose(ball.center_at(0.019), c0 + 0.019 * v, rtol=0, atol=1e-12)
        results.append(redundancy.solve(problem))
    assert np.allclose(results[0].clearance, results[1].clearance, rtol=0, atol=1e-12)
    assert np.ptp(results[0].trajectory.center[:, 0, 0]) > 0.5  # it did move


@pytest.mark.parametrize(
    "change, field, words",
    [
        (dict(path=lambda p: p + 0.01), "path", "path point 0"),
        (dict(times=lambda t: t**1.1, dt=None), "times", "evenly spaced"),
        (
            dict(obstacles=[{"shape": "sphere", "name": "ball", "center": [6, 5.5, 0], "radius": -1}]),
            "obstacles[0].radius",
            "radius > 0",
        ),
        (
            dict(obstacles=[{"shape": "box", "name": "b", "center": [6, 5.5, 0], "radius": 1}]),
            "obstacles[0].radius",
            "a box has no radius",
        ),
        (dict(q0=[0.1, 0.2]), "q0", "expected 3 values"),
        (
            dict(obstacles=[{"shape": "sphere", "name": "ball", "center": "here", "radius": 1}]),
            "obstacles[0].center",
            "3 finite numbers",
        ),
        (dict(end_effector="nope"), "robot.end_effector", "unknown frame"),
        (dict(path=lambda p: np.hstack([p, np.tile([1.0, 0, 0, 0], (len(p), 1))])), "path", "poses given"),
    ],
)
def test_mistakes_are_one_line_errors_naming_the_argument(change, field, words):
    q0 = np.radians([35, 325, 68])
    points = planar_start(q0) + np.arange(5)[:, None] * np.array([-0.5, 0.0, 0.0])
    arguments = dict(
        robot=PLANAR_URDF,
        end_effector="tip",
        task=["x", "y"],
        q0=q0,
        path=points,
        dt=None,
        times=np.arange(5) * 0.001,
        settings=redundancy.SchemeSettings(name="least-norm"),
    )
    for key, value in change.items():
        arguments[key] = value(arguments[key]) if callable(value) else value
    if "path" in change and "poses" in words:
        arguments["path"] = change["path"](points)
    with pytest.raises(redundancy.ConfigError) as info:
        redundancy.problem(**arguments)
    assert info.value.field == field and words in str(info.value) and "\n" not in str(info.value)


# --- 2. results as arrays -----------------------------------------------------------------------
@pytest.mark.slow
def test_to_dict_is_json_and_round_trips_the_arrays(panda_yaml):
    _, result = panda_yaml
    text = json.dumps(result.to_dict(), allow_nan=False)
    back = json.loads(text)
    arrays = back["arrays"]
    for name in ("times", "q", "qdot", "clearance", "costate"):
        assert np.array_equal(np.array(arrays[name]), getattr(result, name)), name
    # a link of two capsules is a pair of each (links 5 and 7)
    assert (
        arrays["pairs"]
        == result.pair_labels
        == ["panda_link5#0-ball", "panda_link5#1-ball", "panda_link6-ball", "panda_link7#0-ball", "panda_link7#1-ball"]
    )
    assert len(arrays["costate_labels"]) == result.costate.shape[1] == 15
    assert back["summary"]["iterations"] == result.shooting.iterations
    assert np.array_equal(np.array(back["summary"]["lambda0"]), result.lambda0)


@pytest.mark.slow
def test_qdot_moves_the_hand_at_the_path_speed(panda_yaml):
    """J_e(q_k) qdot_k = xdot_e: the line's 0.4 m in 2 s (along y), at every interior point (the
    central differences' error is second order in the 0.02 s step)."""
    problem, result = panda_yaml
    model = problem.robot.model
    data = model.createData()
    frame = problem.robot.ee_frame_id
    xdot = (problem.path.targets[-1] - problem.path.targets[0]) / 2.0  # (0, 0.2, 0) m/s to 1e-4
    worst = 0.0
    for q, qdot in zip(result.q[1:-1], result.qdot[1:-1]):
        J = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
        worst = max(worst, float(np.linalg.norm(J @ qdot - xdot)))
    assert worst < 2e-3 * 0.2  # 0.2 % of the hand's speed
    assert result.qdot.shape == result.q.shape


# --- 3. warm starts -----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def panda_moving_yaml():
    """panda_two_spheres_moving from its YAML, solved once (cold) for the module."""
    problem = redundancy.load("panda_two_spheres_moving")
    return problem, redundancy.solve(problem)


@pytest.mark.slow
@pytest.mark.parametrize("scene", ["panda_yaml", "panda_moving_yaml"])
@pytest.mark.parametrize("shift", [[0.01, 0.0, 0.0], [0.0, 0.0, 0.01]], ids=["x", "z"])
def test_warm_start_after_the_obstacles_move_1cm(scene, shift, request):
    """Moved by 1 cm: from the previous lambda(t0) and its exact Jacobian, Broyden's updates
    converge (|residual| <= tol) with no Newton iteration at all, at most 2 allowed (measured:
    5-7 updates, each one plain rollout, and no rollout with sensitivities, against 5-6 Newton
    iterations and 7 such rollouts cold). A second move, warm-started from the first warm
    solve (Broyden's estimate of J carried on), converges the same way."""
    problem, cold = request.getfixturevalue(scene)
    assert cold.converged and cold.shooting.jacobian_point is not None
    previous = cold
    for step in (1, 2):
        shifted = moved(problem, step * np.asarray(shift))
        warm = redundancy.solve(shifted, warm_start=previous)
        note = warm.warm_start
        assert warm.converged and note.used and note.converged, note
        assert warm.shooting.residual_norm <= problem.settings.shooting.tol
        assert note.method == "newton-broyden" and note.newton_iterations <= 2, note
        assert note.jacobian_rollouts <= 2
        assert note.jacobian_rollouts_saved == (cold.totals.jacobian_rollouts - warm.totals.jacobian_rollouts) >= 4
        assert note.rollouts <= cold.totals.rollouts + 2  # plain ones, about 4x cheaper
        assert warm.min_clearance > 0.0  # every pair still clear
        previous = warm
    # the same scene from the warm start's lambda0 alone (no Jacobian): Newton, as configured
    bare = redundancy.WarmStart(lambda0=cold.shooting.lambda0, pairs=tuple(cold.pair_labels))
    plain = redundancy.solve(moved(problem, shift), warm_start=bare)
    assert plain.warm_start.method == "newton" and plain.converged
    assert plain.shooting.iterations < cold.shooting.iterations  # measured: 3-4 against 5-6


def test_warm_start_of_a_continuation_starts_at_its_weight_scale():
    """With only a clearance target (the weights chosen, raised by the continuation), the warm
    start begins at the previous final weight scale, and meets the target from there, alone (no
    other start begins beside a warm one: it is short)."""
    settings = dict(Q=None, R=None, clearance_target=0.3, shooting=redundancy.ShootingSettings())
    cold = redundancy.solve(thesis_in_code(**settings))
    assert cold.target.met and cold.target.weight_scale != 1.0
    warm = redundancy.solve(thesis_in_code(center=(6.0, 5.51, 0.0), **settings), warm_start=cold)
    note = warm.warm_start
    assert note.used and note.converged and note.weight_scale == cold.target.weight_scale
    assert warm.continuation[0].weight_scale == cold.target.weight_scale
    assert warm.target.met and warm.min_clearance >= 0.3
    assert note.rollouts_saved > 0 and (warm.race is None or warm.race.attempts is None)


def test_a_warm_start_of_other_pairs_is_a_cold_start_with_a_note():
    cheap = dict(shooting=redundancy.ShootingSettings(method="newton"), integrator="one-step")
    previous = redundancy.solve(thesis_in_code(**cheap))
    problem = thesis_in_code(**cheap)
    problem = redundancy.problem(
        robot=problem.robot, q0=problem.q0, path=problem.path, obstacles=problem.obstacles, settings=problem.settings
    )  # every link: 3 pairs
    warm = redundancy.solve(problem, warm_start=previous)
    assert warm.warm_start.used is False and "pairs" in warm.warm_start.reason
    assert np.array_equal(warm.q, redundancy.solve(problem).q)
    later = redundancy.WarmStart.from_result(previous, time=previous.times[3])
    assert np.array_equal(later.lambda0, previous.costate[3]) and later.pairs == ("link2-ball",)
    middle = redundancy.WarmStart.from_result(previous, time=0.5 * (previous.times[3] + previous.times[4]))
    assert np.allclose(middle.lambda0, 0.5 * (previous.costate[3] + previous.costate[4]), rtol=1e-12, atol=0)
    least = redundancy.solve(problem, scheme="least-norm", warm_start=previous)
    assert least.warm_start.summary()["warm_start"] == {"used": False, "reason": "least-norm has no costate"}


# --- 4. keyword-only, typed, with units ---------------------------------------------------------
@pytest.mark.parametrize(
    "function",
    [
        redundancy.load,
        redundancy.solve,
        redundancy.step_state,
        redundancy.problem,
        redundancy.obstacle,
        build.make_robot,
        redundancy.WarmStart.from_result,
    ],
)
def test_public_functions_are_keyword_only_typed_and_state_units(function):
    parameters = list(inspect.signature(function).parameters.values())
    first = 0 if function in (redundancy.problem,) else 1
    assert all(p.kind is p.KEYWORD_ONLY for p in parameters[first:]), function.__name__
    hints = typing.get_type_hints(function)
    assert all(p.name in hints for p in parameters if p.name not in ("cls", "problem")), function.__name__
    assert "return" in hints
    doc = inspect.getdoc(function)
    assert any(unit in doc for unit in ("(s)", " s ", "rad", "model units")), function.__name__
