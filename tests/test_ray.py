"""``redundancy sweep --engine ray``: the same jobs as Ray tasks on a local Ray instance give the
same table and summary as ``--engine local``, and resume the same; without Ray a one-line error.
And the scoreboard (``scoreboard.png`` of a sweep, ``redundancy scoreboard``), drawn from the
same local sweep (it needs no Ray)."""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import pytest
import yaml

from redundancy.cli import main
from redundancy.harness.sweep import TIME_COLUMNS

from helpers import SETS

SHIPPED = SETS / "planar_position"
PROBLEMS = ("planar_position_000", "planar_position_001")
SCHEMES = "least-norm,dp"


def cli(*argv) -> int:
    return main([str(a) for a in argv])


def table(path: Path) -> list[dict]:
    with (path / "results.csv").open(newline="") as f:
        return [{k: v for k, v in r.items() if k not in TIME_COLUMNS} for r in csv.DictReader(f)]


def schemes(path: Path) -> dict:
    """summary.json's per-scheme figures without the times."""
    entries = json.loads((path / "summary.json").read_text())["schemes"]
    return {s: {k: v for k, v in e.items() if "time" not in k} for s, e in entries.items()}


def small_set(folder: Path) -> Path:
    """Two shipped planar problems, their URDF path made absolute."""
    folder.mkdir(parents=True)
    for name in PROBLEMS:
        data = yaml.safe_load((SHIPPED / f"{name}.yaml").read_text())
        data["robot"]["urdf"] = str((SHIPPED / data["robot"]["urdf"]).resolve())
        (folder / f"{name}.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    return folder


@pytest.fixture(scope="module")
def problem_set(tmp_path_factory) -> Path:
    return small_set(tmp_path_factory.mktemp("set") / "planar")


@pytest.fixture(scope="module")
def local(problem_set, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sweep") / "local"
    assert cli("sweep", problem_set, "--schemes", SCHEMES, "--workers", 2, "--out", out, "--quiet") == 0
    return out


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, logging_level="warning")
    yield ray
    ray.shutdown()


@pytest.mark.slow
def test_ray_gives_the_local_table_and_resumes(problem_set, local, local_ray, tmp_path):
    on_ray = tmp_path / "ray"
    assert cli("sweep", problem_set, "--schemes", SCHEMES, "--engine", "ray", "--out", on_ray, "--quiet") == 0
    rows = table(on_ray)
    assert rows == table(local)
    assert [(r["problem"], r["scheme"]) for r in rows] == [(p, s) for p in PROBLEMS for s in ("dp", "least-norm")]
    assert {r["scheme"]: r["success"] for r in rows} == {"dp": "true", "least-norm": "false"}  # can fail
    assert schemes(on_ray) == schemes(local)
    summary = json.loads((on_ray / "summary.json").read_text())
    assert summary["engine"] == "ray" and summary["jobs_run"] == 4
    assert (on_ray / "scoreboard.png").is_file() and not (on_ray / ".jobs").exists()
    # resume on Ray: a row lost is run again, the others are kept
    lines = (on_ray / "results.csv").read_text().splitlines()
    (on_ray / "results.csv").write_text("\n".join(lines[:-1]) + "\n")
    assert cli("sweep", problem_set, "--schemes", SCHEMES, "--engine", "ray", "--out", on_ray, "--quiet") == 0
    assert json.loads((on_ray / "summary.json").read_text())["jobs_run"] == 1
    assert table(on_ray) == table(local)


def test_without_ray_a_one_line_error(problem_set, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    out = tmp_path / "out"
    assert cli("sweep", problem_set, "--schemes", "least-norm", "--engine", "ray", "--out", out) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: --engine: ") and "redundancy[ray]" in err and "\n" not in err
    assert not out.exists()


def test_an_address_needs_the_ray_engine(problem_set, tmp_path, capsys):
    assert cli("sweep", problem_set, "--address", "auto", "--out", tmp_path / "out") == 2
    assert "--address" in capsys.readouterr().err


# --- the scoreboard ---------------------------------------------------------------------------
@pytest.mark.slow
def test_scoreboard_of_sweeps(local, tmp_path, capsys):
    from PIL import Image

    from redundancy.harness.scoreboard import read_summaries, scoreboard_figure
    from redundancy.harness.sweep import summarize

    with Image.open(local / "scoreboard.png") as image:
        assert image.size[0] <= 650
    other = tmp_path / "other"  # a second set: one scheme, half its jobs met the target
    other.mkdir()
    rows = {
        (p, "dp"): {"problem": p, "scheme": "dp", "exit_code": 0, "success": ok, "solve_time_s": t}
        for p, ok, t in (("a", True, 1.0), ("b", False, 3.0))
    }
    (other / "summary.json").write_text(json.dumps({"set": "configs/problems/other", "schemes": summarize(rows)}))
    out = tmp_path / "board"
    assert cli("scoreboard", local, other, "--out", out, "--quiet") == 0
    assert sorted(p.name for p in out.iterdir()) == ["scoreboard.md", "scoreboard.png"]
    md = (out / "scoreboard.md").read_text().splitlines()
    mine = json.loads((local / "summary.json").read_text())["schemes"]
    assert md[2].startswith(f"| planar | dp | 2/2 | 100 % | {mine['dp']['median_solve_time_s']:.3g} |")
    assert md[3].startswith("| planar | least-norm | 0/2 | 0 % |")
    assert md[4] == "| other | dp | 1/2 | 50 % | 2 | 2.8 | - |"
    # one point per (set, scheme) at (median solve time, success rate in %)
    sets = read_summaries([local, other])
    assert list(sets) == ["planar", "other"]
    ax = scoreboard_figure(sets).axes[0]
    points = sorted(
        (float(line.get_xdata()[0]), float(line.get_ydata()[0])) for line in ax.lines if len(line.get_xdata())
    )
    expected = sorted(
        [(mine["dp"]["median_solve_time_s"], 100.0), (mine["least-norm"]["median_solve_time_s"], 0.0), (2.0, 50.0)]
    )
    assert points == expected
    assert cli("scoreboard", tmp_path / "nowhere", "--out", out) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: DIRS: no summary.json in") and "\n" not in err
