"""The global scheme's settings when a config gives no weights: chosen from the problem's scales.

A config that gives ``Q`` is taken as written (the thesis' and the hand-made scenes). Without
``Q`` (e.g. ``scheme: {name: global-costate, clearance_target: 0.02}``) the keys it leaves out
are chosen, each from the problem's own scales, so that metres and the thesis' units, 1 s and
19 ms, behave alike (L = the robot's reach, T = the path's duration, both in model units):

* ``clearance_target``: 1 % of L (1.5 cm on the Panda);
* ``cost: bounded``, with ``influence_distance`` = max(3 x target, 8 % of L): it acts on the
  surfaces near the links, and far links do not push (the quadratic cost's flaw);
* ``Q`` = 100 / (L^2 T^2) on every row: the costate of the bounded cost grows as Q d_i T, the
  null-space push moves a link by about L^2 T^2 Q d_i, so this pushes a link about the influence
  distance over the path (gain 100, from the hand-tuned Panda and Kinova scenes, scaled down so
  that the continuation raises it rather than overshooting);
* ``substeps`` (exact integrator): enough for 100 rollout steps along the path, at most 4 per
  segment (1 on a 100-segment path; 4 on the planar sets' 18 segments);
* the continuation on the weight scale from there (along its tangent, then growth 1.5, up to
  1000x), its first shooting from least norm's first-order costate and its intermediate points
  to a loose tolerance (redundancy.schemes.costate.continuation), costates only for the pairs that come
  within the influence distance (redundancy.schemes.costate.active_set); the shooting by
  ``newton-broyden`` (the exact Jacobian once, Broyden's updates after);
* ``effort_budget`` = EFFORT_BUDGET plain rollouts of the path over every attempt (each with
  sensitivities counts 4; redundancy.schemes.costate.race): past it no attempt begins and none takes
  a further step, so a target out of reach ends with exit 4 and the best so far rather than
  after every attempt's whole continuation.

Every key the config gives still overrides its rule.
"""

from __future__ import annotations

import dataclasses
import math

from ..settings import DEFAULT_SUBSTEPS, SchemeSettings

__all__ = ["complete", "TARGET_FRACTION", "INFLUENCE_FRACTION", "WEIGHT_GAIN", "MIN_ROLLOUT_STEPS", "EFFORT_BUDGET"]

TARGET_FRACTION = 0.01  #: default clearance target, x reach
INFLUENCE_FRACTION = 0.08  #: smallest influence distance, x reach
INFLUENCE_PER_TARGET = 3.0  #: influence distance, x clearance target (if larger)
WEIGHT_GAIN = 100.0  #: Q x reach^2 x duration^2
#: rollout steps along the path the chosen ``substeps`` give at least (at most DEFAULT_SUBSTEPS
#: per segment): one per segment on 100-segment paths, where the motion stays within a few mrad
#: and its minimum clearance within a few 1e-4 m of those at DEFAULT_SUBSTEPS, at a quarter of
#: the rollout steps (the solve times: benchmarks/equal_resolution.py)
MIN_ROLLOUT_STEPS = 100
#: the solve's effort budget (plain rollouts on the race's timeline) where the library chooses:
#: a few times what the slowest solve that meets its target spends, and a fraction of what an
#: attempt at a target out of the scheme's reach runs to (the figures: benchmarks/efforts.py)
EFFORT_BUDGET = 1000.0


def complete(settings: SchemeSettings, problem) -> tuple[SchemeSettings, list[str]]:
    """``settings`` with the keys left unset (None) chosen by the rules of the module docstring
    when no ``Q`` is given (with ``Q``, only the cost: ``quadratic``); and the keys chosen."""
    if settings.Q is not None:
        if settings.shooting.method is None:
            settings = dataclasses.replace(settings, shooting=dataclasses.replace(settings.shooting, method="newton"))
        return (settings, []) if settings.cost is not None else (dataclasses.replace(settings, cost="quadratic"), [])
    reach, duration = problem.reach, problem.path.duration
    chosen: dict = {}
    if settings.shooting.method is None:
        chosen["shooting"] = dataclasses.replace(settings.shooting, method="newton-broyden")
    target = settings.clearance_target
    if target is None:
        target = chosen["clearance_target"] = TARGET_FRACTION * reach
    cost = settings.cost or "bounded"
    if settings.cost is None:
        chosen["cost"] = cost
    if settings.influence_distance is None and cost == "bounded":
        chosen["influence_distance"] = max(INFLUENCE_PER_TARGET * max(target, 0.0), INFLUENCE_FRACTION * reach)
    if settings.substeps is None and settings.integrator == "exact":
        # enough rollout steps, and no more: one per segment on a fine path
        chosen["substeps"] = min(DEFAULT_SUBSTEPS, max(1, math.ceil(MIN_ROLLOUT_STEPS / problem.path.segments)))
    if settings.effort_budget is None:
        chosen["effort_budget"] = EFFORT_BUDGET
    chosen["Q"] = (WEIGHT_GAIN / (reach**2 * max(duration, 1e-12) ** 2),) * len(problem.robot.point_rows)
    return dataclasses.replace(settings, **chosen), sorted(chosen)
