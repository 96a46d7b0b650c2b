"""Sweep schemes over a problem set: every (problem, scheme) job as one ``redundancy run``.

Each job runs ``python -m redundancy run CONFIG --scheme S --out JOB_DIR --quiet --no-figures`` in its own
process (a pool of ``workers`` threads keeps that many running, or Ray tasks on a cluster:
:mod:`redundancy.harness.engines`), so a crash, a hang or a change of the library's internals
cannot take the sweep down: the exit code
comes from the command (0 ok, 2 bad input, 3 not converged, 4 clearance target not met, 5 path
not followed, 1 a bug or a crash, -1 timed out) and the figures from its summary.json. JOB_DIR
is a temporary folder under ``DIR/.jobs`` removed after the job, or with ``keep_runs``
``DIR/runs/<problem>/<scheme>`` (trajectory.csv, summary.json, figures) kept.

``DIR/results.csv`` gets one row per job (``COLUMNS``) as each job ends (flushed), so a killed
sweep keeps its rows; a rerun with the same DIR skips the jobs recorded there (resume) and
rewrites the table sorted by (problem, scheme), ``DIR/summary.json`` and ``DIR/scoreboard.png``
(success rate against median solve time per scheme). ``DIR/sweep.log``
gets one line per job run. A job succeeds when its exit code is 0, its verdict passed (summary's
``passed``: every check of redundancy.solver.checks, tracking, clearance, self clearance, joint
limits, speed, acceleration, step) and its minimum clearance is at least the problem's clearance
target (``meta.clearance_target``, else ``scheme.clearance_target``, else 0): the same target for
every scheme of the sweep, also those not told it. ``failed_checks`` names the checks that failed.
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml

from ..errors import ConfigError
from ..files import leftover_staging
from ..io.output import write_json
from .engines import EngineSession, check_engine, run_jobs
from .table import COLUMNS, TIME_COLUMNS, csv_cell, read_table, summarize, write_table

__all__ = [
    "COLUMNS",
    "TIME_COLUMNS",
    "Job",
    "find_problems",
    "clearance_target",
    "succeeded",
    "run_job",
    "sweep",
    "read_table",
    "summarize",
    "failed_row",
    "csv_cell",
    "scheme_list",
]

TIMEOUT_EXIT = -1

_NAME = re.compile(r"^[A-Za-z0-9_.\-]+$")


@dataclass(frozen=True)
class Job:
    """One (problem, scheme) run: the config file and the clearance the problem asks for."""

    problem: str
    scheme: str
    config: Path
    clearance_target: float  #: model units

    @property
    def key(self) -> tuple[str, str]:
        return (self.problem, self.scheme)


# --- the set ----------------------------------------------------------------------------------
def clearance_target(config: Path) -> float:
    """The problem's clearance target: meta, else scheme, else 0 (a malformed file: 0; its job
    then fails with exit code 2 from the command)."""
    try:
        raw = yaml.safe_load(config.read_text())
    except (OSError, yaml.YAMLError, UnicodeDecodeError):
        return 0.0
    if not isinstance(raw, dict):
        return 0.0
    for block in ("meta", "scheme"):
        value = raw.get(block)
        if (
            isinstance(value, dict)
            and isinstance(value.get("clearance_target"), (int, float))
            and not isinstance(value.get("clearance_target"), bool)
        ):
            return float(value["clearance_target"])
    return 0.0


def find_problems(set_dir: str | Path) -> list[tuple[str, Path, float]]:
    """(name, config, clearance target) of each problem of a set folder, sorted by name: the
    files listed in its index.json, or else every *.yaml in it."""
    folder = Path(set_dir)
    if not folder.is_dir():
        raise ConfigError(f"problem set folder not found: {folder}", field="SET_DIR")
    index = folder / "index.json"
    if index.is_file():
        try:
            files = [folder / p["file"] for p in json.loads(index.read_text())["problems"]]
        except (ValueError, KeyError, TypeError) as exc:
            raise ConfigError(f"malformed index.json ({exc})", field="SET_DIR", source=str(index)) from None
        missing = [f.name for f in files if not f.is_file()]
        if missing:
            raise ConfigError(
                f"index.json lists missing files: {', '.join(missing)}", field="SET_DIR", source=str(index)
            )
    else:
        files = sorted(folder.glob("*.yaml"))
    if not files:
        raise ConfigError(f"no problems in {folder} (no index.json, no *.yaml)", field="SET_DIR")
    names = [f.stem for f in files]
    if len(set(names)) != len(names):
        raise ConfigError(f"problem names repeat in {folder}", field="SET_DIR")
    return sorted((f.stem, f.resolve(), clearance_target(f)) for f in files)


# --- one job ----------------------------------------------------------------------------------
def _environment() -> dict[str, str]:
    """The job's environment: this redundancy package first on the path, one BLAS thread."""
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parent.parent.parent)
    env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
    for key in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        env.setdefault(key, "1")
    env.setdefault("MPLBACKEND", "Agg")
    return env


