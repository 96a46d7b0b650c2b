"""The layout keeps its layers: no import cycle (module- or function-level), each layer imports
only from the layers below it, no library module imports the CLI. The code passes ruff's lint
(pyproject.toml's [tool.ruff]: each function's complexity, branches and statements bounded),
and every function over MAX_FUNCTION_LINES lines of code says why on its def line."""

from __future__ import annotations

import ast
import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

import redundancy

PACKAGE = Path(redundancy.__file__).resolve().parent
ROOT = Path(__file__).resolve().parent.parent
LINTED = ("redundancy", "tests", "benchmarks")  # the trees ruff checks, from the repository root
#: a function's code (its docstring aside) longer than this says why on its def line
MAX_FUNCTION_LINES = 60
#: that reason: ruff's size rules suppressed (C901, PLR0912, PLR0915) with the why, or ``# long: why``
REASON = re.compile(r"#\s*(?:noqa:[A-Z0-9,\s]*\b(?:C901|PLR0912|PLR0915)\b[A-Z0-9,\s]*|long:\s*)[^\W\d].{9,}")

#: lower first; a module may import its own layer and the layers below
LAYERS = [
    {"errors", "tolerances", "settings", "compat", "files"},  # files: one file written whole or not at all
    {"kinematics"},
    {"model"},
    {"solver", "retime"},  # retime: a solved joint path's timing under speed and acceleration limits
    {"schemes"},  # the dp oracle (schemes/dp/) beside the schemes it labels
    {"io"},
    {"viz", "reproduction", "harness", "horizon"},
    {"cli", "__init__", "__main__"},
]


def modules() -> dict[str, Path]:
    """Dotted module name (within the package) -> file, for every module of the installed package."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        if "_builtin" in path.parts:
            continue
        parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
        if parts[-1] == "__init__" and len(parts) > 1:
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The package's modules that ``name`` imports, at any depth of its code."""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        targets = []
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1] if node.level > 1 else package
                stem = ".".join([*base, *(node.module.split(".") if node.module else [])])
            elif node.module == "redundancy":
                targets = ["__init__"]
                stem = None
            elif node.module and node.module.startswith("redundancy."):
                stem = node.module[len("redundancy.") :]
            else:
                continue
            if stem is not None:
                targets = [f"{stem}.{a.name}" if stem else a.name for a in node.names] + [stem]
        elif isinstance(node, ast.Import):
            targets = [
                a.name[len("redundancy.") :] if a.name != "redundancy" else "__init__"
                for a in node.names
                if a.name == "redundancy" or a.name.startswith("redundancy.")
            ]
        for target in targets:
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


def graph() -> dict[str, set[str]]:
    mods = modules()
    return {name: imports(name, path, set(mods)) for name, path in mods.items()}


def layer(name: str) -> int:
    top = name.split(".")[0]
    return next(i for i, group in enumerate(LAYERS) if top in group)


def test_every_module_has_a_layer():
    assert all(isinstance(layer(name), int) for name in modules())


def find_cycle(g: dict[str, set[str]]) -> list[str]:
    """One cycle of the graph (its nodes in order, the first repeated at the end), or []."""
    state: dict[str, int] = {}

    def visit(node: str, stack: list[str]) -> list[str]:
        state[node] = 1
        for nxt in sorted(g.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt) :] + [node, nxt] if nxt in stack else [node, nxt]
            if nxt not in state and (found := visit(nxt, stack + [node])):
                return found
        state[node] = 2
        return []

    for node in sorted(g):
        if node not in state and (found := visit(node, [])):
            return found
    return []


def test_no_import_cycle():
    g = graph()
    assert not (cycle := find_cycle(g)), " -> ".join(cycle)
    # the package root imports its public names; nothing imports the package root back
    assert not [n for n, targets in g.items() if "__init__" in targets]


def test_each_layer_imports_only_from_below():
    bad = [f"{a} -> {b}" for a, targets in graph().items() for b in targets if b != "__init__" and layer(b) > layer(a)]
    assert not bad, bad


def test_no_library_module_imports_the_cli():
    bad = [
        a
        for a, targets in graph().items()
        if not a.startswith(("cli", "__main__")) and any(t.startswith("cli") for t in targets)
    ]
    assert not bad


