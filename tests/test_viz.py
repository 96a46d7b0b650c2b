"""Figures and the meshcat scene, without a browser: the files `run` writes, arm.png showing the
arm pass the obstacle (read off the image), figures of several results side by side, the
animation's frames (exact kinematics, witness points, moving obstacles), and the options'
one-line errors."""

from __future__ import annotations

import json
from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.colors import rgb_to_hsv
from PIL import Image

import redundancy
from redundancy.cli import main
from redundancy.errors import ConfigError
from redundancy.model.obstacles import Obstacle
from redundancy.viz import figures, static_page
from redundancy.viz.meshcat_scene import MeshcatScene, sample_frames

from helpers import costate_scheme, state_of


@pytest.fixture(scope="module")
def horizontal():
    problem = redundancy.load("thesis_horizontal")
    newton = costate_scheme(problem, method="newton")
    return {
        "least-norm": redundancy.solve(problem, scheme="least-norm"),
        "thesis": redundancy.solve(problem),
        "newton": newton.solve(problem),
    }


def run(args, capsys):
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


# --- arm.png: does the arm pass the obstacle? ---------------------------------------------------
def arm_pixels_inside_the_circle(png) -> tuple[int, int]:
    """(arm pixels inside the obstacle's circle, arm pixels in all), read off the image: the
    circle is the red pixels' bounding circle, the arm the viridis-coloured pixels."""
    rgb = np.asarray(Image.open(png).convert("RGB")).astype(float) / 255.0
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    red = (r - g > 0.15) & (r - b > 0.15) & (np.abs(g - b) < 0.08)
    ys, xs = np.nonzero(red)
    assert xs.size > 500, "no obstacle circle in the image"
    cx, cy = 0.5 * (xs.min() + xs.max()), 0.5 * (ys.min() + ys.max())
    radius = 0.25 * ((xs.max() - xs.min()) + (ys.max() - ys.min()))
    hsv = rgb_to_hsv(rgb)
    hue, sat, val = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    arm = (sat > 0.35) & (val > 0.15) & (hue > 0.12) & (hue < 0.88)
    yy, xx = np.mgrid[: rgb.shape[0], : rgb.shape[1]]
    inside = np.hypot(xx - cx, yy - cy) < 0.92 * radius
    return int(np.count_nonzero(arm & inside)), int(np.count_nonzero(arm))


@pytest.mark.slow
def test_arm_png_shows_the_arm_passing_the_obstacle(tmp_path, capsys):
    gc, ln = tmp_path / "gc", tmp_path / "ln"
    assert run(["run", "thesis_horizontal", "--out", gc, "--quiet"], capsys)[0] == 0
    assert run(["run", "thesis_horizontal", "--scheme", "least-norm", "--out", ln, "--quiet"], capsys)[0] == 7
    gc_inside, gc_arm = arm_pixels_inside_the_circle(gc / "arm.png")
    ln_inside, ln_arm = arm_pixels_inside_the_circle(ln / "arm.png")
    print(f"arm pixels inside the circle: global-costate {gc_inside} of {gc_arm}, least-norm {ln_inside} of {ln_arm}")
    assert gc_arm > 5000 and ln_arm > 5000
    assert gc_inside == 0  # every drawn configuration stays outside the obstacle
    assert ln_inside > 200  # the least-norm arm runs through it (thesis figure 9): the test can fail


@pytest.mark.slow
def test_run_writes_every_figure_of_a_costate_scheme_and_fewer_for_least_norm(tmp_path, capsys):
    code, stdout, _ = run(["run", "thesis_vertical", "--out", tmp_path / "gc"], capsys)
    assert code == 0
    names = {"arm.png", "clearance.png", "joints.png", "costate.png", "residual.png"}
    assert names <= {p.name for p in (tmp_path / "gc").iterdir()}
    assert all(n in stdout for n in names)
    for name in names:
        with Image.open(tmp_path / "gc" / name) as image:
            assert image.size[0] <= 700 and image.size[1] <= 700, (name, image.size)
    assert run(["run", "thesis_vertical", "--scheme", "least-norm", "--out", tmp_path / "ln"], capsys)[0] == 7
    assert {p.name for p in (tmp_path / "ln").iterdir()} == {
        "trajectory.csv",
        "summary.json",
        "arm.png",
        "clearance.png",
        "joints.png",
    }


@pytest.mark.slow
def test_figures_take_several_results(tmp_path, horizontal):
    results = list(horizontal.values())
    figures.arm_figure(results[0], tmp_path / "one.png")
    figures.arm_figure(results, tmp_path / "three.png")
    with Image.open(tmp_path / "one.png") as one, Image.open(tmp_path / "three.png") as three:
        assert three.size[0] > 2 * one.size[0]
    for draw in (figures.draw_clearance, figures.draw_joints, figures.draw_costate, figures.draw_residual):
        fig, ax = plt.subplots()
        draw(ax, results)
        labels = ax.get_legend_handles_labels()[1]
        plt.close(fig)
        if draw is figures.draw_residual:
            assert labels == ["global-costate (influence)", "global-costate (newton)"]
        elif draw is figures.draw_costate:  # least-norm has no costate
            assert len(labels) == 4 and all("least-norm" not in s for s in labels)
        elif draw is figures.draw_joints:
            assert len(labels) == 9
        else:
            assert len(labels) == 3
    fig, ax = plt.subplots()
    figures.draw_residual(ax, results)
    assert ax.get_yscale() == "log"
    ys = ax.get_lines()[0].get_ydata()
    assert ys[0] > 1 and ys[-1] < 1e-10  # |lambda(t1)| from ~20 down to the tolerance
    plt.close(fig)


