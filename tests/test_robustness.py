"""It never lies and never crashes: singular arms, unreachable points, failed and diverging
solves, interrupted runs, and the same numbers twice."""

from __future__ import annotations

import csv
import json
import math
import signal
import subprocess
import sys
import time

import pytest

from redundancy.cli import main

from helpers import planar_config, read_config

STRETCH = 18.0 - (6.0 + 12.0 * math.cos(math.radians(30.0)))  # tip x from 16.39 to 18: straight arm


def run(args, capsys):
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def read_rows(folder):
    return list(csv.DictReader((folder / "trajectory.csv").open()))


def all_finite(rows, *, except_columns=()):
    return all(math.isfinite(float(v)) for r in rows for k, v in r.items() if k not in except_columns)


def stretch_config(margin, integrator):
    """The planar arm (30, -30, -30 degrees: tip on the x axis) moving out to x = 18 - margin:
    the arm straightens, J_e loses rank at x = 18 (its reach)."""
    return planar_config(
        q0_deg=(30, -30, -30),
        step=((STRETCH - margin) / 10, 0.0, 0.0),
        segments=10,
        obstacles=[{"name": "far", "shape": "sphere", "center": [-10.0, -10.0, 0.0], "radius": 1.0}],
        scheme={"name": "least-norm", "integrator": integrator},
    )


@pytest.mark.slow
@pytest.mark.parametrize("integrator", ["one-step", "exact"])
def test_a_path_into_the_stretched_out_posture_stays_finite_and_reports_it(integrator, tmp_path, scene_file, capsys):
    out = tmp_path / "out"
    code, _, err = run(["run", scene_file(stretch_config(1e-4, integrator)), "--out", out, "--quiet"], capsys)
    summary = json.loads((out / "summary.json").read_text())
    assert code == 0, err
    assert all_finite(read_rows(out))
    assert summary["min_singular_value_step"] == 10  # lowest at the last, stretched point
    assert summary["min_singular_value"] < 0.6
    if integrator == "exact":
        assert summary["path_followed"] and summary["max_tracking_error"] < 1e-9 * 18


def test_the_singular_point_itself_is_reported_unreached(tmp_path, scene_file, capsys):
    """At x = 18 exactly, the damped pseudo-inverse cannot close the last 5e-5: the run says
    which point, by how much, and exits 5, with the results written and marked."""
    out = tmp_path / "out"
    code, _, err = run(["run", scene_file(stretch_config(0.0, "exact")), "--out", out], capsys)
    assert code == 5
    assert "path point(s) not reached, the worst point 10 by" in err and len(err.strip().splitlines()) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["path_followed"] is False
    assert summary["off_path_points"][0]["step"] == 10 and summary["off_path_points"][0]["distance"] > 1e-6
    assert all_finite(read_rows(out))


def test_a_path_point_beyond_reach_is_bad_input(tmp_path, scene_file, capsys):
    out = tmp_path / "out"
    code, _, err = run(["run", scene_file(stretch_config(-0.5, "exact")), "--out", out], capsys)
    assert code == 2 and "path: path point 8 is 0.07846 beyond the arm's reach 18 (3 point(s) out of reach)" in err
    assert not out.exists()


def test_the_panda_with_its_wrist_aligned(tmp_path, scene_file, capsys):
    """A pose task from a configuration where J_e (6 x 7) has rank 5 (joint 5 at 0 aligns the
    wrist axes; s_min 3e-7): damped, no NaN, the singular value and where it was reported."""
    data = {
        "robot": {
            "example_robot_data": "panda_collision",
            "locked_joints": ["panda_finger_joint1", "panda_finger_joint2"],
            "end_effector": "panda_hand_tcp",
            "task": ["x", "y", "z", "rx", "ry", "rz"],
            "q0": [-1.9494, 1.7628, -0.9288, -0.467, 0.0, 1.2181, 1.3602],
        },
        "obstacles": [],
        "path": {"type": "line", "step": [0.0, 0.0, 0.002], "segments": 20, "duration": 1.0},
        "limits": False,  # q0 has joint 2 at its upper limit, which the task pushes past: the singular J_e alone here
        "scheme": {"name": "least-norm", "integrator": "exact"},
    }
    out = tmp_path / "out"
    code, stdout, err = run(["run", scene_file(data), "--out", out], capsys)
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["min_singular_value"] < 1e-5 and summary["min_singular_value_step"] == 0
    assert summary["path_followed"] and summary["max_tracking_error"] < 1e-9
    assert summary["max_orientation_error"] < 1e-9
    rows = read_rows(out)
    assert all(r["min_clearance"] == "inf" for r in rows)  # no obstacle: nothing is near
    assert all_finite(rows, except_columns={"min_clearance"})
    assert "no obstacles" in stdout