def _ruff(*args: str) -> subprocess.CompletedProcess:
    if not all((ROOT / tree).is_dir() for tree in LINTED) or not (ROOT / "pyproject.toml").is_file():
        pytest.skip("not a source checkout")
    if importlib.util.find_spec("ruff") is None:
        pytest.skip("ruff is not installed (the test extra: pip install '.[test]')")
    return subprocess.run(
        [sys.executable, "-m", "ruff", *args, "--no-cache", *LINTED], cwd=ROOT, capture_output=True, text=True
    )


def test_ruff_passes():
    """``ruff check redundancy tests benchmarks``, configured by pyproject.toml, finds nothing."""
    run = _ruff("check")
    assert run.returncode == 0, run.stdout + run.stderr


def test_the_code_is_formatted():
    """``ruff format --check redundancy tests benchmarks``: the layout is the formatter's (ruff's
    version pinned in pyproject.toml's test extra, so the layout does not move under CI)."""
    run = _ruff("format", "--check")
    assert run.returncode == 0, run.stdout + run.stderr


def long_functions(source: str) -> list[tuple[int, str, int]]:
    """(def line, name, lines of code) of each function whose code after its docstring runs over
    MAX_FUNCTION_LINES lines and whose signature (its def line to the line before its body) gives
    no REASON. A line of code is one on which a statement begins, so a call the formatter lays out
    over several lines counts once: the measure does not change with the layout."""
    lines = source.splitlines()
    found = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        body = node.body
        code = body[1:] if len(body) > 1 and ast.get_docstring(node, clean=False) is not None else body
        length = len(
            {inner.lineno for statement in code for inner in ast.walk(statement) if isinstance(inner, ast.stmt)}
        )
        signature = lines[node.lineno - 1 : body[0].lineno - 1]
        if length > MAX_FUNCTION_LINES and not any(REASON.search(line) for line in signature):
            found.append((node.lineno, node.name, length))
    return found


def test_every_long_function_says_why():
    """No function of more than MAX_FUNCTION_LINES lines of code without its reason on its def line."""
    trees = [ROOT / tree for tree in LINTED if (ROOT / tree).is_dir()] or [PACKAGE]
    bad = [
        f"{path.relative_to(tree.parent)}:{line} {name} ({length} lines)"
        for tree in trees
        for path in sorted(tree.rglob("*.py"))
        for line, name, length in long_functions(path.read_text())
    ]
    assert not bad, bad


def test_the_checker_sees_function_level_imports_and_cycles(tmp_path):
    """The checks above can fail: a function-level import is found, and a made-up cycle is one."""
    path = tmp_path / "mod.py"
    path.write_text("def f():\n    from ..cli import main\n    from .. import schemes\n")
    assert imports("viz.mod", path, {"cli", "cli.main", "schemes", "viz.mod"}) == {"cli", "cli.main", "schemes"}
    assert layer("viz.mod") < layer("cli.main")
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) == []


def test_the_length_check_sees_a_long_function_and_its_reason():
    """61 lines of code after a docstring are too long without a reason on the def line; 60 are not."""
    body = '    """A docstring\n    over two lines."""\n' + "    x = 1\n" * MAX_FUNCTION_LINES
    assert long_functions("def f():\n" + body) == []
    assert long_functions("def f():\n" + body + "    return x\n") == [(1, "f", MAX_FUNCTION_LINES + 1)]
    for reason in (
        "# long: one loop whose state is shared",
        "# noqa: PLR0915  one loop whose state is shared",
        "# noqa: C901, PLR0912  one loop whose state is shared",
    ):
        assert long_functions(f"def f():  {reason}\n" + body + "    return x\n") == [], reason
    for none in ("# long:", "# noqa: PLR0915", "# noqa: E501  a line that is long", "# a comment long enough"):
        assert long_functions(f"def f():  {none}\n" + body + "    return x\n") != [], none
    # the formatter's layout: a reason on any line of the signature; a call over many lines is one line
    assert (
        long_functions("def f(\n    a,  # long: one loop whose state is shared\n):\n" + body + "    return x\n") == []
    )
    call = "    y = g(\n" + "        1,\n" * 5 + "    )\n"
    assert long_functions("def f():\n" + body[: -len("    x = 1\n")] + call) == []