# --- the meshcat scene ----------------------------------------------------------------------
def test_frames_are_exact_kinematics_with_the_witness_points(horizontal):
    result = horizontal["thesis"]
    frames = sample_frames(result, substeps=3)
    tr = result.trajectory
    assert len(frames) == 3 * tr.steps + 1
    np.testing.assert_allclose(frames.q[::3], tr.q)
    np.testing.assert_allclose(frames.robot_points[::3], tr.witness, atol=1e-12)
    np.testing.assert_allclose(frames.clearance[::3], tr.clearance, atol=1e-12)
    gap = np.linalg.norm(frames.robot_points - frames.obstacle_points, axis=2)
    np.testing.assert_allclose(gap, frames.clearance, atol=1e-9)  # clearance > 0 throughout
    # between path points the witness point is that of the interpolated configuration
    robot = result.problem.robot
    state_of(robot).update(frames.q[4])
    proximity = result.problem.proximity
    np.testing.assert_allclose(
        proximity.compute(state_of(proximity.robot), frames.t[4]).witness, frames.robot_points[4], atol=1e-12
    )


def test_animation_moves_robot_pairs_and_lasts_the_playback(horizontal):
    vis = static_page.recording_visualizer()
    scene = MeshcatScene(vis, horizontal["thesis"], playback_s=5.0).draw()
    anim = scene.animation()
    paths = {str(p.lower()) for p in anim.clips}
    assert any("/redundancy/robot/visuals/link2" in p for p in paths)
    for node in ("robot_point", "obstacle_point", "segment"):
        assert f"/meshcat/redundancy/pairs/link2-ball/{node}" in paths
    clip = next(c for p, c in anim.clips.items() if "link2-ball/segment" in p.lower())
    assert set(clip.tracks) == {"position", "quaternion", "scale"}
    frames = clip.tracks["position"].frames
    assert len(frames) == len(scene.frames) and frames[0] == 0
    assert frames[-1] / clip.fps == pytest.approx(5.0)
    # the segment's length is the clearance, frame by frame
    lengths = np.array([v[1] for v in clip.tracks["scale"].values])
    np.testing.assert_allclose(lengths, scene.frames.clearance[:, 0], atol=1e-9)


@dataclass(frozen=True, eq=False)
class MovingBall(Obstacle):
    velocity: np.ndarray = None

    def center_at(self, t: float) -> np.ndarray:
        return self.center + self.velocity * t


def test_a_moving_obstacle_moves_in_the_animation(horizontal):
    result = horizontal["least-norm"]
    ball = result.problem.obstacles[0]
    moving = MovingBall(
        name=ball.name,
        shape=ball.shape,
        geometry=ball.geometry,
        center=ball.center,
        radius=ball.radius,
        velocity=np.array([100.0, 0.0, 0.0]),
    )  # 1.9 over the path
    problem = result.problem
    original = problem.obstacles
    problem.obstacles = (moving,)
    try:
        anim = MeshcatScene(static_page.recording_visualizer(), result).draw().animation()
    finally:
        problem.obstacles = original
    clip = next(c for p, c in anim.clips.items() if p.lower().endswith("/obstacles/ball"))
    positions = np.array(clip.tracks["position"].values)
    np.testing.assert_allclose(positions[0], ball.center)
    np.testing.assert_allclose(positions[-1], ball.center + [100.0 * problem.path.duration, 0, 0])


def test_collision_geometry_and_bad_options(horizontal):
    vis = static_page.recording_visualizer()
    scene = MeshcatScene(vis, horizontal["thesis"], geometry="collision").draw()
    paths = {str(p.lower()) for p in scene.animation().clips}
    assert any("/robot/collisions/" in p for p in paths) and not any("/robot/visuals/" in p for p in paths)
    with pytest.raises(ConfigError, match="--geometry"):
        MeshcatScene(vis, horizontal["thesis"], geometry="wireframe")
    with pytest.raises(ConfigError, match="--playback"):
        MeshcatScene(vis, horizontal["thesis"], playback_s=0.0)


def test_notebook_view_is_an_iframe_holding_the_page(horizontal):
    view = static_page.notebook_view(horizontal["thesis"], height=300)
    assert view.data.startswith('<div style="height: 300px')
    assert '<iframe srcdoc="' in view.data and "redundancyCommand(&quot;" in view.data


# --- the command line -----------------------------------------------------------------------
@pytest.mark.parametrize(
    "args, field",
    [
        (["--playback", "0"], "--playback"),
        (["--playback", "nan"], "--playback"),
        (["--html", "{tmp}"], "--html"),
    ],
)
def test_bad_view_options_are_one_line(args, field, tmp_path, capsys):
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    out = tmp_path / "out"
    code, _, err = run(["run", "thesis_horizontal", "--out", out, "--html", tmp_path / "x.html", *args], capsys)
    assert code == 2 and err.startswith("error: ") and field in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_view_serves_then_exits_after_its_duration(capsys):
    code, stdout, err = run(["view", "thesis_horizontal", "--duration", "0"], capsys)
    assert code == 0, err
    lines = stdout.splitlines()
    assert lines[0].startswith("meshcat: http://127.0.0.1:") and lines[0].endswith("/static/")
    assert "serving for 0 s" in stdout
    assert run(["view", "thesis_horizontal", "--duration", "-1"], capsys)[0] == 2


@pytest.mark.slow
def test_html_page_size_and_summary_untouched(tmp_path, capsys):
    page = tmp_path / "p.html"
    assert run(["run", "thesis_diagonal", "--out", tmp_path / "o", "--html", page, "--quiet"], capsys)[0] == 0
    size = page.stat().st_size
    print(f"thesis_diagonal page: {size} bytes")
    assert 0.85e6 < size < 3e6  # meshcat's viewer (0.85 MB) and the scene
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["converged"] is True
