"""Writing results: whole or not at all.

Everything a command writes goes first into a staging folder beside the destination, which is
renamed into place only when complete; an interrupted run leaves the previous results (or
none), never a truncated CSV or JSON passed off as whole. One file alone is written the same way
by :func:`redundancy.files.write_file`.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import shutil
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np

from ..files import replaced_prefix, staging_prefix, umask, write_file

__all__ = ["staged_directory", "write_csv", "write_json"]


@contextlib.contextmanager
def staged_directory(destination: Path) -> Iterator[Path]:
    """Yield an empty staging folder; on success it replaces ``destination`` as a whole."""
    destination = Path(destination)
    destination.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=staging_prefix(destination.name), dir=destination.parent))
    try:
        yield stage
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    old = None
    if destination.exists():
        old = Path(tempfile.mkdtemp(prefix=replaced_prefix(destination.name), dir=destination.parent))
        os.rename(destination, old / destination.name)
    os.chmod(stage, 0o777 & ~umask())  # mkdtemp makes it private; results are not
    os.rename(stage, destination)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def write_csv(path: Path, columns: Mapping[str, np.ndarray]) -> None:
    """One row per index of the columns; floats with full precision."""
    names = list(columns)
    data = [np.asarray(columns[n]) for n in names]
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(names)
        for i in range(len(data[0]) if data else 0):
            writer.writerow([_cell(col[i]) for col in data])


def _cell(value) -> str:
    if isinstance(value, (np.integer, int)):
        return str(int(value))
    return repr(float(value))


def write_json(path: Path, payload: Mapping) -> Path:
    """JSON without NaN or infinity (a non-finite number is a bug, and raises), written whole or
    not at all (:func:`redundancy.files.write_file`)."""
    return write_file(path, json.dumps(payload, indent=2, allow_nan=False) + "\n")
