"""Clutter problem sets (redundancy.harness.clutter): 3-8 obstacles of mixed shapes on line,
polyline and arc paths, two or more hit by least norm, and a witness that passes the verdict;
every claim checked here through the library and coal, not through the generator's numbers."""

from __future__ import annotations

import json
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
import yaml

import redundancy
from redundancy.cli import main
from redundancy.harness.clutter import HIT_COUNT, OBSTACLE_COUNT, _lowest
from redundancy.model.obstacle_files import geometry_points, mesh_obstacle
from redundancy.model.obstacles import make_obstacle
from redundancy.solver.checks import check_motion

from helpers import witness_clearance

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / "configs" / "problems"
CLUTTER_SETS = sorted(p.name for p in SHIPPED.iterdir() if p.is_dir() and "clutter" in p.name)


def cli(*argv) -> int:
    return main([str(a) for a in argv])


def _obstacle_clearance(problem, qs: np.ndarray, obstacle) -> float:
    """Smallest clearance over the motion between every link with geometry and ``obstacle``
    (each of its pieces), by coal at the default request: the generator's rules measured anew."""
    placement = obstacle.placement()
    tf_o = coal.Transform3s(placement.rotation, placement.translation)
    return witness_clearance(problem, qs, [(piece, tf_o) for piece in obstacle.pieces])


def _check_clutter_set(folder: Path) -> dict[str, int]:
    """Every problem of a clutter set as its rules say; the count of each path kind and shape."""
    index = json.loads((folder / "index.json").read_text())
    assert index["scene"] == "clutter" and index["robot"] in ("panda", "kinova")
    seen: dict[str, int] = {}
    for entry in index["problems"]:
        path = folder / entry["file"]
        raw = yaml.safe_load(path.read_text())
        meta = raw["meta"]
        assert meta == entry["meta"] and meta["scene"] == "clutter"
        target = meta["clearance_target"]
        assert raw["path"]["type"] == meta["path"] in ("line", "polyline", "arc")
        obstacles = raw["obstacles"]
        assert OBSTACLE_COUNT[0] <= len(obstacles) == meta["obstacles"] <= OBSTACLE_COUNT[1]
        for o in obstacles:
            seen[o["shape"]] = seen.get(o["shape"], 0) + 1
            if o["shape"] == "mesh":
                assert (folder / o["file"]).is_file()
        seen[meta["path"]] = seen.get(meta["path"], 0) + 1
        problem = redundancy.load(path, scheme="least-norm")
        ln = redundancy.solve(problem)
        by_obstacle = {name: float(c.min()) for name, c in ln.clearance_by_obstacle().items()}
        hits = [name for name, c in by_obstacle.items() if c < 0]
        assert HIT_COUNT[0] <= len(hits) == meta["obstacles_hit"]
        for name in hits:  # least norm collides by 1-4 cm with each hit
            assert -0.04 - 1e-9 <= by_obstacle[name] <= -0.01 + 1e-9
        assert [round(by_obstacle[o["name"]], 6) for o in obstacles] == pytest.approx(
            meta["least_norm_clearances"], abs=1.01e-6
        )
        qs = np.load(folder / meta["witness"])
        assert np.array_equal(qs[0], raw["robot"]["q0"])
        verdict = check_motion(problem, qs, clearance_target=target)
        assert verdict.passed, [c.name for c in verdict.failed()]  # tracking, limits, speed, ..., clearance
        for obstacle in problem.obstacles:
            w = _obstacle_clearance(problem, qs, obstacle)
            assert w >= target - 1e-9
            assert _obstacle_clearance(problem, qs[:1], obstacle) >= 0.03  # the start is clear
            assert _lowest(obstacle) >= -1e-9  # above the base plane
        hand = problem.path.targets[:, :3]
        for obstacle in problem.obstacles:
            placement = obstacle.placement()
            tf_o = coal.Transform3s(placement.rotation, placement.translation)
            near = min(
                coal.distance(
                    coal.Sphere(1e-9),
                    coal.Transform3s(np.eye(3), x),
                    piece,
                    tf_o,
                    coal.DistanceRequest(),
                    coal.DistanceResult(),
                )
                for x in hand
                for piece in obstacle.pieces
            )
            assert near >= 0.10 - 1e-6  # the hand's path stays 10 cm from every obstacle
    return seen


