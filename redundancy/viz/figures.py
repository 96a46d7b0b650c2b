"""Matplotlib figures of results: the arm along the path, three views of a 3D arm at its closest
approach, clearance per obstacle, joint angles, the costate and the shooting residual per iteration.

Every figure takes one result or several: ``arm_figure`` puts several side by side, the others
overlay them in one axes with a label per result (scheme, shooting method, scene when they
differ), so ``run`` and ``compare`` (and the notebooks) share them. Each ``draw_*`` draws into a
given axes; each ``*_figure`` writes a PNG and returns its path. Sizes and resolution are kept
small: ``run`` writes these on every call.

No pyplot: figures are :class:`matplotlib.figure.Figure` objects drawn with the Agg canvas, so
writing them touches no global state and leaves a notebook's inline backend alone; with
``path=None`` a ``*_figure`` only returns the figure (a notebook shows it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from ..kinematics.state import KinematicState
from ..model.obstacle_files import geometry_points
from ..model.obstacles import FILE_SHAPES
from . import views

__all__ = [
    "arm_figure",
    "views_figure",
    "clearance_figure",
    "min_clearance_figure",
    "joints_figure",
    "costate_figure",
    "residual_figure",
    "run_figures",
    "draw_arm",
    "draw_clearance",
    "draw_min_clearance",
    "draw_joints",
    "draw_costate",
    "draw_residual",
    "result_label",
    "DPI",
]

#: at most this many configurations of the arm in one panel (the thesis draws every path point)
MAX_ARMS = 60
#: resolution of every PNG written (dots per inch); figures are 6.5 in wide or less per panel
DPI = 100
_LINESTYLES = ("-", "--", ":", "-.")


def _as_list(results) -> list:
    return list(results) if isinstance(results, Sequence) else [results]


def result_label(result, *, with_scene: bool = False) -> str:
    """``scheme`` or ``scheme (shooting method)``, prefixed by the scene if asked."""
    label = result.scheme_name + (f" ({result.shooting.method})" if result.shooting is not None else "")
    return f"{result.problem.name}: {label}" if with_scene else label


def _labels(results: list) -> list[str]:
    with_scene = len({r.problem.name for r in results}) > 1
    return [result_label(r, with_scene=with_scene) for r in results]


def _figure(width: float, height: float) -> Figure:
    return Figure(figsize=(width, height), dpi=DPI)


def _save(fig: Figure, path: Path | None) -> Figure:
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=DPI)
    return fig


# --- the arm ----------------------------------------------------------------------------------
def draw_arm(ax, result, *, title: str | None = None) -> None:
    """The arm at every path point (at most :data:`MAX_ARMS` of them; x-y plane, a top view for 3D
    robots), with the obstacles and
    the path, as the thesis' figures 9-14: start A, end B, the obstacle's circle (its safety
    zone). A moving obstacle is drawn at the start (filled) and the end (dashed outline). A mesh
    or a point cloud is drawn as the x-y footprint of each piece queried (its convex hull's
    outline: a raw mesh's filled in, a point cloud's with its cells' centres); other shapes as
    a cross at their centre."""
    problem, tr = result.problem, result.trajectory
    robot = problem.robot
    n = len(tr.times)
    colors = matplotlib.colormaps["viridis"](np.linspace(0.0, 0.9, n))
    stride = max(1, math.ceil(n / MAX_ARMS))  # a long path: every stride-th configuration
    state = KinematicState(robot)  # the figure's own kinematic data
    for k in sorted({*range(0, n, stride), n - 1}):
        chain = np.vstack([np.zeros(3), state.update(tr.q[k]).joint_origins()])
        ax.plot(chain[:, 0], chain[:, 1], "-", color=colors[k], lw=1.2, alpha=0.9)
        ax.plot(chain[1:-1, 0], chain[1:-1, 1], "o", color=colors[k], ms=2.0)
    t0, t1 = float(tr.times[0]), float(tr.times[-1])
    for obstacle in problem.obstacles:
        c0 = np.asarray(obstacle.placement(t0).translation)
        c1 = np.asarray(obstacle.placement(t1).translation)
        radius = getattr(obstacle, "radius", None)
        if radius:
            ax.add_patch(Circle((c0[0], c0[1]), radius, fill=True, color="tab:red", alpha=0.25))
            ax.add_patch(Circle((c0[0], c0[1]), radius, fill=False, color="tab:red", lw=1.5))
            if np.linalg.norm(c1 - c0) > 1e-9 * max(1.0, radius):
                ax.add_patch(Circle((c1[0], c1[1]), radius, fill=False, color="tab:red", lw=1.0, ls="--"))
        elif obstacle.shape in FILE_SHAPES and (outlines := _footprints(obstacle, t0)):
            for outline in outlines:
                ax.add_patch(Polygon(outline, closed=True, fill=True, color="tab:red", alpha=0.25))
                ax.add_patch(Polygon(outline, closed=True, fill=False, color="tab:red", lw=1.0))
            if obstacle.shape == "points":  # the centres of the occupied cells
                cells = _placed(obstacle, t0, np.asarray(obstacle.geometry.toBoxes()).reshape(-1, 6)[:, :3])
                ax.plot(cells[:, 0], cells[:, 1], ".", color="tab:red", ms=1.0)
        else:
            ax.plot(c0[0], c0[1], "x", color="tab:red", ms=8)
        if np.linalg.norm(c1 - c0) > 0:
            ax.annotate("", (c1[0], c1[1]), (c0[0], c0[1]), arrowprops={"arrowstyle": "->", "color": "tab:red"})
        ax.annotate(obstacle.name, (c0[0], c0[1]), ha="center", va="center", fontsize=8)
    ee = tr.ee_position
    desired = _desired_positions(result)
    ax.plot(desired[:, 0], desired[:, 1], "k--", lw=0.8, label="path")
    ax.annotate("A", ee[0, :2], textcoords="offset points", xytext=(4, 4), fontsize=10)
    ax.annotate("B", ee[-1, :2], textcoords="offset points", xytext=(4, 4), fontsize=10)
    ax.plot(0.0, 0.0, "ks", ms=5)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.grid(True, alpha=0.3)
    ax.set_title(title or f"{problem.name}: {result_label(result)}", fontsize=10)


def _footprints(obstacle, t: float) -> list[np.ndarray]:
    """The x-y outline (convex hull) of each piece of ``obstacle`` placed at time t; [] when
    they are all flat in x-y (a degenerate hull)."""
    from scipy.spatial import ConvexHull, QhullError

    out = []
    for piece in obstacle.pieces:
        xy = _placed(obstacle, t, geometry_points(piece))[:, :2]
        try:
            out.append(xy[ConvexHull(xy).vertices])
        except (QhullError, ValueError):
            continue
    return out


def _placed(obstacle, t: float, points: np.ndarray) -> np.ndarray:
    """Points (N, 3) of the obstacle's frame in the world at time t."""
    placement = obstacle.placement(t)
    return points @ placement.rotation.T + placement.translation


def _desired_positions(result) -> np.ndarray:
    """The desired end-effector path in 3D: the task's position rows from the path, the other
    coordinates from the reached end-effector (N+1 x 3)."""
    tr = result.trajectory
    desired = np.array(tr.ee_position, dtype=float)
    for col, row in enumerate(result.problem.robot.task_rows):
        if row < 3:
            desired[:, row] = tr.targets[:, col]
    return desired


def arm_figure(results, path: Path | None = None, *, titles: Sequence[str] | None = None) -> Figure:
    """The arm along the path; several results side by side (one panel each, shared axes)."""
    results = _as_list(results)
    n = len(results)
    panel = min(6.5, 16.0 / n)  # inches per panel
    fig = _figure(panel * n, panel * 0.92 + 0.3)
    axes = fig.subplots(1, n, squeeze=False, sharex=True, sharey=True)
    for i, (ax, result) in enumerate(zip(axes[0], results)):
        draw_arm(ax, result, title=titles[i] if titles else None)
    return _save(fig, path)


# --- three views of a 3D arm ------------------------------------------------------------------
def views_figure(result, path: Path | None = None) -> Figure:
    """A 3D arm in three orthographic views (columns: front x-z, side y-z, top x-y), at the start,
    the closest approach (the path point of the smallest link-obstacle clearance the verdict
    measures) and the end (rows), one scale throughout: every link's collision geometry and every
    obstacle drawn as its silhouette (:mod:`redundancy.viz.views`), the desired hand path dashed,
    the nearest link and obstacle highlighted with the shortest segment between them, and the
    clearance in each row's title. Without a link-obstacle pair the middle row is the middle
    path point."""
    tr = result.trajectory
    last = len(tr.times) - 1
    closest = views.closest_step(result)
    rows = [
        ("start", 0),
        ("closest approach", closest) if closest is not None else ("midway", last // 2),
        ("end", last),
    ]
    desired = _desired_positions(result)
    fig = Figure(figsize=(8.6, 9.2), dpi=DPI, layout="constrained")
    fig.suptitle(f"{result.problem.name}: {result_label(result)}", fontsize=11)
    grid = fig.subplots(3, 3, sharex="col", sharey="col")  # a column: one view, one extent
    extents = []  # per row and view, the (2, 2) corners drawn
    for axes, (label, k) in zip(grid, rows):
        scene = views.instant(result, k)
        extents.append([views.draw_view(ax, scene, view, desired=desired) for ax, view in zip(axes, views.VIEWS)])
        axes[1].set_title(_row_title(label, scene), fontsize=10)
    for ax in grid[:-1].flat:  # a column's x axis is labelled once, at the bottom
        ax.set_xlabel("")
    corners = np.array(extents)  # (row, view, low/high, across/up)
    low, high = corners[:, :, 0].min(axis=0), corners[:, :, 1].max(axis=0)
    half = 0.53 * float((high - low).max())  # one scale in every panel: the widest extent, 6% margin
    for ax, (cx, cy) in zip(grid[0], 0.5 * (low + high)):
        ax.set_xlim(cx - half, cx + half)
        ax.set_ylim(cy - half, cy + half)
    if path is not None:
        fig.savefig(path, dpi=DPI)
    return fig


def _row_title(label: str, scene) -> str:
    where = f"{label}: path point {scene.k}, t = {scene.t:.3g} s"
    if scene.clearance is None:
        return f"{where}, no link-obstacle pair"
    return f"{where}, clearance {scene.clearance:.4g} ({scene.pair})"


# --- along the path ---------------------------------------------------------------------------
def draw_clearance(ax, results) -> None:
    """Clearance to each obstacle along the path, the minimum over every link (< 0: a link is
    inside), and the robot's clearance to itself (its self pairs), as the verdict measures them."""
    results = _as_list(results)
    for i, (result, label) in enumerate(zip(results, _labels(results))):
        curves = dict(result.clearance_by_obstacle())
        own = result.self_clearance()
        if own is not None:
            curves["self"] = own
        k = np.arange(len(result.trajectory.times))
        for j, (name, values) in enumerate(curves.items()):
            # colour: the obstacle; line style: the result (as in the joint and costate figures)
            ax.plot(
                k,
                values,
                _LINESTYLES[i % 4],
                marker="o",
                ms=2.5,
                lw=1.2,
                color=f"C{j % 10}",
                label=name if len(results) == 1 else f"{label}, {name}",
            )
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("path point k")
    ax.set_ylabel("clearance (model units)")
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)


def draw_min_clearance(ax, results, *, target: float | None = None) -> None:
    """The clearance of each result along the path, the minimum over its (link, obstacle) pairs:
    one line per result (``compare``'s figure), the target dotted when given."""
    results = _as_list(results)
    for i, (result, label) in enumerate(zip(results, _labels(results))):
        clearance = result.trajectory.clearance
        if not clearance.size:
            continue
        ax.plot(
            np.arange(len(clearance)),
            clearance.min(axis=1),
            _LINESTYLES[i % 4],
            marker="o",
            ms=2.5,
            lw=1.3,
            color=f"C{i % 10}",
            label=f"{label} (min {result.min_clearance:.3g})",
        )
    ax.axhline(0.0, color="k", lw=0.8)
    if target:
        ax.axhline(target, color="0.4", lw=0.8, ls=":", label=f"target {target:g}")
    ax.set_xlabel("path point k")
    ax.set_ylabel("min clearance (model units)")
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)


