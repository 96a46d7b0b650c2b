"""Beyond the thesis' solver: exact tracking, clearance targets, several costates, joint limits,
a bounded cost and a terminal cost, each on planar scenes through the config pipeline."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import redundancy
from redundancy.cli import main

from helpers import planar_config, planar_problem, read_config

THESIS = ["thesis_horizontal", "thesis_vertical", "thesis_diagonal"]


@pytest.mark.slow
@pytest.mark.parametrize("config", THESIS)
def test_exact_integrator_keeps_the_tip_on_the_path_and_the_link_clear(config, tmp_path, scene_file, capsys):
    """integrator: exact on the thesis paths. With the thesis' own weights exact integration
    enters the zone slightly (its avoidance leans on its lagging integrator), so the run asks for
    clearance >= 0.05 and the continuation raises Q by the factor it needs; summary.json reports
    the tracking error and the clearance."""
    data = read_config(config)
    data["scheme"].update(integrator="exact", clearance_target=0.05)
    data["scheme"]["shooting"] = {"method": "newton"}
    out = tmp_path / "out"
    assert main(["run", str(scene_file(data)), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    rows = list(csv.DictReader((out / "trajectory.csv").open()))
    reach = 18.0
    assert summary["max_tracking_error"] <= 1e-9 * reach
    assert summary["max_tracking_error_relative"] <= 1e-9
    assert max(float(r["tracking_error"]) for r in rows) <= 1e-9 * reach
    assert min(float(r["clearance_ball"]) for r in rows) > 0
    assert summary["clearance_target_met"] is True and summary["min_clearance"] >= 0.05
    assert 1.0 <= summary["weight_scale"] <= 1.5
    print(
        f"{config}: weight scale {summary['weight_scale']:.3f}, min clearance "
        f"{summary['min_clearance']:.4f}, tracking {summary['max_tracking_error']:.1e}"
    )


# Planar cases where the thesis' weights (Q = 650) leave the link inside the zone: other start
# angles, obstacle places and path directions, each starting clear of the obstacle.
TARGET_CASES = {
    "thesis start, exact integration": dict(),
    "vertical path, higher ball": dict(q0_deg=(35, 320, 90), center=(6.0, 6.0, 0.0), step=(0.0, 0.5, 0.0), segments=8),
    "diagonal path, ball to the right": dict(center=(7.0, 5.0, 0.0), step=(-0.4, 0.2, 0.0), segments=16),
    "other start, diagonal up-left": dict(
        q0_deg=(30, 330, 60), center=(6.5, 4.5, 0.0), step=(-0.3, 0.3, 0.0), segments=14
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(TARGET_CASES))
def test_clearance_target_is_reached_or_reported_unreachable(case, tmp_path, scene_file):
    data = planar_config(
        **TARGET_CASES[case], scheme={"clearance_target": 0.1, "growth": 2.0, "max_weight_scale": 64.0}
    )
    ln = redundancy.solve(planar_problem(**TARGET_CASES[case]), scheme="least-norm")
    base = redundancy.solve(planar_problem(**TARGET_CASES[case]))
    assert ln.min_clearance < 0 and base.min_clearance < 0.1  # the thesis' weights fall short
    out = tmp_path / "out"
    code = main(["run", str(scene_file(data)), "--out", str(out), "--quiet"])
    summary = json.loads((out / "summary.json").read_text())
    clearance = min(float(r["min_clearance"]) for r in csv.DictReader((out / "trajectory.csv").open()))
    assert summary["min_clearance"] == pytest.approx(clearance)  # what it claims is what it wrote
    if summary["clearance_target_met"]:
        assert code == 0 and clearance >= 0.1
    else:  # short of the target: exit 4, or 7 where its best still touches the ball
        assert code == (4 if clearance > 0 else 7) and clearance < 0.1
        assert summary["weight_scale_tried"] >= summary["weight_scale"]
    scales = [h["weight_scale"] for h in summary["continuation"]]
    assert scales[0] == 1.0 and max(scales) <= 64.0
    print(
        f"{case}: met={summary['clearance_target_met']}, scale {summary['weight_scale']:.3g}, "
        f"min clearance {clearance:.3f} (least-norm {ln.min_clearance:.3f}, Q=650 {base.min_clearance:.3f})"
    )


@pytest.mark.slow
def test_an_unreachable_target_exits_4_and_says_so(tmp_path, scene_file, capsys):
    data = planar_config(scheme={"clearance_target": 5.0, "growth": 2.0, "max_weight_scale": 4.0})
    out = tmp_path / "out"
    code = main(["run", str(scene_file(data)), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 4
    assert "clearance target 5 not reached" in err and len(err.strip().splitlines()) == 1
    assert "`--scheme dp` says whether the target is reachable" in err  # one redundant DOF: the oracle applies
    summary = json.loads((out / "summary.json").read_text())
    assert summary["clearance_target_met"] is False and summary["min_clearance"] < 5.0
    assert summary["weight_scale_tried"] == 4.0


def test_two_obstacles_and_two_collidable_links():
    """A post at (4, 4), below the ball, that least-norm's link 2 also sweeps through."""
    obstacles = [
        {"name": "ball", "shape": "sphere", "center": [6.0, 5.5, 0.0], "radius": 1.5},
        {"name": "post", "shape": "sphere", "center": [4.0, 4.0, 0.0], "radius": 0.5},
    ]
    problem = planar_problem(obstacles=obstacles, links=("link2", "link3"), scheme={"Q": [300, 300]})
    ln = redundancy.solve(problem, scheme="least-norm")
    result = redundancy.solve(problem)
    assert result.converged and result.shooting.terminal_costate_norm < 1e-10
    assert result.trajectory.costate.shape[1] == 8  # 2 links x 2 obstacles x (x, y)
    by_obstacle = result.clearance_by_obstacle()
    assert min(ln.clearance_by_obstacle()["ball"]) < 0 and min(ln.clearance_by_obstacle()["post"]) < 0
    assert by_obstacle["ball"].min() > 0 and by_obstacle["post"].min() > 0
    assert result.max_tracking_error <= 1e-9 * problem.reach


