"""Redundancy resolution schemes behind one interface (:class:`Scheme`), by name."""

from __future__ import annotations

import dataclasses

from ..errors import ConfigError
from ..model.reach import reach_margin
from ..solver.limits import JointLimitGuard
from .base import Progress, Scheme
from .costate import GlobalCostate
from .damped_least_squares import DampedLeastSquares
from .defaults import complete
from .direct import Direct
from .dp import DynamicProgramming
from .free_start import FreeStart
from .gradient_projection import GradientProjection
from .least_norm import LeastNorm
from .local import LocalScheme
from .maciejewski_klein import MaciejewskiKlein
from .qp_dampers import QPDampers
from .task_priority import TaskPriority

__all__ = [
    "Scheme",
    "Progress",
    "LeastNorm",
    "GlobalCostate",
    "DynamicProgramming",
    "Direct",
    "LocalScheme",
    "DampedLeastSquares",
    "GradientProjection",
    "MaciejewskiKlein",
    "TaskPriority",
    "QPDampers",
    "FreeStart",
    "SCHEMES",
    "make_scheme",
]

#: every scheme by its config name
SCHEMES: dict[str, type[Scheme]] = {
    cls.name: cls
    for cls in (
        LeastNorm,
        GlobalCostate,
        DynamicProgramming,
        Direct,
        DampedLeastSquares,
        GradientProjection,
        MaciejewskiKlein,
        TaskPriority,
        QPDampers,
    )
}


def make_scheme(problem, name: str | None = None) -> Scheme:
    """The scheme ``name`` (default: the problem's) built from the problem's settings, with
    their sizes checked against the robot; with a free start (``problem.free_starts``), solved
    from each start in turn (:class:`FreeStart`), except ``dp``, whose first layer is free."""
    scheme = _fixed_start_scheme(problem, name)
    if problem.free_starts and scheme.name != DynamicProgramming.name:
        return FreeStart(scheme, lambda fixed: _fixed_start_scheme(fixed, scheme.name))
    return scheme


def _fixed_start_scheme(problem, name: str | None) -> Scheme:
    """:func:`make_scheme`'s scheme from the problem's q0."""
    settings = problem.settings
    name = name or settings.name
    if name not in SCHEMES:
        raise ConfigError(f"unknown scheme {name!r}; use one of {', '.join(SCHEMES)}", field="scheme.name")
    if name != settings.name:
        settings = dataclasses.replace(settings, name=name)
    limits = JointLimitGuard.for_limits(problem.limits, problem.path.dt)  # None: ``limits: off``
    if name == DynamicProgramming.name:
        redundant = problem.robot.nv - len(problem.robot.task_rows)
        if redundant != 1:
            raise ConfigError(
                f"dp needs exactly one redundant DOF; this robot has {problem.robot.nv} joints "
                f"for {len(problem.robot.task_rows)} task rows ({redundant} redundant)",
                field="scheme.name",
            )
        joint = settings.dp.parameter_joint
        if joint is not None and joint not in problem.robot.joint_names:
            raise ConfigError(
                f"unknown joint {joint!r}; joints: {', '.join(problem.robot.joint_names)}",
                field="scheme.dp.parameter_joint",
            )
        if settings.dp.resolution < 2:
            raise ConfigError(f"must be >= 2 (got {settings.dp.resolution})", field="scheme.dp.resolution")
    if name == GlobalCostate.name:
        settings, chosen = complete(settings, problem)
        _check_costate(problem, settings, chosen)
        return GlobalCostate(settings, limits=limits, chosen=chosen)
    if name == Direct.name:  # the same cost as global-costate, so the same settings
        settings, chosen = complete(settings, problem)
        _check_costate(problem, settings, chosen)
        _check_direct(settings)
        return Direct(settings, limits=limits, chosen=chosen)
    scheme = SCHEMES[name](settings, limits=limits)
    if isinstance(scheme, LocalScheme):
        return scheme.for_problem(problem)  # its scales, checked (scheme.local.*)
    return scheme


def _check_direct(settings) -> None:
    if settings.cost == "bounded" and len(set(settings.Q)) > 1:
        raise ConfigError(
            "direct with cost: bounded needs equal entries of Q (its costate rate is the gradient of a cost only then)",
            field="scheme.Q",
        )
    d = settings.direct
    if d.init not in ("zero", "global-costate"):
        raise ConfigError(f"unknown init {d.init!r}; use zero or global-costate", field="scheme.direct.init")


def _check_costate(problem, settings, chosen) -> None:
    p, nv = len(problem.robot.point_rows), problem.robot.nv
    if len(settings.Q) != p:
        axes = ", ".join("xyz"[i] for i in problem.robot.point_rows)
        raise ConfigError(f"expected {p} values (one per row of x_k: {axes}), got {len(settings.Q)}", field="scheme.Q")
    if settings.R is not None and len(settings.R) != nv:
        raise ConfigError(f"expected {nv} values (one per joint), got {len(settings.R)}", field="scheme.R")
    if settings.cost == "bounded" and not (settings.influence_distance or 0) > 0:
        raise ConfigError("cost: bounded needs influence_distance > 0 (model units)", field="scheme.influence_distance")
    if problem.proximity.out_of_reach:  # left out by the settings the problem was built with (model.reach)
        needed = reach_margin(settings, problem.reach)
        if needed is None or needed > problem.proximity.reach_margin:
            raise ConfigError(
                f"{len(problem.proximity.out_of_reach)} pairs were left out of this problem as out "
                "of reach, and these settings act farther (the quadratic cost from any distance): "
                "build the problem with them",
                field="scheme.cost" if needed is None else "scheme",
            )
    sh = settings.shooting
    size = problem.proximity.size * p  # the link-obstacle pairs (GlobalCostate.pushed adds self pairs where untuned)
    if size == 0:
        raise ConfigError(f"{settings.name} needs at least one obstacle and one collidable link", field="obstacles")
    if sh.lambda0 is not None and len(sh.lambda0) != size:
        raise ConfigError(
            f"expected {size} values ({problem.proximity.size} pairs x {p} rows), got {len(sh.lambda0)}",
            field="scheme.shooting.lambda0",
        )
    if sh.method == "influence" and settings.terminal_weight:
        # eq. (A.3-20) with the program's influence matrices (Pp without Q1) diverges here
        raise ConfigError(
            "a terminal weight needs shooting method newton (the thesis' influence "
            "matrices omit Q1 and eq. A.3-20 with them diverges)",
            field="scheme.terminal_weight",
        )
