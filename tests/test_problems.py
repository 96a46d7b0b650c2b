"""Generated problem sets (redundancy.harness): reproducible, feasible by construction, and the
sweep over them: the same table with 1 or 2 workers, resumable, every job a row."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
import yaml

import redundancy
from redundancy.cli import main
from redundancy.harness.generate import ROBOTS
from redundancy.harness.sweep import COLUMNS, TIME_COLUMNS, Job, failed_row, summarize, sweep
from redundancy.harness.table import write_table
from redundancy.solver.checks import check_motion

from helpers import cut_writes, witness_clearance

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / "configs" / "problems"
SETS = {"planar_position": 12, "panda_position": 6, "kinova_position": 4, "panda_pose": 4}


def cli(*argv) -> int:
    """The redundancy command line."""
    return main([str(a) for a in argv])  # the redundancy command itself


def rows(path: Path) -> list[dict]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def without_times(table: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in TIME_COLUMNS} for r in table]


@pytest.fixture(scope="module")
def planar_set(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("planar") / "set"
    assert cli("problems", "generate", "--robot", "planar", "--count", 2, "--seed", 7, "--out", out, "--quiet") == 0
    return out


@pytest.fixture(scope="module")
def swept(planar_set, tmp_path_factory) -> Path:
    """A least-norm sweep of the planar set with 2 workers."""
    out = tmp_path_factory.mktemp("sweep") / "two"
    assert cli("sweep", planar_set, "--schemes", "least-norm", "--workers", 2, "--out", out, "--quiet") == 0
    return out


# --- generation -------------------------------------------------------------------------------
def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.mark.slow
def test_generation_is_reproducible(tmp_path):
    for robot in ("planar", "panda"):
        a, b, c = (tmp_path / robot / n for n in "abc")
        for out, seed in ((a, 2), (b, 2), (c, 11)):
            assert (
                cli("problems", "generate", "--robot", robot, "--count", 1, "--seed", seed, "--out", out, "--quiet")
                == 0
            )
        assert _files(a) == _files(b)  # byte-identical: YAML, witness and index.json
        assert _files(a).keys() == _files(c).keys()
        assert all(_files(a)[n] != _files(c)[n] for n in _files(a))


def test_generation_gives_up_clearly_after_its_attempts(tmp_path, capsys):
    # problem 0 of seed 1 takes 2 starts (configs/problems/planar_position: meta.attempts)
    shipped = yaml.safe_load((SHIPPED / "planar_position" / "planar_position_000.yaml").read_text())
    assert shipped["meta"]["attempts"] == 2
    assert (
        cli(
            "problems",
            "generate",
            "--robot",
            "planar",
            "--count",
            1,
            "--seed",
            1,
            "--max-attempts",
            1,
            "--out",
            tmp_path,
        )
        == 3
    )
    err = capsys.readouterr().err.strip()
    assert (
        err.startswith(
            "error: problem 0 of seed 1 (planar, position): no start, witness and sphere met every rule in 1 attempts ("
        )
        and "\n" not in err
    )
    assert not list(tmp_path.glob("*.yaml"))


def _normalized(path: Path) -> str:
    """A YAML file's text with its urdf path (relative in the repository, absolute elsewhere,
    e.g. into the installed package's copy) reduced to the file it names, which must exist."""
    lines = []
    for line in path.read_text().splitlines():
        if line.startswith("  urdf: "):
            urdf = (path.parent / line.split(": ", 1)[1]).resolve()
            assert urdf.is_file(), urdf
            line = "  urdf: " + urdf.name
        lines.append(line)
    return "\n".join(lines)


@pytest.mark.slow
def test_shipped_planar_set_is_what_its_command_writes(tmp_path):
    # configs/problems/README.md: --robot planar --count 12 --seed 1; problem i does not depend
    # on --count, so the first two are regenerated here
    assert (
        cli("problems", "generate", "--robot", "planar", "--count", 2, "--seed", 1, "--out", tmp_path, "--quiet") == 0
    )
    for name in ("planar_position_000", "planar_position_001"):
        assert _normalized(tmp_path / f"{name}.yaml") == _normalized(SHIPPED / "planar_position" / f"{name}.yaml")
        # the same motion to rounding: numpy builds differ in the last bit (4e-16 rad seen)
        np.testing.assert_allclose(
            np.load(tmp_path / f"{name}.witness.npy"),
            np.load(SHIPPED / "planar_position" / f"{name}.witness.npy"),
            rtol=0,
            atol=1e-12,
        )


