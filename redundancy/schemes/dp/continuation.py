"""The self-motion of one redundant DOF at every path point by continuation of an inverse
kinematics given as a function (robot-free; the grids of :mod:`redundancy.schemes.dp.oracle` for
any chain but the planar 3R arm): per path point, per grid value of one joint, the IK branches
found from the previous path point's nodes, from their neighbours and from random seeds.

A branch's domain in the parameter moves with the path point. Where it grows into a value that
another branch already holds, neither the previous path point's node (there is none on this
branch) nor the fill of empty values (the value is not empty) seeds it, so every branch end is
also tried one value on (``branch_out``). Without that, the graph can miss, for some path
points, the branch the best motion runs on, so that dp reports far less clearance than a known
motion keeps; the extra solves cost a modest share of dp's time.

The solves come in batches wherever none depends on another (a layer's nodes seeded from the
previous path point's, the fill of empty grid values one neighbour deep at a time, the random
seeds of a layer, a refinement round): ``newton`` takes a batch of seeds.
"""

from __future__ import annotations

import numpy as np

from .graph import TWO_PI, JointSpace

__all__ = ["parameter_grid", "BranchLayer", "continuation_layers", "DEDUPE"]

DEDUPE = 1e-6  #: branches closer than this (rad, max norm) are one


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
        #: per node, the node of the previous path point it was continued from (or None)
        self.origins: list[list[np.ndarray | None]] = [[] for _ in self.values]

    def add(self, g: int, q: np.ndarray, joints: JointSpace, cap: int, origin=None) -> bool:
        slot = self.slots[g]
        if len(slot) >= cap:
            return False
        if slot and np.abs(joints.difference(q, np.asarray(slot))).max(axis=1).min() < DEDUPE:
            return False  # within DEDUPE (max norm) of a node already there
        slot.append(q)
        self.origins[g].append(origin)
        return True

    def insert(self, g: int, value: float) -> None:
        self.values.insert(g, value)
        self.slots.insert(g, [])
        self.origins.insert(g, [])


def neighbour_gaps(slots: list[list[np.ndarray]], joints: JointSpace):
    """For each pair of neighbouring grid values (g, g + 1): ``(forward, backward, filled)``.
    forward[g, i] (G-1, C; C the most nodes a value has): the distance (rad, max norm, circular
    joints wrapped) from node i of value g to the nearest node of value g + 1; backward[g, i]:
    from node i of g + 1 to the nearest of g; NaN where there is no node i, inf where the
    other value has no node. filled[g]: both values have nodes."""
    G, C = len(slots), max((len(slot) for slot in slots), default=0)
    nodes = np.full((G, max(C, 1), len(joints.q0)), np.nan)
    for g, slot in enumerate(slots):
        if slot:
            nodes[g, : len(slot)] = slot
    d = joints.difference(nodes[:-1, :, None, :], nodes[1:, None, :, :])  # (G-1, nodes of g, of g+1, nv)
    d = np.abs(d).max(axis=3)  # NaN where either node is missing
    missing = np.isnan(d)
    forward = np.where(missing, np.inf, d).min(axis=2)
    backward = np.where(missing, np.inf, d).min(axis=1)
    exists = ~np.isnan(nodes[:, :, 0])
    forward[~exists[:-1]] = np.nan
    backward[~exists[1:]] = np.nan
    return forward, backward, exists[:-1].any(axis=1) & exists[1:].any(axis=1)


def _largest(gaps: np.ndarray) -> np.ndarray:
    """Per row, the largest gap of an existing node (-inf for none)."""
    return np.where(np.isnan(gaps), -np.inf, gaps).max(axis=1)


