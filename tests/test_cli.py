"""The command line: outputs of `run` and `reproduce`, exit codes, and one-line errors for bad
input with no traceback and no output folder left behind."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest

from redundancy.cli import main

from helpers import read_config


def run_cli(args, capsys):
    code = main([str(a) for a in args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.slow
def test_run_writes_the_trajectory_summary_and_figures(tmp_path, capsys):
    out = tmp_path / "out"
    code, stdout, _ = run_cli(["run", "thesis_horizontal", "--out", out], capsys)
    assert code == 0
    assert {p.name for p in out.iterdir()} == {
        "trajectory.csv",
        "summary.json",
        "arm.png",
        "clearance.png",
        "joints.png",
        "costate.png",
        "residual.png",
    }
    rows = list(csv.DictReader((out / "trajectory.csv").open()))
    assert len(rows) == 20
    expected = [
        "step",
        "t",
        "q1",
        "q2",
        "q3",
        "ee_x",
        "ee_y",
        "ee_z",
        "min_clearance",
        "clearance_ball",
        "lambda_link2_ball_x",
        "lambda_link2_ball_y",
    ]
    assert all(c in rows[0] for c in expected)
    summary = json.loads((out / "summary.json").read_text())
    for key in (
        "scheme",
        "converged",
        "iterations",
        "lambda0",
        "terminal_costate_norm",
        "min_clearance",
        "max_tracking_error",
        "wall_time_s",
    ):
        assert key in summary
    assert summary["converged"] is True and summary["scheme"] == "global-costate"
    assert summary["terminal_costate_norm"] <= 1e-10
    assert summary["min_clearance"] == pytest.approx(min(float(r["min_clearance"]) for r in rows))
    # the costate columns end at lambda(t1) = 0 and start at lambda0
    assert abs(float(rows[-1]["lambda_link2_ball_x"])) < 1e-9
    assert float(rows[0]["lambda_link2_ball_x"]) == pytest.approx(summary["lambda0"][0])
    assert "shooting influence: 29 iterations" in stdout  # the thesis method on the horizontal path


def test_scheme_override(tmp_path, capsys):
    out = tmp_path / "ln"
    code, _, err = run_cli(["run", "thesis_horizontal", "--scheme", "least-norm", "--out", out], capsys)
    assert code == 7 and "collision" in err  # least norm passes link 2 through the ball: never exit 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scheme"] == "least-norm" and summary["min_clearance"] < 0
    assert summary["passed"] is False and summary["checks"]["failed"] == ["clearance"]
    header = (out / "trajectory.csv").read_text().splitlines()[0]
    assert "lambda" not in header


@pytest.mark.slow
def test_a_second_run_replaces_the_first_as_a_whole(tmp_path, capsys):
    out = tmp_path / "out"
    assert run_cli(["run", "thesis_vertical", "--out", out], capsys)[0] == 0
    assert run_cli(["run", "thesis_vertical", "--scheme", "least-norm", "--out", out], capsys)[0] == 7  # a collision
    assert json.loads((out / "summary.json").read_text())["scheme"] == "least-norm"
    assert [p.name for p in tmp_path.iterdir()] == ["out"]  # no staging folders left


@pytest.mark.slow
def test_not_converged_says_so_and_exits_3(tmp_path, capsys, scene_file):
    data = read_config("thesis_horizontal")
    data["scheme"]["shooting"]["max_iterations"] = 2
    out = tmp_path / "out"
    code, _, err = run_cli(["run", scene_file(data), "--out", out], capsys)
    assert code == 3
    assert "did not converge" in err and "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["converged"] is False and summary["iterations"] == 2
    assert len(summary["residual_history"]) == 3
    assert summary["terminal_costate_norm"] > 1e-10


def edit(path, value):
    """A function that sets data[path...] = value (or deletes the key if value is DELETE)."""

    def apply(data):
        node = data
        for key in path[:-1]:
            node = node[key]
        if value is DELETE:
            del node[path[-1]]
        else:
            node[path[-1]] = value
        return data

    return apply


DELETE = object()

BAD_INPUTS = {
    "unknown top-level key": (edit(["colour"], "red"), "colour"),
    "unknown robot key": (edit(["robot", "end_efector"], "tip"), "robot.end_efector"),
    "unknown shooting key": (edit(["scheme", "shooting", "tolerance"], 1e-9), "scheme.shooting.tolerance"),
    "unknown link": (edit(["robot", "collidable_links"], ["link9"]), "robot.collidable_links[0]"),
    "unknown frame": (edit(["robot", "end_effector"], "hand"), "robot.end_effector"),
    "unknown scheme": (edit(["scheme", "name"], "potential-field"), "scheme"),
    "unknown shooting method": (edit(["scheme", "shooting", "method"], "secant"), "scheme.shooting.method"),
    "Q too long": (edit(["scheme", "Q"], [650, 650, 650]), "scheme.Q"),
    "R too short": (edit(["scheme", "R"], [1, 1]), "scheme.R"),
    "q0 too short": (edit(["robot", "q0_deg"], [35, 325]), "robot.q0_deg"),
    "center of 2 values": (edit(["obstacles", 0, "center"], [6.0, 5.5]), "obstacles[0].center"),
    "step of 2 values": (edit(["path", "step"], [-0.5, 0.0]), "path.step"),
    "zero radius": (edit(["obstacles", 0, "radius"], 0.0), "obstacles[0].radius"),
    "negative radius": (edit(["obstacles", 0, "radius"], -1.5), "obstacles[0].radius"),
    "zero dt": (edit(["path", "dt"], 0), "path.dt"),
    "negative dt": (edit(["path", "dt"], -0.001), "path.dt"),
    "zero segments": (edit(["path", "segments"], 0), "path.segments"),
    "missing path": (edit(["path"], DELETE), "path"),
    "missing URDF file": (edit(["robot", "urdf"], "/nonexistent/arm.urdf"), "robot.urdf"),
    "q0 outside limits": (edit(["robot", "q0_deg"], [35, 900, 68]), "robot.q0_deg"),
    "obstacle on the start": (edit(["obstacles", 0, "center"], [8.0, 3.3, 0.0]), "obstacles[0]"),
    "radius as text": (edit(["obstacles", 0, "radius"], "big"), "obstacles[0].radius"),
    "unknown shape": (edit(["obstacles", 0, "shape"], "cube"), "obstacles[0]"),
    "step off the task plane": (edit(["path", "step"], [-0.5, 0.0, 0.2]), "path.step"),
    "terminal weight with the thesis method": (edit(["scheme", "terminal_weight"], 0.01), "scheme.terminal_weight"),
    "bounded cost without influence distance": (edit(["scheme", "cost"], "bounded"), "scheme"),
    "unknown integrator": (edit(["scheme", "integrator"], "rk4"), "scheme.integrator"),
    "limits of an unknown joint": (edit(["robot", "limits"], {"joint7": [0, 1]}), "robot.limits.joint7"),
    "negative clearance growth": (edit(["scheme", "growth"], 0.5), "scheme.growth"),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_input_is_one_line_naming_the_field(case, tmp_path, capsys, scene_file):
    mutate, field = BAD_INPUTS[case]
    config = scene_file(mutate(read_config("thesis_horizontal")))
    out = tmp_path / "out"
    code, stdout, err = run_cli(["run", config, "--out", out], capsys)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert str(config) in lines[0] and field in lines[0], lines[0]
    assert "Traceback" not in err
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["scene.yaml"]


def test_missing_config_file(tmp_path, capsys):
    code, _, err = run_cli(["run", tmp_path / "nope.yaml", "--out", tmp_path / "out"], capsys)
    assert code == 2 and "config file not found" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_broken_yaml(tmp_path, capsys):
    path = tmp_path / "broken.yaml"
    path.write_text("robot: [urdf: x\n  end_effector: tip\n")
    code, _, err = run_cli(["run", path], capsys)
    assert code == 2 and "invalid YAML at line" in err and len(err.strip().splitlines()) == 1


def test_broken_urdf(tmp_path, capsys, scene_file):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text("<robot name='x'><link name='a'></robot>")
    data = read_config("thesis_horizontal")
    data["robot"]["urdf"] = str(urdf)
    code, _, err = run_cli(["run", scene_file(data)], capsys)
    assert code == 2 and "not valid XML" in err and "robot.urdf" in err
    assert len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_the_installed_command_prints_no_traceback(tmp_path, scene_file):
    """The real process: stderr is exactly one line, the exit code 2."""
    data = read_config("thesis_horizontal")
    data["obstacles"][0]["radius"] = -1
    proc = subprocess.run(
        [sys.executable, "-m", "redundancy", "run", str(scene_file(data)), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "obstacles[0].radius" in proc.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_reproduce_thesis_prints_the_tables_and_iteration_counts(tmp_path, capsys):
    out = tmp_path / "thesis"
    code, stdout, _ = run_cli(["reproduce", "thesis", "--out", out], capsys)
    assert code == 0
    for n in range(1, 7):
        assert f"Table {n}:" in stdout
        assert (out / f"table_{n}.csv").is_file()
    assert stdout.count("largest deviation") == 6 and "all within tolerance" in stdout
    summary = json.loads((out / "summary.json").read_text())
    newton = [s for s in summary["shooting"] if s["method"] == "newton"]
    assert len(newton) == 3 and all(s["converged"] and s["iterations"] <= 6 for s in newton)
    assert [s["iterations_thesis"] for s in newton] == [45, 21, 18]
