"""Every scene in configs/ runs, and its claim holds: who collides and who does not, tracking
error, convergence. The clearance of a global-costate run is also checked over *all* links with
collision geometry, not only the collidable ones the costate sees."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import redundancy
from redundancy.cli import main
from redundancy.io.build import builtin_configs
from redundancy.model.proximity import Proximity

from helpers import state_of

THESIS = {"thesis_horizontal", "thesis_vertical", "thesis_diagonal"}  # claims: test_thesis_tables
SCENES = ["panda_line_sphere", "panda_two_spheres_moving", "kinova_shelf", "planar_3r_two_obstacles"]
#: scenes whose obstacles come from files (configs/scenes/): claims in tests/test_real_scenes.py
FILE_SCENES = {"panda_table_shelf", "kinova_bin", "panda_point_cloud"}


def test_every_config_has_a_claim_tested_here_or_in_the_thesis_tables():
    assert set(builtin_configs()) == THESIS | set(SCENES) | FILE_SCENES


def clearance_all_links(problem, trajectory) -> dict[str, float]:
    """Min clearance per obstacle along a trajectory, over every link with geometry."""
    prox = Proximity(problem.robot, problem.obstacles, self_pairs=())
    worst = {o.name: np.inf for o in problem.obstacles}
    for t, q in zip(trajectory.times, trajectory.q):
        state_of(problem.robot).update(q)
        snap = prox.compute(state_of(prox.robot), t)
        for pair, c in zip(prox.pairs, snap.clearance):
            worst[pair.obstacle] = min(worst[pair.obstacle], float(c))
    return worst


@pytest.fixture(scope="module")
def solved():
    cache = {}

    def get(name, scheme=None):
        key = (name, scheme)
        if key not in cache:
            problem = redundancy.load(name)
            cache[key] = (problem, redundancy.solve(problem, scheme=scheme))
        return cache[key]

    return get


@pytest.mark.slow
def test_panda_line_sphere_summary_json_least_norm_collides_global_costate_clears(tmp_path, capsys):
    """The issue's headline: summary.json shows least-norm min clearance < 0 and global costate
    > 0, tracking error < 1e-4 m, converged."""
    out = {}
    for scheme, code in (("least-norm", 7), ("global-costate", 0)):  # 7: least norm's collision
        folder = tmp_path / scheme
        assert main(["run", "panda_line_sphere", "--scheme", scheme, "--out", str(folder), "--quiet"]) == code
        out[scheme] = json.loads((folder / "summary.json").read_text())
    capsys.readouterr()
    ln, gc = out["least-norm"], out["global-costate"]
    print(
        f"panda_line_sphere: least-norm {ln['min_clearance']:.4f} m, global-costate "
        f"{gc['min_clearance']:.4f} m, tracking {gc['max_tracking_error']:.2e} m, "
        f"{gc['iterations']} Newton iterations, {gc['wall_time_s']:.2f} s"
    )
    assert ln["min_clearance"] < -0.05
    assert gc["converged"] and gc["terminal_costate_norm"] <= 1e-10 and gc["iterations"] <= 8
    assert gc["min_clearance"] > 0.02
    assert gc["max_tracking_error"] < 1e-4
    assert gc["collision_geometry"] == {"capsule": 13}
    assert gc["max_orientation_error"] is None


@pytest.mark.slow
def test_panda_line_sphere_global_costate_clears_every_link(solved):
    problem, result = solved("panda_line_sphere")
    assert min(clearance_all_links(problem, result.trajectory).values()) > 0.02


@pytest.mark.slow
def test_panda_two_moving_spheres(solved):
    """Least norm runs into both moving spheres; the global costate scheme clears both with
    every link, tracking the line."""
    problem, ln = solved("panda_two_spheres_moving", "least-norm")
    _, gc = solved("panda_two_spheres_moving")
    assert all(o.moving for o in problem.obstacles)
    ln_by = {k: v.min() for k, v in ln.clearance_by_obstacle().items()}
    assert ln_by["falling"] < 0 and ln_by["rising"] < -0.03
    assert gc.converged and gc.shooting.iterations <= 8
    by_obstacle = clearance_all_links(problem, gc.trajectory)
    assert min(by_obstacle.values()) > 0.03, by_obstacle
    assert gc.max_tracking_error < 1e-4
    # the recorded centres are c(t): the spheres moved 0.4 m in 2 s
    centers = gc.trajectory.center[:, problem.pair_labels.index("panda_link5#0-falling")]
    np.testing.assert_allclose(centers[-1] - centers[0], [0, 0, -0.4], atol=1e-12)


@pytest.mark.slow
def test_kinova_shelf(solved):
    """7 DOF, boxes: least norm hits the post, not the boards; the global costate with the
    bounded cost converges, tracks the line and clears the post and the boards with every link
    (with the thesis cost it does not clear the post: the boards' far centres dominate)."""
    problem, ln = solved("kinova_shelf", "least-norm")
    _, gc = solved("kinova_shelf")
    assert problem.robot.nv == 7 and problem.robot.collision_geometry_kinds() == {"capsule": 8}
    ln_by = {k: v.min() for k, v in ln.clearance_by_obstacle().items()}  # every link's
    assert ln_by["post"] < -0.02 and ln_by["lower_board"] > 0.05 and ln_by["upper_board"] > 0.05
    assert gc.converged and gc.shooting.iterations <= 8
    assert gc.max_tracking_error < 1e-4
    gc_by = {k: v.min() for k, v in gc.clearance_by_obstacle().items()}  # every link's
    assert gc_by["lower_board"] > 0.05 and gc_by["upper_board"] > 0.05 and gc_by["post"] > 0.005
    assert min(clearance_all_links(problem, gc.trajectory).values()) > 0
    thesis_cost = dataclasses.replace(problem.settings, cost="quadratic", Q=(4.0, 4.0, 4.0))
    thesis = redundancy.solve(dataclasses.replace(problem, settings=thesis_cost))
    assert thesis.converged and thesis.clearance_by_obstacle()["post"].min() < 0


def test_planar_3r_two_obstacles(solved):
    """Least norm hits the ball and the block with link 2; the global scheme, with a costate
    block per (link, obstacle) pair, clears both with the tip exactly on the path."""
    problem, ln = solved("planar_3r_two_obstacles", "least-norm")
    _, gc = solved("planar_3r_two_obstacles")
    assert problem.proximity.size == 4 and gc.shooting.lambda0.size == 8
    assert ln.clearance_by_obstacle()["ball"].min() < -1.0
    assert ln.clearance_by_obstacle()["block"].min() < -0.1
    assert gc.converged and gc.shooting.iterations <= 6
    assert all(v.min() > 0.2 for v in gc.clearance_by_obstacle().values())
    assert gc.max_tracking_error <= 1e-9 * problem.reach
