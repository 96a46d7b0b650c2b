"""Helpers for tests: the repository's configs as editable dicts."""

from __future__ import annotations

import weakref
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"
#: generated sets frozen before the executable-motion limits, with ``limits: off`` (tests/data/README.md)
SETS = ROOT / "tests" / "data" / "sets"


def read_config(name: str) -> dict:
    """A repository config as a dict, with its URDF path made absolute."""
    data = yaml.safe_load((CONFIGS / f"{name}.yaml").read_text())
    if "urdf" in data.get("robot", {}):
        data["robot"]["urdf"] = str((CONFIGS / data["robot"]["urdf"]).resolve())
    return data


def planar_config(
    *,
    q0_deg=(35, 325, 68),
    center=(6.0, 5.5, 0.0),
    step=(-0.5, 0.0, 0.0),
    segments=19,
    dt=0.001,
    links=("link2",),
    obstacles=None,
    scheme=None,
    motion_limits=False,
    **robot,
) -> dict:
    """A planar 3R scene like the thesis' horizontal run, with any part replaced (``motion_limits``:
    the config's ``limits:``, off as the thesis' pseudo-time has them)."""
    data = read_config("thesis_horizontal")
    data["limits"] = motion_limits
    data["robot"].update(q0_deg=list(q0_deg), collidable_links=list(links), **robot)
    data["obstacles"] = obstacles or [{"name": "ball", "shape": "sphere", "center": list(center), "radius": 1.5}]
    data["path"].update(step=list(step), segments=segments, dt=dt)
    data["scheme"] = {
        "name": "global-costate",
        "Q": [650, 650],
        "R": [1, 1, 1],
        "integrator": "exact",
        "shooting": {"method": "newton"},
        **(scheme or {}),
    }
    return data


def planar_problem(**kwargs):
    """The Problem of :func:`planar_config` (through the config pipeline)."""
    from redundancy.io.build import build_problem
    from redundancy.io.schema import SceneConfig

    return build_problem(SceneConfig.model_validate(planar_config(**kwargs)), base_dir=ROOT)


_STATES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def state_of(robot):
    """One KinematicState per robot, for tests that evaluate kinematics step by step."""
    from redundancy.kinematics.state import KinematicState

    state = _STATES.get(robot)
    if state is None:
        state = _STATES[robot] = KinematicState(robot)
    return state


def forward(robot, q):
    """x_e(q), through the robot's test state."""
    return state_of(robot).update(q).task_position().copy()


def costate_scheme(problem, **shooting):
    """The problem's global-costate scheme with its shooting settings replaced (e.g. method)."""
    import dataclasses

    from redundancy.schemes import GlobalCostate, make_scheme

    base = make_scheme(problem, "global-costate")
    settings = dataclasses.replace(base.settings, shooting=dataclasses.replace(base.settings.shooting, **shooting))
    return GlobalCostate(settings, limits=base.limits)


class _CutStream:
    """A file whose write of data starting with ``starting`` stops halfway with an error, as a
    kill or a full disk would; the halves written go to ``halves``."""

    def __init__(self, stream, starting: bytes, halves: list[bytes]):
        self.stream, self.starting, self.halves = stream, starting, halves

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stream.close()

    def write(self, data: bytes) -> int:
        if data.startswith(self.starting):
            self.stream.write(data[: len(data) // 2])
            self.stream.flush()
            self.halves.append(data[: len(data) // 2])
            raise OSError(28, "No space left on device")
        return self.stream.write(data)


def cut_writes(monkeypatch, *, starting: bytes = b"") -> list[bytes]:
    """Make each write through ``os.fdopen`` (as :func:`redundancy.files.write_file` writes) of
    data starting with ``starting`` stop halfway with OSError 28; the list of the halves written,
    filled as writes are cut."""
    import os

    fdopen, halves = os.fdopen, []
    monkeypatch.setattr(os, "fdopen", lambda *a, **k: _CutStream(fdopen(*a, **k), starting, halves))
    return halves


def witness_clearance(problem, qs, pieces) -> float:
    """Smallest distance over the joint path ``qs`` between every robot geometry (all links with
    geometry, not only the collidable ones) and the ``pieces`` ((coal geometry, its
    ``coal.Transform3s`` in the world) each), by coal at the default request: a clearance measured
    apart from the library's proximity code."""
    import coal
    import numpy as np
    import pinocchio as pin

    model, data = problem.robot.model, problem.robot.model.createData()
    obstacles = {o.name for o in problem.obstacles}
    robot_geoms = [g for g in problem.proximity.geometry_model.geometryObjects if g.name.split("/")[0] not in obstacles]
    smallest = np.inf
    for q in qs:
        pin.forwardKinematics(model, data, q)
        for g in robot_geoms:
            m = data.oMi[g.parentJoint] * g.placement
            tf = coal.Transform3s(m.rotation, m.translation)
            for shape, tf_shape in pieces:
                d = coal.distance(g.geometry, tf, shape, tf_shape, coal.DistanceRequest(), coal.DistanceResult())
                smallest = min(smallest, d)
    return float(smallest)
