"""Scheme settings as frozen dataclasses: what a scheme is told, fixed for a whole solve.

Defaults live here and only here (the YAML schema in :mod:`redundancy.io.schema` leaves a key it
was not given unset, and the builder fills it from these). Variants are made with
``dataclasses.replace(settings, integrator="one-step")``; a scheme never changes its settings.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

__all__ = [
    "SchemeSettings",
    "ShootingSettings",
    "DPSettings",
    "LocalSettings",
    "DirectSettings",
    "INTEGRATORS",
    "COSTS",
    "SHOOTING_METHODS",
    "SENSITIVITIES",
    "DIRECT_INITS",
    "DEFAULT_SUBSTEPS",
]

#: ``one-step``: one closed-loop step per path segment (the thesis' program, appendix C);
#: ``exact``: ``substeps`` steps, then Newton onto the path point (see redundancy.solver.rollout)
INTEGRATORS = ("one-step", "exact")
DEFAULT_SUBSTEPS = 4  #: steps per path segment of the exact integrator where none are given
#: state cost models of the global scheme (redundancy.solver.costs)
COSTS = ("quadratic", "bounded")
#: ``influence``: the thesis' eq. (75) with its program's influence matrices; ``newton``
#: (a line search with a watchdog); ``newton-watchdog`` (the watchdog alone): solver.shooting
#: ``newton-broyden`` (Broyden updates of newton's Jacobian, newton where they stall)
SHOOTING_METHODS = ("influence", "newton", "newton-watchdog", "newton-broyden")
#: where newton's Jacobian comes from
SENSITIVITIES = ("exact", "finite-difference")
#: where the ``direct`` scheme starts: alpha = 0 (least norm's motion) or the costate's extremal
DIRECT_INITS = ("zero", "global-costate")


@dataclass(frozen=True, kw_only=True)
class ShootingSettings:
    """How lambda(t0) is found (redundancy.solver.shooting)."""

    #: None: the library's choice (redundancy.schemes.defaults): newton where the config gives
    #: the weights Q, newton-broyden where it leaves them to the library
    method: Literal["influence", "newton", "newton-watchdog", "newton-broyden"] | None = None
    sensitivities: Literal["exact", "finite-difference"] = "exact"
    tol: float = 1e-10  #: on |lambda(t1) - lambda_f|
    max_iterations: int = 50
    fd_step: float = 1e-6  #: relative finite-difference step
    line_search: bool = True  #: backtracking on |residual| (newton)
    #: first guess; None: zeros, or least norm's first-order costate where the library chose the
    #: weights (redundancy.schemes.costate.starts.first_order_costate)
    lambda0: tuple[float, ...] | None = None


@dataclass(frozen=True, kw_only=True)
class DPSettings:
    """The grid of the ``dp`` oracle (redundancy.schemes.dp.oracle.solve_dp)."""

    resolution: int = 360  #: values of the self-motion parameter per path point
    #: rad between path points, a bound below the problem's step and speed bounds; None: the
    #: problem's bounds alone (with ``limits: off``: 15 deg planar, 7 deg else)
    max_joint_step: float | None = None
    parameter_joint: str | None = None  #: 7-DOF pose tasks: the joint that parametrises the self-motion


@dataclass(frozen=True, kw_only=True)
class LocalSettings:
    """The local schemes' obstacle terms (redundancy.schemes.local); None: chosen from the
    problem's scales (L = the robot's reach, T = the path's duration), as documented there."""

    #: 1/s, rate of the obstacle term (each scheme says how it enters); None: the scheme's
    #: dimensionless default / T
    gain: float | None = None
    influence_distance: float | None = None  #: d_i, model units; None: max(3 d_s, 0.08 L)
    #: d_s, model units: clearance the dampers stop at and below which gains are full;
    #: None: 1.25 x ``clearance_target`` if given, else 0.01 L
    stopping_distance: float | None = None
    #: model units per rad: damped least squares damps below this s_min; None: 0.05 L
    damping_threshold: float | None = None
    #: model units per rad: the damping mu at a singular Jacobian; None: 0.02 L
    max_damping: float | None = None
    #: qp-dampers: rad (m for prismatic joints) each joint may move in one step, a trust region
    #: for the dampers' linearisation
    max_step: float = 0.3