@pytest.mark.slow
@pytest.mark.parametrize("name", CLUTTER_SETS)
def test_shipped_clutter_sets_are_feasible_by_construction(name):
    _check_clutter_set(SHIPPED / name)


def test_shipped_clutter_sets_mix_shapes_and_paths():
    assert {"panda_clutter_position", "panda_clutter_pose", "kinova_clutter_position"} <= set(CLUTTER_SETS)
    shapes, kinds = set(), set()
    for name in CLUTTER_SETS:
        for entry in json.loads((SHIPPED / name / "index.json").read_text())["problems"]:
            raw = yaml.safe_load((SHIPPED / name / entry["file"]).read_text())
            shapes |= {o["shape"] for o in raw["obstacles"]}
            kinds.add(raw["path"]["type"])
    assert shapes == {"sphere", "box", "capsule", "mesh"}
    assert kinds == {"line", "polyline", "arc"}


@pytest.mark.slow
def test_shipped_clutter_problem_is_what_its_command_writes(tmp_path):
    # configs/problems/README.md: --scene clutter --robot panda --count 3 --seed 61; problem i does
    # not depend on --count, so the first is regenerated here
    assert (
        cli(
            "problems",
            "generate",
            "--scene",
            "clutter",
            "--robot",
            "panda",
            "--count",
            1,
            "--seed",
            61,
            "--out",
            tmp_path,
            "--quiet",
        )
        == 0
    )
    shipped = SHIPPED / "panda_clutter_position"
    written = sorted(p.name for p in tmp_path.iterdir() if p.name != "index.json")
    assert written == sorted(p.name for p in shipped.iterdir() if p.name.startswith("panda_clutter_position_000"))
    for name in written:
        if name.endswith(".npy"):  # the same motion to rounding (numpy builds differ in the last bit)
            np.testing.assert_allclose(np.load(tmp_path / name), np.load(shipped / name), rtol=0, atol=1e-12)
        else:
            assert (tmp_path / name).read_bytes() == (shipped / name).read_bytes(), name


def test_clutter_on_the_planar_arm_is_a_one_line_error(tmp_path, capsys):
    assert (
        cli(
            "problems",
            "generate",
            "--scene",
            "clutter",
            "--robot",
            "planar",
            "--count",
            1,
            "--seed",
            0,
            "--out",
            tmp_path,
        )
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "--scene:" in err and "\n" not in err


@pytest.mark.parametrize("shape", ["sphere", "box", "capsule", "mesh"])
def test_lowest_point_against_the_shapes_points(shape, tmp_path):
    rng = np.random.default_rng(3)
    rotation = pin.rpy.rpyToMatrix(*rng.uniform(-np.pi, np.pi, 3))
    center = np.array([0.1, -0.2, 0.5])
    if shape == "mesh":
        obj = tmp_path / "m.obj"
        v = rng.normal(size=(12, 3)) * 0.05
        from scipy.spatial import ConvexHull

        faces = ConvexHull(v).simplices
        obj.write_text(
            "".join(f"v {x} {y} {z}\n" for x, y, z in v) + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces)
        )
        obstacle = mesh_obstacle("m", file=obj, center=center, rotation=rotation)
        brute = float((geometry_points(obstacle.geometry) @ rotation.T + center)[:, 2].min())
    else:
        obstacle = make_obstacle(
            shape, "o", center, rotation=rotation, radius=0.04, length=0.1, size=[0.05, 0.08, 0.11]
        )
        # the surface sampled densely: points on the shape's boundary by coal's support of many directions
        dirs = rng.normal(size=(2000, 3))
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        tf = coal.Transform3s(rotation, center)
        probe = coal.Sphere(1e-9)
        lowest = np.inf
        for d in dirs[:2000]:  # from far points all around: the nearest points are on the surface
            x = center + 1.0 * d
            result = coal.DistanceResult()
            coal.distance(obstacle.geometry, tf, probe, coal.Transform3s(np.eye(3), x), coal.DistanceRequest(), result)
            lowest = min(lowest, float(result.getNearestPoint1()[2]))
        brute = lowest
    assert _lowest(obstacle) <= brute + 1e-9  # never above a point of the shape
    assert _lowest(obstacle) == pytest.approx(brute, abs=2e-3)  # and as low as the sampled surface goes
