"""The saved HTML page and the live view, opened in headless Chromium: the robot is drawn (many
pixels differ from the same page with our scene hidden) and it moves (two animation times give
two different pictures). Also: the offline page is the page meshcat's own server exports."""

from __future__ import annotations

import signal
import subprocess
import sys

import meshcat
import meshcat.geometry as mg
import meshcat.transformations as mtf
import pytest
from meshcat.animation import Animation

import redundancy
from redundancy.cli import main
from redundancy.viz import static_page
from redundancy.viz.meshcat_scene import MeshcatScene

from browser import SIZE, changed_pixels, screenshot, wait_until_served

PIXELS = SIZE[0] * SIZE[1]


@pytest.fixture(scope="module")
def horizontal():
    return redundancy.solve(redundancy.load("thesis_horizontal"))


def hidden_scene_page(result) -> str:
    """The same page with everything of ours hidden: the background, as Chromium draws it."""
    vis = static_page.recording_visualizer()
    MeshcatScene(vis, result).draw()
    vis["redundancy"].set_property("visible", False)
    return static_page.synchronous_commands(vis.static_html())


@pytest.mark.slow
def test_saved_page_draws_the_robot_and_plays_the_motion(tmp_path, capsys, horizontal):
    page = tmp_path / "thesis.html"
    code = main(
        ["run", "thesis_horizontal", "--out", str(tmp_path / "out"), "--html", str(page), "--playback", "4", "--quiet"]
    )
    assert code == 0 and page.is_file()
    text = page.read_text()
    assert "<script src=" not in text and "<link" not in text  # nothing fetched: opens offline
    assert 'fetch("data:' not in text and text.count('redundancyCommand("') > 20  # synchronous
    background = tmp_path / "background.html"
    background.write_text(hidden_scene_page(horizontal))
    empty = screenshot(background.as_uri(), tmp_path / "background.png")
    start = screenshot(page.as_uri() + "?t=0", tmp_path / "t0.png")
    end = screenshot(page.as_uri() + "?t=4", tmp_path / "t4.png")
    drawn_start, drawn_end = changed_pixels(start, empty), changed_pixels(end, empty)
    moved = changed_pixels(start, end)
    print(f"pixels drawn: t=0 {drawn_start}, t=4 {drawn_end}; differing between them {moved} of {PIXELS}")
    assert drawn_start > 0.01 * PIXELS and drawn_end > 0.01 * PIXELS
    assert moved > 0.003 * PIXELS
    # the same time twice gives the same picture: the difference above is the motion
    again = screenshot(page.as_uri() + "#t=4", tmp_path / "t4_again.png")
    assert changed_pixels(end, again) < 0.001 * PIXELS


@pytest.mark.slow
def test_a_panda_loaded_directly_is_drawn_and_moves(tmp_path):
    from panda_scene import panda_problem

    result = redundancy.solve(panda_problem(), scheme="least-norm")
    page = static_page.save_html(result, tmp_path / "panda.html", geometry="collision", playback_s=3)
    vis = static_page.recording_visualizer()
    MeshcatScene(vis, result, geometry="collision").draw()
    vis["redundancy"].set_property("visible", False)
    (tmp_path / "empty.html").write_text(static_page.synchronous_commands(vis.static_html()))
    empty = screenshot((tmp_path / "empty.html").as_uri(), tmp_path / "empty.png")
    start = screenshot(page.as_uri() + "?t=0", tmp_path / "p0.png")
    end = screenshot(page.as_uri() + "?t=3", tmp_path / "p3.png")
    print(
        f"panda pixels drawn {changed_pixels(start, empty)}, moved {changed_pixels(start, end)}, "
        f"page {page.stat().st_size} bytes"
    )
    assert changed_pixels(start, empty) > 0.02 * PIXELS
    assert changed_pixels(start, end) > 0.002 * PIXELS


@pytest.mark.slow
def test_the_view_command_serves_a_live_page_until_interrupted(tmp_path):
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "redundancy",
            "view",
            "thesis_horizontal",
            "--duration",
            "60",
            "--playback",
            "1",
            "--quiet",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # Ctrl-C's default: a pytest-xdist worker (or a shell without job
        # control) passes SIGINT on ignored, and Python then keeps it ignored
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        line = proc.stdout.readline().strip()
        assert line.startswith("meshcat: http://127.0.0.1:"), (
            line,
            proc.stderr.read() if proc.poll() is not None else "",
        )
        url = line.split(" ", 1)[1]
        wait_until_served(url)
        # a Chromium that opens the live page in its first moments can hang (seen under pytest's
        # capture, not reproduced outside it): a fresh one after 40 s
        live = screenshot(url, tmp_path / "live.png", budget_ms=3000, timeout_s=40, attempts=3)
        reference = tmp_path / "background.html"
        reference.write_text(hidden_scene_page(redundancy.solve(redundancy.load("thesis_horizontal"))))
        background = screenshot(reference.as_uri(), tmp_path / "background.png")
        drawn = changed_pixels(live, background)
        print(f"live view pixels drawn {drawn}")
        assert drawn > 0.01 * PIXELS
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_the_offline_page_is_the_page_meshcats_server_exports(monkeypatch):
    """RecordingWindow must stay what meshcat's server does; if meshcat changes, this fails."""
    import itertools
    import uuid

    def draw(vis):
        counter = itertools.count()  # the same uuids on both sides
        monkeypatch.setattr(mg.uuid, "uuid1", lambda: uuid.UUID(int=next(counter)))
        box, material, ball = mg.Box([0.2, 0.3, 0.4]), mg.MeshLambertMaterial(color=0xFF0000), mg.Sphere(0.1)
        vis["a/box"].set_object(box, material)
        vis["a/box"].set_transform(mtf.translation_matrix([0.1, 0.2, 0.3]))
        vis["a"].set_property("visible", True)
        vis["b"].set_object(ball)
        vis["b"].delete()
        anim = Animation(default_framerate=10)
        for k in range(3):
            with anim.at_frame(vis, k) as frame:
                frame["a/box"].set_transform(mtf.translation_matrix([0.1 * k, 0, 0]))
        vis.set_animation(anim)

    server = meshcat.Visualizer()
    try:
        draw(server)
        expected = server.static_html()
    finally:
        server.window.server_proc.terminate()
        server.window.server_proc.wait()
    offline = static_page.recording_visualizer()
    draw(offline)
    assert offline.static_html() == expected
