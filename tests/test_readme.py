"""The README: at most 200 lines, its two commands the ones CI runs, and its YAML and Python
examples run as written."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
import yaml

import redundancy

from helpers import ROOT

README = (ROOT / "README.md").read_text()


def _block(language: str) -> str:
    """The fenced block of ``language`` that follows the marker the tests run."""
    marker = "<!-- the test suite runs this block: tests/test_readme.py -->"
    blocks = re.findall(re.escape(marker) + r"\n```" + language + r"\n(.*?)```", README, re.S)
    assert len(blocks) == 1, f"one {language} block marked for the tests"
    return blocks[0]


def test_the_readme_is_short_and_opens_with_the_two_commands():
    lines = README.splitlines()
    assert len(lines) <= 200
    commands = [line for line in lines[:6] if line.startswith("python3 -m venv")]
    assert len(commands) == 2
    assert commands[0].endswith("redundancy run thesis_horizontal --out results/thesis_horizontal")
    ci = (ROOT / ".ci" / "run").read_text()
    assert "pip install --quiet '.[test]'" in ci and "pytest -q" in ci and commands[1].endswith("pytest -q")


@pytest.mark.slow
def test_the_yaml_example_solves_and_passes(tmp_path):
    path = tmp_path / "panda_reach.yaml"
    path.write_text(_block("yaml"))
    assert yaml.safe_load(path.read_text())["scheme"] == {"name": "global-costate", "clearance_target": 0.02}
    code = subprocess.run(
        [
            sys.executable,
            "-m",
            "redundancy",
            "run",
            str(path),
            "--out",
            str(tmp_path / "out"),
            "--quiet",
            "--no-figures",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert code.returncode == 0, code.stderr
    assert (tmp_path / "out" / "summary.json").is_file()


@pytest.mark.slow
def test_the_python_example_runs(capsys):
    namespace: dict = {}
    exec(compile(_block("python"), "README.md", "exec"), namespace)
    result = namespace["result"]
    assert result.status().ok and result.verdict.passed
    assert result.verdict["clearance"].value >= 0.02 and result.q.shape == (101, 7)
    assert namespace["again"].warm_start.used
    assert "Status(code=<ExitCode.OK: 0>" in capsys.readouterr().out
    assert isinstance(result, redundancy.Result)
