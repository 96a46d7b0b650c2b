"""`redundancy bench` runs and writes its report (its figures are not asserted: speed is measured
in benchmarks, never in tests)."""

from __future__ import annotations

import json

import pytest

from redundancy.cli import main
from redundancy.harness import pink as pink_bench, scenes as bench

from helpers import forward


@pytest.mark.slow
def test_bench_quick_writes_its_rows(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--scenes", "thesis_horizontal", "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    assert report["quick"] and report["machine"]["nproc"] >= 1 and report["machine"]["python"]
    rows = {r["what"]: r for r in report["rows"]}
    assert set(rows) == {
        "least-norm step",
        "costate step, one-step",
        "costate point, exact",
        "sensitivities point",
        "global solve",
    }
    assert all(r["value"] > 0 and r["scene"] == "thesis_horizontal" for r in rows.values())
    assert rows["global solve"]["extra"]["converged"] is True
    assert rows["global solve"]["extra"]["rollouts"] >= rows["global solve"]["extra"]["iterations"]
    printed = capsys.readouterr().out
    assert "| thesis_horizontal | least-norm step |" in printed and f"wrote {out}" in printed


def test_bench_writes_markdown_and_skips_pink_with_a_note(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(bench, "PINK_SCENE", "thesis_horizontal")
    monkeypatch.setattr(pink_bench, "available", lambda: False)
    out = tmp_path / "bench.md"
    assert main(["bench", "--quick", "--scenes", "thesis_horizontal", "--out", str(out)]) == 0
    assert "pink is not installed" in capsys.readouterr().err
    text = out.read_text()
    assert text.startswith("`redundancy bench --quick` on ") and "| thesis_horizontal | global solve |" in text
    assert "pink step" not in text


def test_bench_unknown_scene_is_one_line(capsys):
    assert main(["bench", "--quick", "--scenes", "nowhere"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "nowhere" in err and "--scenes" in err


def test_pink_follows_the_same_panda_path():
    import numpy as np
    import pytest

    import redundancy

    if not pink_bench.available():
        pytest.skip("pink (the bench extra) is not installed")
    problem = redundancy.load("panda_line_sphere")
    end = problem.path.targets[-1]
    for barrier in (False, True):
        qs = pink_bench.PinkFollower(problem, barrier=barrier).follow()
        assert qs.shape == (len(problem.path.targets), problem.robot.nq) and np.all(np.isfinite(qs))
        if barrier:  # the barrier holds the links off the sphere (and slows the hand)
            assert pink_bench._min_clearance(problem, qs) > 0.0
        else:
            assert np.linalg.norm(forward(problem.robot, qs[-1]) - end) < 0.01