def _ball_clearance(problem, qs: np.ndarray, ball: dict) -> float:
    """Minimum distance over the path from every robot geometry to the YAML's sphere ``ball``, by
    coal (independent of the generator's capsule math): the sphere built from the YAML itself."""
    gm = problem.proximity.geometry_model
    assert [g.name for g in gm.geometryObjects if g.name.split("/")[0] == ball["name"]] == [ball["name"]]
    assert [o.name for o in problem.obstacles] == [ball["name"]]  # every other geometry is the robot's
    sphere = (coal.Sphere(ball["radius"]), coal.Transform3s(np.eye(3), np.array(ball["center"], dtype=float)))
    return witness_clearance(problem, qs, [sphere])


def _tracking(problem, qs: np.ndarray) -> float:
    """Largest task error of a joint trajectory against the path (position and orientation)."""
    robot = problem.robot
    model, data = robot.model, robot.model.createData()
    rows = np.asarray(robot.task_rows)
    targets = problem.path.targets
    worst = 0.0
    for q, target in zip(qs, targets):
        pin.framesForwardKinematics(model, data, q)
        oMf = data.oMf[robot.ee_frame_id]
        err = list(target[: int(np.sum(rows < 3))] - oMf.translation[rows[rows < 3]])
        if np.any(rows >= 3):
            err += list(pin.log3(pin.exp3(target[-3:]) @ oMf.rotation.T))
        worst = max(worst, float(np.linalg.norm(err)))
    return worst


def _check_set(folder: Path, count: int) -> tuple[list[float], list[float]]:
    index = json.loads((folder / "index.json").read_text())
    assert len(index["problems"]) == count
    scale = ROBOTS[index["robot"]].scale
    least, witness = [], []
    for entry in index["problems"]:
        path = folder / entry["file"]
        raw = yaml.safe_load(path.read_text())
        meta = raw["meta"]
        assert meta == entry["meta"]
        target = meta["clearance_target"]
        assert raw["scheme"] == {"name": "global-costate", "clearance_target": target}
        problem = redundancy.load(path, scheme="least-norm")
        result = redundancy.solve(problem)
        ln = float(result.trajectory.clearance.min())
        assert -0.04 * scale - 1e-9 <= ln <= -0.01 * scale + 1e-9  # least norm collides by 1-4 cm
        assert abs(ln - meta["least_norm_min_clearance"]) <= 1e-6 * scale
        qs = np.load(folder / meta["witness"])
        assert qs.shape == (len(problem.path.targets), problem.robot.model.nq)
        assert np.array_equal(qs[0], raw["robot"]["q0"])
        reach = problem.robot.reach
        assert _tracking(problem, qs) <= 1e-9 * reach  # on every path point
        assert np.all(qs >= problem.robot.lower_limits) and np.all(qs <= problem.robot.upper_limits)
        # within the robot's speed, step and acceleration limits at the path's timing (measured
        # here), and clear of itself (the verdict's self pairs)
        limits, dt = problem.limits, problem.path.dt
        assert problem.path.duration == pytest.approx(1.0) and limits.enforced
        steps = np.abs(np.diff(qs, axis=0))
        assert np.all(steps <= limits.velocity * dt * (1 + 1e-9)) and np.all(steps <= limits.max_step * (1 + 1e-9))
        assert np.all(np.abs(np.diff(qs, n=2, axis=0)) <= limits.acceleration * dt**2 * (1 + 1e-9))
        assert check_motion(problem, qs)["self_clearance"].passed
        (ball,) = raw["obstacles"]
        w = _ball_clearance(problem, qs, ball)
        assert w >= target and abs(w - meta["witness_min_clearance"]) <= 1e-5 * scale
        assert _ball_clearance(problem, qs[:1], ball) >= 0.03 * scale  # the start is clear
        assert ball["shape"] == "sphere" and 0.04 * scale <= ball["radius"] <= 0.08 * scale
        least.append(ln)
        witness.append(w)
    return least, witness


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SETS))
def test_shipped_sets_are_feasible_by_construction(name):
    _check_set(SHIPPED / name, SETS[name])


@pytest.mark.slow
def test_generated_set_is_feasible_by_construction(planar_set):
    _check_set(planar_set, 2)


