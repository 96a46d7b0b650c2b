"""The verdict (redundancy.solver.checks) and ``redundancy check``: every check names what it
found on hand-made bad trajectories, the exit codes follow from it, another planner's CSV is
judged by the same rules, and the problem's limits come from the URDF, the datasheets and the
config."""

from __future__ import annotations

import json

import numpy as np
import pytest

import redundancy
from redundancy.cli.main import main
from redundancy.errors import ExitCode
from redundancy.solver.checks import check_motion

from helpers import CONFIGS, read_config


@pytest.fixture(scope="module")
def panda():
    """panda_line_sphere (capsules, 100 segments in 2 s) and its global-costate solution."""
    problem = redundancy.load("panda_line_sphere")
    return problem, redundancy.solve(problem)


@pytest.mark.slow
def test_a_solution_passes_every_check_and_says_so(panda):
    problem, result = panda
    verdict = result.verdict
    assert verdict.passed and result.status().code == ExitCode.OK
    assert {c.name for c in verdict.checks} == {
        "tracking_position",
        "tracking_orientation",
        "clearance",
        "self_clearance",
        "joint_limits",
        "speed",
        "acceleration",
        "step",
    }
    summary = result.summary()
    assert summary["passed"] is True and summary["checks"]["failed"] == []
    # the Panda's datasheet acceleration and the URDF's speed limits apply; self pairs are checked
    assert summary["checks"]["acceleration"]["bound"] == 1.0 and summary["checks"]["speed"]["bound"] == 1.0
    assert summary["min_self_clearance"] > 0 and summary["limits"]["sources"]["acceleration"].startswith("Franka")
    # an independent look at the speed: the largest joint step over the segment time
    speed = np.abs(np.diff(result.q, axis=0)) / problem.path.dt / problem.limits.velocity
    assert verdict["speed"].value == pytest.approx(speed.max(), rel=1e-12) and speed.max() <= 1.0


@pytest.fixture(scope="module")
def bare():
    """panda_line_sphere without its sphere, and its (least-norm) motion."""
    data = read_config("panda_line_sphere")
    data["obstacles"] = []
    data["scheme"] = {"name": "least-norm"}
    problem = redundancy.load(_write(data))
    return problem, redundancy.solve(problem).q


@pytest.mark.parametrize(
    "edit, failed, code",
    [
        ("speed", {"speed"}, ExitCode.LIMITS_VIOLATED),
        ("acceleration", {"acceleration"}, ExitCode.LIMITS_VIOLATED),
        ("step", {"step"}, ExitCode.LIMITS_VIOLATED),
        ("joint limit", {"joint_limits"}, ExitCode.LIMITS_VIOLATED),
        ("self-collision", {"self_clearance"}, ExitCode.COLLISION),
        ("off the path", {"tracking_position"}, ExitCode.PATH_NOT_FOLLOWED),
    ],
)
def test_each_violated_criterion_is_named(bare, edit, failed, code):
    """Hand-made bad trajectories from an obstacle-free motion: the checks that fail are the
    ones made to, and the exit code is theirs."""
    problem, q = bare
    q = q.copy()
    v, dt, n = problem.limits.velocity, problem.path.dt, len(q)
    if edit == "speed":  # joint 1 at 1.5 x its speed limit over ten segments
        q[10:, 0] += 1.5 * v[0] * dt * np.clip(np.arange(n - 10), 0, 10)
    elif edit == "acceleration":  # joint 7 up at 0.3 x its speed limit, then down: a kink at point 50
        q[:, 6] += 0.3 * v[6] * dt * np.minimum(np.arange(n), n - 1 - np.arange(n) - 1).clip(0)
    elif edit == "step":  # a 10 degree jump of joint 4 (faster than its speed limit too)
        q[60:, 3] -= np.radians(10.0)
    elif edit == "joint limit":  # joint 4 beyond its upper limit at the end, slowly
        q[:, 3] = np.linspace(q[0, 3], problem.robot.upper_limits[3] + 0.01, n)
    elif edit == "self-collision":  # the hand folded onto the base: a self-colliding pose
        q[:] = q[0]
        q[:, 1], q[:, 3] = 1.7, -3.0
        q[:, 5] = 0.0
    else:  # the hand stops while the path goes on (within every speed limit)
        q[40:, :] = q[40]
    # the edits move the hand off the path: only the off-path case asks for tracking
    verdict = check_motion(problem, q, path_tolerance=-1.0 if edit == "off the path" else None)
    names = {c.name for c in verdict.failed()}
    assert failed <= names, (names, edit)
    assert verdict.status().code == code, verdict.status().message
    for check in verdict.failed():
        assert check.line().startswith(check.name) and "FAILED" in check.line()
        if check.name not in ("tracking_position", "tracking_orientation"):
            assert check.count >= 1 and check.violations, check


