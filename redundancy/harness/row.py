"""One measured figure of ``redundancy bench``."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["Row"]


@dataclass
class Row:
    """One measured figure."""

    scene: str
    what: str
    value: float  #: in ``unit``
    unit: str  #: "us", "ms", ...
    ratio: float | None = None  #: value / the reference's value, measured in the same run
    ratio_to: str | None = None  #: what the ratio is relative to
    extra: dict = field(default_factory=dict)  #: counts (iterations, rollouts, evaluations)