def min_clearance_figure(results, path: Path | None = None, *, target: float | None = None) -> Figure:
    return _panel(
        lambda ax, r: draw_min_clearance(ax, r, target=target), _as_list(results), "min clearance over the pairs", path
    )


def _panel(draw, results, title: str, path: Path | None) -> Figure:
    """One 6.5 x 3.6 in panel drawn by ``draw(ax, results)``, titled ``<scene>: title``."""
    fig = _figure(6.5, 3.6)
    ax = fig.subplots()
    draw(ax, results)
    ax.set_title(f"{_scene_title(results)}: {title}", fontsize=10)
    return _save(fig, path)


def _or_inf(value):
    return float("inf") if value is None else value


def clearance_figure(results, path: Path | None = None) -> Figure:
    results = _as_list(results)
    mins = ", ".join(f"{_or_inf(r.verdict['clearance'].value):.3g}" for r in results)
    return _panel(draw_clearance, results, f"clearance per obstacle (min {mins})", path)


def _scene_title(results: list) -> str:
    names = list(dict.fromkeys(r.problem.name for r in results))
    if len(results) == 1:
        return f"{names[0]}, {result_label(results[0])}"
    return ", ".join(names)


def _joint_units(result) -> tuple[np.ndarray, str]:
    """Joint coordinates in degrees when every joint is a 1-dof revolute one, else as stored."""
    model = result.problem.robot.model
    kinds = [model.joints[j].shortname() for j in range(1, model.njoints) if model.nqs[j] > 0]
    revolute = all(model.nqs[j] == 1 for j in range(1, model.njoints) if model.nqs[j] > 0) and all(
        k.startswith("JointModelR") and not k.startswith("JointModelRUB") for k in kinds
    )
    q = result.trajectory.q
    return (np.degrees(q), "deg") if revolute else (q, "rad or m")


