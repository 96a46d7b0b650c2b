"""Processes that behave: the library solves in the calling process unless asked, and no attempt
process outlives the solving process, whatever ends it (SIGKILL, SIGTERM, Ctrl-C)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

import redundancy

from helpers import SETS

pytestmark = pytest.mark.slow  # raced solves in processes of their own

PROBLEM = SETS / "panda_position" / "panda_position_000.yaml"


def _children(pid: int) -> set[int]:
    """The live processes whose parent is ``pid`` (from /proc)."""
    out = set()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":  # ppid, state
            out.add(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _raced(tmp_path) -> Path:
    """A Panda problem whose raised target keeps the race's attempts running for a while."""
    data = yaml.safe_load(PROBLEM.read_text())
    data["robot"]["example_robot_data"] = "panda_collision"
    data["scheme"] = {"name": "global-costate", "clearance_target": 0.3, "start_processes": 2}
    path = tmp_path / "raced.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc to find the attempt processes")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM, signal.SIGINT], ids=["kill", "term", "ctrl-c"])
def test_no_attempt_process_outlives_a_killed_solve(tmp_path, sig):
    run = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "redundancy",
            "run",
            str(_raced(tmp_path)),
            "--out",
            str(tmp_path / "out"),
            "--quiet",
            "--no-figures",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline, children = time.time() + 120, set()
        while not children and time.time() < deadline and run.poll() is None:
            time.sleep(0.1)
            children = _children(run.pid)
        assert children, "the solve raced no attempt in a process of its own"
        os.kill(run.pid, sig)
        run.wait(timeout=30)
        time.sleep(1.0)
        assert not [pid for pid in children if _alive(pid)], "an attempt process outlived its parent"
    finally:
        if run.poll() is None:
            run.kill()


def test_the_library_solves_in_the_calling_process():
    problem = redundancy.load(PROBLEM)
    assert problem.settings.start_processes is None
    before = _children(os.getpid())
    result = redundancy.solve(problem)
    assert result.converged and _children(os.getpid()) == before
    assert result.race.attempts  # several starts, one after another, in this process
