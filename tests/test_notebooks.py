"""The notebooks run from top to bottom in a fresh kernel (this interpreter's, through nbclient)
and their key numbers are what the thesis and the schemes give. They are committed without
outputs."""

from __future__ import annotations

import json
import sys

import nbformat
import pytest
from nbclient import NotebookClient

from helpers import ROOT

NOTEBOOKS = ROOT / "notebooks"


def execute(name: str, tmp_path) -> tuple[nbformat.NotebookNode, dict]:
    book = nbformat.read(NOTEBOOKS / name, as_version=4)
    client = NotebookClient(book, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}})
    client.execute()  # raises CellExecutionError, with the cell and traceback, on any error
    cell = next(c for c in book.cells if "key-numbers" in c.metadata.get("tags", []))
    text = "".join(o.get("text", "") for o in cell.outputs if o.output_type == "stream")
    line = next(s for s in text.splitlines() if s.startswith("KEY NUMBERS "))
    return book, json.loads(line[len("KEY NUMBERS ") :])


def outputs(book, mime: str) -> list[str]:
    return [
        o["data"][mime]
        for c in book.cells
        if c.cell_type == "code"
        for o in c.outputs
        if "data" in o and mime in o["data"]
    ]


@pytest.mark.parametrize("name", sorted(p.name for p in NOTEBOOKS.glob("*.ipynb")))
def test_committed_without_outputs(name):
    book = nbformat.read(NOTEBOOKS / name, as_version=4)
    nbformat.validate(book)
    for cell in book.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, (name, cell.source[:60])


@pytest.mark.slow
def test_thesis_reproduction_notebook(tmp_path):
    book, key = execute("01_thesis_reproduction.ipynb", tmp_path)
    assert key["python"] == sys.executable  # the kernel is this environment's interpreter
    assert key["ok"] is True
    assert sorted(key["tables"]) == ["1", "2", "3", "4", "5", "6"]
    for number, table in key["tables"].items():
        assert table["within_tolerance"], (number, table)
        assert table["theta_deg"] < 2e-3 and table["xy"] < 1e-3 and table["G"] < 1e-3
    shots = {(s["path"], s["method"]): s for s in key["shooting"]}
    assert [shots[(p, "influence")]["iterations_thesis"] for p in ("horizontal", "vertical", "diagonal45")] == [
        45,
        21,
        18,
    ]
    for (path, method), s in shots.items():
        assert s["lambda0_relative_error"] < 1e-3, (path, method)
        assert s["iterations"] <= (6 if method == "newton" else 45), (path, method)
    for run, clearance in key["min_clearance"].items():
        assert (clearance < 0) == ("least-norm" in run), run  # least norm hits, the costate avoids
    assert len(outputs(book, "image/png")) == 3  # figures 9-14, two per picture
    assert sum("<caption" in h for h in outputs(book, "text/html")) == 6  # tables 1-6


@pytest.mark.slow
def test_panda_avoidance_notebook(tmp_path):
    book, key = execute("02_panda_avoidance.ipynb", tmp_path)
    assert key["python"] == sys.executable
    runs = key["runs"]
    scenes, schemes = ("panda_line_sphere", "panda_two_spheres_moving"), ("least-norm", "global-costate")
    assert set(runs) == {f"{scene}/{scheme}" for scene in scenes for scheme in schemes}
    for name, run in runs.items():
        assert run["converged"] and run["path_followed"], name
        assert run["max_tracking_error"] < 1e-4, name  # m: the hand on the line with either scheme
        if name.endswith("/least-norm"):
            assert (run["iterations"], run["rollouts"]) == (0, 1), name
        else:
            assert 1 <= run["iterations"] <= 10 and run["rollouts"] > run["iterations"], name
    line_ln, line_gc = runs["panda_line_sphere/least-norm"], runs["panda_line_sphere/global-costate"]
    assert line_ln["min_clearance"] < -0.05  # the forearm and wrist run through the ball
    assert line_gc["min_clearance"] > 0.02  # the costate keeps links 5-7 clear of it
    moving_ln, moving_gc = runs["panda_two_spheres_moving/least-norm"], runs["panda_two_spheres_moving/global-costate"]
    for sphere in ("falling", "rising"):
        assert moving_ln["min_clearance_by_obstacle"][sphere] < 0, sphere  # least norm hits both
        assert moving_gc["min_clearance_by_obstacle"][sphere] > 0, sphere  # the costate avoids both
    assert moving_gc["min_clearance"] > 0
    tables = [h for h in outputs(book, "text/html") if h.startswith("<table")]
    assert len(tables) == 1 and tables[0].count("<tr>") == 1 + len(runs)
    for run in runs.values():  # the table shows the computed numbers
        assert f"<td>{run['min_clearance']:.4f}</td>" in tables[0]
    assert len(outputs(book, "image/png")) == 4  # 2 scenes x (clearance per pair, joint angles)
    views = [h for h in outputs(book, "text/html") if "<iframe srcdoc=" in h and "redundancyCommand(" in h]
    assert len(views) == 2
    for scene, view in zip(scenes, views):  # each scene's global costate motion, in 3D
        assert f"<title>{scene}: global-costate (newton)</title>" in view


@pytest.mark.slow
def test_compare_schemes_notebook(tmp_path):
    book, key = execute("03_compare_schemes.ipynb", tmp_path)
    assert key["python"] == sys.executable
    expected = {"least-norm", "global-costate (influence)", "global-costate (newton)"}
    assert expected <= set(key["variants"])
    runs = key["runs"]
    for scene in ("thesis_horizontal", "thesis_vertical", "thesis_diagonal"):
        ln = runs[f"{scene}/least-norm"]
        thesis, newton = runs[f"{scene}/global-costate (influence)"], runs[f"{scene}/global-costate (newton)"]
        assert ln["min_clearance"] < -1.0  # the link runs deep into the obstacle
        assert thesis["converged"] and newton["converged"]
        assert thesis["min_clearance"] > 0 and newton["min_clearance"] > 0
        assert newton["iterations"] < thesis["iterations"]
        for a, b in zip(thesis["lambda0"], newton["lambda0"]):  # two methods, one solution
            assert a == pytest.approx(b, rel=1e-6)
        assert max(thesis["max_tracking_error"], newton["max_tracking_error"]) < 0.12
    assert len(outputs(book, "image/png")) == 9  # 3 scenes x (arm, clearance, residual)
    assert any("<iframe srcdoc=" in h and "redundancyCommand(" in h for h in outputs(book, "text/html"))


@pytest.mark.slow
def test_from_a_planner_notebook(tmp_path):
    book, key = execute("04_from_a_planner.ipynb", tmp_path)
    assert key["python"] == sys.executable
    assert key["waypoints"] == 200 and key["segments"] == 60  # the CSV read; a short stretch of it
    assert key["least_norm_ball_clearance"] < -0.02  # blind, the elbow meets the ball where it stops
    assert key["horizon_min_clearance"] > 0.0  # the moving horizon keeps both obstacles clear
    assert key["horizon_max_hand_error"] < 1e-9  # plain Pinocchio: the hand on the CSV's positions
    # the verdict on the played motion: all but the acceleration where one plan hands over to the next
    assert set(key["horizon_failed_checks"]) <= {"acceleration"}
    assert key["max_joint_step_deg"] < 7.0  # CppFlow's criterion
    assert key["resolves"] == 12 and key["converged"]
    assert key["methods"][0] == "newton" and "newton-broyden" in key["methods"][1:]
    assert len(outputs(book, "image/png")) == 1
