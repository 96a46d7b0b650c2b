"""What the local (one step at a time) obstacle-avoidance schemes share.

Each of them takes, per rollout step of h seconds, the least-norm task step ``J_e+ e`` (or a
damped one) plus an obstacle term, and leaves the end-effector on the path: with the exact
integrator the rollout projects onto every path point (redundancy.solver.rollout).

**Clearance gradients.** For pair j (a collidable link and an obstacle) with clearance d_j,
unit normal n_j from the link to the obstacle and J_kj the Jacobian of the link's point at the
robot-side witness point (redundancy.model.proximity): ``g_j = d d_j / dq = -n_j^T J_kj``
(1 x nv, model units per rad), checked against finite differences in tests/test_local_schemes.py.

**Scales** (:class:`LocalScales`, from :class:`~redundancy.settings.LocalSettings`; L = the robot's
reach, T = the path's duration, both in model units and s):

* stopping distance ``d_s``: ``stopping_distance``, else 1.25 x the scheme's ``clearance_target``
  (a margin for the linearisation between steps: the dampers stop at d_s to first order), else 0.01 L;
* influence distance ``d_i``: ``influence_distance``, else max(3 d_s, 0.08 L) (the global scheme's rule);
* ``gain`` (1/s): ``gain``, else the scheme's dimensionless ``GAIN`` / T, so that the obstacle term
  acts alike on the thesis' 19 ms paths and 2 s ones; a step of h seconds uses the fraction
  ``r = min(gain h, 1)`` (:meth:`LocalScheme._rate`: no step asks for more than the whole gap);
* ``damping_threshold`` eps: 0.05 L per rad; ``max_damping`` mu_max: 0.02 L per rad.

**Damped inverse** (:func:`damped_inverse`): ``A# = V diag(s_i / (s_i^2 + mu_i^2)) U^T`` with the
Nakamura-Hanafusa (1986) rule on each singular value, ``mu_i^2 = (1 - (s_i / eps)^2) mu_max^2``
for s_i < eps, else 0: the Moore-Penrose inverse away from singular directions, bounded near them.

A scheme that was given a ``clearance_target`` reports whether its minimum clearance met it
(summary.json's ``clearance_target_met``; exit code 4 when not): the local schemes do not
adapt to it beyond the default stopping distance.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..errors import ConfigError, SolveError
from ..model.proximity import clearance_gradients
from ..settings import SchemeSettings
from ..solver.evaluate import StepState
from ..solver.limits import JointLimitGuard
from ..solver.results import Result
from ..solver.sections import ClearanceTargetRecord
from .base import Progress, Scheme

__all__ = [
    "LocalScales",
    "LocalScheme",
    "local_scales",
    "clearance_gradients",
    "ramp",
    "damped_inverse",
    "STOPPING_FRACTION",
    "STOPPING_PER_TARGET",
    "INFLUENCE_FRACTION",
    "INFLUENCE_PER_STOPPING",
    "THRESHOLD_FRACTION",
    "DAMPING_FRACTION",
]

STOPPING_FRACTION = 0.01  #: default stopping distance without a clearance target, x reach
STOPPING_PER_TARGET = 1.25  #: default stopping distance, x clearance target
INFLUENCE_FRACTION = 0.08  #: smallest default influence distance, x reach
INFLUENCE_PER_STOPPING = 3.0  #: default influence distance, x stopping distance (if larger)
THRESHOLD_FRACTION = 0.05  #: default damping threshold, x reach (per rad)
DAMPING_FRACTION = 0.02  #: default max damping, x reach (per rad)


@dataclass(frozen=True)
class LocalScales:
    """The numbers a local step uses (model units, s, rad), resolved for one problem."""

    gain: float  #: 1/s
    influence: float  #: d_i
    stopping: float  #: d_s
    damping_threshold: float  #: eps, model units per rad
    max_damping: float  #: mu_max, model units per rad
    reach: float  #: L
    max_step: float  #: rad per step and joint (qp-dampers)

    def record(self) -> dict:
        return {
            "gain": self.gain,
            "influence_distance": self.influence,
            "stopping_distance": self.stopping,
            "damping_threshold": self.damping_threshold,
            "max_damping": self.max_damping,
            "max_step": self.max_step,
        }


def local_scales(settings: SchemeSettings, problem, default_gain: float) -> tuple[LocalScales, list[str]]:
    """The scales of ``settings.local`` for ``problem`` by the module docstring's rules, and the
    keys chosen; ConfigError (``scheme.local.*``) if d_s >= d_i."""
    s, reach, duration = settings.local, problem.reach, max(problem.path.duration, 1e-12)
    chosen = [
        key
        for key in ("gain", "influence_distance", "stopping_distance", "damping_threshold", "max_damping")
        if getattr(s, key) is None
    ]
    stopping = s.stopping_distance
    if stopping is None:
        target = settings.clearance_target
        stopping = STOPPING_PER_TARGET * max(target, 0.0) if target is not None else STOPPING_FRACTION * reach
    influence = s.influence_distance
    if influence is None:
        influence = max(INFLUENCE_PER_STOPPING * stopping, INFLUENCE_FRACTION * reach)
    if not stopping < influence:
        field = "stopping_distance" if s.stopping_distance is not None else "influence_distance"
        raise ConfigError(
            f"the stopping distance {stopping:g} must be below the influence distance {influence:g} (model units)",
            field=f"scheme.local.{field}",
        )
    scales = LocalScales(
        gain=s.gain if s.gain is not None else default_gain / duration,
        influence=float(influence),
        stopping=float(stopping),
        damping_threshold=s.damping_threshold if s.damping_threshold is not None else THRESHOLD_FRACTION * reach,
        max_damping=s.max_damping if s.max_damping is not None else DAMPING_FRACTION * reach,
        reach=float(reach),
        max_step=float(s.max_step),
    )
    return scales, chosen


def ramp(d: np.ndarray, influence: float, stopping: float) -> np.ndarray:
    """A gain in [0, 1] that grows as the clearance d falls: 0 for d >= d_i, 1 for d <= d_s,
    smooth (3 s^2 - 2 s^3, s = (d_i - d) / (d_i - d_s)) between."""
    s = np.clip((influence - np.asarray(d, dtype=float)) / (influence - stopping), 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def damped_inverse(A: np.ndarray, threshold: float, max_damping: float) -> np.ndarray:
    """``A#`` (n x m) of an m x n matrix by the module docstring's per-singular-value
    Nakamura-Hanafusa damping (``threshold`` eps, ``max_damping`` mu_max, units of A's
    singular values)."""
    U, s, Vt = np.linalg.svd(np.atleast_2d(A), full_matrices=False)
    mu2 = np.where(s < threshold, (1.0 - (s / threshold) ** 2) * max_damping**2, 0.0)
    denominator = s * s + mu2
    inv = np.divide(s, denominator, out=np.zeros_like(s), where=denominator > 0)
    return (Vt.T * inv) @ U.T


class LocalScheme(Scheme):
    """A local scheme: :meth:`step` with the problem's :class:`LocalScales` (resolved by
    :func:`redundancy.schemes.make_scheme`, or by :meth:`solve` for the problem it solves)."""

    GAIN: ClassVar[float]  #: the default gain x the path's duration (dimensionless)

    def __init__(
        self,
        settings: SchemeSettings | None = None,
        *,
        limits: JointLimitGuard | None = None,
        scales: LocalScales | None = None,
        chosen: list[str] | None = None,
    ) -> None:
        super().__init__(settings, limits=limits)
        self.scales = scales
        self.chosen = list(chosen or [])

    def for_problem(self, problem) -> LocalScheme:
        """The same scheme with its scales resolved for ``problem``."""
        scales, chosen = local_scales(self.settings, problem, self.GAIN)
        return type(self)(self.settings, limits=self.limits, scales=scales, chosen=chosen)

    def record(self) -> dict:
        out = super().record()
        out["local"] = None if self.scales is None else self.scales.record()
        out["chosen"] = [f"local.{key}" for key in self.chosen]
        return out

    def solve(self, problem, *, progress: Progress | None = None) -> Result:
        """One rollout of :meth:`step` (with the scales of ``problem``); with a clearance
        target, whether the minimum clearance met it."""
        scheme = self if self.scales is not None else self.for_problem(problem)
        result = Scheme.solve(scheme, problem.with_self_pairs(), progress=progress)  # they push self pairs too
        target = self.settings.clearance_target
        if target is not None:
            result.target = ClearanceTargetRecord(target, result.min_clearance >= target)
        return result

    def ignores_beyond(self) -> float | None:
        """The influence distance d_i: every local step leaves a pair at d >= d_i alone."""
        return self._scales().influence

    # --- for the steps ------------------------------------------------------------------------
    def _scales(self) -> LocalScales:
        if self.scales is None:
            raise SolveError(
                f"{self.name} has no scales: build it with make_scheme(problem) or scheme.for_problem(problem)"
            )
        return self.scales

    def _rate(self, state: StepState) -> float:
        """``r = min(gain h, 1)``: the fraction of its gap the obstacle term closes in this step."""
        return min(self._scales().gain * state.dt, 1.0)

    def _limited(self, state: StepState, dq: np.ndarray) -> np.ndarray:
        """dq kept inside the joint limits by the null-space correction, when limits are set."""
        if self.limits is not None:
            return self.limits.correct(state.q, dq, state.inverse.null_projector, state.dt, state.previous)
        return dq

    def _potential_step(self, state: StepState) -> np.ndarray:
        """Liegeois' alpha = -k grad H for the clearance potential
        ``H = 1/2 sum_j ((d_i - d_j)_+ / d_i)^2`` (dimensionless), with k = gain h (d_i / L)^2 rad^2:
        ``alpha = gain h (d_i / L^2) sum_j ((d_i - d_j)_+ / d_i) g_j^T`` (gain h not capped: a
        constant k, as Liegeois', not a fraction of a gap)."""
        sc, snapshot = self._scales(), state.proximity
        if not snapshot.clearance.size:
            return np.zeros(len(state.q))
        weights = np.maximum(sc.influence - snapshot.clearance, 0.0) / sc.influence
        if not weights.any():
            return np.zeros(len(state.q))
        g = clearance_gradients(snapshot)
        return sc.gain * state.dt * sc.influence / sc.reach**2 * (weights @ g)


def replace_scales(scheme: LocalScheme, **changes) -> LocalScheme:
    """``scheme`` with some of its resolved scales changed (for tests and studies)."""
    changed = copy.copy(scheme)
    changed.scales = dataclasses.replace(scheme._scales(), **changes)
    return changed