def _one_line(stderr: str) -> str:
    """The line of a failed job's stderr that says why: its last ``error:`` line, else its last."""
    lines = [line.strip() for line in stderr.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith("error:")]
    line = (errors or lines or [""])[-1]
    line = re.sub(r" \(results written to [^)]*\)$", "", line)  # the job's scratch folder: no part of why
    return line[:400]


def _float(value) -> float | None:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def run_job(
    job: Job, *, out: Path, timeout: float | None = None, keep_runs: bool = False, env: dict[str, str] | None = None
) -> dict:
    """Run one job as ``python -m redundancy run`` in the sweep folder ``out``; its row."""
    if keep_runs:
        job_dir = out / "runs" / job.problem / job.scheme
        if job_dir.exists():
            shutil.rmtree(job_dir)
        job_dir.parent.mkdir(parents=True, exist_ok=True)
        try:
            return _run(job, job_dir, timeout=timeout, env=env)
        finally:
            for staging in leftover_staging(job_dir.parent, job.scheme):  # left by a timeout
                shutil.rmtree(staging, ignore_errors=True)
    (out / ".jobs").mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp(prefix=f"{job.problem}.{job.scheme}.", dir=out / ".jobs"))
    try:
        return _run(job, scratch / "run", timeout=timeout, env=env)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def _run(job: Job, out: Path, *, timeout: float | None, env: dict[str, str] | None) -> dict:
    """The row of one ``redundancy run`` into ``out``: its exit code, stderr and summary.json."""
    command = [
        sys.executable,
        "-m",
        "redundancy",
        "run",
        str(job.config),
        "--scheme",
        job.scheme,
        "--out",
        str(out),
        "--quiet",
        "--no-figures",
    ]
    row = {c: None for c in COLUMNS}
    row.update(problem=job.problem, scheme=job.scheme, clearance_target=job.clearance_target, success=False)
    start = time.perf_counter()
    try:
        done = subprocess.run(
            command,
            capture_output=True,
            text=True,
            timeout=timeout,
            env=env or _environment(),
            stdin=subprocess.DEVNULL,
        )
    except subprocess.TimeoutExpired:
        row.update(
            exit_code=TIMEOUT_EXIT, error=f"timeout after {timeout:g} s", wall_time_s=time.perf_counter() - start
        )
        return row
    except OSError as exc:
        row.update(exit_code=1, error=f"cannot start the job: {exc}", wall_time_s=time.perf_counter() - start)
        return row
    row["wall_time_s"] = time.perf_counter() - start
    code = done.returncode
    if code < 0:  # killed by a signal: a crash
        row.update(
            exit_code=1,
            error=f"killed by signal {-code}" + (f": {_one_line(done.stderr)}" if done.stderr.strip() else ""),
        )
    else:
        row["exit_code"] = code
        if code != 0:
            row["error"] = _one_line(done.stderr) or f"exit code {code}"
    summary_path = out / "summary.json"
    summary = None
    if summary_path.is_file():
        try:
            summary = json.loads(summary_path.read_text())
        except (OSError, ValueError):
            summary = None
    if isinstance(summary, dict):
        clearance = summary.get("min_clearance", None)
        row["min_clearance"] = math.inf if clearance is None else _float(clearance)
        for key in ("max_tracking_error", "joint_limit_violation", "min_self_clearance"):
            row[key] = _float(summary.get(key))
        checks = summary.get("checks") if isinstance(summary.get("checks"), dict) else {}
        for key, check in (
            ("max_speed_ratio", "speed"),
            ("max_acceleration_ratio", "acceleration"),
            ("max_joint_step", "step"),
        ):
            row[key] = _float((checks.get(check) or {}).get("value"))
        failed = checks.get("failed")
        row["failed_checks"] = " ".join(failed) if isinstance(failed, list) else None
        for key in ("iterations", "rollouts"):
            value = summary.get(key)
            row[key] = int(value) if isinstance(value, int) and not isinstance(value, bool) else None
        row["solve_time_s"] = _float(summary.get("wall_time_s"))
        row["success"] = succeeded(row["exit_code"], summary, job.clearance_target)
    elif row["exit_code"] == 0:
        row["error"] = "exit code 0 but no summary.json"
    return row


def succeeded(exit_code: int, summary: dict, clearance_target: float) -> bool:
    """A run's success: exit code 0, its verdict passed (summary's ``passed``), its path followed
    and its minimum clearance (None in summary.json: no obstacle, inf) at least ``clearance_target``."""
    clearance = summary.get("min_clearance", None)
    clearance = math.inf if clearance is None else _float(clearance)
    return bool(
        exit_code == 0
        and summary.get("passed") is True
        and clearance is not None
        and clearance >= clearance_target
        and summary.get("path_followed") is True
    )


# --- the sweep --------------------------------------------------------------------------------
def scheme_list(schemes: str | Sequence[str]) -> list[str]:
    """The scheme names in ``schemes`` (comma-separated or a list), in order, each once; none at
    all is a one-line error naming ``--schemes``."""
    names = [s.strip() for s in (schemes.split(",") if isinstance(schemes, str) else schemes)]
    names = list(dict.fromkeys(s for s in names if s))
    if not names:
        raise ConfigError("give at least one scheme name", field="--schemes")
    return names


