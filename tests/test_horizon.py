"""The moving horizon (redundancy.horizon): on panda_two_spheres_moving with the spheres' motion
hidden until it happens, it keeps every pair clear and the hand on the path; least norm does
not; a warm re-solve costs at most 5 rollouts of one horizon (the solver's counters, not time)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from redundancy.cli.main import main
from redundancy.errors import ConfigError
from redundancy.horizon import RESOLVE_TOL, Controller, horizon_segments, run_horizon, sub_problem
from redundancy.io.build import load
from redundancy.model.obstacles import LinearMotion
from redundancy.schemes import make_scheme

from helpers import read_config

SCENE = "panda_two_spheres_moving"


@pytest.fixture(scope="module")
def scene():
    return load(SCENE)


@pytest.fixture(scope="module")
def hidden(scene):
    """The defaults (H = 1 s, P = 0.1 s: 20 re-solves), the spheres seen one position a period."""
    return run_horizon(scene, reveal="positions", measure=False)


@pytest.mark.slow
def test_hidden_motion_keeps_every_pair_clear_and_the_hand_on_the_path(scene, hidden):
    h = hidden.horizon.figures
    assert (h["horizon_segments"], h["period_segments"], h["resolves"]) == (50, 5, 20)
    assert hidden.status().ok and h["resolves_converged"] == 20
    target = scene.settings.clearance_target
    assert hidden.min_clearance > (0.0 if target is None else target)
    assert hidden.trajectory.clearance.min() > 0.0  # every pair, every path point
    assert hidden.off_path_points() == [] and hidden.max_tracking_error <= hidden.path_tolerance
    # the clearance is measured against the true spheres, not the controller's extrapolation
    for k in (0, 37, 100):
        true = [scene.obstacles[p.obstacle_index].center_at(k * scene.path.dt) for p in scene.proximity.pairs]
        np.testing.assert_allclose(hidden.trajectory.center[k], true, atol=1e-15)


@pytest.mark.slow
def test_least_norm_on_the_same_scene_collides(scene, hidden):
    least_norm = make_scheme(scene, "least-norm").solve(scene)
    assert least_norm.min_clearance < 0.0 < hidden.min_clearance
    np.testing.assert_allclose(least_norm.trajectory.q[0], hidden.trajectory.q[0])


@pytest.mark.slow
def test_warm_re_solves_cost_at_most_five_rollouts(hidden):
    h = hidden.horizon.figures
    per = h["per_resolve"]
    assert per[0]["method"] == "newton"  # the first, cold: the scheme's own Newton
    assert all(p["method"] == "newton-broyden" for p in per[1:])  # warm: Broyden's updates, no fallback
    assert h["median_rollouts"] <= 5  # the solver's own counters (timing goes to BENCHMARKS)
    extending = [p["rollouts"] for p in per[1:] if p["t"] < 1.0 - 1e-9]  # the horizon's end moves
    # plain rollouts each (Broyden from the previous J): the cold solve's 5 mostly carry
    # sensitivities, each about 4 plain ones' cost on the Panda. Measured: 3, then 4 each, to
    # the re-solve's tol RESOLVE_TOL |lambda(t0)|
    assert len(extending) == 9 and max(extending) <= 5
    first_lambda0 = hidden.shooting.lambda0  # the run's report is its first (cold) re-solve's
    assert h["tol"] == pytest.approx(RESOLVE_TOL * np.linalg.norm(first_lambda0), rel=1e-12)
    assert hidden.summary()["rollouts"] == sum(p["rollouts"] for p in per)
    # once the horizon reaches the path's end, the shifted solution is the solution: one rollout
    tail = [p for p in per if p["t"] > 1.0 + 1e-9]
    assert tail and all(p["rollouts"] == 1 for p in tail)


@pytest.mark.slow
def test_the_re_solve_tolerance_changes_the_motion_by_nothing_that_matters(scene, hidden):
    """Against re-solves to the scene's own 1e-10: the played joints within 1e-6 rad, the
    clearance within 1e-6 m (measured: 4e-8 rad, 1e-8 m)."""
    strict = run_horizon(scene, reveal="positions", measure=False, tol=scene.settings.shooting.tol)
    assert strict.horizon.figures["tol"] == scene.settings.shooting.tol < hidden.horizon.figures["tol"]
    assert np.abs(strict.q - hidden.q).max() < 1e-6
    assert np.abs(strict.trajectory.clearance - hidden.trajectory.clearance).max() < 1e-6


def test_velocity_is_the_finite_difference_of_what_was_seen(scene):
    controller = Controller(scene)
    falling = scene.obstacles[0]
    first = controller.obstacles_seen(0.0, observed={"falling": falling.center_at(0.0)})
    assert first[0].motion is None  # one sighting: no velocity yet
    assert isinstance(first[1].motion, LinearMotion)  # not observed: the problem's own model
    later = controller.obstacles_seen(0.1, observed={"falling": falling.center_at(0.1)})
    np.testing.assert_allclose(later[0].motion.velocity, [0.0, 0.0, -0.2], atol=1e-12)
    np.testing.assert_allclose(later[0].center_at(0.5), falling.center_at(0.6), atol=1e-12)
    given = controller.obstacles_seen(
        0.2, observed={"falling": falling.center_at(0.2)}, velocities={"falling": [0.1, 0, 0]}
    )
    np.testing.assert_allclose(given[0].center_at(1.0), falling.center_at(0.2) + [0.1, 0, 0])


def test_sub_problem_is_the_slice_of_the_path_from_now(scene):
    settings = Controller(scene).settings
    sub = sub_problem(scene, start=80, end=100, q0=scene.q0, obstacles=scene.obstacles, settings=settings)
    np.testing.assert_array_equal(sub.path.targets, scene.path.targets[80:])
    assert sub.path.dt == scene.path.dt and sub.proximity.size == scene.proximity.size


@pytest.mark.parametrize(
    "horizon, period, field",
    [
        (0.0, None, "horizon"),
        (None, -1.0, "period"),
        (0.1, 0.5, "horizon"),
        (1.0, 0.001, "period"),
        (float("nan"), None, "horizon"),
    ],
)
def test_bad_horizon_or_period(scene, horizon, period, field):
    with pytest.raises(ConfigError) as error:
        horizon_segments(scene, horizon_s=horizon, period_s=period)
    assert error.value.field == field


def test_step_input_errors_name_the_argument(scene):
    controller = Controller(scene)
    with pytest.raises(ConfigError, match="not a path point"):
        controller.step(scene.q0, t=0.013)
    with pytest.raises(ConfigError, match="expected 7 joint values") as error:
        controller.step(scene.q0[:6], t=0.0)
    assert error.value.field == "q"
    with pytest.raises(ConfigError, match="unknown obstacle") as error:
        controller.step(scene.q0, t=0.0, observed={"ghost": [0, 0, 0]})
    assert error.value.field == "observed"


def test_cli_bad_values_are_one_line(tmp_path, capsys):
    code = main(["run", SCENE, "--horizon", "0.5", "--period", "1", "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith("error: --horizon:")
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_cli_reports_a_re_solve_that_did_not_converge(tmp_path, capsys):
    data = read_config(SCENE)
    data["scheme"]["shooting"]["max_iterations"] = 1  # the first, cold re-solve cannot converge
    config = tmp_path / "scene.yaml"
    config.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    code = main(
        ["run", str(config), "--horizon", "0.5", "--period", "0.5", "--out", str(out), "--no-figures", "--quiet"]
    )
    err = capsys.readouterr().err
    assert code == 3 and "re-solve at t = 0 s" in err
    summary = json.loads((out / "summary.json").read_text())
    h = summary["horizon"]
    assert summary["converged"] is False and h["not_converged_at_s"][0] == 0.0
    assert h["resolves"] == 4 and h["median_resolve_in_rollouts"] > 0
    lines = (out / "trajectory.csv").read_text().splitlines()
    assert len(lines) == 102 and "lambda_panda_link5#0_falling_x" in lines[0]
