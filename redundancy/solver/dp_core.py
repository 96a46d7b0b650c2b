"""Robot-free core of the dynamic-programming oracle (:mod:`redundancy.dp`): a layered graph,
one layer of nodes per path point, searched exactly for the motion that maximises its minimum
clearance and, among those, minimises its summed squared joint steps; and the grids of the
self-motion its nodes come from (the planar 3R closed form, and the continuation of an IK
given as a function), in numpy only.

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

__all__ = ["MaximinPath", "maximin_path", "bottleneck_values", "step_costs", "JointSpace",
           "planar_ik", "planar_layer", "parameter_grid", "BranchLayer", "continuation_layers", "wrap"]

TWO_PI = 2.0 * np.pi
DEDUPE = 1e-6  #: branches closer than this (rad, max norm) are one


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
            raise ValueError(f"costs[{k}] has shape {cost.shape}, expected "
                             f"({len(clearance[k])}, {len(clearance[k + 1])})")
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


# --- self-motion grids (robot-free: the IK comes in as a function or as planar geometry) -----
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

    def distance(self, a: np.ndarray, b: np.ndarray) -> float:
        d = b - a
        d[self.circular] = wrap(d[self.circular])
        return float(np.abs(d).max())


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


def planar_layer(geometry, tip: np.ndarray, phi: np.ndarray, joints: "JointSpace", spacing: float,
                  rounds: int = 12):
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
    circular, cap = joints.circular, 4 * len(phi)
    ring = np.r_[phi, start + TWO_PI]  # the last interval closes the turn
    q, valid = planar_ik(geometry, tip, ring)
    q = joints.normalise(q)
    for _ in range(rounds):
        if len(ring) - 1 >= cap:
            break
        d = np.diff(q, axis=0)
        d[..., circular] = wrap(d[..., circular])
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
    return (q[valid], np.broadcast_to(phi[:, None], valid.shape)[valid],
            np.broadcast_to(np.array([1, -1]), valid.shape)[valid])


def parameter_grid(joints: JointSpace, j: int, resolution: int) -> np.ndarray:
    """``resolution`` values of joint j through q0[j]: over one turn for a circular joint, over
    [lower, upper] otherwise."""
    q0j = joints.q0[j]
    if joints.circular[j]:
        h = TWO_PI / resolution
        return q0j + h * (np.arange(resolution) - resolution // 2)
    lo, hi = joints.lower[j], joints.upper[j]
    h = (hi - lo) / (resolution - 1)
    below = int(np.floor((q0j - lo) / h + 1e-9))
    above = int(np.floor((hi - q0j) / h + 1e-9))
    return q0j + h * np.arange(-below, above + 1)


class BranchLayer:
    """Branches per parameter value at one path point: sorted values, and per value a list of
    configurations (normalised)."""

    def __init__(self, values) -> None:
        self.values: list[float] = list(values)
        self.slots: list[list[np.ndarray]] = [[] for _ in self.values]

    def add(self, g: int, q: np.ndarray, joints: JointSpace, cap: int) -> bool:
        slot = self.slots[g]
        if len(slot) >= cap or any(joints.distance(q, other) < DEDUPE for other in slot):
            return False
        slot.append(q)
        return True

    def insert(self, g: int, value: float) -> None:
        self.values.insert(g, value)
        self.slots.insert(g, [])


def _far(a: list[np.ndarray], b: list[np.ndarray], joints: JointSpace, spacing: float) -> bool:
    """Whether some node of ``a`` or ``b`` has no node of the other within ``spacing``."""
    d = np.array(b)[None, :, :] - np.array(a)[:, None, :]
    d[..., joints.circular] = wrap(d[..., joints.circular])
    d = np.abs(d).max(axis=2)
    return bool(d.min(axis=1).max() > spacing or d.min(axis=0).max() > spacing)


def continuation_layers(newton, joints: JointSpace, j: int, values: np.ndarray, points: int, *,
                        seeds: int, reseeds: int, max_branches: int, track_margin: float,
                        spacing: float, rounds: int = 3, rng_seed: int = 0) -> list[BranchLayer]:
    """The self-motion at path points k = 0..points-1 by continuation (see :mod:`redundancy.dp`):
    ``newton(seeds, k, j, values)`` returns, per row of ``seeds`` (B, nv), the configuration
    with q[j] = values[b] on path point k nearest to seeds[b] (a NaN row where there is none);
    ``values`` is the initial grid of q[j]."""
    N = points - 1
    finest = (values[1] - values[0]) / 2 ** rounds if len(values) > 1 else np.inf
    cap = 4 * len(values)

    def solve_many(starts, k, values):
        """Per start, the normalised node at its grid value, or None (no convergence, or
        beyond ``track_margin``): one batch for ``newton``."""
        qs = joints.normalise(newton(np.asarray(starts), k, j, np.asarray(values, dtype=float)))
        kept = np.isfinite(qs).all(axis=1) & joints.inside(qs, track_margin)
        return [q if keep else None for q, keep in zip(qs, kept)]

    def seeded(layer, k, jobs):
        """Solve every (grid index, start) of ``jobs`` in one batch; add the nodes in order."""
        if jobs:
            found = solve_many([start for _, start in jobs], k, [layer.values[g] for g, _ in jobs])
            for (g, _), q in zip(jobs, found):
                if q is not None:
                    layer.add(g, q, joints, max_branches)

    def sweep(layer, k, g_start, q_start, direction):
        q, g = q_start, g_start + direction
        while 0 <= g < len(layer.values):
            q = solve_many([q], k, [layer.values[g]])[0]
            if q is None or not layer.add(g, q, joints, max_branches):
                return  # lost, or merged into a known branch
            g += direction

    rng = np.random.default_rng(rng_seed)
    lo = np.where(joints.circular, joints.q0 - np.pi, joints.lower)
    hi = np.where(joints.circular, joints.q0 + np.pi, joints.upper)

    def explore(layer, k, count, start=None, g=None):
        """``count`` random seeds (after ``start`` at ``g``), each new branch swept both ways.
        The seeds' own solves are one batch: none depends on the sweeps before it."""
        jobs = [] if start is None else [(g, start)]
        for _ in range(count):
            start = rng.uniform(lo, hi)
            jobs.append((int(rng.integers(len(layer.values))), start))
        found = solve_many([start for _, start in jobs], k, [layer.values[g] for g, _ in jobs])
        for (g, _), q in zip(jobs, found):
            if q is not None and layer.add(g, q, joints, max_branches):
                sweep(layer, k, g, q, +1)
                sweep(layer, k, g, q, -1)

    def refine(layer, k):
        """Halve the intervals whose neighbouring nodes are more than ``spacing`` apart (not
        below ``finest``, at most ``cap`` values), seeding the new values from both sides."""
        for _ in range(rounds):
            v, slots = layer.values, layer.slots
            far = [g for g in range(len(v) - 1) if v[g + 1] - v[g] > 1.5 * finest
                   and slots[g] and slots[g + 1] and _far(slots[g], slots[g + 1], joints, spacing)]
            if not far or len(v) + len(far) > cap:
                return
            nearby = [slots[g] + slots[g + 1] for g in far]
            for g in reversed(far):  # from the back: the indices before g stay valid
                layer.insert(g + 1, 0.5 * (v[g] + v[g + 1]))
            # the new value of interval far[n] is now at far[n] + n + 1
            seeded(layer, k, [(g + n + 1, start) for n, g in enumerate(far) for start in nearby[n]])

    def fill(layer, k):
        """Seed each empty grid value from its filled neighbour, first rightwards (from g - 1),
        then leftwards (from g + 1), each a run of batches: a value filled seeds the next."""
        G = len(layer.values)
        for step in (1, -1):
            todo = [g for g in range(G) if not layer.slots[g] and 0 <= g - step < G and layer.slots[g - step]]
            while todo:
                seeded(layer, k, [(g, start) for g in todo for start in layer.slots[g - step]])
                todo = [g + step for g in todo if layer.slots[g] and 0 <= g + step < G and not layer.slots[g + step]]

    layer = BranchLayer(values)
    explore(layer, 0, seeds, joints.q0, int(np.argmin(np.abs(values - joints.q0[j]))))
    refine(layer, 0)
    layers = [layer]
    for k in range(1, N + 1):
        prev = layers[-1]
        layer = BranchLayer(prev.values)
        # the same parameter value one path point on, every node in one batch
        seeded(layer, k, [(g, start) for g, slot in enumerate(prev.slots) for start in slot])
        fill(layer, k)
        explore(layer, k, reseeds)  # branches that enter the limits mid-path
        refine(layer, k)
        layers.append(layer)
    return layers