def continuation_layers(  # noqa: C901, PLR0915  its nested steps (explore, sweep, refine, fill, branch out) share newton, the joint space and one seeded rng; the loop over the path points is short
    newton,
    joints: JointSpace,
    j: int,
    values: np.ndarray,
    points: int,
    *,
    seeds: int,
    reseeds: int,
    max_branches: int,
    track_margin: float,
    spacing: float,
    rounds: int = 3,
    rng_seed: int = 0,
    starts=(),
) -> list[BranchLayer]:
    """The self-motion at path points k = 0..points-1 by continuation (see :mod:`redundancy.schemes.dp.oracle`):
    ``newton(seeds, k, j, values)`` returns, per row of ``seeds`` (B, nv), the configuration
    with q[j] = values[b] on path point k nearest to seeds[b] (a NaN row where there is none);
    ``values`` is the initial grid of q[j]. Path point 0 is explored from q0, then from
    ``starts`` (configurations on it: a free start's), then from ``seeds`` random ones."""
    N = points - 1
    finest = (values[1] - values[0]) / 2**rounds if len(values) > 1 else np.inf
    cap = 4 * len(values)

    def solve_many(starts, k, values):
        """Per start, the normalised node at its grid value, or None (no convergence, or
        beyond ``track_margin``): one batch for ``newton``."""
        qs = joints.normalise(newton(np.asarray(starts), k, j, np.asarray(values, dtype=float)))
        kept = np.isfinite(qs).all(axis=1) & joints.inside(qs, track_margin)
        return [q if keep else None for q, keep in zip(qs, kept)]

    def seeded(layer, k, jobs, origins=None):
        """Solve every (grid index, start) of ``jobs`` in one batch; add the nodes in order."""
        if jobs:
            found = solve_many([start for _, start in jobs], k, [layer.values[g] for g, _ in jobs])
            for n, ((g, _), q) in enumerate(zip(jobs, found)):
                if q is not None:
                    layer.add(g, q, joints, max_branches, None if origins is None else origins[n])

    def predict(q, origin):
        """The seed one path point on: q continued by its last step (where it has one)."""
        return q if origin is None else q + joints.difference(origin, q)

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

    def explore(layer, k, count, jobs=()):
        """``count`` random seeds (after the (grid index, start) ``jobs``), each new branch swept
        both ways. The seeds' own solves are one batch: none depends on the sweeps before it."""
        jobs = list(jobs)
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
            forward, backward, filled = neighbour_gaps(slots, joints)
            # both values filled, and some node of one with no node of the other within spacing
            gap = np.fmax(_largest(forward), _largest(backward))
            far = [int(g) for g in np.flatnonzero(filled & (gap > spacing)) if v[g + 1] - v[g] > 1.5 * finest]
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

    def branch_out(layer, k):
        """Extend each branch end by one value: a node with no node of the neighbouring value
        within ``2 spacing`` (the refinement leaves a branch's neighbouring nodes closer) is
        seeded there, both sides in one batch; a node new there (its branch's domain grew
        into a value another branch holds, which ``fill`` leaves alone) is swept on."""
        slots = layer.slots
        forward, backward, filled = neighbour_gaps(slots, joints)
        ends_forward = np.argwhere(filled[:, None] & (forward > 2 * spacing))
        ends_backward = np.argwhere(filled[:, None] & (backward > 2 * spacing))
        jobs = [(g + 1, slots[g][i], 1) for g, i in ends_forward] + [(g, slots[g + 1][i], -1) for g, i in ends_backward]
        if not jobs:
            return
        found = solve_many([q for _, q, _ in jobs], k, [layer.values[g] for g, _, _ in jobs])
        for (g, _, d), q in zip(jobs, found):
            if q is not None and layer.add(g, q, joints, max_branches):
                sweep(layer, k, g, q, d)

    layer = BranchLayer(values)
    explore(layer, 0, seeds, [(int(np.argmin(np.abs(values - q[j]))), q) for q in (joints.q0, *starts)])
    refine(layer, 0)
    layers = [layer]
    for k in range(1, N + 1):
        prev = layers[-1]
        layer = BranchLayer(prev.values)
        # the same parameter value one path point on, every node in one batch
        nodes = [(g, q, o) for g, slot in enumerate(prev.slots) for q, o in zip(slot, prev.origins[g])]
        seeded(layer, k, [(g, predict(q, o)) for g, q, o in nodes], [q for _, q, _ in nodes])
        fill(layer, k)
        branch_out(layer, k)  # branches whose domain grew into a value another branch holds
        explore(layer, k, reseeds)  # branches that enter the limits mid-path
        refine(layer, k)
        layers.append(layer)
    return layers
