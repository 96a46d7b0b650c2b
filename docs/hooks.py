"""mkdocs hooks: the parts of the site generated from the code, at build time.

* A page's ``<!-- generated: NAME -->`` line is replaced by the Markdown of generator NAME
  (``GENERATORS``): the configuration reference (:mod:`redundancy.io.reference`, from the
  pydantic schema), the command-line reference and the exit codes
  (:mod:`redundancy.cli.reference`, from the argparse parser and ``ExitCode``), the schemes
  (``redundancy.schemes.SCHEMES``), the module map (the package's own docstrings, in the layers
  of ``tests/test_architecture.py``) and the thesis reproduction's cases and tolerances
  (:mod:`redundancy.reproduction`). An unknown NAME fails the build.
* ``benchmarks.md`` is the repository's ``BENCHMARKS.md`` itself, with the images it shows.
* The equations, ``\\( .. \\)`` and ``\\[ .. \\]`` in the pages, become MathML at build time
  (latex2mathml): the browser renders them, with no script and nothing fetched.

The package is imported from this repository (its root first on ``sys.path``), whatever is
installed.
"""

from __future__ import annotations

import ast
import html as htmllib
import posixpath
import re
import sys
import warnings
from pathlib import Path

from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # mkdocs restores sys.path after loading the hooks: import now
with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message="zmq.eventloop.ioloop", category=DeprecationWarning)  # meshcat's
    import redundancy  # noqa: E402
    import redundancy.cli.reference  # noqa: E402,F401  (what imports meshcat, in the same quiet)
    import redundancy.reproduction  # noqa: E402,F401

if Path(redundancy.__file__).resolve().parent != ROOT / "redundancy":
    raise PluginError(f"redundancy imported from {redundancy.__file__}, not from {ROOT}")

MATH = re.compile(r'<(span|div) class="arithmatex">(.*?)</\1>', re.DOTALL)
MARKER = re.compile(r"^<!--\s*generated:\s*([\w-]+)\s*-->\s*$", re.MULTILINE)
#: files of the repository shown on the site as they are: (file, page)
COPIED = (("BENCHMARKS.md", "benchmarks.md"),)


# --- generators: each (page) -> Markdown ------------------------------------------------------
def config_reference(page) -> str:
    from redundancy.io.reference import render

    return render(heading_level=2)


def cli_reference(page) -> str:
    from redundancy.cli.reference import render

    return render(heading_level=2)


def exit_codes(page) -> str:
    from redundancy.cli.reference import render_exit_codes

    return render_exit_codes()


def schemes(page) -> str:
    """Every registered scheme: its page, the first paragraph of its module's docstring, its class."""
    import inspect

    from redundancy.schemes import SCHEMES

    lines = ["| scheme | what it is | class |", "|---|---|---|"]
    for name, cls in SCHEMES.items():
        first = " ".join((inspect.getdoc(sys.modules[cls.__module__]) or "").split("\n\n")[0].split())
        lines.append(f"| [`{name}`]({_link(page, f'schemes/{name}.md')}) | {_md(first)} | `{cls.__name__}` |")
    return "\n".join(lines) + "\n"


def modules(page) -> str:
    """The module map: the layers of tests/test_architecture.py, lowest first, each module with
    the first sentence of its docstring."""
    package = ROOT / "redundancy"
    layers = _architecture_layers()
    rows: dict[int, list[str]] = {i: [] for i in range(len(layers))}
    for path in sorted(package.rglob("*.py")):
        if "_builtin" in path.parts or path.name == "__main__.py":
            continue
        parts = list(path.relative_to(package).with_suffix("").parts)
        if parts[-1] == "__init__" and len(parts) > 1:
            parts = parts[:-1]
        top = parts[0]
        layer = next((i for i, group in enumerate(layers) if top in group), None)
        if layer is None:
            raise PluginError(f"{path}: in no layer of tests/test_architecture.py")
        doc = ast.get_docstring(ast.parse(path.read_text())) or ""
        name = "redundancy" if parts == ["__init__"] else "redundancy." + ".".join(parts)
        rows[layer].append(f"| `{name}` | {_md(_first_sentence(doc))} |")
    out = []
    for i, group in enumerate(layers):
        names = ", ".join(f"`{g}`" for g in sorted(group))
        out += [f"### Layer {i + 1}: {names}", "", "| module | holds |", "|---|---|", *rows[i], ""]
    return "\n".join(out)


