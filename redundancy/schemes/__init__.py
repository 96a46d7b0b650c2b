"""Redundancy resolution schemes behind one interface (:class:`Scheme`), by name."""

from __future__ import annotations

from ..costs import make_cost
from ..errors import ConfigError
from ..limits import JointLimitGuard
from .base import Progress, Scheme
from .global_costate import GlobalCostate
from .least_norm import LeastNorm

__all__ = ["Scheme", "Progress", "LeastNorm", "GlobalCostate", "SCHEMES", "make_scheme"]

#: every scheme by its config name
SCHEMES: dict[str, type[Scheme]] = {cls.name: cls for cls in (LeastNorm, GlobalCostate)}


def make_scheme(problem, name: str | None = None) -> Scheme:
    """The scheme ``name`` (default: the problem's) built from the problem's scheme settings,
    with their sizes checked against the robot."""
    settings = problem.scheme
    name = name or settings.name
    if name not in SCHEMES:
        raise ConfigError(f"unknown scheme {name!r}; use one of {', '.join(SCHEMES)}", field="scheme.name")
    limits = None
    if settings.joint_limits is not None:
        limits = JointLimitGuard(problem.robot.lower_limits.copy(), problem.robot.upper_limits.copy(),
                                 settings.joint_limits.margin)
    integration = {"integrator": settings.integrator,
                   "substeps": settings.substeps if settings.integrator == "exact" else 1,
                   "limits": limits}
    if name == LeastNorm.name:
        return LeastNorm(**integration)
    p, nv = len(problem.robot.point_rows), problem.robot.nv
    if settings.Q is None:
        raise ConfigError(f"required by {name} (one weight per position row of the task)", field="scheme.Q")
    if len(settings.Q) != p:
        axes = ", ".join("xyz"[i] for i in problem.robot.point_rows)
        raise ConfigError(f"expected {p} values (one per row of x_k: {axes}), got {len(settings.Q)}",
                          field="scheme.Q")
    R = settings.R if settings.R is not None else [1.0] * nv
    if len(R) != nv:
        raise ConfigError(f"expected {nv} values (one per joint), got {len(R)}", field="scheme.R")
    sh = settings.shooting
    size = problem.proximity.size * p
    if size == 0:
        raise ConfigError(f"{name} needs at least one obstacle and one collidable link", field="obstacles")
    if sh.lambda0 is not None and len(sh.lambda0) != size:
        raise ConfigError(f"expected {size} values ({problem.proximity.size} pairs x {p} rows), "
                          f"got {len(sh.lambda0)}", field="scheme.shooting.lambda0")
    if sh.method == "thesis" and settings.terminal_weight:
        # eq. (A.3-20) with the program's influence matrices (Pp without Q1) diverges here
        raise ConfigError("a terminal weight needs shooting method newton (the thesis' influence "
                          "matrices omit Q1 and eq. A.3-20 with them diverges)", field="scheme.terminal_weight")
    cost = make_cost(settings.cost, influence_distance=settings.influence_distance)
    return GlobalCostate(Q=settings.Q, R=R, cost=cost, **integration, method=sh.method,
                         sensitivities=sh.sensitivities, tol=sh.tol, max_iterations=sh.max_iterations,
                         fd_step=sh.fd_step, line_search=sh.line_search, lambda0=sh.lambda0,
                         terminal_weight=settings.terminal_weight,
                         clearance_target=settings.clearance_target, growth=settings.growth,
                         max_weight_scale=settings.max_weight_scale)
