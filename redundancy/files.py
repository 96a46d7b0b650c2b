"""Writing one file whole or not at all, and the names of the staging copies.

A file is written first to a temporary file beside it, then renamed into place: a reader, or a
run killed midway, sees the previous file (or none) or the new one, never a truncated one. The
staging copies of a file or folder called ``name`` are named ``.<name>.partial-<random>``, and a
folder on its way out (redundancy.io.output.staged_directory) ``.<name>.old-<random>``, so whatever
a killed writer leaves behind is found by :func:`leftover_staging`.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["leftover_staging", "replaced_prefix", "staging_prefix", "umask", "write_file"]


def staging_prefix(name: str) -> str:
    """The start of the name of a staging copy of the file or folder ``name``."""
    return f".{name}.partial-"


def replaced_prefix(name: str) -> str:
    """The start of the name of the folder that holds the previous ``name`` while the new one is
    renamed into place."""
    return f".{name}.old-"


def leftover_staging(folder: Path | str, name: str) -> list[Path]:
    """The staging copies of ``name`` in ``folder`` and a previous ``name`` on its way out (left by
    a writer that was killed), sorted."""
    folder = Path(folder)
    return sorted([*folder.glob(staging_prefix(name) + "*"), *folder.glob(replaced_prefix(name) + "*")])


def umask() -> int:
    """The process's file-creation mask (read by setting it and setting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_file(path: Path | str, data: bytes | str) -> Path:
    """Write ``data`` (str as UTF-8) to ``path`` whole or not at all: a temporary file beside it,
    renamed into place; makes the parent folder. Returns ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = data.encode("utf-8") if isinstance(data, str) else data
    handle, temp = tempfile.mkstemp(prefix=staging_prefix(path.name), dir=path.parent)
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(payload)
        os.chmod(temp, 0o666 & ~umask())  # mkstemp makes it private; results are not
        os.replace(temp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temp)
        raise
    return path
