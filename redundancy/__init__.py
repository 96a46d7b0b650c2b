"""redundancy: resolve the kinematic redundancy of robot arms so that the end-effector follows a
path while the links avoid obstacles (Khadem 1988, on Pinocchio and coal).

From a planner, in code (arrays in, arrays out; model units, rad, s)::

    problem = redundancy.problem(robot="panda_collision", end_effector="panda_hand_tcp", q0=q0,
                                 path=points, dt=0.02, locked_joints=["panda_finger_joint1",
                                 "panda_finger_joint2"], obstacles=[redundancy.obstacle(
                                 "sphere", name="ball", center=c, radius=0.06)])
    result = redundancy.solve(problem)                    # Result: .q, .qdot, .clearance, .to_dict()
    again = redundancy.solve(moved, warm_start=result)    # a scene changed a little: fewer rollouts

or from a YAML config: ``redundancy.load("configs/thesis_horizontal.yaml")`` (or a built-in name).
"""

from __future__ import annotations

import functools

from . import schemes
from .errors import ConfigError, ExitCode, InfeasibleStep, ModelError, NonFiniteRollout, RedundancyError, SolveError
from .io.build import load
from .model import build as _build
from .model.build import make_robot as robot, obstacle
from .model.limits import MotionLimits
from .model.obstacles import LinearMotion, Motion, WaypointMotion
from .model.problem import Problem
from .schemes.base import Progress
from .schemes.costate import GlobalCostate
from .settings import DirectSettings, DPSettings, LocalSettings, SchemeSettings, ShootingSettings
from .solver.evaluate import step_state
from .solver.results import Result, Status, WarmStart
from .solver.sections import WarmStartRecord

__all__ = [
    "load",
    "problem",
    "robot",
    "obstacle",
    "solve",
    "step_state",
    "Problem",
    "Result",
    "Status",
    "WarmStart",
    "SchemeSettings",
    "ShootingSettings",
    "LocalSettings",
    "DirectSettings",
    "MotionLimits",
    "DPSettings",
    "Motion",
    "LinearMotion",
    "WaypointMotion",
    "schemes",
    "RedundancyError",
    "ConfigError",
    "ModelError",
    "SolveError",
    "NonFiniteRollout",
    "InfeasibleStep",
    "ExitCode",
    "__version__",
]

__version__ = "0.1.0"


@functools.wraps(_build.problem)
def problem(**arguments) -> Problem:
    built = _build.problem(**arguments)
    schemes.make_scheme(built)  # the scheme's sizes checked against the robot now, as load does
    return built


def solve(
    problem: Problem,
    *,
    scheme: str | None = None,
    warm_start: Result | WarmStart | None = None,
    progress: Progress | None = None,
) -> Result:
    """Solve ``problem`` with its scheme, or with the scheme named ``scheme``.

    ``warm_start``: a previous Result (or a :class:`WarmStart`) of a problem with the same pairs,
    e.g. after an obstacle moved: the global costate scheme starts from its lambda(t0) (and, with
    a clearance target, at its weight scale). ``result.warm_start`` says whether it was
    used and what it saved; other schemes have no costate and ignore it (so noted).
    ``progress(iteration, residual)`` is called by iterative solves. The Result's arrays are in
    the problem's units: times (s), q (rad), clearance (model units)."""
    solver = schemes.make_scheme(problem, scheme)
    if warm_start is None:
        return solver.solve(problem, progress=progress)
    if isinstance(solver, GlobalCostate):
        return solver.solve(problem, progress=progress, warm_start=warm_start)
    result = solver.solve(problem, progress=progress)
    reason = (
        "a free start (q0: free) solves each start cold"
        if problem.free_starts and solver.name != "dp"
        else f"{solver.name} has no costate"
    )
    result.warm_start = WarmStartRecord(used=False, reason=reason)
    return result