def test_a_speed_violation_says_whether_the_task_forces_it():
    """The thesis' horizontal path at its pseudo-time (0.5 per ms) with the planar arm's 10 rad/s:
    least norm's own steps are 10 times too fast, and no step of the joints can be slower there."""
    data = read_config("thesis_horizontal")
    data["limits"] = {"max_joint_step_deg": False}
    problem = redundancy.load(_write(data))
    verdict = check_motion(problem, redundancy.solve(problem, scheme="least-norm").q)
    speed = verdict["speed"]
    assert not speed.passed and speed.value > 5
    assert all(v["forced_by_task"] for v in speed.violations)
    # at the path's stated timing x 1000 (1 s a segment) least norm is far within
    slow = redundancy.load(_write({**data, "path": {**data["path"], "dt": 1.0}}))
    assert check_motion(slow, redundancy.solve(slow, scheme="least-norm").q)["speed"].passed


def test_limits_off_check_no_limit_and_the_thesis_keeps_its_tables():
    problem = redundancy.load("thesis_horizontal")
    assert not problem.limits.enforced
    result = redundancy.solve(problem)
    verdict = result.verdict
    for name in ("joint_limits", "speed", "acceleration", "step", "self_clearance"):
        assert verdict[name].bound is None and verdict[name].passed
    assert verdict["tracking_position"].bound is None  # the one-step integrator's lag is its model
    assert result.status().ok


@pytest.mark.slow
def test_redundancy_check_reproduces_a_runs_verdict(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "panda_line_sphere", "--out", str(out), "--no-figures", "--quiet"]) == 0
    capsys.readouterr()
    code = main(["check", "panda_line_sphere", str(out / "trajectory.csv"), "--json", str(tmp_path / "v.json")])
    printed = capsys.readouterr().out
    assert code == 0 and "passes every check" in printed
    summary = json.loads((out / "summary.json").read_text())
    again = json.loads((tmp_path / "v.json").read_text())
    for name in ("clearance", "self_clearance", "speed", "acceleration", "step", "joint_limits"):
        assert again[name]["value"] == pytest.approx(summary["checks"][name]["value"], rel=1e-9, abs=1e-15)
    # least norm's motion, as another planner's CSV with the joint names as its header
    ln = redundancy.solve(redundancy.load("panda_line_sphere"), scheme="least-norm")
    names = ln.problem.robot.joint_names
    csv = tmp_path / "other.csv"
    csv.write_text(",".join(names) + "\n" + "\n".join(",".join(repr(float(v)) for v in row) for row in ln.q) + "\n")
    assert main(["check", "panda_line_sphere", str(csv), "--quiet"]) == ExitCode.COLLISION
    assert "clearance" in capsys.readouterr().out


