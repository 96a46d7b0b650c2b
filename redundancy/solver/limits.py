"""Joint position, speed and acceleration limits kept by a saturation in the null space of J_e.

After a scheme's step of h seconds proposes q+ = q + dq, every joint must end in its box

    lo = max(min(lower + margin, q), q - s),   hi = min(max(upper - margin, q), q + s),
    s = (1 - SPEED_MARGIN) v h

(v the speed bound: the joint's velocity limit, or the step bound at the path's timing,
redundancy.model.limits; a joint already outside the band, a start within the margin, may stay
but not go further out). With an acceleration limit a, a joint also moves towards a limit at
most at the braking speed ``sqrt(2 a d)`` (d its distance to the band), so that it arrives at
rest, not at full speed; and given the previous step's displacement dq-, within
``q + dq- +- a h^2`` where that meets the box (each bound at 1 - SPEED_MARGIN of its limit). The
joints A that would leave their box are brought back to it by the smallest null-space motion
(SNS, saturation in the null space: Flacco, De Luca and Khatib, ICRA 2012)

    dq <- dq - N[:, A] N[A, A]^+ p_A,    p_A = q+_A - bound_A

so the end-effector task is not disturbed. The correction moves other joints too: any that it
pushes out of its box joins A, held at the bound it crossed, and the correction is made again
from the proposed dq, until no joint leaves its box (at most n passes). If a limited joint has
no null-space freedom (N[A, A] ~ 0) the path itself needs it beyond its bound: the violation
stays and the verdict reports it (redundancy.solver.checks), never hidden. The acceleration
bound gives way first: where the joints cannot all be held within it, the step keeps the box of
position and speed alone, and then that box at 1 - SPEED_MARGIN / 10 of the limits.

Why a saturation for the global scheme: its rollout with the saturation is the map the shooting
solves, and the saturation has an exact Jacobian for a fixed active set (below), so the
residual lambda(t1) and Newton's Jacobian stay exact; a penalty on joint speed would change the
control law of eq. (25) and only discourage, not bound, the speed. With K = N[:, A] N[A, A]^-1,
E_A the rows A and S = diag(d bound_a / dq_a) (0 for a position limit, 1 for a speed bound
q_a +- s, 1 - a h / v for the braking one), the corrected q+ has the Jacobian
``(I - K E_A) dq+/dq + K S E_A - (dN[:, A] - K dN[A, A]) N[A, A]^-1 p_A`` with respect to q
and ``(I - K E_A) dq+/dlambda`` with respect to lambda; the bound from the previous step dq-
makes a step depend on the one before, ``K D E_A`` with respect to dq- (D = 1 on those bounds),
which the rollout carries in its sensitivities (redundancy.solver.rollout).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["JointLimitGuard", "limit_violation", "SPEED_MARGIN"]

#: fraction of a speed or acceleration bound kept free: the projection onto the path point
#: (exact integrator) adds a row-space step after the saturated ones, up to a few percent of
#: them where a local scheme's null-space push is strong
SPEED_MARGIN = 0.05


@dataclass(frozen=True, eq=False)
class JointLimitGuard:
    lower: np.ndarray  #: rad
    upper: np.ndarray  #: rad
    margin: float  #: rad kept from each position limit
    speed: np.ndarray | None = None  #: rad/s per joint (inf: none); None: no speed bound
    #: rad/s^2 per joint (inf: none); None: none. The braking speed near a position limit, and
    #: the bound from the previous step where a step is given it (see the module docstring)
    acceleration: np.ndarray | None = None

    @classmethod
    def for_limits(cls, limits, dt: float) -> JointLimitGuard | None:
        """The guard of a problem's MotionLimits (redundancy.model.limits) on a path of ``dt``
        seconds per segment; None when the limits are off."""
        if not limits.enforced:
            return None
        speed, acceleration = limits.step_speed(dt), limits.acceleration
        return cls(
            limits.lower.copy(),
            limits.upper.copy(),
            limits.margin,
            speed if np.isfinite(speed).any() else None,
            acceleration.copy() if np.isfinite(acceleration).any() else None,
        )

    def __post_init__(self) -> None:
        object.__setattr__(self, "_band", (self.lower + self.margin, self.upper - self.margin))

    def box(
        self,
        q: np.ndarray,
        h: float,
        previous: np.ndarray | None,
        *,
        with_previous: bool = False,
        kept: float = 1.0 - SPEED_MARGIN,
    ):
        """(lo, hi, lo_slope, hi_slope): the box of q+ and d(bound)/dq of each joint's bound (0 for
        a position limit, 1 for a speed or acceleration bound, 1 - a h / v for a braking one),
        the speed and acceleration bounds at ``kept`` of their limits; ``with_previous``: also
        (lo_prev, hi_prev), d(bound)/d(previous step): 1 for the bound from it, else 0."""
        # a joint already outside the band (a start within the margin) may stay, not go further
        lo = np.minimum(self._band[0], q)
        hi = np.maximum(self._band[1], q)
        lo_slope, hi_slope = np.zeros(len(q)), np.zeros(len(q))
        if self.speed is not None:
            s = kept * self.speed * h
            lo, lo_slope = _tighter(lo, lo_slope, q - s, 1.0, below=True)
            hi, hi_slope = _tighter(hi, hi_slope, q + s, 1.0, below=False)
        lo_prev, hi_prev = np.zeros(len(q)), np.zeros(len(q))
        if self.acceleration is not None:
            # braking: towards a limit at most the speed v = sqrt(2 a d) that stops it there (d the
            # distance left), so that a joint reaches its limit at rest, not at full speed
            a = kept * self.acceleration
            v_hi = np.sqrt(2.0 * a * np.maximum(self._band[1] - q, 0.0))
            v_lo = np.sqrt(2.0 * a * np.maximum(q - self._band[0], 0.0))
            with np.errstate(divide="ignore", invalid="ignore"):
                lo, lo_slope = _tighter(lo, lo_slope, q - v_lo * h, 1.0 - a * h / v_lo, below=True)
                hi, hi_slope = _tighter(hi, hi_slope, q + v_hi * h, 1.0 - a * h / v_hi, below=False)
            if previous is not None:
                # the step may change by a h^2 from the previous one, where that box meets the others
                lo_a, hi_a = q + previous - a * h * h, q + previous + a * h * h
                fits = (lo_a <= hi) & (hi_a >= lo)
                lo_a, hi_a = np.where(fits, lo_a, -np.inf), np.where(fits, hi_a, np.inf)
                lo_prev, hi_prev = (lo_a > lo).astype(float), (hi_a < hi).astype(float)
                lo, lo_slope = _tighter(lo, lo_slope, lo_a, 1.0, below=True)
                hi, hi_slope = _tighter(hi, hi_slope, hi_a, 1.0, below=False)
        if with_previous:
            return lo, hi, lo_slope, hi_slope, lo_prev, hi_prev
        return lo, hi, lo_slope, hi_slope

    def _active(self, q: np.ndarray, dq: np.ndarray, null_projector: np.ndarray, box):
        """(A, p_A, corrected dq, d(bound)/dq and d(bound)/d(previous) of A's bounds) in ``box``
        (:meth:`box` with_previous): see the module docstring."""
        nxt = q + dq
        low, high, low_slope, high_slope, low_prev, high_prev = box
        bound = np.full(len(q), np.nan)  # the bound each active joint is held at
        slope, by_previous = np.zeros(len(q)), np.zeros(len(q))
        corrected = dq
        for _ in range(len(q)):
            after = q + corrected
            below, above = after < low, after > high
            new = np.flatnonzero(np.isnan(bound) & (below | above))
            if new.size == 0:
                break
            bound[new] = np.where(below[new], low[new], high[new])
            slope[new] = np.where(below[new], low_slope[new], high_slope[new])
            by_previous[new] = np.where(below[new], low_prev[new], high_prev[new])
            active = np.flatnonzero(~np.isnan(bound))
            p = nxt[active] - bound[active]
            inner = np.linalg.pinv(null_projector[np.ix_(active, active)], rcond=1e-9)
            corrected = dq - null_projector[:, active] @ (inner @ p)
        active = np.flatnonzero(~np.isnan(bound))
        return active, nxt[active] - bound[active], corrected, slope[active], by_previous[active]

    def correct(
        self, q: np.ndarray, dq: np.ndarray, null_projector: np.ndarray, h: float, previous: np.ndarray | None = None
    ) -> np.ndarray:
        """dq of a step of ``h`` seconds corrected so that q + dq stays in its box (with
        ``previous``, the previous step's displacement: also within the acceleration bound of
        it), by the smallest null-space motion."""
        return self._resolve(q, dq, null_projector, h, previous)[0]

    def _resolve(self, q, dq, null_projector, h: float, previous):
        """(corrected dq, the active set of :meth:`_active` it was made with). The boxes in turn,
        until the null space holds every joint in one: with the acceleration bound from the
        previous step; without it (the task forces that acceleration); with the speed and
        acceleration bounds at 1 - SPEED_MARGIN / 10 of their limits (the task needs nearly all
        of them; a little is kept for the projection onto the path). Where no box holds, the last
        correction: the task forces the violation."""
        tries = [(previous, 1.0 - SPEED_MARGIN)] if previous is not None else []
        tries += [(None, 1.0 - SPEED_MARGIN), (None, 1.0 - SPEED_MARGIN / 10)]
        for before, kept in tries:
            box = self.box(q, h, before, with_previous=True, kept=kept)
            low, high = box[0], box[1]
            after = q + dq
            if not ((after < low).any() or (after > high).any()):  # inside: nothing to correct
                return dq, self._active(q, dq, null_projector, box)
            active = self._active(q, dq, null_projector, box)
            after = q + active[2]
            if not (np.any(after < low - 1e-12) or np.any(after > high + 1e-12)):
                return active[2], active
            # more joints at a bound than the null space can hold them with: the smallest
            # null-space change of the proposed step into the box, where one exists
            projected = self._projected(q, dq, null_projector, low, high)
            if projected is not None:
                return projected, active
        return active[2], active

    @staticmethod
    def _projected(q, dq, null_projector, low, high):
        """dq + x, argmin |x| with dq + x in the box and x in the null space of J_e (x = N y): a
        QP; None where the box admits none."""
        from .qp import solve_qp

        n = len(q)
        row_space = np.eye(n) - null_projector  # x in the null space: (I - N) x = 0
        x = solve_qp(np.eye(n), row_space, np.zeros(n), None, None, low - q - dq, high - q - dq)
        return None if x is None else dq + null_projector @ x

    def correction_jacobian(
        self,
        q,
        dq,
        null_projector,
        d_null_projector,
        dq_jacobian,
        dq_costate,
        h: float,
        previous: np.ndarray | None = None,
    ):
        """The Jacobians of q + corrected dq with respect to q, to lambda and to the previous
        step (None where no bound comes from it), from those of q + dq."""
        active, p_active, _, slope, by_previous = self._resolve(q, dq, null_projector, h, previous)[1]
        if active.size == 0:
            return dq_jacobian, dq_costate, None
        N, dN = null_projector, d_null_projector
        inner = np.linalg.pinv(N[np.ix_(active, active)], rcond=1e-9)
        K = N[:, active] @ inner
        G = np.eye(len(q))
        G[:, active] -= K
        m = inner @ p_active
        # d/dq_i of N[:, A] N[A, A]^-1 p_A at fixed p_A: (dN_i[:, A] - K dN_i[A, A]) m
        moving = np.einsum("ina,a->ni", dN[:, :, active], m) - K @ np.einsum(
            "iba,a->bi", dN[:, active][:, :, active], m
        )
        jacobian = G @ dq_jacobian - moving
        jacobian[:, active] += K * slope  # a bound that moves with q_a: p_A's d/dq_a loses its slope
        to_previous = None
        if by_previous.any():  # the bound q_a + dq-_a +- a h^2 moves with the previous step
            to_previous = np.zeros((len(q), len(q)))
            to_previous[:, active] = K * by_previous
        return jacobian, G @ dq_costate, to_previous


def _tighter(bound, slope, other, other_slope, *, below: bool):
    """The tighter of two bounds per joint (the larger of two lower ones, the smaller of two
    upper ones) and the slope of the one kept."""
    take = other > bound if below else other < bound
    return np.where(take, other, bound), np.where(take, other_slope, slope)


def limit_violation(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """The largest excursion (rad) of any joint beyond its limits over a trajectory q (T x n)."""
    return float(max(np.max(lower - q, initial=0.0), np.max(q - upper, initial=0.0), 0.0))