# --- the sweep --------------------------------------------------------------------------------
@pytest.mark.slow
def test_sweep_table_same_with_one_or_two_workers(planar_set, swept, tmp_path):
    one = tmp_path / "one"
    assert (
        cli("sweep", planar_set, "--schemes", "least-norm", "--workers", 1, "--out", one, "--keep-runs", "--quiet") == 0
    )
    assert sorted(p.parent.parent.name for p in one.glob("runs/*/least-norm/summary.json")) == [
        "planar_position_000",
        "planar_position_001",
    ]
    assert sorted(p.name for p in swept.iterdir()) == ["results.csv", "scoreboard.png", "summary.json", "sweep.log"]
    table = rows(swept / "results.csv")
    assert list(table[0]) == list(COLUMNS)
    assert without_times(rows(one / "results.csv")) == without_times(table)
    assert [(r["problem"], r["scheme"]) for r in table] == [
        ("planar_position_000", "least-norm"),
        ("planar_position_001", "least-norm"),
    ]
    for r in table:  # least norm runs fine and hits the sphere: exit 7, a collision, no success
        meta = yaml.safe_load((planar_set / f"{r['problem']}.yaml").read_text())["meta"]
        assert r["exit_code"] == "7" and r["success"] == "false" and r["failed_checks"] == "clearance"
        assert float(r["min_clearance"]) == pytest.approx(meta["least_norm_min_clearance"], abs=1e-6)
        assert float(r["clearance_target"]) == meta["clearance_target"]
    summary = json.loads((swept / "summary.json").read_text())["schemes"]["least-norm"]
    assert summary["jobs"] == 2 and summary["successes"] == 0 and summary["success_rate"] == 0.0
    assert summary["median_solve_time_vs_least_norm"] == 1.0


@pytest.mark.slow
def test_killed_sweep_resumes(planar_set, swept, tmp_path):
    out = tmp_path / "resumed"
    shutil.copytree(swept, out)
    whole = (out / "results.csv").read_text().splitlines()
    # a sweep killed after its first job, while writing the second row
    (out / "results.csv").write_text("\n".join(whole[:2]) + "\n" + whole[2][:25])
    log_before = (out / "sweep.log").read_text().splitlines()
    assert cli("sweep", planar_set, "--schemes", "least-norm", "--workers", 2, "--out", out, "--quiet") == 0
    new = (out / "sweep.log").read_text().splitlines()[len(log_before) :]
    assert [line.split("\t")[:2] for line in new] == [["planar_position_001", "least-norm"]]
    assert without_times(rows(out / "results.csv")) == without_times(rows(swept / "results.csv"))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["jobs"] == 2 and summary["jobs_run"] == 1
    # a second rerun has nothing left to do
    assert cli("sweep", planar_set, "--schemes", "least-norm", "--out", out, "--quiet") == 0
    assert len((out / "sweep.log").read_text().splitlines()) == len(log_before) + 1


@pytest.mark.slow
def test_timed_out_job_is_a_row(planar_set, tmp_path):
    out = tmp_path / "timeout"
    assert (
        cli("sweep", planar_set, "--schemes", "least-norm", "--workers", 2, "--timeout", 0.05, "--out", out, "--quiet")
        == 0
    )
    table = rows(out / "results.csv")
    assert len(table) == 2
    for r in table:
        assert r["exit_code"] == "-1" and r["success"] == "false"
        assert r["error"] == "timeout after 0.05 s" and r["min_clearance"] == ""


@pytest.mark.slow
def test_failed_job_is_a_row_with_its_error(tmp_path):
    folder = tmp_path / "broken"
    folder.mkdir()
    (folder / "bad.yaml").write_text("robot: {urdf: nowhere.urdf}\n")
    out = tmp_path / "out"
    assert cli("sweep", folder, "--schemes", "least-norm", "--workers", 1, "--out", out, "--quiet") == 0
    (r,) = rows(out / "results.csv")
    assert r["problem"] == "bad" and r["exit_code"] == "2" and r["success"] == "false"
    assert r["error"].startswith("error: ") and "\n" not in r["error"]
    assert json.loads((out / "summary.json").read_text())["schemes"]["least-norm"]["exit_codes"] == {"2": 1}


def test_a_job_killed_while_writing_leaves_no_staging_folder_in_the_kept_runs(tmp_path, monkeypatch):
    """With --keep-runs a job killed by its timeout while writing leaves its run's staging folder
    (io.output's staged_directory) in runs/<problem>/; the sweep removes it, and only it: another
    scheme's run of the same problem may be writing beside it."""
    from redundancy.harness import sweep as sweep_module
    from redundancy.io.output import staged_directory

    other = tmp_path / "runs" / "p" / ".dp.partial-writing"  # another scheme's, still being written
    other.mkdir(parents=True)
    kept, stages = [], []

    def killed(command, **kwargs):  # the job's `redundancy run`, killed inside its staged writing
        writing = staged_directory(Path(command[command.index("--out") + 1]))
        stages.append(writing.__enter__())
        kept.append(writing)  # never exited, as a killed process never exits it
        (stages[-1] / "summary.json").write_text("{")
        raise sweep_module.subprocess.TimeoutExpired(command, kwargs["timeout"])

    monkeypatch.setattr(sweep_module.subprocess, "run", killed)
    job = Job("p", "least-norm", tmp_path / "p.yaml", 0.25)
    row = sweep_module.run_job(job, out=tmp_path, timeout=0.5, keep_runs=True)
    assert row["error"] == "timeout after 0.5 s" and len(stages) == 1
    assert stages[0].parent == other.parent and not stages[0].exists()
    assert [p.name for p in other.parent.iterdir()] == [other.name]


