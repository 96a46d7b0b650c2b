"""The inputs of BENCHMARKS.md: the generated sets in benchmarks/sets, as benchmarks/report.py's
SETS says (robot, task, count, seed, scene), whole, loadable, and what their command writes."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

import redundancy
from redundancy.cli import main
from redundancy.harness.scene_text import _repo_root

ROOT = Path(__file__).resolve().parent.parent
SETS_DIR = ROOT / "benchmarks" / "sets"
_spec = importlib.util.spec_from_file_location("report", ROOT / "benchmarks" / "report.py")
report = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(report)
SETS = {spec[0]: spec for spec in report.SETS}


def test_the_sets_folder_holds_exactly_the_reports_sets():
    assert report.SET_ROOT == SETS_DIR
    assert sorted(p.name for p in SETS_DIR.iterdir() if p.is_dir()) == sorted(SETS)


@pytest.mark.parametrize("name", sorted(SETS))
def test_a_set_is_whole_and_made_as_the_report_says(name):
    _, robot, task, count, seed, scene = SETS[name]
    folder = SETS_DIR / name
    index = json.loads((folder / "index.json").read_text())
    assert (index["robot"], index["task"], index["seed"], index.get("scene", "sphere")) == (robot, task, seed, scene)
    entries = index["problems"]
    assert [e["name"] for e in entries] == [f"{name}_{i:03d}" for i in range(count)]
    listed = set()
    for entry in entries:
        assert entry["meta"]["seed"] == seed and entry["meta"]["index"] == int(entry["name"][-3:])
        listed |= {entry["file"], entry["witness"]}
        segments = yaml.safe_load((folder / entry["file"]).read_text())["path"]["segments"]
        assert np.load(folder / entry["witness"]).shape[0] == segments + 1  # one row per path point
    files = {p.name for p in folder.iterdir()} - {"index.json"}
    meshes = {f for f in files if f.endswith(".obj")}
    assert files - meshes == listed  # nothing missing, nothing left over
    for entry in (entries[0], entries[-1]):  # relative URDF and mesh paths resolve here
        assert redundancy.load(folder / entry["file"]).name == entry["name"]


@pytest.mark.parametrize("name", ["panda_clutter_position", "kinova_clutter_position"])
def test_the_shipped_clutter_problems_are_the_first_of_the_benchmark_sets(name):
    shipped = ROOT / "configs" / "problems" / name
    files = sorted(p.name for p in shipped.iterdir() if p.name != "index.json")
    assert files
    for file in files:
        assert (shipped / file).read_bytes() == (SETS_DIR / name / file).read_bytes(), file


@pytest.mark.slow
@pytest.mark.parametrize("name", ["panda_position", "kinova_position", "planar_position", "panda_pose"])
def test_a_sets_first_problem_is_what_its_command_writes(name, tmp_path):
    # problem i draws from numpy.random.default_rng([seed, i]): --count 1 writes problem 0 of the set
    _, robot, task, _, seed, scene = SETS[name]
    out = tmp_path / "sets" / name  # the same depth below a folder as benchmarks/sets/NAME
    argv = ["problems", "generate", "--robot", robot, "--task", task, "--count", "1", "--seed", str(seed)]
    assert main([*argv, "--scene", scene, "--out", str(out), "--quiet"]) == 0
    for file in sorted(p.name for p in out.iterdir() if p.name != "index.json"):
        shipped = SETS_DIR / name / file
        if file.endswith(".npy"):  # the same motion to rounding (numpy builds differ in the last bit)
            np.testing.assert_allclose(np.load(out / file), np.load(shipped), rtol=0, atol=1e-12)
        else:
            written = (out / file).read_text().replace((_repo_root().resolve() / "urdf").as_posix(), "../../../urdf")
            assert written == shipped.read_text(), file


def test_the_readme_scoreboard_is_written_from_the_sweeps(tmp_path, monkeypatch):
    # one set's sweep: least norm 0.1 s and 0.2 s; the global scheme 2 s (20x) and 6 s (30x), one passed
    sweep = tmp_path / "sweeps" / "panda_position"
    sweep.mkdir(parents=True)
    rows = ["problem,scheme,success,solve_time_s"]
    for problem, least, costate, passed in (("p0", 0.1, 2.0, "true"), ("p1", 0.2, 6.0, "false")):
        rows += [f"{problem},least-norm,false,{least}", f"{problem},global-costate,{passed},{costate}"]
        rows += [f"{problem},qp-dampers,true,{least}", f"{problem},gradient-projection,false,{least}"]
    (sweep / "results.csv").write_text("\n".join(rows) + "\n")
    table = report.readme_scoreboard(tmp_path)
    assert table[2] == "| Panda position (50, 41) | **1/2, 25x** | 2/2, 1x | 0/2, 1x | 0/2 |"
    assert len(table) == 3  # the sets with no sweep are left out
    readme = tmp_path / "README.md"
    readme.write_text(f"before\n{report.README_MARKS[0]}\nold\n{report.README_MARKS[1]}\nafter\n")
    monkeypatch.setattr(report, "ROOT", tmp_path)
    report.write_readme_scoreboard(tmp_path)
    lines = ["before", report.README_MARKS[0], *table, report.README_MARKS[1], "after"]
    assert readme.read_text() == "\n".join(lines) + "\n"


def test_the_readme_has_the_scoreboards_marks():
    text = (ROOT / "README.md").read_text()
    begin, end = (text.index(mark) for mark in report.README_MARKS)
    assert begin < end


def test_the_report_is_stamped_with_the_commit_its_steps_ran_at(tmp_path):
    (tmp_path / "commits.json").write_text(json.dumps({"sweep a": "abc1234", "bench": "abc1234"}))
    text = report.render(tmp_path, 5400.0)
    assert "The figures at commit `abc1234` on " in text and "ran its steps in 1.5 h" in text
    assert "another commit" not in text
    (tmp_path / "commits.json").write_text(json.dumps({"sweep a": "abc1234", "bench": "def5678"}))
    text = report.render(tmp_path, None)
    assert f"at commit `{report._commit()}`" in text and "sweep a at `abc1234`; bench at `def5678`" in text
