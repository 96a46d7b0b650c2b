"""redundancy: resolve the kinematic redundancy of robot arms so that the end-effector follows a
path while the links avoid obstacles (Khadem 1988, on Pinocchio and coal).

Three lines from a planner::

    problem = redundancy.load("configs/thesis_horizontal.yaml")   # or a built-in scene name
    result = redundancy.solve(problem, scheme="global-costate")    # Result: .trajectory, .summary()
    dq, _ = redundancy.schemes.LeastNorm().step(redundancy.step_state(problem, q, x_target), None)
"""

from __future__ import annotations

from . import schemes
from .errors import ConfigError, ExitCode, ModelError, RedundancyError, SolveError
from .io.build import load
from .model.problem import Problem
from .settings import JointLimitSettings, SchemeSettings, ShootingSettings
from .solver.evaluate import step_state
from .solver.results import Result, Status

__all__ = ["load", "solve", "step_state", "Problem", "Result", "Status", "SchemeSettings",
           "ShootingSettings", "JointLimitSettings", "schemes", "RedundancyError", "ConfigError",
           "ModelError", "SolveError", "ExitCode", "__version__"]

__version__ = "0.1.0"


def solve(problem: Problem, *, scheme: str | None = None, progress=None) -> Result:
    """Solve ``problem`` with its scheme, or with the scheme named ``scheme``."""
    return schemes.make_scheme(problem, scheme).solve(problem, progress=progress)
