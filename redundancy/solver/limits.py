"""Joint position limits kept by a correction in the null space of J_e.

After a scheme's step proposes q+ = q + dq, the joints A that would leave the band
[lower + margin, upper - margin] are brought back to it by the smallest null-space motion
(saturation in the null space, as Flacco, De Luca and Khatib 2012):

    dq <- dq - N[:, A] N[A, A]^+ p_A,    p_A = q+_A - bound_A

so the end-effector task is not disturbed. The correction moves other joints too: any that it
pushes out of the band joins A, held at the bound it crossed, and the correction is made again
from the proposed dq, until no joint leaves the band (at most n passes). If a limited joint has no null-space freedom
(N[A, A] ~ 0) the path itself needs it beyond its limit: the violation stays and is reported
(``joint_limit_violation`` in summary.json), never hidden. For the sensitivities, with
K = N[:, A] N[A, A]^-1 and the active set held fixed, the corrected q+ has the Jacobian
``(I - K E_A) dq+/dq - (dN[:, A] - K dN[A, A]) N[A, A]^-1 p_A`` (E_A selects rows A).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["JointLimitGuard", "limit_violation"]


@dataclass(frozen=True, eq=False)
class JointLimitGuard:
    lower: np.ndarray  #: rad
    upper: np.ndarray  #: rad
    margin: float  #: rad kept from each limit

    def _active(self, q: np.ndarray, dq: np.ndarray, null_projector: np.ndarray):
        """(A, p_A, corrected dq): the active set, the excursions of q + dq beyond the bounds
        A is held at, and the corrected step (see the module docstring)."""
        nxt = q + dq
        low, high = self.lower + self.margin, self.upper - self.margin
        bound = np.full(len(q), np.nan)  # the bound each active joint is held at
        corrected = dq
        for _ in range(len(q)):
            after = q + corrected
            new = np.flatnonzero(np.isnan(bound) & ((after < low) | (after > high)))
            if new.size == 0:
                break
            bound[new] = np.where(after[new] < low[new], low[new], high[new])
            active = np.flatnonzero(~np.isnan(bound))
            p = nxt[active] - bound[active]
            inner = np.linalg.pinv(null_projector[np.ix_(active, active)], rcond=1e-9)
            corrected = dq - null_projector[:, active] @ (inner @ p)
        active = np.flatnonzero(~np.isnan(bound))
        return active, nxt[active] - bound[active], corrected

    def correct(self, q: np.ndarray, dq: np.ndarray, null_projector: np.ndarray) -> np.ndarray:
        """dq corrected so that q + dq stays in the band, by the smallest null-space motion."""
        return self._active(q, dq, null_projector)[2]

    def correction_jacobian(self, q, dq, null_projector, d_null_projector, dq_jacobian, dq_costate):
        """The Jacobians (wrt q and wrt lambda) of q + corrected dq, from those of q + dq."""
        active, p_active, _ = self._active(q, dq, null_projector)
        if active.size == 0:
            return dq_jacobian, dq_costate
        N, dN = null_projector, d_null_projector
        inner = np.linalg.pinv(N[np.ix_(active, active)], rcond=1e-9)
        K = N[:, active] @ inner
        G = np.eye(len(q))
        G[:, active] -= K
        m = inner @ p_active
        # d/dq_i of N[:, A] N[A, A]^-1 p_A at fixed p_A: (dN_i[:, A] - K dN_i[A, A]) m
        moving = np.einsum("ina,a->ni", dN[:, :, active], m) \
            - K @ np.einsum("iba,a->bi", dN[:, active][:, :, active], m)
        return G @ dq_jacobian - moving, G @ dq_costate


def limit_violation(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """The largest excursion (rad) of any joint beyond its limits over a trajectory q (T x n)."""
    return float(max(np.max(lower - q, initial=0.0), np.max(q - upper, initial=0.0), 0.0))