def _swept_set(tmp_path: Path) -> tuple[Path, Path]:
    """A one-problem set and a sweep folder that has already recorded its one job (nothing to run)."""
    folder = tmp_path / "set"
    folder.mkdir()
    (folder / "p.yaml").write_text("meta: {clearance_target: 0.25}\n")
    out = tmp_path / "out"
    out.mkdir()
    job = Job("p", "least-norm", folder / "p.yaml", 0.25)
    write_table(out / "results.csv", {job.key: failed_row(job, "recorded earlier")})
    return folder, out


@pytest.mark.parametrize("before", [None, '{"jobs": 7}\n'])
def test_a_sweep_cut_while_writing_its_summary_leaves_the_previous_one(before, tmp_path, monkeypatch):
    """summary.json is written whole or not at all: a write cut halfway leaves the previous file
    (or none), never half a JSON document, and no staging file behind."""
    folder, out = _swept_set(tmp_path)
    whole = sweep(folder, schemes="least-norm", out=out, figure=False, show_progress=False)
    assert (whole["jobs"], whole["jobs_run"]) == (1, 0)  # the set up runs no job: only the writing is tested
    assert json.loads((out / "summary.json").read_text())["schemes"]["least-norm"]["exit_codes"] == {"1": 1}
    if before is None:
        (out / "summary.json").unlink()
    else:
        (out / "summary.json").write_text(before)
    table = (out / "results.csv").read_bytes()

    write_bytes = Path.write_bytes
    halves = cut_writes(monkeypatch, starting=b"{")  # JSON only: results.csv is written whole

    def cut_text(path, text, *args, **kwargs):  # a write in place, cut the same way
        write_bytes(path, text.encode()[: len(text) // 2])
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Path, "write_text", cut_text)
    with pytest.raises(OSError, match="No space left"):
        sweep(folder, schemes="least-norm", out=out, figure=False, show_progress=False)
    monkeypatch.undo()
    if before is None:
        assert not (out / "summary.json").exists()
    else:
        assert (out / "summary.json").read_text() == before
    assert (out / "results.csv").read_bytes() == table
    kept = {"results.csv", "sweep.log"} | ({"summary.json"} if before else set())
    assert {p.name for p in out.iterdir()} == kept  # no staging file left behind
    assert len(halves) == 1 and halves[0].startswith(b"{")  # the summary's write was the one cut


def test_summary_per_scheme():
    def row(problem, scheme, success, t):
        return {"problem": problem, "scheme": scheme, "exit_code": 0, "success": success, "solve_time_s": t}

    table = {
        (r["problem"], r["scheme"]): r
        for r in [
            row("a", "least-norm", False, 1.0),
            row("b", "least-norm", False, 2.0),
            row("c", "least-norm", False, 3.0),
            row("a", "global-costate", True, 2.0),
            row("b", "global-costate", True, 4.0),
            row("c", "global-costate", False, 9.0),
        ]
    }
    s = summarize(table)
    gc = s["global-costate"]
    assert (gc["jobs"], gc["successes"]) == (3, 2) and gc["success_rate"] == pytest.approx(2 / 3)
    assert gc["median_solve_time_s"] == 4.0 and gc["p90_solve_time_s"] == pytest.approx(8.0)
    assert gc["median_solve_time_vs_least_norm"] == pytest.approx(4.0 / 2.0)
    assert s["least-norm"]["success_rate"] == 0.0


@pytest.mark.parametrize(
    "argv, field",
    [
        (["problems", "generate", "--robot", "planar", "--task", "pose", "--count", 1, "--seed", 0], "--task"),
        (["problems", "generate", "--robot", "panda", "--count", 0, "--seed", 0], "--count"),
        (["problems", "generate", "--robot", "panda", "--count", 1, "--seed", -1], "--seed"),
        (
            ["problems", "generate", "--robot", "panda", "--count", 1, "--seed", 0, "--clearance-target", -0.1],
            "--clearance-target",
        ),
        (["sweep", "nowhere", "--workers", 1], "SET_DIR"),
        (["sweep", SHIPPED / "planar_position", "--workers", 0], "--workers"),
        (["sweep", SHIPPED / "planar_position", "--timeout", 0], "--timeout"),
        (["sweep", SHIPPED / "planar_position", "--schemes", ","], "--schemes"),
    ],
)
def test_bad_arguments_are_one_line_errors(argv, field, tmp_path, capsys):
    assert cli(*argv, "--out", tmp_path / "out") == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and f"{field}:" in err and "\n" not in err
