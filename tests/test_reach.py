"""Pairs out of reach (redundancy.model.reach): the bound holds against coal's distances at
random configurations, far obstacles leave the queries without changing any result, and
nothing is left out where the cost acts from any distance."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import yaml

import redundancy
from redundancy.errors import ConfigError
from redundancy.model.obstacles import LinearMotion, box, capsule, sphere
from redundancy.model.proximity import Proximity
from redundancy.model.reach import MARGIN_FRACTION, geometry_balls, obstacle_balls, out_of_reach, reach_margin
from redundancy.model.urdf import load_robot
from redundancy.schemes import make_scheme

from helpers import CONFIGS, state_of

ROBOTS = {
    "panda": dict(
        example_robot_data="panda_collision",
        end_effector="panda_hand_tcp",
        locked_joints=["panda_finger_joint1", "panda_finger_joint2"],
    ),
    "kinova": dict(urdf=str(CONFIGS.parent / "urdf" / "kinova_gen3_7dof.urdf"), end_effector="end_effector_link"),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", ROBOTS)
def test_every_pair_is_at_least_as_far_as_its_bound_at_random_configurations(name):
    """At 200 random configurations inside the limits, coal's clearance of every (link geometry,
    obstacle) pair is at least the distance between their balls, and the pairs the margin
    leaves out are farther than it every time."""
    robot = load_robot(task=["x", "y", "z"], **ROBOTS[name])
    rng = np.random.default_rng(3)
    obstacles = []
    for i in range(12):  # from inside the workspace to beyond it, three shapes
        direction = rng.normal(size=3)
        center = direction / np.linalg.norm(direction) * rng.uniform(0.3, 2.5)
        shape = i % 3
        obstacles.append(
            sphere(f"s{i}", center, 0.05)
            if shape == 0
            else box(f"b{i}", center, [0.1, 0.3, 0.05])
            if shape == 1
            else capsule(f"c{i}", center, 0.04, 0.3)
        )
    proximity = Proximity(robot, obstacles, self_pairs=())
    balls = geometry_balls(robot)
    margin = 0.2
    far = out_of_reach(robot, obstacles, proximity.links, margin)
    assert far and len(far) < len(proximity.links) * len(obstacles)  # some of each
    state = state_of(robot)
    low, high = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    low, high = np.maximum(low, -np.pi), np.minimum(high, np.pi)
    bounds = []
    for pair in proximity.pairs:
        geometries = [
            g
            for g, geom in enumerate(robot.collision_model.geometryObjects)
            if robot.model.frames[geom.parentFrame].name == pair.link
        ]
        gid = geometries[0 if pair.part is None else pair.part]
        bounds.append(
            min(
                np.linalg.norm(balls[gid][0] - c) - balls[gid][1] - r
                for c, r in obstacle_balls(obstacles[pair.obstacle_index])
            )
        )
    bounds = np.array(bounds)
    is_far = np.array([(p.link, p.obstacle) in far for p in proximity.pairs])
    closest = np.full(len(bounds), np.inf)
    for _ in range(200):
        clearance = proximity.compute(state.update(rng.uniform(low, high)), 0.0).clearance
        assert np.all(clearance >= bounds - 1e-9)
        closest = np.minimum(closest, clearance)
    assert np.all(closest[is_far] > margin)
    assert np.any(closest[~is_far] < margin + 0.3)  # the bound is not vacuous: near pairs come near


def _clutter(tmp_path, count: int, *, scheme: dict) -> redundancy.Problem:
    """panda_line_sphere with ``count - 1`` spheres 3-5 m from the base (the arm reaches 1.4 m)."""
    config = yaml.safe_load((CONFIGS / "panda_line_sphere.yaml").read_text())
    config["scheme"] = scheme
    rng = np.random.default_rng(5)
    for i in range(count - 1):
        direction = rng.normal(size=3)
        center = direction / np.linalg.norm(direction) * rng.uniform(3.0, 5.0)
        config["obstacles"].append({"name": f"far{i}", "shape": "sphere", "center": center.tolist(), "radius": 0.06})
    path = tmp_path / f"clutter_{count}.yaml"
    path.write_text(yaml.safe_dump(config))
    return redundancy.load(path)


@pytest.mark.slow
def test_far_obstacles_leave_the_queries_and_change_nothing(tmp_path):
    """99 spheres beyond reach: their pairs are left out (the proximity and the verdict's
    pairs are the one sphere's), summary.json counts them, and gradient projection's motion
    is bit-identical to the one-sphere scene's."""
    scheme = {"name": "gradient-projection", "clearance_target": 0.02}
    one, hundred = _clutter(tmp_path, 1, scheme=scheme), _clutter(tmp_path, 100, scheme=scheme)
    assert hundred.proximity.reach_margin == pytest.approx(MARGIN_FRACTION * hundred.reach)
    assert hundred.pair_labels == one.pair_labels
    assert hundred.checked().pair_labels == one.checked().pair_labels
    links = len(one.pair_labels)  # pairs per obstacle: one per link geometry
    assert len(hundred.proximity.out_of_reach) == 99 * links
    a, b = redundancy.solve(one), redundancy.solve(hundred)
    assert np.array_equal(a.q, b.q) and a.verdict.passed == b.verdict.passed
    assert b.summary()["pairs_out_of_reach"] == 99 * links and a.summary()["pairs_out_of_reach"] == 0


@pytest.mark.slow
def test_nothing_is_left_out_where_the_cost_acts_from_any_distance(tmp_path):
    """With Q given (the thesis' quadratic cost) every pair stays; a problem built without far
    pairs and then given the quadratic cost, or an influence distance past its margin, is
    refused, naming the setting."""
    quadratic = _clutter(tmp_path, 10, scheme={"name": "global-costate", "Q": [4, 4, 4]})
    assert quadratic.proximity.reach_margin is None and not quadratic.proximity.out_of_reach
    assert len(quadratic.proximity.obstacles) == 10
    bounded = _clutter(tmp_path, 10, scheme={"name": "global-costate", "clearance_target": 0.02})
    assert bounded.proximity.out_of_reach
    make_scheme(bounded)  # its own settings act within the margin
    for change, field in (
        (dict(Q=(4.0, 4.0, 4.0)), "scheme.cost"),
        (dict(cost="bounded", influence_distance=bounded.reach), "scheme"),
    ):
        changed = dataclasses.replace(bounded, settings=dataclasses.replace(bounded.settings, **change))
        with pytest.raises(ConfigError) as info:
            make_scheme(changed)
        assert info.value.field == field and "out of reach" in str(info.value)


def test_a_moving_obstacle_is_never_left_out():
    robot = load_robot(task=["x", "y", "z"], **ROBOTS["panda"])
    still = sphere("still", [4.0, 0.0, 0.5], 0.05)
    moving = sphere("moving", [4.0, 0.0, 0.5], 0.05, motion=LinearMotion(np.array([-1.0, 0.0, 0.0])))
    far = out_of_reach(robot, [still, moving], robot.collision_links, 0.5)
    assert {o for _, o in far} == {"still"}


def test_the_margin_follows_the_settings():
    settings = redundancy.SchemeSettings()
    assert reach_margin(settings, 2.0) == pytest.approx(MARGIN_FRACTION * 2.0)
    assert reach_margin(dataclasses.replace(settings, clearance_target=0.2), 2.0) == pytest.approx(2.4)
    assert reach_margin(dataclasses.replace(settings, influence_distance=0.5), 2.0) == pytest.approx(2.0)
    assert reach_margin(dataclasses.replace(settings, Q=(1.0,)), 2.0) is None
    assert reach_margin(dataclasses.replace(settings, Q=(1.0,), cost="bounded"), 2.0) == pytest.approx(1.0)


def test_a_chain_with_a_planar_joint_is_unbounded(tmp_path):
    """A planar joint translates without bound: the links after it keep every pair; a prismatic
    joint adds its largest travel to the ball's radius."""
    urdf = tmp_path / "planar_base.urdf"
    link = (
        '<link name="{0}"><collision><geometry><sphere radius="0.05"/></geometry></collision>'
        '<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>'
    )
    urdf.write_text(f"""<robot name="r"><link name="world"/>{link.format("slider")}{link.format("base")}
{link.format("arm")}{link.format("tip")}
<joint name="slide" type="prismatic"><parent link="world"/><child link="slider"/><axis xyz="1 0 0"/>
  <limit lower="-0.5" upper="2.0" effort="1" velocity="1"/></joint>
<joint name="floor" type="planar"><parent link="slider"/><child link="base"/><axis xyz="0 0 1"/></joint>
<joint name="turn" type="revolute"><parent link="base"/><child link="arm"/><origin xyz="0 0 0.3"/>
  <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
<joint name="tip_joint" type="fixed"><parent link="arm"/><child link="tip"/><origin xyz="0.4 0 0"/></joint></robot>""")
    robot = load_robot(urdf=str(urdf), end_effector="tip", task=["x", "y"])
    model, planar = robot.model, robot.model.getJointId("floor")
    low, high = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    q = model.idx_qs[planar]
    low[q : q + 4], high[q : q + 4] = -1.0, 1.0  # finite limits do not bound a planar joint's reach here
    model.lowerPositionLimit, model.upperPositionLimit = low, high
    balls = geometry_balls(robot)
    by_link = {
        robot.model.frames[g.parentFrame].name: balls[i] for i, g in enumerate(robot.collision_model.geometryObjects)
    }
    assert by_link["slider"][1] == pytest.approx(2.0 + 0.05)  # the travel and the sphere
    assert by_link["base"][1] == np.inf and by_link["arm"][1] == np.inf
    far = out_of_reach(robot, [sphere("ball", [50.0, 0.0, 0.0], 0.1)], robot.collision_links, 0.5)
    assert {link for link, _ in far} == {"slider"}