def thesis_cases(page) -> str:
    from redundancy.reproduction import CASES, reference_table

    lines = ["| thesis path | built-in config | least-norm table | global-costate table | rows |",
             "|---|---|---|---|---|"]
    for path, config, least_norm, global_costate in CASES:
        rows = len(reference_table(least_norm))
        lines.append(f"| {path} | `{config}` | {least_norm} | {global_costate} | {rows} |")
    return "\n".join(lines) + "\n"


def thesis_tolerances(page) -> str:
    from redundancy.reproduction import TOLERANCES

    meaning = {"theta_deg": "joint angles theta1..3, degrees",
               "xy": "end-effector x and y, model units (link length 6)",
               "G": "the state constraint G = R^2 - |x_k - c|^2, model units^2",
               "lambda0_rel": "converged lambda(t0) against the reported one, relative"}
    lines = ["| key | largest deviation accepted | on |", "|---|---|---|"]
    lines += [f"| `{k}` | {v:g} | {_md(meaning.get(k, k))} |" for k, v in TOLERANCES.items()]
    return "\n".join(lines) + "\n"


GENERATORS = {
    "config-reference": config_reference,
    "cli-reference": cli_reference,
    "exit-codes": exit_codes,
    "schemes": schemes,
    "modules": modules,
    "thesis-cases": thesis_cases,
    "thesis-tolerances": thesis_tolerances,
}


# --- mkdocs events ----------------------------------------------------------------------------
def on_files(files, config):
    for source, page in COPIED:
        text = (ROOT / source).read_text()
        files.append(File.generated(config, page, content=text))
        for link in re.findall(r"!\[[^\]]*\]\(([^)\s]+)\)", text):
            if not re.match(r"^[a-z]+:|^/", link) and files.get_file_from_path(link) is None:
                files.append(File.generated(config, link, abs_src_path=str(ROOT / link)))
    return files


def on_page_content(html, page, config, files):
    """The equations (pymdownx.arithmatex's spans and divs) as MathML, rendered by the browser
    itself: no script, nothing fetched."""
    from latex2mathml.converter import convert

    def mathml(match: re.Match) -> str:
        tex = htmllib.unescape(match.group(2)).strip()
        block = match.group(1) == "div"
        tex = tex.removeprefix("\\[" if block else "\\(").removesuffix("\\]" if block else "\\)")
        try:
            return convert(tex.strip(), display="block" if block else "inline")
        except Exception as exc:  # noqa: BLE001  (the converter's own errors: report the page and the TeX)
            raise PluginError(f"{page.file.src_uri}: cannot convert {tex!r} to MathML: {exc}") from None

    return MATH.sub(mathml, html)


def on_page_markdown(markdown, page, config, files):
    def generate(match: re.Match) -> str:
        name = match.group(1)
        if name not in GENERATORS:
            raise PluginError(f"{page.file.src_uri}: unknown generated block {name!r}; "
                              f"known: {', '.join(GENERATORS)}")
        return GENERATORS[name](page)

    return MARKER.sub(generate, markdown)


# --- helpers ----------------------------------------------------------------------------------
def _architecture_layers() -> list[set[str]]:
    tree = ast.parse((ROOT / "tests" / "test_architecture.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "LAYERS" for t in node.targets):
            return [set(group) for group in ast.literal_eval(node.value)]
    raise PluginError("tests/test_architecture.py has no LAYERS")


def _link(page, target: str) -> str:
    return posixpath.relpath(target, posixpath.dirname(page.file.src_uri) or ".")


def _first_sentence(doc: str) -> str:
    paragraph = " ".join(doc.split("\n\n")[0].split())
    match = re.match(r"^(.+?[.:])(\s|$)", paragraph)
    return match.group(1).rstrip(":") if match and len(match.group(1)) > 40 else paragraph


def _md(text: str) -> str:
    """Docstring text for one table cell: Sphinx roles as code, pipes and angle brackets escaped."""
    from redundancy.io.reference import plain

    parts = re.split(r"(`+[^`]*`+)", " ".join(plain(text).split()))
    return "".join(p if p.startswith("`") else
                   p.replace("|", "\\|").replace("<", "&lt;") for p in parts)
