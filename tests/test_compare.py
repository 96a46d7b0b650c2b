"""``redundancy compare``: every scheme on one scene, its numbers those of ``redundancy run
--scheme NAME``; and ``Result.joint_speed_integral`` (int |qdot|^2 dt) against closed forms."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from redundancy.cli import main
from redundancy.cli.compare import COLUMNS, SUMMARY_KEYS, scheme_names
from redundancy.schemes import SCHEMES
from redundancy.solver.results import Result
from redundancy.solver.rollout import Trajectory

from helpers import planar_config

SCHEMES_TRIED = ("least-norm", "dp", "global-costate")


def cli(*argv) -> int:
    return main([str(a) for a in argv])


def rows(path: Path) -> list[dict]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def compared(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("compare") / "thesis_horizontal"
    assert cli("compare", "thesis_horizontal", "--schemes", ",".join(SCHEMES_TRIED), "--out", out, "--quiet") == 0
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, tuple[int, Path]]:
    """(exit code, output folder) of ``redundancy run thesis_horizontal --scheme NAME``."""
    base = tmp_path_factory.mktemp("runs")
    return {
        s: (cli("run", "thesis_horizontal", "--scheme", s, "--out", base / s, "--quiet", "--no-figures"), base / s)
        for s in SCHEMES_TRIED
    }


@pytest.mark.slow
def test_compare_table_is_what_run_writes(compared, runs):
    assert sorted(p.name for p in compared.iterdir()) == ["clearance.png", "compare.csv", "compare.md"]
    table = rows(compared / "compare.csv")
    assert list(table[0]) == list(COLUMNS)
    assert [r["scheme"] for r in table] == list(SCHEMES_TRIED)
    for r in table:
        code, folder = runs[r["scheme"]]
        summary = json.loads((folder / "summary.json").read_text())
        assert int(r["exit_code"]) == code
        for column, key in SUMMARY_KEYS.items():
            if column == "solve_time_s":  # a time: measured twice, not equal
                assert float(r[column]) > 0
            elif summary.get(key) is None:
                assert r[column] in ("", "inf")
            else:
                assert float(r[column]) == summary[key], (r["scheme"], column)  # full precision, same run
    by = {r["scheme"]: r for r in table}
    # on the thesis' horizontal path least norm drives link 2 into the ball; the costate scheme
    # (the thesis' own weights, one-step integrator) and the dp oracle clear it
    assert by["least-norm"]["success"] == "false" and float(by["least-norm"]["min_clearance"]) < 0
    assert by["global-costate"]["success"] == "true" and int(by["global-costate"]["iterations"]) > 1
    assert by["dp"]["success"] == "true"
    assert float(by["dp"]["min_clearance"]) >= float(by["global-costate"]["min_clearance"])  # its optimum
    md = (compared / "compare.md").read_text()
    assert all(f"| {s} " in md for s in SCHEMES_TRIED)
    with Image.open(compared / "clearance.png") as image:
        assert image.size[0] <= 650 and image.size[1] > 100


@pytest.mark.slow
def test_joint_speed_integral_against_the_dp_oracle_and_the_csv(runs):
    """The dp oracle's own secondary cost is sum |dq|^2 over its graph's edges: on a path of
    uniform dt it is int |qdot|^2 dt x dt; and the integral recomputed from trajectory.csv."""
    folder = runs["dp"][1]
    summary = json.loads((folder / "summary.json").read_text())
    dt = 0.001  # configs/thesis_horizontal.yaml
    assert summary["joint_speed_integral"] * dt == pytest.approx(summary["dp_cost"], rel=1e-12)
    for scheme in SCHEMES_TRIED:
        folder = runs[scheme][1]
        table = rows(folder / "trajectory.csv")
        total = 0.0
        for a, b in zip(table, table[1:]):
            dq2 = sum((float(b[f"q{j}"]) - float(a[f"q{j}"])) ** 2 for j in (1, 2, 3))
            total += dq2 / (float(b["t"]) - float(a["t"]))
        assert json.loads((folder / "summary.json").read_text())["joint_speed_integral"] == pytest.approx(
            total, rel=1e-12
        )


def _result(times, q) -> Result:
    n = len(times)
    zeros = np.zeros((n, 2))
    tr = Trajectory(
        times=np.asarray(times, float),
        q=np.asarray(q, float),
        x=zeros,
        targets=zeros,
        ee_position=np.zeros((n, 3)),
        clearance=np.zeros((n, 0)),
        witness=np.zeros((n, 0, 3)),
        center=np.zeros((n, 0, 3)),
        min_singular_value=np.ones(n),
        costate=None,
    )
    return Result("test", None, tr, converged=True)


def test_joint_speed_integral_closed_forms():
    # a constant velocity b over uneven steps: int |b|^2 dt = |b|^2 T exactly
    t = np.array([0.0, 0.1, 0.35, 0.4, 1.3])
    b = np.array([0.3, -1.2, 2.0])
    assert _result(t, 0.7 + np.outer(t, b)).joint_speed_integral == pytest.approx(b @ b * 1.3, rel=1e-13)
    # a circle q = (cos wt, sin wt) sampled every h: each chord gives (2 - 2 cos wh) / h, and the
    # sum tends to the continuous w^2 T from below, with relative error (wh)^2 / 12 + O(h^4)
    w, T = 2.0, 3.0
    for n in (10, 100, 1000):
        t = np.linspace(0.0, T, n + 1)
        h = T / n
        value = _result(t, np.column_stack([np.cos(w * t), np.sin(w * t)])).joint_speed_integral
        assert value == pytest.approx(n * (2 - 2 * math.cos(w * h)) / h, rel=1e-10)
        assert 1 - value / (w * w * T) == pytest.approx((w * h) ** 2 / 12, rel=0.02)
    assert _result([0.0], [[1.0, 2.0]]).joint_speed_integral == 0.0


def test_a_scheme_that_cannot_run_is_listed_not_fatal(scene_file, tmp_path, capsys):
    """With an x task the planar arm has two redundant DOF: dp is n/a, the others run."""
    data = planar_config(task=["x"], scheme={"Q": [650]})
    path = scene_file(data)
    out = tmp_path / "out"
    assert cli("compare", path, "--schemes", "least-norm,dp", "--out", out) == 0
    printed = capsys.readouterr().out
    (dp_line,) = [line for line in printed.splitlines() if line.startswith("| dp ")]
    cells = [c.strip() for c in dp_line.strip("|").split("|")]
    assert cells[:3] == ["dp", "n/a", "2"] and cells[-1].startswith("n/a: dp needs exactly one redundant DOF")
    by = {r["scheme"]: r for r in rows(out / "compare.csv")}
    assert by["dp"]["exit_code"] == "2" and by["dp"]["success"] == "false" and by["dp"]["min_clearance"] == ""
    assert by["least-norm"]["exit_code"] == "7" and by["least-norm"]["min_clearance"] != ""  # through the ball
    assert (out / "clearance.png").is_file()


def test_default_schemes_are_the_registry():
    assert scheme_names(None) == list(SCHEMES)
    assert scheme_names(" dp, least-norm,dp ") == ["dp", "least-norm"]


@pytest.mark.parametrize(
    "argv, field",
    [
        (["thesis_horizontal", "--schemes", "least-norm,nope"], "--schemes"),
        (["thesis_horizontal", "--schemes", ","], "--schemes"),
        (["no_such_scene"], "built-in scenes"),
    ],
)
def test_bad_input_is_a_one_line_error(argv, field, tmp_path, capsys):
    out = tmp_path / "out"
    assert cli("compare", *argv, "--out", out) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and field in err and "\n" not in err
    assert not out.exists()


def test_a_broken_scene_fails_for_all(scene_file, tmp_path, capsys):
    data = planar_config()
    data["obstacles"][0]["radius"] = -1.0
    assert cli("compare", scene_file(data), "--schemes", "least-norm", "--out", tmp_path / "out") == 2
    err = capsys.readouterr().err.strip()
    assert "obstacles[0].radius" in err and "\n" not in err
