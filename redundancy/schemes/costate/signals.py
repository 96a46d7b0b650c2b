"""The global scheme's control-flow signals: exceptions raised inside a solve to end an attempt,
a phase or a continuation round early, and caught within redundancy.schemes.costate. They never
reach a user; the user-facing hierarchy is redundancy.errors."""

from __future__ import annotations

__all__ = ["Skipped", "SameExtremal", "NoMotionStart", "PairsJoin", "Outrun", "OverBudget"]


class Skipped(Exception):
    """An attempt that ends before its continuation (why in the message), with the rollouts it ran."""

    def __init__(self, message: str, rollouts: int = 0, jacobian_rollouts: int = 0) -> None:
        super().__init__(message)
        self.rollouts, self.jacobian_rollouts = rollouts, jacobian_rollouts


class SameExtremal(Skipped):
    """An attempt's first solution is an earlier attempt's: the same continuation would follow."""

    def __init__(self, rollouts: int, jacobian_rollouts: int) -> None:
        super().__init__("the first solution is an earlier attempt's", rollouts, jacobian_rollouts)


class NoMotionStart(Skipped):
    """A motion (a local scheme's, dp's or a descent's) gives no start (why in the message), with
    the rollouts of the motions, the fits and any descent."""


class PairsJoin(Exception):
    """Raised by the active set's watch (GlobalCostate's ``watch``) at a converged shooting whose
    motion brings pairs outside the set within the influence distance: where the continuation
    resumes (redundancy.schemes.costate.active_set)."""

    def __init__(self, report, scale: float, near) -> None:
        super().__init__("pairs came within the influence distance")
        self.report, self.scale, self.near = report, scale, near


class Outrun(Exception):
    """An attempt's effort passed that of an attempt that met the target: it cannot win."""


class OverBudget(Outrun):
    """An attempt's effort passed its budget (or its phase's: Effort.phase)."""