def draw_joints(ax, results) -> None:
    """Joint angles along the path: one colour per joint, one line style per result."""
    results = _as_list(results)
    unit = "deg"
    for i, (result, label) in enumerate(zip(results, _labels(results))):
        q, unit = _joint_units(result)
        names = result.problem.robot.joint_names
        k = np.arange(len(q))
        for j in range(q.shape[1]):
            name = names[j] if len(results) == 1 else f"{label}, {names[j]}"
            ax.plot(k, q[:, j], _LINESTYLES[i % 4], color=f"C{j % 10}", lw=1.3, label=name)
    ax.set_xlabel("path point k")
    ax.set_ylabel(f"q ({unit})")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)


def joints_figure(results, path: Path | None = None) -> Figure:
    return _panel(draw_joints, _as_list(results), "joint coordinates", path)


def draw_costate(ax, results) -> None:
    """The costate lambda along the path (one curve per pair and axis); results without one are
    skipped. It ends at lambda(t1) = 0 when shooting converged."""
    results = _as_list(results)
    for i, (result, label) in enumerate(zip(results, _labels(results))):
        lam = result.trajectory.costate
        if lam is None:
            continue
        k = np.arange(len(lam))
        for j, name in enumerate(result.costate_labels()):
            shown = name if len(results) == 1 else f"{label}, {name}"
            ax.plot(k, lam[:, j], _LINESTYLES[i % 4], color=f"C{j % 10}", lw=1.3, label=shown)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("path point k")
    ax.set_ylabel("costate lambda")
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, ncol=2)


