"""State cost models of the global scheme: the costate rate they give, and its q-derivative.

With the thesis' sign convention (maximum principle, eq. 20-21) a state cost l(x_k) gives the
costate rate ``lambda' = dl/dx_k`` and the control ``u = R1^-1 J_k^T lambda`` (eq. 25); with
``lambda(t1) = 0``, ``lambda(t) = -int_t^t1 dl/dx_k``: the null-space push accumulates what the
cost will want later. Per pair j, with n_j the unit vector from the obstacle to the robot and
d_j the clearance:

``quadratic`` ``l_j = 1/2 (R^2 - (x_kj - c_j)^T Q1 (x_kj - c_j))`` (eq. 19);
             ``lambda_j' = -Q1 (x_kj - c_j)`` (eq. 26). It rewards distance without bound, so far
             links keep pushing.
``bounded``  ``l_j = q/(3 d_i) (d_i - d_j)_+^3`` with an influence distance d_i (model units; a
             self pair's SELF_INFLUENCE_FRACTION of a link-obstacle pair's);
             ``lambda_j' = -Q1 (d_i - d_j)_+^2 / d_i n_j``: zero beyond d_i, C^1 at d_i, and of
             magnitude q d_i at contact (q the entries of Q1).

``value`` is l summed over the pairs (the quadratic one without the thesis' constant R^2, which
changes no extremal) and ``gradient`` its exact d/dq (sliding witness points included): the
direct scheme's cost (redundancy.solver.adjoint). For ``bounded`` l exists only with equal
entries of Q1 (else the rate is no gradient); ``value`` then raises ValueError.

A terminal cost ``h = w l(x_k(t1))`` (eq. A.3-20 with ``w`` in seconds) changes the boundary
condition to ``lambda(t1) = -dh/dx_k = -w lambda'(t1)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

__all__ = ["CostModel", "QuadraticCost", "BoundedCost", "make_cost", "pair_influence", "SELF_INFLUENCE_FRACTION"]


class CostModel:
    """A state cost: ``rate`` is lambda' per pair (P x p); ``rate_derivative`` its d/dq."""

    name: ClassVar[str]

    def rate(self, snapshot, rows: np.ndarray, Q: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def rate_derivative(self, snapshot, derivatives, rows: np.ndarray, Q: np.ndarray) -> np.ndarray:
        """d lambda'/dq per pair, (P, p, nv)."""
        raise NotImplementedError

    def value(self, snapshot, rows: np.ndarray, Q: np.ndarray) -> float:
        """l, summed over the pairs."""
        raise NotImplementedError

    def gradient(self, snapshot, derivatives, rows: np.ndarray, Q: np.ndarray) -> np.ndarray:
        """dl/dq, (nv,), from the pair derivatives (redundancy.kinematics.derivatives)."""
        raise NotImplementedError


@dataclass(frozen=True)
class QuadraticCost(CostModel):
    """The thesis' cost, eq. (19)."""

    name: ClassVar[str] = "quadratic"

    def rate(self, snapshot, rows, Q):
        return -Q * (snapshot.witness[:, rows] - snapshot.center[:, rows])

    def rate_derivative(self, snapshot, derivatives, rows, Q):
        return -Q[None, :, None] * derivatives.witness[:, rows, :]

    def value(self, snapshot, rows, Q):
        r = snapshot.witness[:, rows] - snapshot.center[:, rows]
        return float(-0.5 * np.sum(Q * r * r))

    def gradient(self, snapshot, derivatives, rows, Q):
        return np.einsum("pr,prn->n", self.rate(snapshot, rows, Q), derivatives.witness[:, rows, :])


@dataclass(frozen=True, eq=False)
class BoundedCost(CostModel):
    influence_distance: float | np.ndarray  #: d_i, model units: one, or one per pair (P,)
    name: ClassVar[str] = "bounded"

    def _magnitude(self, clearance):
        di = self.influence_distance
        inside = np.maximum(di - clearance, 0.0)
        return inside**2 / di, -2.0 * inside / di  # phi(d), phi'(d)

    def rate(self, snapshot, rows, Q):
        phi, _ = self._magnitude(snapshot.clearance)
        away = -snapshot.normal
        return -Q * phi[:, None] * away[:, rows]

    def rate_derivative(self, snapshot, derivatives, rows, Q):
        phi, dphi = self._magnitude(snapshot.clearance)
        away = -snapshot.normal[:, rows]  # (P, p)
        d_away = derivatives.away[:, rows, :]  # (P, p, n)
        d_phi = dphi[:, None] * derivatives.clearance  # (P, n)
        return -Q[None, :, None] * (away[:, :, None] * d_phi[:, None, :] + phi[:, None, None] * d_away)

    @staticmethod
    def _weight(Q) -> float:
        if np.ptp(Q) > 1e-12 * np.max(np.abs(Q)):
            raise ValueError("the bounded cost has a value only with equal entries of Q")
        return float(Q[0])

    def value(self, snapshot, rows, Q):
        inside = np.maximum(self.influence_distance - snapshot.clearance, 0.0)
        return self._weight(Q) * float(np.sum(inside**3 / (3.0 * self.influence_distance)))

    def gradient(self, snapshot, derivatives, rows, Q):
        phi, _ = self._magnitude(snapshot.clearance)
        return -self._weight(Q) * (phi @ derivatives.clearance)


def make_cost(name: str, *, influence_distance: float | np.ndarray | None = None) -> CostModel:
    """The cost ``name``; ``influence_distance``: the bounded cost's d_i, one or one per pair."""
    if name == "quadratic":
        return QuadraticCost()
    if name == "bounded":
        if influence_distance is None or not np.all(np.asarray(influence_distance) > 0):
            raise ValueError("the bounded cost needs influence_distance > 0")
        d = np.asarray(influence_distance, dtype=float)
        return BoundedCost(float(d) if d.ndim == 0 else d)
    raise ValueError(f"unknown cost {name!r}")


#: a self pair's influence distance, x the link-obstacle pairs': two links of the robot are
#: pushed apart only where they come really near (they are held above 0, not to a target)
SELF_INFLUENCE_FRACTION = 0.25


def pair_influence(proximity, influence_distance: float) -> float | np.ndarray:
    """d_i per pair of ``proximity``: ``influence_distance`` for a link-obstacle pair,
    SELF_INFLUENCE_FRACTION of it for a self pair (a scalar where there are none)."""
    if not proximity.self_mask.any():
        return influence_distance
    return np.where(proximity.self_mask, SELF_INFLUENCE_FRACTION * influence_distance, influence_distance)
