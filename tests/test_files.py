"""Writing a file whole or not at all (redundancy.files), through every writer that writes one:
a write cut midway leaves the previous file (or none) and no staging copy."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from redundancy.files import leftover_staging, staging_prefix, write_file
from redundancy.harness.scoreboard import scoreboard_figure
from redundancy.io.output import staged_directory, write_json
from redundancy.model.obstacle_files import _read_cache, _write_cache
from redundancy.model.srdf import read_disabled, write_srdf

from helpers import cut_writes

PAIRS = [("panda_link0", "panda_link5", "Never"), ("panda_hand", "panda_link7", "Adjacent")]
SETS = {
    "planar": {
        "least-norm": {"median_solve_time_s": 0.02, "success_rate": 0.5},
        "global-costate": {"median_solve_time_s": 1.5, "success_rate": 1.0},
    }
}
PIECES = [(np.eye(3, 3), np.array([[0, 1, 2]])), (np.ones((4, 3)), np.array([[0, 1, 2], [1, 2, 3]]))]

#: each writer of one file, and a check that what it wrote is whole
WRITERS = {
    "file": (lambda p: write_file(p, "line\n" * 200), lambda p: p.read_text() == "line\n" * 200),
    "json": (lambda p: write_json(p, {"a": list(range(50))}), lambda p: p.read_text().endswith("]\n}\n")),
    "srdf": (lambda p: write_srdf(p, "panda", PAIRS, comment="two pairs"), lambda p: read_disabled(p) == PAIRS),
    "scoreboard.png": (lambda p: scoreboard_figure(SETS, p), lambda p: Image.open(p).size[0] > 100),
}


@pytest.mark.parametrize("before", [None, b"previous\n"], ids=["none", "previous"])
@pytest.mark.parametrize("writer", list(WRITERS))
def test_a_write_cut_midway_leaves_the_previous_file_and_no_staging_copy(writer, before, tmp_path, monkeypatch):
    write, whole = WRITERS[writer]
    path = tmp_path / f"out.{writer}"
    write(path)
    assert whole(path)  # uncut, the writer writes the whole file
    if before is None:
        path.unlink()
    else:
        path.write_bytes(before)
    halves = cut_writes(monkeypatch)
    with pytest.raises(OSError, match="No space left"):
        write(path)
    monkeypatch.undo()
    assert len(halves) == 1 and len(halves[0]) > 10  # the write was cut midway, not before it began
    assert [p.name for p in tmp_path.iterdir()] == ([] if before is None else [path.name])
    if before is not None:
        assert path.read_bytes() == before


def test_a_decomposition_cache_cut_midway_is_no_cache(tmp_path, monkeypatch):
    """The cache is written whole or not at all, and a failed write is no error: the pieces are
    decomposed again next time."""
    cache = tmp_path / "l.obj.coacd.npz"
    _write_cache(cache, "key-1", PIECES)
    read = _read_cache(cache, "key-1")
    assert len(read) == 2 and all(
        np.array_equal(v, pv) and np.array_equal(f, pf) for (v, f), (pv, pf) in zip(read, PIECES)
    )
    cache.unlink()
    halves = cut_writes(monkeypatch)
    _write_cache(cache, "key-1", PIECES)
    monkeypatch.undo()
    assert len(halves) == 1 and list(tmp_path.iterdir()) == []


def test_a_folder_that_cannot_be_written_is_no_cache(tmp_path, monkeypatch):
    """A read-only folder (mkstemp refused, as for a user without write access): no cache, no error."""
    import redundancy.files as files

    def refused(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(files.tempfile, "mkstemp", refused)
    _write_cache(tmp_path / "l.obj.coacd.npz", "key-1", PIECES)
    with pytest.raises(PermissionError):  # the same refusal to any other writer is an error
        write_file(tmp_path / "x.txt", "x")
    monkeypatch.undo()
    assert list(tmp_path.iterdir()) == []


def test_leftover_staging_finds_the_staging_copies_of_files_and_folders(tmp_path, monkeypatch):
    """What a writer killed midway leaves is what leftover_staging finds: the staging folder of
    staged_directory and the temporary file of write_file; nothing of another name."""
    destination = tmp_path / "run"
    (tmp_path / ".runs.partial-x").mkdir()  # another name's
    with staged_directory(destination) as stage:
        assert leftover_staging(tmp_path, "run") == [stage]
        assert stage.name.startswith(staging_prefix("run"))
    assert leftover_staging(tmp_path, "run") == [] and destination.is_dir()

    import redundancy.files as files

    seen = []
    replace = files.os.replace
    monkeypatch.setattr(
        files.os, "replace", lambda a, b: (seen.extend(leftover_staging(tmp_path, "x.json")), replace(a, b))
    )
    write_file(tmp_path / "x.json", "{}\n")
    monkeypatch.undo()
    assert [p.parent for p in seen] == [tmp_path] and not seen[0].exists()
    assert leftover_staging(tmp_path, "x.json") == []


def test_leftover_staging_finds_a_previous_folder_on_its_way_out(tmp_path, monkeypatch):
    """A writer killed between staged_directory's two renames (the previous folder moved aside,
    the new one not yet in place) leaves the previous folder under the replaced prefix and the
    staging copy: leftover_staging finds both."""
    import redundancy.io.output as output

    destination = tmp_path / "run"
    destination.mkdir()
    renames = []

    def killed_at_the_second(source, target):
        renames.append(target)
        if len(renames) == 2:
            raise KeyboardInterrupt
        return real(source, target)

    real = output.os.rename
    monkeypatch.setattr(output.os, "rename", killed_at_the_second)
    with pytest.raises(KeyboardInterrupt), staged_directory(destination):
        pass
    monkeypatch.undo()
    left = leftover_staging(tmp_path, "run")
    assert not destination.exists() and len(left) == 2
    assert {p.name.split("-")[0] for p in left} == {".run.partial", ".run.old"}