def _schemes(schemes) -> list[str]:
    """The sweep's schemes: any name a ``redundancy run --scheme`` may be given (an unknown one
    is each job's exit code 2)."""
    names = scheme_list(schemes)
    for name in names:
        if not _NAME.match(name):
            raise ConfigError(f"not a scheme name: {name!r}", field="--schemes")
    return names


def failed_row(job: Job, message: str) -> dict:
    """The row of a job that gave no result of its own (exit code 1, ``message`` as its error)."""
    row = {c: None for c in COLUMNS}
    row.update(
        problem=job.problem,
        scheme=job.scheme,
        clearance_target=job.clearance_target,
        success=False,
        exit_code=1,
        error=message,
        wall_time_s=0.0,
    )
    return row


def sweep(
    set_dir: str | Path,
    *,
    schemes="least-norm,global-costate",
    workers: int | None = 1,
    out: str | Path,
    timeout: float | None = None,
    keep_runs: bool = False,
    show_progress: bool | None = None,
    engine: str = "local",
    address: str | None = None,
    figure: bool = True,
) -> dict:
    """Run every (problem, scheme) job of ``set_dir`` not yet in ``out/results.csv``, ``workers``
    at a time (``timeout`` s each, default none); rewrite the table and ``out/summary.json``.
    ``keep_runs``: keep each job's outputs in ``out/runs/<problem>/<scheme>``.
    ``engine``: ``local`` (threads here; ``workers`` None: one per CPU) or ``ray`` (Ray tasks
    at ``address``; ``workers`` None: as many as the cluster runs), see
    :mod:`redundancy.harness.engines`; the same rows either way.
    ``figure``: also write ``out/scoreboard.png``, whole or not at all (:mod:`redundancy.harness.scoreboard`).
    Returns the summary (per scheme, see :func:`summarize`) with ``jobs`` (every row) and
    ``jobs_run`` (the jobs this call ran; the other rows come from the table).
    ``show_progress``: a tqdm bar on stderr (default: when stderr is a terminal)."""
    names = _schemes(schemes)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ConfigError(f"must be a positive integer (got {workers!r})", field="--workers")
    if workers is None and engine == "local":
        workers = os.cpu_count() or 1
    if timeout is not None and not (0 < timeout < math.inf):
        raise ConfigError(f"must be a positive number of seconds (got {timeout!r})", field="--timeout")
    check_engine(engine, address)  # a missing extra is an error before any file is written
    problems = find_problems(set_dir)
    out = Path(out).resolve()  # absolute: a Ray worker may start elsewhere
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{out} exists and is not a folder", field="--out")
    table_path, log_path = out / "results.csv", out / "sweep.log"
    rows: dict[tuple[str, str], dict] = dict(read_table(table_path))
    jobs = [Job(name, scheme, config, target) for name, config, target in problems for scheme in names]
    pending = [job for job in jobs if job.key not in rows]
    session = EngineSession(engine, address, active=bool(pending))  # Ray: connected now, or an error
    out.mkdir(parents=True, exist_ok=True)
    write_table(table_path, rows)  # clean: a line cut short by a kill is gone before appending
    # a Ray worker makes its own environment (its node's package and interpreter)
    kwargs = {
        "out": out,
        "timeout": timeout,
        "keep_runs": keep_runs,
        "env": _environment() if engine == "local" else None,
    }
    from tqdm import tqdm

    show = sys.stderr.isatty() if show_progress is None else show_progress
    start = time.perf_counter()
    with (
        session,
        tqdm(total=len(pending), desc="sweep", unit="job", file=sys.stderr, disable=not show) as bar,
        table_path.open("a", newline="") as table,
        log_path.open("a") as log,
    ):
        writer = csv.writer(table)

        def record(job: Job, row: dict) -> None:
            rows[job.key] = row
            writer.writerow([csv_cell(row[c]) for c in COLUMNS])
            table.flush()
            log.write(f"{row['problem']}\t{row['scheme']}\texit {row['exit_code']}\t{row['wall_time_s']:.3f} s\n")
            log.flush()
            bar.update(1)

        if pending:
            run_jobs(
                pending,
                run_job,
                kwargs,
                on_row=record,
                failed=failed_row,
                engine=engine,
                workers=workers,
                address=address,
            )
    write_table(table_path, rows)
    try:
        (out / ".jobs").rmdir()  # the jobs' scratch folders, all removed
    except OSError:
        pass
    summary = {
        "set": str(Path(set_dir)),
        "jobs": len(rows),
        "jobs_run": len(pending),
        "sweep_time_s": time.perf_counter() - start,
        "engine": engine,
        "workers": workers,
        "timeout_s": timeout,
        "schemes": summarize(rows),
    }
    write_json(out / "summary.json", summary)  # whole or not at all: a kill leaves the previous one
    if figure:
        from .scoreboard import scoreboard_figure

        scoreboard_figure({Path(set_dir).resolve().name: summary["schemes"]}, out / "scoreboard.png")
    return summary
