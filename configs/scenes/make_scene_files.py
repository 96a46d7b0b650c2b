"""Make the data files of the real-style scenes in configs/ (run from anywhere; it writes
beside itself):

- ``shelf.obj``: a shelf (two sides, a bottom, a middle board, a top and a back) as one
  watertight triangle mesh, the union of its boards (trimesh's boolean union with manifold3d, a
  package this script needs and the library does not). Its origin is the middle of its bottom
  front edge, x into the shelf, z up (m). Non-convex: its convex hull fills the compartments
  (configs/panda_table_shelf.yaml loads it with ``mode: decomposed``; the decomposition is
  cached beside it as ``shelf.obj.coacd.npz``, made by loading that scene);
- ``bin_cell.urdf``: a work cell of fixed links (a table, its top at z = 0, and on it a bin of a
  floor and four walls 0.28 m tall, as boxes) for configs/kinova_bin.yaml's ``world:``;
- ``post.npy``: 2000 points sampled on the surface of a cylinder (a post, radius 5 cm, 0.8 m
  tall, its origin at the centre of its base) for configs/panda_point_cloud.yaml.

The files are committed; run this again only to change them (then load the shelf's scene once so
that its decomposition is cached again, and commit both).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

HERE = Path(__file__).resolve().parent

# --- the shelf (m) -----------------------------------------------------------------------------
SHELF_WIDTH, SHELF_DEPTH, SHELF_HEIGHT = 0.8, 0.35, 0.76  # outer: along y, x, z
BOARD = 0.02  # thickness of every board
MIDDLE_BOARD_Z = 0.30  # its bottom face, above the shelf's bottom


def board(low, high) -> trimesh.Trimesh:
    """A box from corner ``low`` to corner ``high``."""
    low, high = np.asarray(low, float), np.asarray(high, float)
    center = trimesh.transformations.translation_matrix(0.5 * (low + high))
    return trimesh.creation.box(extents=high - low, transform=center)


def shelf() -> trimesh.Trimesh:
    w, d, h, t = 0.5 * SHELF_WIDTH, SHELF_DEPTH, SHELF_HEIGHT, BOARD
    parts = [board([0, -w, 0], [d, -w + t, h]), board([0, w - t, 0], [d, w, h]),  # sides
             board([0, -w, 0], [d, w, t]), board([0, -w, h - t], [d, w, h]),  # bottom, top
             board([0, -w, MIDDLE_BOARD_Z], [d, w, MIDDLE_BOARD_Z + t]),  # the middle board
             board([d - t, -w, 0], [d, w, h])]  # the back
    mesh = trimesh.boolean.union(parts, engine="manifold")
    mesh.merge_vertices()
    assert mesh.is_watertight and mesh.is_volume
    return mesh


# --- the bin cell (m) ----------------------------------------------------------------------------
TABLE = {"center": (0.55, 0.0, -0.02), "size": (0.7, 1.0, 0.04)}  # its top at z = 0
BIN_CENTER = (0.5, 0.0)  # x, y of the bin's centre, on the table
BIN_OUTER = (0.36, 0.46, 0.28)  # along x, y, z
WALL = 0.015


def bin_cell_urdf() -> str:
    cx, cy = BIN_CENTER
    lx, ly, lz = BIN_OUTER
    t = WALL
    boxes = {"table": (TABLE["center"], TABLE["size"]),
             "bin_floor": ((cx, cy, 0.5 * t), (lx, ly, t)),
             "bin_wall_near": ((cx - 0.5 * (lx - t), cy, 0.5 * lz), (t, ly, lz)),  # the robot's side
             "bin_wall_far": ((cx + 0.5 * (lx - t), cy, 0.5 * lz), (t, ly, lz)),
             "bin_wall_left": ((cx, cy + 0.5 * (ly - t), 0.5 * lz), (lx - 2 * t, t, lz)),
             "bin_wall_right": ((cx, cy - 0.5 * (ly - t), 0.5 * lz), (lx - 2 * t, t, lz))}

    def xyz(v):
        return " ".join(f"{float(x):.4f}".rstrip("0").rstrip(".") if x else "0" for x in v)

    lines = ['<?xml version="1.0"?>',
             "<!-- A work cell for configs/kinova_bin.yaml, made by configs/scenes/make_scene_files.py: a",
             "     table (its top at z = 0, the robot's base on it) and a bin of a floor and four walls on",
             "     it, every link fixed to the world (m). -->",
             '<robot name="bin_cell">', '  <link name="world"/>']
    for name, (center, size) in boxes.items():
        lines += [f'  <link name="{name}"><collision><origin xyz="{xyz(center)}"/>'
                  f'<geometry><box size="{xyz(size)}"/></geometry></collision>'
                  f'<visual><origin xyz="{xyz(center)}"/><geometry><box size="{xyz(size)}"/></geometry></visual></link>',
                  f'  <joint name="{name}_joint" type="fixed"><parent link="world"/><child link="{name}"/></joint>']
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


# --- the post (m) ------------------------------------------------------------------------------
POST_RADIUS, POST_HEIGHT, POST_POINTS = 0.05, 0.8, 2000


def post_points(seed: int = 0) -> np.ndarray:
    """Points uniform on the cylinder's surface (side and both caps, by area), float32 (N, 3)."""
    rng = np.random.default_rng(seed)
    r, h = POST_RADIUS, POST_HEIGHT
    side, cap = 2 * np.pi * r * h, np.pi * r * r
    kinds = rng.choice(3, size=POST_POINTS, p=np.array([side, cap, cap]) / (side + 2 * cap))
    angle = rng.uniform(0, 2 * np.pi, POST_POINTS)
    radius = np.where(kinds == 0, r, r * np.sqrt(rng.uniform(0, 1, POST_POINTS)))
    z = np.where(kinds == 0, rng.uniform(0, h, POST_POINTS), np.where(kinds == 1, 0.0, h))
    return np.c_[radius * np.cos(angle), radius * np.sin(angle), z].astype(np.float32)


def main() -> None:
    shelf().export(HERE / "shelf.obj")
    (HERE / "bin_cell.urdf").write_text(bin_cell_urdf())
    np.save(HERE / "post.npy", post_points())
    for name in ("shelf.obj", "bin_cell.urdf", "post.npy"):
        print(f"{name}: {(HERE / name).stat().st_size} bytes")


if __name__ == "__main__":
    main()