@pytest.mark.slow
@pytest.mark.parametrize("scheme", ["least-norm", "global-costate"])
def test_joint_limits_are_held_in_the_null_space(scheme):
    """The horizontal path drives joint 3 from 68 to 134 degrees; its upper limit is set to
    1.9 rad (109 degrees). Without the guard the violation is reported; with it the joint stays
    within limit - margin and the tip still follows the path exactly."""
    settings = {"clearance_target": 0.05} if scheme == "global-costate" else {}
    free = redundancy.solve(planar_problem(limits={"joint3": [0.5, 1.9]}, scheme=settings), scheme=scheme)
    guarded = redundancy.solve(
        planar_problem(
            limits={"joint3": [0.5, 1.9]},
            scheme=settings,
            motion_limits={"margin": 0.01, "speed": False, "max_joint_step_deg": False},
        ),
        scheme=scheme,
    )
    if scheme == "least-norm":
        assert free.summary()["joint_limit_violation"] > 0.3
    assert guarded.summary()["joint_limit_violation"] == 0.0
    # the limit was reached and held (the projection onto the path moves it by < 1e-3 rad)
    assert 1.9 - 0.01 - 1e-3 <= guarded.trajectory.q[:, 2].max() <= 1.9
    assert guarded.max_tracking_error <= 1e-9 * 18.0


def test_bounded_cost_leaves_far_links_alone():
    """With the obstacle beyond the influence distance all along, the bounded cost's costate is
    zero and the motion is the least-norm one; the thesis' cost still pushes."""
    far = dict(center=(-8.0, 12.0, 0.0))
    ln = redundancy.solve(planar_problem(**far), scheme="least-norm")
    assert ln.min_clearance > 1.0
    bounded = redundancy.solve(planar_problem(**far, scheme={"cost": "bounded", "influence_distance": 1.0}))
    thesis = redundancy.solve(planar_problem(**far))
    assert bounded.converged and np.abs(bounded.trajectory.costate).max() == 0.0
    np.testing.assert_allclose(bounded.trajectory.q, ln.trajectory.q, atol=1e-12)
    assert np.abs(thesis.trajectory.q - ln.trajectory.q).max() > 0.1


def test_a_terminal_cost_helps_where_the_obstacle_is_met_late():
    """The ball sits where least-norm meets it only in the last fifth of the path (from point 17
    of 19). With lambda(t1) = 0 the push dies at the end and the link ends inside the zone; the
    terminal cost of eq. (A.3-20), lambda(t1) = -w dl/dx_k, keeps pushing and it ends clear."""
    late = dict(center=(5.0, 5.8, 0.0))
    ln = redundancy.solve(planar_problem(**late), scheme="least-norm")
    inside = np.flatnonzero(ln.trajectory.clearance[:, 0] < 0)
    assert inside.size and inside[0] >= 0.8 * 19
    settings = {"cost": "bounded", "influence_distance": 0.5, "Q": [20000, 20000]}
    plain = redundancy.solve(planar_problem(**late, scheme=settings))
    terminal = redundancy.solve(planar_problem(**late, scheme={**settings, "terminal_weight": 0.002}))
    assert plain.converged and terminal.converged
    assert plain.min_clearance < 0 < terminal.min_clearance
    assert terminal.summary()["terminal_residual_norm"] < 1e-10
    assert terminal.summary()["terminal_costate_norm"] > 1.0  # lambda(t1) is not zero any more
