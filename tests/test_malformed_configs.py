"""Property: every malformed config gives one line naming the field or file, exit code 2, no
traceback and no output folder. Hypothesis mutates the built-in configs (deletes keys, adds
unknown ones, puts wrong types, sizes and values in, cuts and garbles the YAML text) and keeps
the 500 mutants that the loader rejects."""

from __future__ import annotations

import contextlib
import copy
import io
import tempfile
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, assume, given, settings, strategies as st

from redundancy.cli import main
from redundancy.errors import ConfigError
from redundancy.io.build import load

from helpers import CONFIGS, read_config

pytestmark = pytest.mark.slow

BASES = [read_config(p.stem) for p in sorted(CONFIGS.glob("*.yaml"))]

WRONG_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.builds(list),
    st.builds(dict),
    st.lists(st.integers(-3, 3), max_size=5),
    st.just(-1.0),
    st.just(0.0),
    st.just("link9"),
    st.builds(lambda: [1.0, 2.0]),
    st.builds(lambda: {"x": 1}),
)  # fresh containers per draw: a shared one mutated later would make the strategy flaky


def paths_in(node, prefix=()):
    """Every key path (tuple of keys and indices) in a nested config."""
    out = []
    if isinstance(node, dict):
        for k, v in node.items():
            out.append(prefix + (k,))
            out.extend(paths_in(v, prefix + (k,)))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out.append(prefix + (i,))
            out.extend(paths_in(v, prefix + (i,)))
    return out


def parent_of(data, path):
    node = data
    for key in path[:-1]:
        node = node[key]
    return node


@st.composite
def mutated_text(draw):
    data = copy.deepcopy(draw(st.sampled_from(BASES)))
    for _ in range(draw(st.integers(1, 3))):
        paths = paths_in(data)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = parent_of(data, path)
        kind = draw(st.sampled_from(["delete", "replace", "unknown", "grow", "shrink", "rename"]))
        key = path[-1]
        if kind == "delete":
            del parent[key]
        elif kind == "replace":
            parent[key] = draw(WRONG_VALUES)
        elif kind == "unknown" and isinstance(parent, dict):
            parent[draw(st.text("abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=10))] = draw(WRONG_VALUES)
        elif kind == "grow" and isinstance(parent[key], list):
            parent[key] = parent[key] + [draw(WRONG_VALUES)]
        elif kind == "shrink" and isinstance(parent[key], list) and parent[key]:
            parent[key] = parent[key][:-1]
        elif kind == "rename" and isinstance(parent[key], str):
            parent[key] = draw(st.text(min_size=0, max_size=8))
    text = yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
    if draw(st.integers(0, 9)) == 0:  # damage the text itself
        cut = draw(st.integers(0, len(text)))
        text = text[:cut] + draw(st.sampled_from(["", ":", "[", "{a: ", "\t", "- -", "\x00", "]]"])) + text[cut:]
    return text


@settings(max_examples=500, deadline=None, suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(text=mutated_text())
def test_malformed_config_is_one_line_naming_the_field_exit_2(text):
    with tempfile.TemporaryDirectory() as folder:
        config = Path(folder) / "scene.yaml"
        config.write_bytes(text.encode("utf-8", "surrogatepass"))
        try:
            load(config)
            rejected = None
        except ConfigError as error:
            rejected = error
        assume(rejected is not None)  # a mutant that is still valid is not a malformed config
        message = str(rejected)
        assert "\n" not in message and message.startswith(str(config)), message
        assert rejected.field or "YAML" in message or "mapping" in message or "read" in message, message
        out = Path(folder) / "out"
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(["run", str(config), "--out", str(out), "--quiet"])
        assert code == 2
        lines = err.getvalue().strip().splitlines()
        assert len(lines) == 1 and lines[0] == f"error: {message}", err.getvalue()
        assert "Traceback" not in err.getvalue()
        assert not out.exists()
