"""One exception hierarchy, and the exit codes the command line maps it to.

Every error a user can cause is a :class:`ConfigError`: its message is one line that names the
file, field, link, frame or joint at fault. A solve that does not converge is not an exception
in the library (its :meth:`~redundancy.solver.results.Result.status` says so); the command line
turns the status into its exit code.
"""

from __future__ import annotations

from enum import IntEnum

__all__ = [
    "ExitCode",
    "RedundancyError",
    "ConfigError",
    "ModelError",
    "SolveError",
    "NonFiniteRollout",
    "InfeasibleStep",
]


class ExitCode(IntEnum):
    """Exit codes of the ``redundancy`` command (documented in the README)."""

    OK = 0
    INTERNAL = 1  #: a bug in redundancy itself (reported with a traceback)
    BAD_INPUT = 2  #: a user mistake: config, URDF, names, sizes
    NOT_CONVERGED = 3  #: a shooting solve stopped without meeting its tolerance
    TARGET_NOT_MET = 4  #: a clearance target was not reached within the weight limit
    PATH_NOT_FOLLOWED = 5  #: a path point could not be reached, or the rollout went non-finite
    OUT_OF_TOLERANCE = 6  #: `reproduce`: a value differs from the thesis beyond tolerance
    COLLISION = 7  #: the motion touches an obstacle or the robot itself (a clearance <= 0)
    LIMITS_VIOLATED = 8  #: the motion leaves a joint's position, speed, acceleration or step limit


class RedundancyError(Exception):
    """Base of every error raised on purpose by redundancy."""

    exit_code: ExitCode = ExitCode.INTERNAL


class ConfigError(RedundancyError):
    """A user mistake in a config, a URDF or an argument.

    ``field`` is the dotted path of the offending key (``scheme.Q``, ``obstacles[0].radius``)
    and ``source`` the file it came from; ``str(error)`` joins them into one line.
    """

    exit_code = ExitCode.BAD_INPUT

    def __init__(self, message: str, *, field: str | None = None, source: str | None = None):
        self.message = " ".join(str(message).split())  # one line, whatever the cause printed
        self.field = field
        self.source = source
        super().__init__(self.message)

    def __str__(self) -> str:
        parts = [p for p in (self.source, self.field) if p]
        return ": ".join([*parts, self.message])

    def located(self, *, source: str | None = None, prefix: str | None = None) -> ConfigError:
        """The same error with the file it came from and/or a field prefix added."""
        field = self.field
        if prefix:
            field = f"{prefix}.{field}" if field else prefix
        return type(self)(self.message, field=field, source=self.source or source)


class ModelError(ConfigError):
    """A robot model that cannot be loaded or used: missing URDF, unknown frame, link or joint."""


class SolveError(RedundancyError):
    """A solve that cannot proceed; carries the exit code to use."""

    def __init__(self, message: str, *, exit_code: ExitCode = ExitCode.NOT_CONVERGED):
        super().__init__(" ".join(str(message).split()))
        self.exit_code = exit_code


class NonFiniteRollout(SolveError):
    """A rollout whose joint values became non-finite (a shooting treats it as an infinite
    residual and backs off; a solve left with no finite rollout exits 5)."""

    def __init__(self, message: str):
        super().__init__(message, exit_code=ExitCode.PATH_NOT_FOLLOWED)


class InfeasibleStep(SolveError):
    """A step whose constraints admit no joint displacement (qp-dampers' QP): the solve stops
    there and says which step, never relaxing a constraint (exit 5: the path cannot be followed)."""

    def __init__(self, message: str):
        super().__init__(message, exit_code=ExitCode.PATH_NOT_FOLLOWED)
