"""The layout keeps its layers: no import cycle (module- or function-level), each layer imports
only from the layers below it, no library module imports the CLI, no module over 400 lines."""

from __future__ import annotations

import ast
from pathlib import Path

import redundancy

PACKAGE = Path(redundancy.__file__).resolve().parent

#: lower first; a module may import its own layer and the layers below
LAYERS = [
    {"errors", "tolerances", "settings", "compat"},
    {"kinematics"},
    {"model"},
    {"solver", "retime"},  # retime: a solved joint path's timing under speed and acceleration limits
    {"schemes"},  # dp_oracle beside the schemes it labels
    {"io"},
    {"viz", "reproduction", "bench", "problems", "horizon"},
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
                stem = node.module[len("redundancy."):]
            else:
                continue
            if stem is not None:
                targets = [f"{stem}.{a.name}" if stem else a.name for a in node.names] + [stem]
        elif isinstance(node, ast.Import):
            targets = [a.name[len("redundancy."):] if a.name != "redundancy" else "__init__"
                       for a in node.names if a.name == "redundancy" or a.name.startswith("redundancy.")]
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
                return stack[stack.index(nxt):] + [node, nxt] if nxt in stack else [node, nxt]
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
    bad = [f"{a} -> {b}" for a, targets in graph().items() for b in targets
           if b != "__init__" and layer(b) > layer(a)]
    assert not bad, bad


def test_no_library_module_imports_the_cli():
    bad = [a for a, targets in graph().items() if not a.startswith(("cli", "__main__")) and
           any(t.startswith("cli") for t in targets)]
    assert not bad


def test_no_module_over_400_lines():
    long = {name: n for name, path in modules().items() if (n := len(path.read_text().splitlines())) > 400}
    assert not long, long


def test_the_checker_sees_function_level_imports_and_cycles(tmp_path):
    """The checks above can fail: a function-level import is found, and a made-up cycle is one."""
    path = tmp_path / "mod.py"
    path.write_text("def f():\n    from ..cli import main\n    from .. import schemes\n")
    assert imports("viz.mod", path, {"cli", "cli.main", "schemes", "viz.mod"}) == {"cli", "cli.main", "schemes"}
    assert layer("viz.mod") < layer("cli.main")
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) == []
