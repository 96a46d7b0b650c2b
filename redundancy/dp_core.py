"""Robot-free core of the dynamic-programming oracle (:mod:`redundancy.dp`): a layered graph,
one layer of nodes per path point, searched exactly for the motion that maximises its minimum
clearance and, among those, minimises its summed squared joint steps.

The graph: layer k = 0..N holds M_k nodes, node i of layer k has clearance ``c_k[i]`` (model
units); an edge joins node i of layer k to node j of layer k+1 when ``cost_k[i, j]`` is finite
(the cost of the edge, e.g. ``|q_j - q_i|^2`` in rad^2). A motion is one node per layer joined
by edges. Two passes, each one vectorised sweep over the layers (per step an M_k x M_{k+1}
array):

1. bottleneck (maximin) values, forward::

       b_0[i]     = c_0[i]
       b_{k+1}[j] = min(c_{k+1}[j], max_{i: edge i->j} b_k[i])     (-inf: no edge reaches j)

   ``V* = max_j b_N[j]`` is the largest minimum clearance any motion achieves; if every
   ``b_k`` is -inf from some k on, no motion exists and the graph breaks at that k;

2. least cost among the motions whose minimum clearance is >= V* - tol: these are exactly the
   motions through nodes with ``c >= V* - tol`` only, so a shortest path on that sub-graph::

       D_0[i]     = 0                                    (c_0[i] >= V* - tol, else inf)
       D_{k+1}[j] = min_i D_k[i] + cost_k[i, j]          (c_{k+1}[j] >= V* - tol, else inf)

   with back-pointers; the motion ends at ``argmin D_N``.

Ties (equal cost) are broken towards the lowest node index, so the result is deterministic.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["MaximinPath", "maximin_path", "bottleneck_values", "step_costs"]


@dataclass(frozen=True)
class MaximinPath:
    """The result of :func:`maximin_path`."""

    feasible: bool
    #: (N+1,) node index per layer (None if infeasible)
    nodes: np.ndarray | None
    #: the best minimum clearance V* over all motions (-inf if infeasible)
    bottleneck: float
    #: summed edge cost of the returned motion (inf if infeasible)
    cost: float
    #: first layer no motion from layer 0 reaches (None if feasible)
    break_layer: int | None = None


def bottleneck_values(clearance: Sequence[np.ndarray], costs: Sequence[np.ndarray]) -> list[np.ndarray]:
    """Forward maximin values ``b_k`` of pass 1 (see the module docstring), one array per layer;
    -inf marks nodes no motion from layer 0 reaches."""
    b = np.asarray(clearance[0], dtype=float).copy()
    out = [b]
    for k, cost in enumerate(costs):
        c_next = np.asarray(clearance[k + 1], dtype=float)
        edge = np.isfinite(cost)
        best = np.where(edge, b[:, None], -np.inf).max(axis=0) if len(b) else np.full(len(c_next), -np.inf)
        b = np.minimum(c_next, best)
        out.append(b)
    return out


def maximin_path(clearance: Sequence[np.ndarray], costs: Sequence[np.ndarray], *,
                 tol: float = 0.0) -> MaximinPath:
    """The motion through the layered graph that maximises its minimum node clearance and,
    among the motions within ``tol`` of that maximum, minimises its summed edge cost.

    ``clearance``: N+1 arrays (M_k,), the node clearances; ``costs``: N arrays (M_k, M_{k+1}),
    the edge costs, ``np.inf`` where there is no edge (costs >= 0). Every node of layer 0 may
    start a motion (give a one-node layer 0 for a fixed start). Exact: it agrees with the
    enumeration of all motions (``tests/test_dp.py``)."""
    if len(costs) != len(clearance) - 1:
        raise ValueError(f"{len(clearance)} layers need {len(clearance) - 1} cost arrays, got {len(costs)}")
    for k, cost in enumerate(costs):
        if cost.shape != (len(clearance[k]), len(clearance[k + 1])):
            raise ValueError(f"costs[{k}] has shape {cost.shape}, expected "
                             f"({len(clearance[k])}, {len(clearance[k + 1])})")
    b = bottleneck_values(clearance, costs)
    for k, bk in enumerate(b):
        if not np.any(np.isfinite(bk)):
            return MaximinPath(False, None, -np.inf, np.inf, break_layer=k)
    best = float(b[-1].max())
    threshold = best - tol
    allowed = [np.asarray(c, dtype=float) >= threshold for c in clearance]
    D = np.where(allowed[0], 0.0, np.inf)
    back = []
    for k, cost in enumerate(costs):
        total = D[:, None] + cost  # (M_k, M_{k+1}); inf + x = inf
        arg = np.argmin(total, axis=0)
        D = total[arg, np.arange(total.shape[1])]
        D = np.where(allowed[k + 1], D, np.inf)
        back.append(arg)
    end = int(np.argmin(D))
    if not np.isfinite(D[end]):  # cannot happen: a motion achieving `best` is allowed
        raise AssertionError("maximin_path: no motion at the bottleneck value")
    nodes = [end]
    for arg in reversed(back):
        nodes.append(int(arg[nodes[-1]]))
    nodes = np.array(nodes[::-1], dtype=int)
    return MaximinPath(True, nodes, best, float(D[end]))


def step_costs(a: np.ndarray, b: np.ndarray, *, max_step: float,
               circular: np.ndarray | None = None) -> np.ndarray:
    """(M_a, M_b) edge costs ``sum_i dq_i^2`` (rad^2) between configurations ``a`` (M_a, n) and
    ``b`` (M_b, n), ``np.inf`` where ``max_i |dq_i| > max_step`` (rad); ``dq = b - a``, wrapped
    into [-pi, pi] on the ``circular`` joints (a bool mask)."""
    n = a.shape[1]
    cost = np.zeros((len(a), len(b)))
    worst = np.zeros((len(a), len(b)))
    d = np.empty((len(a), len(b)))
    scratch = np.empty((len(a), len(b)))
    for i in range(n):  # one joint at a time: (M_a, M_b) temporaries, not (M_a, M_b, n)
        np.subtract(b[None, :, i], a[:, None, i], out=d)
        if circular is not None and circular[i]:  # d - 2 pi round(d / 2 pi): into [-pi, pi]
            np.multiply(d, 1.0 / (2.0 * np.pi), out=scratch)
            np.rint(scratch, out=scratch)
            scratch *= 2.0 * np.pi
            d -= scratch
        np.abs(d, out=scratch)
        np.maximum(worst, scratch, out=worst)
        d *= d
        cost += d
    cost[worst > max_step] = np.inf
    return cost
