"""Microseconds per distance query of a capsule link against obstacles from files, each mode in
one run: ``python benchmarks/obstacle_queries.py [--repeats N]``.

The meshes are made here with trimesh (an icosphere of 320 triangles, a torus of 2048, the
non-convex L of tests/test_obstacle_files.py), the point clouds drawn at random; each obstacle
is loaded as redundancy loads it (:func:`redundancy.obstacle`) and queried through
``pin.computeDistances`` with one capsule (radius 0.04 m, length 0.2 m) at 200 placements
around it: one query is all the pairs of the capsule with the obstacle's pieces. The figure is
the median over placements of the best of ``--repeats`` timings of 20 calls.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import trimesh

import redundancy


def l_prism() -> trimesh.Trimesh:
    outline = np.array([[0, 0], [0.3, 0], [0.3, 0.1], [0.1, 0.1], [0.1, 0.3], [0, 0.3]], dtype=float)
    vertices = np.vstack([np.c_[outline, np.zeros(6)], np.c_[outline, np.full(6, 0.1)]])
    fan = [[0, k, k + 1] for k in range(1, 5)]
    faces = [f[::-1] for f in fan] + [[i + 6 for i in f] for f in fan]
    faces += [f for k in range(6) for f in ([k, (k + 1) % 6, (k + 1) % 6 + 6], [k, (k + 1) % 6 + 6, k + 6])]
    mesh = trimesh.Trimesh(vertices, np.array(faces))
    mesh.fix_normals()
    return mesh.apply_translation(-mesh.bounds.mean(axis=0))


def obstacles(folder: Path) -> dict:
    trimesh.creation.icosphere(subdivisions=2, radius=0.1).export(folder / "ball.stl")
    trimesh.creation.torus(0.12, 0.04, major_sections=64, minor_sections=16).export(folder / "torus.stl")
    l_prism().export(folder / "l.obj")
    rng = np.random.default_rng(0)
    out = {
        "sphere (baseline: the call's own cost)": redundancy.obstacle("sphere", name="s", center=[0, 0, 0], radius=0.1)
    }
    for mode in ("convex", "decomposed", "raw"):
        for name in ("ball", "l", "torus"):
            if name == "ball" and mode == "decomposed":
                continue
            suffix = "obj" if name == "l" else "stl"
            out[f"{name} {mode}"] = redundancy.obstacle("mesh", name=name, file=folder / f"{name}.{suffix}", mode=mode)
    for count, resolution in ((400, 0.02), (5000, 0.01)):
        cloud = rng.uniform(-0.1, 0.1, (count, 3))
        out[f"{count} points / {resolution} m octree"] = redundancy.obstacle(
            "points", name="cloud", points=cloud, resolution=resolution
        )
    return out


def per_query_us(obstacle, placements, repeats: int) -> float:
    gm = pin.GeometryModel()
    link = gm.addGeometryObject(pin.GeometryObject("link", 0, 0, pin.SE3.Identity(), coal.Capsule(0.04, 0.2)))
    for k, piece in enumerate(obstacle.pieces):
        gid = gm.addGeometryObject(pin.GeometryObject(f"piece{k}", 0, 0, pin.SE3.Identity(), piece))
        gm.addCollisionPair(pin.CollisionPair(link, gid))
    gd = pin.GeometryData(gm)  # after every pair
    model = pin.Model()
    pin.updateGeometryPlacements(model, model.createData(), gm, gd)
    times = []
    for placement in placements:
        gd.oMg[link] = placement
        best = np.inf
        for _ in range(repeats):
            start = time.perf_counter()
            for _ in range(20):
                pin.computeDistances(gm, gd)
            best = min(best, (time.perf_counter() - start) / 20)
        times.append(best)
    return 1e6 * float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    rng = np.random.default_rng(1)
    placements = []
    for _ in range(200):  # 25-35 cm from the obstacles' centres, any orientation
        direction = rng.normal(size=3)
        placements.append(
            pin.SE3(pin.exp3(rng.normal(size=3)), direction / np.linalg.norm(direction) * rng.uniform(0.25, 0.35))
        )
    with tempfile.TemporaryDirectory() as folder:
        print("| obstacle | pieces | us per query |\n|---|---|---|")
        for name, obstacle in obstacles(Path(folder)).items():
            print(f"| {name} | {len(obstacle.pieces)} | {per_query_us(obstacle, placements, args.repeats):.2f} |")


if __name__ == "__main__":
    main()