@dataclass(frozen=True, kw_only=True)
class DirectSettings:
    """The ``direct`` scheme's optimiser, L-BFGS-B (redundancy.schemes.direct)."""

    max_iterations: int = 500
    tol: float = 1e-10  #: relative decrease of the cost per iteration (L-BFGS-B's ftol)
    gradient_tol: float = 1e-8  #: largest |dJ/dz| over the scaled alphas (L-BFGS-B's gtol), relative to |J|
    memory: int = 20  #: L-BFGS correction pairs
    init: Literal["zero", "global-costate"] = "zero"  #: alpha = 0, or the costate scheme's extremal


@dataclass(frozen=True, kw_only=True)
class SchemeSettings:
    """Which scheme, and everything it is told (sizes are checked against the robot by
    :func:`redundancy.schemes.make_scheme`)."""

    name: str = "global-costate"
    #: diag of Q1, one per position row of the task; None: chosen from the problem's scales
    #: with every other key left out (redundancy.schemes.defaults)
    Q: tuple[float, ...] | None = None
    R: tuple[float, ...] | None = None  #: diag of R1, one per joint; None: ones
    #: None: ``quadratic`` (the thesis') when Q is given, else ``bounded`` (schemes.defaults)
    cost: Literal["quadratic", "bounded"] | None = None
    #: d_i of the bounded cost, model units; None: max(3 x ``clearance_target``, 0.08 L) where the
    #: library chooses the weights (schemes.defaults; with ``Q`` and ``cost: bounded`` it must be given)
    influence_distance: float | None = None
    integrator: Literal["one-step", "exact"] = "exact"
    #: steps per path segment with the exact integrator; None: DEFAULT_SUBSTEPS, or where the
    #: global scheme chooses its weights, enough for MIN_ROLLOUT_STEPS (schemes.defaults)
    substeps: int | None = None
    terminal_weight: float = 0.0  #: s; terminal cost h = w l(x_k(t1))
    #: raise the weights until min clearance >= this (model units); None: 0.01 L where the
    #: library chooses the weights (schemes.defaults), else no target
    clearance_target: float | None = None
    growth: float = 1.5  #: weight factor per continuation step
    max_weight_scale: float = 1e3  #: the continuation gives up beyond this scale
    refinements: int = 4  #: bisections of the scale once the target is met
    #: processes the global scheme's attempts run in at once (redundancy.schemes.costate.race); None:
    #: one after another in the solving process (the library's default; the command line uses
    #: one per core where the config leaves it unset): the same answer as in parallel, in more
    #: wall time
    start_processes: int | None = None
    #: the global scheme's effort budget, in plain rollouts of the path (one with sensitivities
    #: counts 4; every attempt on the race's one timeline, redundancy.schemes.costate.race): past it no
    #: attempt begins or steps on, and the best so far is the answer. None: EFFORT_BUDGET where the library
    #: chooses the weights (redundancy.schemes.defaults), else no budget
    effort_budget: float | None = None
    shooting: ShootingSettings = field(default_factory=ShootingSettings)
    dp: DPSettings = field(default_factory=DPSettings)
    local: LocalSettings = field(default_factory=LocalSettings)
    direct: DirectSettings = field(default_factory=DirectSettings)

    @property
    def steps_per_segment(self) -> int:
        """Rollout steps per path segment: ``substeps`` with the exact integrator, else 1."""
        if self.integrator != "exact":
            return 1
        return DEFAULT_SUBSTEPS if self.substeps is None else self.substeps