@pytest.mark.slow
def test_a_diverging_shooting_stops_writes_its_best_iterate_and_exits_3(tmp_path, scene_file, capsys):
    """The thesis' update with a weight 30 times its own diverges: it stops at its iteration
    limit with the best lambda(t0) seen, the residual history and converged: false."""
    data = read_config("thesis_horizontal")
    data["scheme"].update(Q=[20000, 20000])
    data["scheme"]["shooting"]["max_iterations"] = 25
    out = tmp_path / "out"
    code, _, err = run(["run", scene_file(data), "--out", out], capsys)
    assert code == 3 and "did not converge" in err
    summary = json.loads((out / "summary.json").read_text())
    history = summary["residual_history"]
    assert summary["converged"] is False and summary["iterations"] <= 25
    # it diverged: its residual grew past its start (x1.7 on an AVX2 machine, x2 or more elsewhere)
    assert len(history) <= 26 and max(history) > 1.5 * history[0] and min(history) > 1e-10
    assert summary["terminal_residual_norm"] == pytest.approx(min(history))  # the best iterate
    rows = read_rows(out)
    assert float(rows[0]["lambda_link2_ball_x"]) == pytest.approx(summary["lambda0"][0])
    assert all_finite(rows)


@pytest.mark.slow
def test_the_same_config_gives_the_same_numbers_twice(tmp_path, capsys):
    outs = [tmp_path / "a", tmp_path / "b"]
    for out in outs:
        assert run(["run", "panda_two_spheres_moving", "--out", out, "--quiet"], capsys)[0] == 0
    assert (outs[0] / "trajectory.csv").read_bytes() == (outs[1] / "trajectory.csv").read_bytes()
    a, b = (json.loads((o / "summary.json").read_text()) for o in outs)
    a.pop("wall_time_s"), b.pop("wall_time_s")
    assert a == b


def long_config(scene_file):
    """A planar run of a few seconds (2000 segments, exact integrator, Newton)."""
    return scene_file(planar_config(step=(-0.005, 0.0, 0.0), segments=2000), name="long.yaml")


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT], ids=["SIGKILL", "SIGINT"])
def test_an_interrupted_run_leaves_the_previous_results_whole(sig, tmp_path, scene_file, capsys):
    out = tmp_path / "out"
    assert run(["run", "thesis_vertical", "--out", out, "--quiet"], capsys)[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    # the command's own entry point, saying when its imports are done (they take seconds on a
    # loaded machine): the signal then lands in the solve, not in an import. yourdfpy is imported
    # first because the run imports it lazily, and trimesh (which it imports) catches BaseException
    # around its optional imports: a Ctrl-C that lands there is swallowed.
    # (Ctrl-C's handler restored and the signal unblocked: a child of a shell without job
    # control can inherit SIGINT ignored or blocked)
    entry = (
        "import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
        "signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGINT]); import yourdfpy; "
        "from redundancy.cli import main; print('imported', flush=True); sys.exit(main(sys.argv[1:]))"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", entry, "run", str(long_config(scene_file)), "--out", str(out), "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout.readline().strip() == b"imported"
    time.sleep(1.0)  # loaded and solving
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=30)
    assert proc.returncode != 0
    assert "Traceback" not in stderr.decode()
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # untouched, whole
    json.loads((out / "summary.json").read_text())
    if sig == signal.SIGINT:  # a clean interruption also removes its staging folder
        assert proc.returncode == 130
        assert sorted(p.name for p in tmp_path.iterdir()) == ["long.yaml", "out"]


@pytest.mark.slow
def test_a_failure_while_writing_leaves_no_partial_folder(tmp_path, capsys, monkeypatch):
    """A figure that fails mid-write: the previous results stay, no staging folder is left."""
    out = tmp_path / "out"
    assert run(["run", "thesis_vertical", "--out", out, "--quiet"], capsys)[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    from redundancy.viz import figures

    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(figures, "clearance_figure", broken)
    with pytest.raises(OSError):
        main(["run", "thesis_diagonal", "--out", str(out), "--quiet"])
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["out"]
