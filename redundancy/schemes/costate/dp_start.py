"""A start for the global scheme fitted to ``dp``'s motion, where dp is cheap: the planar 3R arm
with a position task, whose self-motion is in closed form (redundancy.schemes.dp.oracle).

dp on a coarse grid (ORACLE_RESOLUTION values of the last link's angle, nodes refined to
ORACLE_SPACING apart) gives the motion from q0 with the largest minimum clearance c*, on the side
of the obstacle where that is (the first-order costate and the local schemes start from least
norm's side, and may all stay inside the obstacle where a motion on its other side keeps
clear). The start is motion_start.fitted_start's on that motion, lambda0 = s G_0, with the
influence distance widened to ``max(INFLUENCE_PER_CLEARANCE x c*, the chosen one)``: dp's motion
keeps every link c* from the obstacle, so where c* exceeds the chosen distance the costate along
it is zero and the fit gives no start; then one shooting (GlobalCostate._continuation's
``single``), which is the attempt's answer or none is.

On the planar sets this one shooting meets the target on most problems, in a few rollouts
(BENCHMARKS.md). It is the first attempt's first phase (GlobalCostate.solve): where it misses,
within ORACLE_BUDGET, the usual first attempt follows and the race begins there.

dp's work is charged to the effort (redundancy.schemes.costate.race) by its nodes: NODE_EFFORT plain
rollout steps each (a node, its clearance and its edges, costs a fraction of a rollout step;
the measured ratio: BENCHMARKS.md).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..dp.oracle import planar_geometry, solve_dp
from .continuation import attempt_label, attempt_record
from .effort import meets_target
from .race import RACE_AFTER, OverBudget
from .starts import NoMotionStart, fitted_start

__all__ = ["ORACLE_START", "ORACLE_RESOLUTION", "ORACLE_SPACING", "INFLUENCE_PER_CLEARANCE", "ORACLE_BUDGET",
           "NODE_EFFORT", "applies", "oracle_attempt", "oracle_phase"]

#: the start's name in ``attempts`` and ``fit``
ORACLE_START = "dp motion"
#: grid values of the last link's angle per path point (5 deg; the oracle's own default is 360)
ORACLE_RESOLUTION = 72
#: the nodes' spacing (rad) after refinement (the oracle's default: a quarter of the joint step,
#: 3.75 deg): coarser, for a cheaper dp; twice as coarse again, 15 deg, loses motions that 7.5
#: finds (BENCHMARKS.md)
ORACLE_SPACING = np.radians(7.5)
#: the influence distance for the fit and the shooting, over dp's minimum clearance: the share
#: of planar problems the phase alone solves is flat from 4.5 to 6 and lower at 3 and below;
#: chosen in the middle of the flat range (the table: BENCHMARKS.md)
INFLUENCE_PER_CLEARANCE = 5.0
#: the effort (plain rollouts) after which the phase stops, dp's charge included: above what the
#: phase spends where it meets the target, so that only one that misses is cut short
#: (BENCHMARKS.md). No other attempt begins within it (Race.begin after it)
ORACLE_BUDGET = 2 * RACE_AFTER
#: dp's charge per node, in plain rollout steps
NODE_EFFORT = 0.2


def applies(scheme, problem) -> bool:
    """Whether the start is tried: the library chose the weights and the influence distance, a
    clearance target is given, no lambda0, and dp's self-motion is in closed form."""
    s = scheme.settings
    return (scheme.untuned and "influence_distance" in scheme.chosen and s.clearance_target is not None
            and s.shooting.lambda0 is None and planar_geometry(problem) is not None)


def oracle_attempt(scheme, problem, seen=None):
    """The one shooting from the start of the module docstring, with ``scheme``'s settings but the
    widened influence distance, its effort counted in ``scheme.effort``: its Result (met or not),
    ``fit`` = ORACLE_START; NoMotionStart where dp gives no start."""
    s, effort = scheme.settings, scheme.effort
    solution = solve_dp(problem, resolution=ORACLE_RESOLUTION, node_spacing=ORACLE_SPACING)
    charge = NODE_EFFORT * float(solution.grid_sizes.sum()) / (problem.path.segments * s.steps_per_segment)
    if effort is not None:
        effort.charge(charge)
    if not solution.feasible:
        raise NoMotionStart(f"dp finds no motion past path point {solution.break_point}", rollouts=0)
    clearance = float(solution.min_clearance)
    wider = max(INFLUENCE_PER_CLEARANCE * clearance, s.influence_distance)
    widened = type(scheme)(dataclasses.replace(s, influence_distance=wider), limits=scheme.limits,
                           chosen=scheme.chosen, effort=effort)
    unit_costate, scale = fitted_start(widened, problem, solution.trajectory, "dp's")
    entry = {"weight_scale": scale, "converged": True, "kind": "dp fit", "iterations": 0, "rollouts": 0,
             "jacobian_rollouts": 0, "min_clearance": clearance, "dp_nodes": int(solution.grid_sizes.sum()),
             "effort": charge}
    result = widened._continuation(problem, None, seen=seen, first=(unit_costate, entry, scale))
    result.extra["fit"] = ORACLE_START
    return result


def oracle_phase(scheme, problem) -> tuple:
    """The first attempt's first phase (GlobalCostate.solve): :func:`oracle_attempt` within
    ORACLE_BUDGET of ``scheme.effort``: (its Result, with ``attempts`` and ``attempt_won``, where it
    met the target; else None, and its record for ``attempts``, whose ``continuation`` leads the
    history of the first attempt that follows and whose ``result`` is its Result, or None where it
    stopped: the answer if no attempt does better). (None, None) where the start does not apply."""
    if not applies(scheme, problem):
        return None, None
    effort = scheme.effort
    try:
        with effort.phase(ORACLE_BUDGET, alone=True):  # no other attempt begins within it
            result = oracle_attempt(scheme, problem)
    except (NoMotionStart, OverBudget) as exc:
        history = [{"weight_scale": None, "kind": "dp fit", "converged": False, "stopped": str(exc)}]
        record, result = {"start": ORACLE_START, "stopped": str(exc)}, None
    else:
        history, record = result.extra["continuation"], attempt_record(result, ORACLE_START)
    record.update(effort=effort.value, begun_at_effort=0.0, won=False)
    if result is not None and meets_target(result):
        record["won"] = True
        result.extra.update(rollouts_total=effort.rollouts, jacobian_rollouts_total=effort.jacobian_rollouts,
                            attempts=[record], attempt_won=attempt_label(result, ORACLE_START))
        return result, None
    return None, {**record, "continuation": history, "result": result}
