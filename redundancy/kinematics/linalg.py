"""Pseudo-inverse and null-space projector of a task Jacobian, with a documented damping rule.

Robot-free: plain numpy on an m x n matrix J (m task rows, n joints, m <= n).

With the singular values s_1 >= ... >= s_m of J (from the eigen-decomposition of J J^T):

* away from singularities (s_m >= threshold) the pseudo-inverse is the Moore-Penrose one,
  ``J+ = J^T (J J^T)^-1`` (thesis eq. 53);
* near them (s_m < threshold) it is damped least squares with a damping that grows as s_m falls
  (Nakamura and Hanafusa 1986): ``J+ = J^T (J J^T + mu^2 I)^-1``,
  ``mu^2 = (1 - (s_m / threshold)^2) * max_damping^2``;
* the null-space projector ``N = I - J^T U_r S_r^-2 U_r^T J`` (= I - J+ J without damping) is
  truncated to the singular directions with s > rank_tolerance, so it stays a projector.

The smallest singular value is returned so that callers can report it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..compat import eigh as _eigh
from ..tolerances import TOLERANCES

__all__ = ["PseudoInverse", "pseudo_inverse"]


@dataclass(frozen=True, slots=True)
class PseudoInverse:
    """J+ (n x m), the null-space projector N (n x n), s_min of J and the damping mu^2 used."""

    pinv: np.ndarray
    null_projector: np.ndarray
    min_singular_value: float
    damping: float


def pseudo_inverse(
    jacobian: np.ndarray,
    *,
    singular_threshold: float,
    max_damping: float,
    rank_tolerance: float = TOLERANCES.rank,
) -> PseudoInverse:
    """Pseudo-inverse of ``jacobian`` by the rule in the module docstring.

    ``singular_threshold`` and ``max_damping`` are in the units of the Jacobian's singular values
    (e.g. metres per radian); ``rank_tolerance`` is relative to the largest singular value.
    """
    J = np.asarray(jacobian, dtype=float)
    gram = J @ J.T
    eigenvalues, U = _eigh(gram)  # ascending: s_m^2 first
    sq = np.maximum(eigenvalues, 0.0)
    smallest = float(sq[0])
    s_min = math.sqrt(smallest)
    if s_min >= singular_threshold:
        mu2 = 0.0
    else:
        mu2 = (1.0 - (s_min / singular_threshold) ** 2) * max_damping**2
    JT_U = J.T @ U
    if smallest > (rank_tolerance**2) * max(float(sq[-1]), _TINY):  # full rank: nothing truncated
        inv_sq = 1.0 / sq
    else:
        keep = sq > (rank_tolerance**2) * max(sq[-1], _TINY)
        inv_sq = np.zeros_like(sq)
        inv_sq[keep] = 1.0 / sq[keep]
    scaled = JT_U * inv_sq  # J^T U_r S_r^-2
    pinv = (JT_U / (sq + mu2)) @ U.T if mu2 > 0.0 else scaled @ U.T
    null_projector = _identity(J.shape[1]) - scaled @ JT_U.T
    return PseudoInverse(pinv, null_projector, s_min, float(mu2))


_TINY = np.finfo(float).tiny
_IDENTITIES: dict[int, np.ndarray] = {}


def _identity(n: int) -> np.ndarray:
    """The n x n identity, made once (read-only: callers get new arrays from it)."""
    eye = _IDENTITIES.get(n)
    if eye is None:
        eye = _IDENTITIES[n] = np.eye(n)
        eye.setflags(write=False)
    return eye
