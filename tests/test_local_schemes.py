"""The local schemes (damped-least-squares, gradient-projection, maciejewski-klein,
task-priority, qp-dampers): on the path, clearer than least norm where least norm collides,
their clearance gradients against finite differences, the QP's constraints and its infeasibility
reported, their settings' errors one line naming the field, and ``redundancy run`` with each."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

import redundancy
from redundancy.cli import main
from redundancy.errors import ConfigError, ExitCode, InfeasibleStep
from redundancy.io.build import load
from redundancy.kinematics.state import KinematicState
from redundancy.schemes import SCHEMES, make_scheme
from redundancy.schemes.local import clearance_gradients, damped_inverse, local_scales, ramp
from redundancy.solver.evaluate import step_state

from helpers import SETS, read_config

LOCAL = ["damped-least-squares", "gradient-projection", "maciejewski-klein", "task-priority", "qp-dampers"]
_SOLVED: dict = {}


def thesis_exact(scene_file) -> str:
    data = read_config("thesis_horizontal")
    data["scheme"]["integrator"] = "exact"
    return str(scene_file(data, "thesis_exact.yaml"))


def solved(config: str, name: str):
    """(problem, result) of scheme ``name`` on ``config``, solved once per session."""
    key = (config if "thesis_exact" not in config else "thesis_exact", name)
    if key not in _SOLVED:
        problem = redundancy.load(config, scheme=name)
        _SOLVED[key] = problem, make_scheme(problem).solve(problem)
    return _SOLVED[key]


def test_the_local_schemes_are_registered():
    assert set(LOCAL) <= set(SCHEMES)


# --- on the path, and clearer than least norm --------------------------------------------------
@pytest.mark.parametrize("name", LOCAL)
def test_thesis_horizontal_as_configured_is_followed_and_clearer_than_least_norm(name):
    _, base = solved("thesis_horizontal", "least-norm")
    problem, result = solved("thesis_horizontal", name)
    # one-step: its lag is its model; a motion that still touches the ball is a collision, exit 7
    assert result.status().code == (ExitCode.OK if result.min_clearance > 0 else ExitCode.COLLISION), (
        result.status().message
    )
    assert base.min_clearance < -1.0  # least norm drives link 2 deep into the ball
    assert result.min_clearance > base.min_clearance + 0.5, result.min_clearance


@pytest.mark.parametrize("name", LOCAL)
def test_thesis_horizontal_exact_tracks_the_path_and_clears_the_ball(name, scene_file):
    config = thesis_exact(scene_file)
    _, base = solved(config, "least-norm")
    problem, result = solved(config, name)
    assert result.max_tracking_error <= 1e-12 * problem.reach
    if name == "task-priority":  # Chiaverini's N J_o# executes the second task only partly here
        assert result.status().code == ExitCode.COLLISION, result.status().message  # still in the ball
        assert result.min_clearance > base.min_clearance + 1.0, result.min_clearance
    else:
        assert result.status().ok, result.status().message
        assert result.min_clearance > 0.1, result.min_clearance  # least norm: -1.39


@pytest.mark.parametrize("name", LOCAL)
def test_panda_line_sphere_tracks_the_line_and_keeps_clear(name):
    _, base = solved("panda_line_sphere", "least-norm")
    problem, result = solved("panda_line_sphere", name)
    assert result.status().ok, result.status().message
    assert result.max_tracking_error <= 1e-10 * problem.reach
    assert base.min_clearance < -0.1
    stopping = result.settings["local"]["stopping_distance"]
    if name == "qp-dampers":  # the dampers stop the links at d_s (to first order)
        assert result.min_clearance >= 0.98 * stopping, result.min_clearance
    else:
        assert result.min_clearance > 0.03, result.min_clearance
    assert result.summary()["settings"]["local"]["influence_distance"] > stopping


def test_a_clearance_target_is_reported(scene_file):
    data = read_config("thesis_horizontal")
    data["scheme"] = {"name": "maciejewski-klein", "clearance_target": 5.0}  # beyond what it reaches
    problem = load(scene_file(data))
    result = make_scheme(problem).solve(problem)
    assert result.target.met is False
    assert result.status().code == ExitCode.TARGET_NOT_MET


# --- the gradients ------------------------------------------------------------------------------
def _clearances(problem, q):
    return problem.proximity.compute(KinematicState(problem.robot, q), 0.0).clearance.copy()


@pytest.mark.parametrize(
    "config, q",
    [
        ("thesis_horizontal", np.radians([35.0, 325.0, 68.0])),
        ("thesis_horizontal", np.radians([70.0, 300.0, 40.0])),
        ("panda_line_sphere", np.array([0.3, -0.5, 0.2, -2.0, 0.4, 1.8, 0.5])),
    ],
)
def test_clearance_gradients_match_finite_differences(config, q):
    problem = redundancy.load(config)
    snapshot = problem.proximity.compute(KinematicState(problem.robot, q), 0.0)
    g = clearance_gradients(snapshot)
    eps = 1e-6
    fd = np.array(
        [(_clearances(problem, q + eps * e) - _clearances(problem, q - eps * e)) / (2 * eps) for e in np.eye(len(q))]
    ).T
    assert np.abs(g).max() > 0.1
    np.testing.assert_allclose(g, fd, atol=1e-5 * np.abs(g).max())


def test_the_potential_step_is_minus_k_times_the_finite_difference_gradient():
    """gradient projection's alpha = -k grad H, H = 1/2 sum ((d_i - d)_+ / d_i)^2, by finite
    differences of H itself (signs and factors included)."""
    problem = redundancy.load("panda_line_sphere", scheme="gradient-projection")
    scheme = make_scheme(problem)
    sc = scheme.scales
    _, base = solved("panda_line_sphere", "least-norm")
    k = int(np.argmin(base.trajectory.clearance.min(axis=1)))
    q = base.trajectory.q[k - 20]  # on least norm's way into the ball
    state = step_state(problem, q=q, target=np.zeros(3), dt=0.01)
    assert (state.proximity.clearance < sc.influence).sum() >= 2

    def H(x):
        return 0.5 * np.sum((np.maximum(sc.influence - _clearances(problem, x), 0.0) / sc.influence) ** 2)

    eps = 1e-6
    grad = np.array([(H(q + eps * e) - H(q - eps * e)) / (2 * eps) for e in np.eye(len(q))])
    k = sc.gain * 0.01 * sc.influence**2 / sc.reach**2
    np.testing.assert_allclose(scheme._potential_step(state), -k * grad, atol=1e-6 * k * np.abs(grad).max())


def test_damped_inverse_is_the_pseudo_inverse_away_from_singularities_and_bounded_near_them():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(3, 7))
    np.testing.assert_allclose(damped_inverse(A, 1e-3, 1e-2), np.linalg.pinv(A), atol=1e-12)
    row = np.array([[1e-3, 0.0, 2e-3]])  # one singular value s = |row| < eps: A^T / (s^2 + mu^2)
    s2 = float((row @ row.T)[0, 0])
    mu2 = (1 - s2 / 0.1**2) * 0.05**2
    np.testing.assert_allclose(damped_inverse(row, 0.1, 0.05), row.T / (s2 + mu2), rtol=1e-12)
    np.testing.assert_allclose(ramp([0.0, 0.1, 0.55, 1.0, 2.0], 1.0, 0.1), [1.0, 1.0, 0.5, 0.0, 0.0])


def test_damped_least_squares_bounds_the_step_near_a_singularity():
    problem = redundancy.load("thesis_horizontal", scheme="damped-least-squares")
    dls = make_scheme(problem)
    q = np.radians([30.0, 1.0, 1.0])  # nearly stretched: s_min of J_e far below eps
    state = step_state(problem, q=q, target=np.zeros(2))
    x = state.x
    state = step_state(problem, q=q, target=x + np.array([-0.3, 0.3]))  # off the stretched arm's motion
    assert state.inverse.min_singular_value < dls.scales.damping_threshold
    least_norm = np.linalg.norm(np.linalg.pinv(state.jacobian) @ state.error)
    damped = np.linalg.norm(dls.step(state, None)[0])
    assert damped < 0.5 * least_norm, (damped, least_norm)


# --- the QP ----------------------------------------------------------------------------------
def test_the_qp_step_meets_the_task_and_its_dampers():
    _, base = solved("panda_line_sphere", "least-norm")
    problem = redundancy.load("panda_line_sphere", scheme="qp-dampers")
    scheme = make_scheme(problem)
    sc = scheme.scales
    k = int(np.argmin(base.trajectory.clearance.min(axis=1)))  # least norm deep in the ball
    q = base.trajectory.q[k - 30]  # on the way in: inside the influence distance
    state = step_state(problem, q=q, target=problem.path.targets[k - 29])
    near = state.proximity.clearance < sc.influence
    assert near.any()
    dq, _ = scheme.step(state, None)
    np.testing.assert_allclose(state.jacobian @ dq, state.error, atol=1e-9 * np.abs(state.error).max())
    rate = min(sc.gain * problem.path.dt, 1.0)
    g = clearance_gradients(state.proximity)[near]
    assert np.all(g @ dq >= -rate * (state.proximity.clearance[near] - sc.stopping) - 1e-9)
    assert np.linalg.norm(dq) >= np.linalg.norm(np.linalg.pinv(state.jacobian) @ state.error) - 1e-12


def test_an_infeasible_qp_is_reported_with_its_step_not_relaxed(scene_file):
    """The thesis' pseudo-time (1 ms per segment) with the URDF's 10 rad/s: no step fits."""
    data = read_config("thesis_horizontal")
    data["limits"] = {}  # every limit on
    data["scheme"] = {"name": "qp-dampers"}
    config = scene_file(data)
    problem = load(config)
    with pytest.raises(InfeasibleStep, match=r"path point 0 .*joint bounds .*exclude the task step"):
        make_scheme(problem).solve(problem)


def test_an_infeasible_qp_exits_5_with_one_line(scene_file, tmp_path, capsys):
    data = read_config("thesis_horizontal")
    data["limits"] = {}  # every limit on
    data["scheme"] = {"name": "qp-dampers"}
    code = main(["run", str(scene_file(data)), "--out", str(tmp_path / "out"), "--quiet", "--no-figures"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == ExitCode.PATH_NOT_FOLLOWED
    assert len(err) == 1 and "infeasible" in err[0] and "path point 0" in err[0], err


@pytest.mark.parametrize("name", LOCAL)
def test_joint_limits_are_kept(name, scene_file):
    """A limit at 70 % of the way the scheme alone takes its most moving joint: the null-space
    correction (qp-dampers: its bounds) holds the joint there, while the task is still tracked."""
    data = read_config("thesis_horizontal")
    data["scheme"]["integrator"] = "exact"
    if name == "qp-dampers":  # one redundant DOF: a joint held at its bound leaves none for the dampers
        data["obstacles"] = []
    problem = load(scene_file(data, "free.yaml"), scheme=name)
    q = make_scheme(problem).solve(problem).trajectory.q
    j = int(np.argmax(np.ptp(q, axis=0)))
    rising = q[:, j].max() - q[0, j] > q[0, j] - q[:, j].min()
    bound = q[0, j] + 0.7 * (q[:, j].max() - q[0, j] if rising else q[:, j].min() - q[0, j])
    data["robot"]["limits"] = {f"joint{j + 1}": [-4 * np.pi, float(bound)] if rising else [float(bound), 4 * np.pi]}
    data["scheme"] = {"name": name, "integrator": "exact"}
    data["limits"] = {"margin": 0.0, "speed": False, "max_joint_step_deg": False}  # position limits alone
    problem = load(scene_file(data, "limited.yaml"))
    result = make_scheme(problem).solve(problem)
    # the joint held at its bound costs the schemes their avoidance here (they may touch the ball:
    # the verdict says so, exit 7); the limit and the path hold
    assert result.verdict["joint_limits"].passed and result.verdict["tracking_position"].passed
    assert result.status().code in (ExitCode.OK, ExitCode.COLLISION), result.status().message
    assert result.joint_limit_violation <= 1e-9 * abs(bound)
    # it held the joint at the bound (within the projection)
    assert np.abs(result.trajectory.q[:, j] - bound).min() < 1e-3


@pytest.mark.parametrize("name", LOCAL)
def test_without_obstacles_each_is_least_norm(name, scene_file):
    data = read_config("thesis_horizontal")
    data["obstacles"] = []
    data["scheme"] = {"name": "least-norm", "integrator": "exact"}
    problem = load(scene_file(data))
    base = make_scheme(problem).solve(problem)
    problem = load(scene_file(data), scheme=name)
    result = make_scheme(problem).solve(problem)
    np.testing.assert_allclose(result.trajectory.q, base.trajectory.q, atol=1e-9)


def test_the_trust_region_turns_a_swing_through_the_ball_into_a_reported_step(scene_file):
    """Planar problem 8: without the step bound the QP, feasible at every step, swings link 2
    through the ball between two path points (the clearance at the path points stays > 0); with
    the default max_step that step is reported infeasible."""
    data = yaml.safe_load((SETS / "planar_position/planar_position_008.yaml").read_text())
    data["robot"]["urdf"] = str((SETS / "planar_position" / data["robot"]["urdf"]).resolve())
    data["scheme"] = {"name": "qp-dampers", "clearance_target": 0.3, "local": {"max_step": 100.0}}
    problem = load(scene_file(data))
    q = make_scheme(problem).solve(problem).trajectory.q
    k = int(np.argmax(np.abs(np.diff(q, axis=0)).max(axis=1)))
    between = [_clearances(problem, (1 - a) * q[k] + a * q[k + 1]).min() for a in np.linspace(0, 1, 11)]
    assert min(between[0], between[-1]) > 0 > min(between)
    data["scheme"] = {"name": "qp-dampers", "clearance_target": 0.3}
    problem = load(scene_file(data, "bounded.yaml"))
    with pytest.raises(InfeasibleStep, match=f"path point {k} "):
        make_scheme(problem).solve(problem)


# --- settings ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "local, field",
    [
        ({"gain": -1.0}, "scheme.local.gain"),
        ({"influence_distance": 0}, "scheme.local.influence_distance"),
        ({"stopping_distance": 3.0, "influence_distance": 2.0}, "scheme.local.stopping_distance"),
        ({"influence_distance": 0.1}, "scheme.local.influence_distance"),
        ({"max_step": "yes please"}, "scheme.local.max_step"),
        ({"max_step": 0.0}, "scheme.local.max_step"),
        ({"gains": 1.0}, "scheme.local.gains"),
    ],
)
def test_a_bad_local_setting_is_one_line_naming_it(local, field, scene_file, tmp_path, capsys):
    data = read_config("thesis_horizontal")
    data["scheme"] = {"name": "gradient-projection", "local": local}
    config = scene_file(data)
    with pytest.raises(ConfigError) as info:
        load(config)
    assert field in str(info.value) and "\n" not in str(info.value), str(info.value)
    code = main(["run", str(config), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and field in err[0], err
    assert not (tmp_path / "out").exists()


def test_local_settings_reach_the_scales(scene_file):
    data = read_config("thesis_horizontal")
    data["scheme"] = {
        "name": "task-priority",
        "local": {"gain": 40.0, "influence_distance": 2.0, "stopping_distance": 0.5, "max_damping": 0.1},
    }
    problem = load(scene_file(data))
    sc, chosen = local_scales(problem.settings, problem, 1.0)
    assert (sc.gain, sc.influence, sc.stopping, sc.max_damping) == (40.0, 2.0, 0.5, 0.1)
    assert chosen == ["damping_threshold"]
    assert sc.damping_threshold == pytest.approx(0.05 * problem.reach)


# --- the command line -------------------------------------------------------------------------
@pytest.mark.parametrize("name", LOCAL)
def test_redundancy_run_with_each_local_scheme(name, tmp_path):
    out = tmp_path / name
    code = main(["run", "thesis_horizontal", "--scheme", name, "--no-figures", "--out", str(out), "--quiet"])
    summary = json.loads((out / "summary.json").read_text())
    _, result = solved("thesis_horizontal", name)
    assert code == int(result.status().code) and code in (0, 7)  # 7: task-priority still touches the ball
    assert summary["passed"] is (code == 0)
    assert summary["scheme"] == name
    assert summary["min_clearance"] == pytest.approx(result.min_clearance, abs=1e-12)
    assert summary["settings"]["local"]["gain"] > 0
    header = (out / "trajectory.csv").read_text().splitlines()[0]
    assert "min_clearance" in header and "lambda" not in header