def costate_figure(results, path: Path | None = None) -> Figure:
    return _panel(draw_costate, _as_list(results), "costate", path)


def draw_residual(ax, results) -> None:
    """|lambda(t1)| per shooting iteration, log scale; results without shooting are skipped."""
    results = _as_list(results)
    for i, (result, label) in enumerate(zip(results, _labels(results))):
        if result.shooting is None:
            continue
        history = np.asarray(result.shooting.residual_norms, dtype=float)
        history = np.where(history > 0, history, np.nan)  # log scale: an exact 0 is not drawn
        ax.semilogy(
            np.arange(len(history)), history, _LINESTYLES[i % 4], marker="o", ms=3, color=f"C{i % 10}", label=label
        )
    ax.set_xlabel("shooting iteration")
    ax.set_ylabel("|lambda(t1)|")
    ax.grid(True, which="both", alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)


def residual_figure(results, path: Path | None = None) -> Figure:
    results = _as_list(results)
    its = ", ".join(str(r.shooting.iterations) for r in results if r.shooting is not None)
    return _panel(draw_residual, results, f"shooting residual ({its} iterations)", path)


def run_figures(result, folder: Path) -> list[str]:
    """The figures of one run, written into ``folder``; returns their file names.

    ``arm.png`` (:func:`arm_figure` for a planar arm, :func:`views_figure` for a 3D one),
    ``clearance.png`` and ``joints.png`` always; ``costate.png`` for costate schemes and
    ``residual.png`` when the scheme shoots.
    """
    folder = Path(folder)
    names = ["arm.png", "clearance.png", "joints.png"]
    (arm_figure if views.planar(result) else views_figure)(result, folder / "arm.png")
    clearance_figure(result, folder / "clearance.png")
    joints_figure(result, folder / "joints.png")
    if result.trajectory.costate is not None:
        costate_figure(result, folder / "costate.png")
        names.append("costate.png")
    if result.shooting is not None:
        residual_figure(result, folder / "residual.png")
        names.append("residual.png")
    return names
