"""The ``redundancy`` command, thin over the library (:mod:`redundancy.cli.main`)."""

from .main import main

__all__ = ["main"]
