"""Matplotlib figures of a result: the arm along the path and the clearance along the path."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["arm_figure", "clearance_figure", "draw_arm"]


def draw_arm(ax, result, *, title: str | None = None) -> None:
    """The arm at every path point (x-y plane), with the obstacles and the path, as the thesis'
    figures 9-14: start A, end B, the obstacle's circle."""
    problem, tr = result.problem, result.trajectory
    robot = problem.robot
    n = len(tr.times)
    colors = plt.cm.viridis(np.linspace(0.0, 0.9, n))
    for k in range(n):
        robot.update(tr.q[k])
        pts = robot.joint_origins()
        chain = np.vstack([np.zeros(3), pts])
        ax.plot(chain[:, 0], chain[:, 1], "-", color=colors[k], lw=1.2, alpha=0.9)
        ax.plot(chain[1:-1, 0], chain[1:-1, 1], "o", color=colors[k], ms=2.0)
    for obstacle in problem.obstacles:
        c = obstacle.center_at(0.0)
        radius = obstacle.radius or 0.0
        ax.add_patch(plt.Circle((c[0], c[1]), radius, fill=True, color="tab:red", alpha=0.25))
        ax.add_patch(plt.Circle((c[0], c[1]), radius, fill=False, color="tab:red", lw=1.5))
        ax.annotate(obstacle.name, (c[0], c[1]), ha="center", va="center", fontsize=8)
    ee = tr.ee_position
    ax.plot(tr.targets[:, 0] if tr.targets.shape[1] > 0 else ee[:, 0],
            tr.targets[:, 1] if tr.targets.shape[1] > 1 else ee[:, 1], "k--", lw=0.8, label="path")
    ax.annotate("A", ee[0, :2], textcoords="offset points", xytext=(4, 4), fontsize=10)
    ax.annotate("B", ee[-1, :2], textcoords="offset points", xytext=(4, 4), fontsize=10)
    ax.plot(0.0, 0.0, "ks", ms=5)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.grid(True, alpha=0.3)
    ax.set_title(title or f"{problem.name}: {result.scheme}")


def arm_figure(result, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(6.5, 6.0), dpi=110)
    draw_arm(ax, result)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def clearance_figure(result, path: Path) -> None:
    """Clearance to each obstacle along the path (< 0: the link is inside it)."""
    tr = result.trajectory
    fig, ax = plt.subplots(figsize=(6.5, 3.6), dpi=110)
    for name, values in result.clearance_by_obstacle().items():
        ax.plot(np.arange(len(tr.times)), values, "o-", ms=3, label=name)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("path point k")
    ax.set_ylabel("clearance (model units)")
    ax.set_title(f"{result.problem.name}: {result.scheme}, min {result.min_clearance:.4g}")
    ax.grid(True, alpha=0.3)
    if result.problem.obstacles:
        ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
