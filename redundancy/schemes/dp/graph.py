"""Robot-free core of the dynamic-programming oracle (:mod:`redundancy.schemes.dp.oracle`): a
layered graph, one layer of nodes per path point, searched exactly for the motion that maximises
its minimum clearance and, among those, minimises its summed squared joint steps; the joint space
its nodes live in, and the planar 3R closed form of the self-motion (the continuation of an IK
given as a function: :mod:`redundancy.schemes.dp.continuation`), in numpy only.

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

__all__ = [
    "MaximinPath",
    "maximin_path",
    "bottleneck_values",
    "step_costs",
    "banded_step_costs",
    "JointSpace",
    "planar_ik",
    "planar_layer",
    "wrap",
]

TWO_PI = 2.0 * np.pi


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


def _cost_getter(clearance, costs):
    """k -> the checked (M_k, M_{k+1}) cost array, from a sequence or a function of k."""
    N = len(clearance) - 1
    if not callable(costs) and len(costs) != N:
        raise ValueError(f"{N + 1} layers need {N} cost arrays, got {len(costs)}")

    def get(k: int) -> np.ndarray:
        cost = np.asarray(costs(k) if callable(costs) else costs[k], dtype=float)
        if cost.shape != (len(clearance[k]), len(clearance[k + 1])):
            raise ValueError(
                f"costs[{k}] has shape {cost.shape}, expected ({len(clearance[k])}, {len(clearance[k + 1])})"
            )
        return cost

    return get


def bottleneck_values(clearance: Sequence[np.ndarray], costs) -> tuple[list[np.ndarray], int | None]:
    """Pass 1 (see the module docstring): the forward maximin values ``b_k``, one array per
    layer, -inf on the nodes no motion from layer 0 reaches; and the first layer no motion
    reaches (None if the last is reached; the sweep stops there). ``costs``: as for
    :func:`maximin_path`."""
    get = _cost_getter(clearance, costs)
    b = np.asarray(clearance[0], dtype=float).copy()
    reached = np.ones(len(b), dtype=bool)
    out = [b]
    if not reached.any():
        return out, 0
    for k in range(len(clearance) - 1):
        edge = np.isfinite(get(k)) & reached[:, None]
        reached = edge.any(axis=0)
        best = np.where(edge, b[:, None], -np.inf).max(axis=0, initial=-np.inf)
        b = np.where(reached, np.minimum(np.asarray(clearance[k + 1], dtype=float), best), -np.inf)
        out.append(b)
        if not reached.any():
            return out, k + 1
    return out, None


def maximin_path(clearance: Sequence[np.ndarray], costs, *, tol: float = 0.0) -> MaximinPath:
    """The motion through the layered graph that maximises its minimum node clearance and,
    among the motions within ``tol`` of that maximum, minimises its summed edge cost.

    ``clearance``: N+1 arrays (M_k,), the node clearances; ``costs``: N arrays (M_k, M_{k+1}),
    the edge costs, ``np.inf`` where there is no edge (costs >= 0), or a function k -> that
    array (called twice per k, once per pass: nothing of size M_k x M_{k+1} is kept). Every
    node of layer 0 may start a motion (give a one-node layer 0 for a fixed start). Exact: it
    agrees with the enumeration of all motions (``tests/test_dp.py``)."""
    get = _cost_getter(clearance, costs)
    b, broken = bottleneck_values(clearance, get)
    if broken is not None:
        return MaximinPath(False, None, -np.inf, np.inf, break_layer=broken)
    best = float(b[-1].max())
    threshold = best - tol
    allowed = [np.asarray(c, dtype=float) >= threshold for c in clearance]
    D = np.where(allowed[0], 0.0, np.inf)
    back = []
    for k in range(len(clearance) - 1):
        total = D[:, None] + get(k)  # (M_k, M_{k+1}); inf + x = inf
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


def step_costs(
    a: np.ndarray, b: np.ndarray, *, max_step: float | np.ndarray, circular: np.ndarray | None = None
) -> np.ndarray:
    """(M_a, M_b) edge costs ``sum_i dq_i^2`` (rad^2) between configurations ``a`` (M_a, n) and
    ``b`` (M_b, n), ``np.inf`` where ``max_i |dq_i| > max_step`` (rad; per joint where
    ``max_step`` is an array: ``max_i |dq_i| / max_step_i > 1``); ``dq = b - a``, wrapped into
    [-pi, pi] on the ``circular`` joints (a bool mask)."""
    n = a.shape[1]
    per_joint = np.ndim(max_step) > 0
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
        if per_joint:
            scratch *= 1.0 / max_step[i]
        np.maximum(worst, scratch, out=worst)
        d *= d
        cost += d
    cost[worst > (1.0 if per_joint else max_step)] = np.inf
    return cost


def banded_step_costs(
    a: np.ndarray,
    b: np.ndarray,
    joint: int,
    *,
    max_step: float | np.ndarray,
    circular: np.ndarray | None = None,
    block: int = 64,
) -> np.ndarray:
    """:func:`step_costs`, value for value, for ``a`` and ``b`` sorted (ascending) on a joint
    that is not circular (dp's parameter joint): a pair further apart than ``max_step`` on it
    has no edge, so each block of ``block`` rows of ``a`` is computed against the columns of
    ``b`` within ``max_step`` of its rows only (the rest is inf). Unsorted input, or a circular
    ``joint``: :func:`step_costs` itself."""
    if (
        (circular is not None and circular[joint])
        or np.any(np.diff(a[:, joint]) < 0)
        or np.any(np.diff(b[:, joint]) < 0)
    ):
        return step_costs(a, b, max_step=max_step, circular=circular)
    cost = np.full((len(a), len(b)), np.inf)
    window = float(max_step[joint]) if np.ndim(max_step) > 0 else max_step
    for start in range(0, len(a), block):
        rows = slice(start, min(start + block, len(a)))
        lo = int(np.searchsorted(b[:, joint], a[rows.start, joint] - window, side="left"))
        hi = int(np.searchsorted(b[:, joint], a[rows.stop - 1, joint] + window, side="right"))
        if hi > lo:
            cost[rows, lo:hi] = step_costs(a[rows], b[lo:hi], max_step=max_step, circular=circular)
    return cost


# --- the joint space and the planar closed form ------------------------------------------------
def wrap(a):
    """Angles into [-pi, pi)."""
    return (a + np.pi) % TWO_PI - np.pi


class JointSpace:
    """Joint limits (rad), the circular joints (limits spanning a full turn or more) and the
    representative of a configuration near the start q0."""

    def __init__(self, lower, upper, q0) -> None:
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self.q0 = np.asarray(q0, dtype=float)
        self.circular = (self.upper - self.lower) >= TWO_PI - 1e-9
        self.any_circular = bool(self.circular.any())

    def normalise(self, q: np.ndarray) -> np.ndarray:
        """q (..., nv) with circular joints within pi of q0 and the others shifted by 2 pi into
        their limits where that helps."""
        q = np.array(q, dtype=float)
        c = self.circular
        q[..., c] = self.q0[c] + wrap(q[..., c] - self.q0[c])
        if c.all():  # no joint to shift into its limits
            return q
        for shift in (TWO_PI, -TWO_PI):
            out = ~c & ((q < self.lower - 1e-12) | (q > self.upper + 1e-12))
            moved = q + shift
            q = np.where(out & (moved >= self.lower) & (moved <= self.upper), moved, q)
        return q

    def inside(self, q: np.ndarray, margin: float = 1e-12) -> np.ndarray:
        return np.all((q >= self.lower - margin) & (q <= self.upper + margin), axis=-1)

    def difference(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``b - a`` (broadcast, joints last) with the circular joints' entries wrapped into
        [-pi, pi): the shortest joint step from a to b."""
        d = b - a
        if self.any_circular:
            d[..., self.circular] = wrap(d[..., self.circular])
        return d


def planar_ik(geometry, tip: np.ndarray, phi: np.ndarray):
    """Closed-form IK of a planar 3R chain for the tip position ``tip`` (2,) and absolute
    last-link angles ``phi`` (G,): (G, 2, 3) configurations (elbow +, elbow -) and (G, 2)
    validity. ``geometry`` = (p1, lengths, betas, alphas): the first joint's position, the
    link lengths, the angles of the link vectors in their joint frames and the joint
    placements' rotations about z (rad)."""
    p1, (l1, l2, l3), (b1, b2, b3), (a1, a2, a3) = geometry
    wrist = tip[None, :] - l3 * np.stack([np.cos(phi), np.sin(phi)], axis=1)
    d = wrist - p1[None, :]
    r2 = np.einsum("ij,ij->i", d, d)
    cos_g = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    ok = np.abs(cos_g) <= 1.0 + 1e-12  # the exact boundary values of phi stay in
    gamma = np.arccos(np.clip(cos_g, -1.0, 1.0))
    g = gamma[:, None] * np.array([1.0, -1.0])  # (G, 2): elbow +, elbow -
    psi1 = np.arctan2(d[:, 1], d[:, 0])[:, None] - np.arctan2(l2 * np.sin(g), l1 + l2 * np.cos(g))
    psi2 = psi1 + g
    q = np.stack([psi1 - b1 - a1, (psi2 - b2) - (psi1 - b1) - a2, (phi[:, None] - b3) - (psi2 - b2) - a3], axis=2)
    valid = np.stack([ok, ok & (gamma > 0.0) & (gamma < np.pi)], axis=1)  # 0, pi: one branch
    return q, valid


def planar_layer(geometry, tip: np.ndarray, phi: np.ndarray, joints: JointSpace, spacing: float, rounds: int = 12):
    """Nodes of one path point: (q (M, 3), phi (M,), elbow sign (M,)). The grid ``phi`` (one
    turn from phi[0]) gets the values where the elbow is straight or folded (the ends of the
    branches, where both meet) and is halved, up to ``rounds`` times, wherever two neighbouring
    nodes of a branch are more than ``spacing`` (rad, max norm) apart."""
    p1, (l1, l2, l3) = geometry[0], geometry[1]
    start = phi[0]
    d0 = tip - p1
    rho, alpha = np.hypot(d0[0], d0[1]), np.arctan2(d0[1], d0[0])
    extra = []
    for radius in (l1 + l2, abs(l1 - l2)):  # |tip - l3 e(phi) - p1| = radius
        c = (rho * rho + l3 * l3 - radius * radius) / (2.0 * l3 * rho) if rho > 0 else 2.0
        if abs(c) <= 1.0:
            extra += [alpha + np.arccos(c), alpha - np.arccos(c)]
    phi = np.unique(np.r_[phi, start + np.mod(np.asarray(extra) - start, TWO_PI)])
    cap = 4 * len(phi)
    ring = np.r_[phi, start + TWO_PI]  # the last interval closes the turn
    q, valid = planar_ik(geometry, tip, ring)
    q = joints.normalise(q)
    for _ in range(rounds):
        if len(ring) - 1 >= cap:
            break
        d = joints.difference(q[:-1], q[1:])
        far = np.flatnonzero(np.any((np.abs(d).max(axis=2) > spacing) & valid[:-1] & valid[1:], axis=1))
        if not far.size:
            break
        mid = 0.5 * (ring[far] + ring[far + 1])  # IK at the new values only, inserted in order
        q_mid, valid_mid = planar_ik(geometry, tip, mid)
        ring = np.insert(ring, far + 1, mid)
        q = np.insert(q, far + 1, joints.normalise(q_mid), axis=0)
        valid = np.insert(valid, far + 1, valid_mid, axis=0)
    phi = ring[:-1]
    q, valid = q[:-1], valid[:-1]
    valid &= joints.inside(q)
    return (
        q[valid],
        np.broadcast_to(phi[:, None], valid.shape)[valid],
        np.broadcast_to(np.array([1, -1]), valid.shape)[valid],
    )