@pytest.mark.parametrize(
    "text, needle",
    [
        ("q1,q2\n0,0\n", "no columns q1..q7"),
        ("", "is empty"),
        ("1,2,3\n", "3 columns without a header"),
        ("q1,q2,q3,q4,q5,q6,q7\n0,0,0,0,0,0,x\n", "not 7 numbers"),
    ],
)
def test_a_bad_trajectory_file_is_one_line(tmp_path, capsys, text, needle):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    code = main(["check", "panda_line_sphere", str(path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == ExitCode.BAD_INPUT and len(err) == 1 and needle in err[0] and "TRAJECTORY" in err[0], err


def test_a_trajectory_of_the_wrong_length_is_refused(tmp_path, capsys):
    path = tmp_path / "short.csv"
    path.write_text("q1,q2,q3,q4,q5,q6,q7\n" + "0,-0.785,0,-2.356,0,1.571,0.785\n" * 3)
    assert main(["check", "panda_line_sphere", str(path)]) == ExitCode.BAD_INPUT
    assert "3 rows" in capsys.readouterr().err


@pytest.mark.slow
def test_cppflow_criteria_judge_steps_without_timing():
    """CppFlow's criteria: the 7 degree step and the hand's pose; no speed or acceleration."""
    problem = redundancy.load(CONFIGS / "cppflow" / "panda__1cube.yaml", scheme="least-norm")
    q = redundancy.solve(problem).q
    verdict = check_motion(problem, q, criteria="cppflow")
    assert verdict["speed"].bound is None and verdict["acceleration"].bound is None
    assert verdict["step"].bound == pytest.approx(np.radians(7.0))
    assert verdict["tracking_position"].bound == 1e-4 and verdict["tracking_orientation"].bound == pytest.approx(
        np.radians(0.1)
    )
    assert not verdict["clearance"].passed  # least norm hits the cube


@pytest.mark.parametrize(
    "limits, field",
    [
        ({"speed_scale": 0}, "limits.speed_scale"),
        ({"acceleration": [1, 2]}, "limits.acceleration"),
        ({"acceleration": {"panda_joint9": 3.0}}, "limits.acceleration.panda_joint9"),
        ({"max_joint_step_deg": -1}, "limits.max_joint_step_deg"),
        ({"margin": -0.1}, "limits.margin"),
        ({"speeds": 1}, "limits.speeds"),
    ],
)
def test_a_bad_limit_is_one_line_naming_it(tmp_path, capsys, limits, field):
    data = read_config("panda_line_sphere")
    data["limits"] = limits
    code = main(["run", str(_write(data, tmp_path)), "--out", str(tmp_path / "out"), "--quiet", "--no-figures"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == ExitCode.BAD_INPUT and len(err) == 1 and field in err[0], err


def test_limits_from_the_config_replace_the_defaults():
    data = read_config("panda_line_sphere")
    data["limits"] = {"speed_scale": 0.5, "acceleration": {"panda_joint1": 3.0}, "max_joint_step_deg": 2}
    problem = redundancy.load(_write(data))
    limits = problem.limits
    np.testing.assert_allclose(limits.velocity, 0.5 * np.array([2.175] * 4 + [2.61] * 3))
    assert limits.acceleration[0] == 3.0 and np.isinf(limits.acceleration[1:]).all()
    assert limits.max_step == pytest.approx(np.radians(2.0))


@pytest.mark.slow
def test_the_global_scheme_holds_a_lowered_speed_limit():
    """panda_line_sphere at half the URDF's speed limits: the saturation in the null space keeps
    every joint within them (it needed 0.33 of the full limits) and the verdict agrees."""
    data = read_config("panda_line_sphere")
    data["limits"] = {"speed_scale": 0.2}
    problem = redundancy.load(_write(data))
    result = redundancy.solve(problem)
    speed = np.abs(np.diff(result.q, axis=0)) / problem.path.dt / problem.limits.velocity
    assert speed.max() <= 1.0 and result.verdict["speed"].passed
    assert speed.max() > 0.9  # the bound was reached and held


def _write(data: dict, folder=None):
    import tempfile
    from pathlib import Path

    import yaml

    folder = Path(folder or tempfile.mkdtemp())
    path = folder / "scene.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.mark.slow
def test_retiming_writes_a_timed_trajectory_within_the_limits(tmp_path, capsys):
    """``run --retime``: trajectory_timed.csv, its duration in summary.json, and the verdict's
    speed and acceleration on the retimed times; measured here from the CSV, independently."""
    out = tmp_path / "out"
    assert main(["run", "panda_line_sphere", "--retime", "--out", str(out), "--no-figures", "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["timing"] == "free" and 0 < summary["retiming"]["duration_s"] < 2.0  # faster than the path's 2 s
    rows = np.genfromtxt(out / "trajectory_timed.csv", delimiter=",", names=True)
    t = rows["t"]
    q = np.column_stack([rows[f"q{i}"] for i in range(1, 8)])
    limits = redundancy.load("panda_line_sphere").limits
    dt = np.diff(t)
    moving = dt > 1e-12
    speed = np.abs(np.diff(q, axis=0))[moving] / dt[moving, None]
    assert np.all(speed <= limits.velocity * (1 + 1e-6)) and speed.max() / limits.velocity.max() > 0.3
    assert summary["checks"]["speed"]["passed"] and summary["checks"]["acceleration"]["passed"]


@pytest.mark.slow
def test_the_moving_horizon_as_written_is_no_silent_collision(tmp_path):
    """panda_two_spheres_moving under the moving horizon with its own weights goes into a sphere:
    the played motion is judged like any other, never exit 0 while it collides."""
    out = tmp_path / "horizon"
    code = main(
        [
            "run",
            "panda_two_spheres_moving",
            "--horizon",
            "0.5",
            "--period",
            "0.05",
            "--out",
            str(out),
            "--no-figures",
            "--quiet",
        ]
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["min_clearance"] > 0 or code != 0
    assert (code == 0) == summary["passed"]
