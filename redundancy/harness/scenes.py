"""Benchmarks of the hot path on the built-in scenes (``redundancy bench``).

Every figure is a min of medians: each of ``repeats`` rounds times ``number`` calls and takes
their median, and the figure is the smallest median (a slow phase of the machine lifts a
round, not the minimum). The rounds visit every measured variant of a scene in turn, so the
ratios of one run compare figures taken in the same phases. Rows, per scene:

``least-norm step``         a least-norm rollout, integrator ``thesis`` (one evaluation and
                            one step per path point), per path point
``costate step, one-step``  the same for the global-costate scheme at the solved lambda(t0)
``costate point, exact``    the global-costate rollout with integrator ``exact`` (``substeps``
                            steps per segment and the projection onto the path), per path point
``sensitivities point``     the rollout of the scene's integrator propagating the exact
                            sensitivities, per path point; ratio: to the same plain rollout
``global solve``            the scene's whole solve (``scheme.solve``), ms; ratio: in plain
                            rollouts of its integrator

and on ``panda_line_sphere`` pink's differential IK on the same robot, path and sphere
(:mod:`redundancy.harness.pink`), timed in the same rounds, the ratios there being ours / pink's.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path

import numpy as np

from .row import Row

__all__ = ["SCENES", "Row", "measure_scene", "run", "format_table", "write"]

#: the built-in scenes measured by default
SCENES = ("panda_line_sphere", "panda_two_spheres_moving", "kinova_shelf", "thesis_horizontal")
#: the scene on which pink is measured
PINK_SCENE = "panda_line_sphere"


def _median_time(fn: Callable[[], object], number: int) -> float:
    times = []
    for _ in range(number):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


class _Interleaved:
    """Round-robin timing of named callables: min of medians per name over the rounds."""

    def __init__(self) -> None:
        self.jobs: dict[str, tuple[Callable[[], object], int]] = {}
        self.best: dict[str, float] = {}

    def add(self, name: str, fn: Callable[[], object], *, number: int) -> None:
        self.jobs[name] = (fn, number)

    def run(self, repeats: int) -> dict[str, float]:
        if repeats > 1:  # one warm-up call each
            for fn, _ in self.jobs.values():
                fn()
        for _ in range(repeats):
            for name, (fn, number) in self.jobs.items():
                self.best[name] = min(self.best.get(name, float("inf")), _median_time(fn, number))
        return self.best


def measure_scene(name: str, *, repeats: int, number: int, solve_repeats: int, pink: bool = False) -> list[Row]:
    """The rows of one built-in scene (see the module docstring); with ``pink``, pink's rows
    too, timed in the same rounds."""
    from ..io.build import load
    from ..schemes import make_scheme
    from ..solver.rollout import rollout

    problem = load(name)
    segments = problem.path.targets.shape[0] - 1
    costate = make_scheme(problem, "global-costate")
    start = time.perf_counter()
    result = costate.solve(problem)
    first_solve = time.perf_counter() - start
    lambda0 = np.asarray(result.shooting.lambda0, dtype=float)
    scene_integrator = costate.settings.integrator
    substeps = costate.settings.steps_per_segment
    least_norm = make_scheme(problem, "least-norm")
    dynamics = costate.dynamics(problem)  # the scene's weights, as the solve's first rollouts
    own = {"integrator": scene_integrator, "substeps": substeps}

    timer = _Interleaved()
    timer.add("least_norm", lambda: rollout(problem, least_norm, integrator="one-step"), number=number)
    timer.add("one-step", lambda: rollout(problem, dynamics, integrator="one-step", costate0=lambda0), number=number)
    timer.add(
        "exact",
        lambda: rollout(problem, dynamics, integrator="exact", substeps=substeps, costate0=lambda0),
        number=number,
    )
    timer.add(
        "sensitivities",
        lambda: rollout(problem, dynamics, **own, costate0=lambda0, sensitivities=True),
        number=max(1, number // 2),
    )
    followers = None
    if pink:
        from . import pink as pink_bench

        followers = pink_bench.followers(problem)
        for key, follower in followers.items():
            timer.add(f"pink {key}", follower.follow, number=number)
    best = timer.run(repeats)
    solve = min([first_solve] + [_timed(lambda: make_scheme(problem).solve(problem)) for _ in range(solve_repeats - 1)])

    us = 1e6 / segments
    ln = best["least_norm"] * us
    one_step = best["one-step"] * us
    plain_own = best["one-step" if scene_integrator == "one-step" else "exact"]
    shooting = result.shooting
    rows = [
        Row(name, "least-norm step", ln, "us"),
        Row(name, "costate step, one-step", one_step, "us", one_step / ln, "least-norm step"),
        Row(
            name,
            "costate point, exact",
            best["exact"] * us,
            "us",
            best["exact"] * us / ln,
            "least-norm step",
            {"substeps": substeps},
        ),
        Row(
            name,
            "sensitivities point",
            best["sensitivities"] * us,
            "us",
            best["sensitivities"] / plain_own,
            f"plain rollout, {scene_integrator}",
            {"integrator": scene_integrator},
        ),
        Row(
            name,
            "global solve",
            solve * 1e3,
            "ms",
            solve / plain_own,
            f"plain rollout, {scene_integrator}",
            {
                "iterations": int(shooting.iterations),
                "rollouts": int(shooting.rollouts),
                "method": shooting.method,
                "converged": bool(shooting.converged),
                "integrator": scene_integrator,
            },
        ),
    ]
    if followers is not None:
        rows += pink_bench.rows(name, problem, followers, best, least_norm_us=ln, costate_us=one_step)
    return rows


def _timed(fn: Callable[[], object]) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def machine() -> dict:
    """What the figures were measured on."""
    import coal
    import numpy
    import pinocchio

    info = {
        "nproc": os.cpu_count(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "numpy": numpy.__version__,
        "pinocchio": pinocchio.__version__,
        "coal": getattr(coal, "__version__", "?"),
    }
    try:
        import pink

        info["pink"] = pink.__version__
    except ImportError:
        info["pink"] = None
    return info


def run(
    *,
    quick: bool = False,
    scenes: Sequence[str] = SCENES,
    pink: bool = True,
    log: Callable[[str], None] = lambda line: print(line, file=sys.stderr),
) -> dict:
    """Measure ``scenes`` (and pink on :data:`PINK_SCENE`): the report as a dict."""
    repeats, number, solve_repeats = (1, 1, 1) if quick else (7, 5, 3)
    rows: list[Row] = []
    for name in scenes:
        with_pink = pink and name == PINK_SCENE
        if with_pink:
            from . import pink as pink_bench

            if not pink_bench.available():
                log("bench: pink is not installed (pip install 'redundancy[bench]'): pink rows skipped")
                with_pink = False
        log(f"bench: {name}" + (" (and pink)" if with_pink else ""))
        rows += measure_scene(name, repeats=repeats, number=number, solve_repeats=solve_repeats, pink=with_pink)
    return {
        "command": "redundancy bench" + (" --quick" if quick else ""),
        "quick": quick,
        "repeats": repeats,
        "number": number,
        "machine": machine(),
        "rows": [asdict(r) for r in rows],
    }


def format_table(report: dict) -> str:
    """The report's rows as a Markdown table."""
    lines = ["| scene | what | value | ratio | to | counts |", "|---|---|---:|---:|---|---|"]
    for r in report["rows"]:
        ratio = "" if r["ratio"] is None else f"{r['ratio']:.3g}"
        counts = ", ".join(f"{k} {v}" for k, v in r["extra"].items())
        lines.append(
            f"| {r['scene']} | {r['what']} | {r['value']:.4g} {r['unit']} | {ratio} | "
            f"{r['ratio_to'] or ''} | {counts} |"
        )
    return "\n".join(lines)


def write(report: dict, path: Path) -> None:
    """The report as JSON (``.json``) or as its Markdown table (any other suffix)."""
    path = Path(path)
    if path.suffix == ".json":
        path.write_text(json.dumps(report, indent=2) + "\n")
    else:
        m = report["machine"]
        path.write_text(
            f"`{report['command']}` on {m['nproc']} cores, Python {m['python']}, "
            f"numpy {m['numpy']}, pinocchio {m['pinocchio']}, pink {m['pink']}\n\n" + format_table(report) + "\n"
        )
