"""The thesis' global scheme (:class:`GlobalCostate`): a null-space motion driven by a costate
found by shooting, its weights raised along a continuation, from several starts raced."""

from .scheme import GlobalCostate

__all__ = ["GlobalCostate"]
