"""Joint position limits kept by a correction in the null space of J_e.

After a scheme's step proposes q+ = q + dq, the joints A that would leave the band
[lower + margin, upper - margin] are brought back to it by the smallest null-space motion
(saturation in the null space, as Flacco, De Luca and Khatib 2012):

    dq <- dq - N[:, A] N[A, A]^+ p_A,    p_A = q+_A - bound_A

so the end-effector task is not disturbed. If a limited joint has no null-space freedom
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

    def _active(self, q: np.ndarray, dq: np.ndarray):
        nxt = q + dq
        low, high = self.lower + self.margin, self.upper - self.margin
        p = np.minimum(nxt - low, 0.0) + np.maximum(nxt - high, 0.0)
        return np.flatnonzero(p), p

    def correct(self, q: np.ndarray, dq: np.ndarray, null_projector: np.ndarray) -> np.ndarray:
        """dq corrected so that q + dq stays in the band, by the smallest null-space motion."""
        active, p = self._active(q, dq)
        if active.size == 0:
            return dq
        N = null_projector
        inner = np.linalg.pinv(N[np.ix_(active, active)], rcond=1e-9)
        return dq - N[:, active] @ (inner @ p[active])

    def correction_jacobian(self, q, dq, null_projector, d_null_projector, dq_jacobian, dq_costate):
        """The Jacobians (wrt q and wrt lambda) of q + corrected dq, from those of q + dq."""
        active, p = self._active(q, dq)
        if active.size == 0:
            return dq_jacobian, dq_costate
        N, dN = null_projector, d_null_projector
        inner = np.linalg.pinv(N[np.ix_(active, active)], rcond=1e-9)
        K = N[:, active] @ inner
        G = np.eye(len(q))
        G[:, active] -= K
        m = inner @ p[active]
        # d/dq_i of N[:, A] N[A, A]^-1 p_A at fixed p_A: (dN_i[:, A] - K dN_i[A, A]) m
        moving = np.einsum("ina,a->ni", dN[:, :, active], m) \
            - K @ np.einsum("iba,a->bi", dN[:, active][:, :, active], m)
        return G @ dq_jacobian - moving, G @ dq_costate


def limit_violation(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """The largest excursion (rad) of any joint beyond its limits over a trajectory q (T x n)."""
    return float(max(np.max(lower - q, initial=0.0), np.max(q - upper, initial=0.0), 0.0))
