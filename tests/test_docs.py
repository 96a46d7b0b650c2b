"""The docs site: its references are generated from the code and it builds with ``--strict``.

Every field of the config schema (recursively: every model, the members of tagged unions
included) has a description, so the generated configuration reference documents it; every
command and option of the parser is in the generated command-line reference; every scheme has
its page; and ``mkdocs build --strict`` passes, and fails on a broken link, a broken anchor, an
API reference to nothing and an unknown generated block.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path
from typing import Annotated, Literal

import pytest
import yaml
from pydantic import BaseModel, Field

from redundancy.cli import reference as cli_reference
from redundancy.io import reference, schema
from redundancy.schemes import SCHEMES

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "mkdocs.yml"
needs_site = pytest.mark.skipif(not CONFIG.exists(), reason="no mkdocs.yml (an installed copy of the tests)")


# --- the schema's descriptions --------------------------------------------------------------
def test_every_schema_field_has_a_description():
    missing = reference.undocumented()
    assert not missing, (
        "schema fields without a description (give each Field(description=...) in "
        f"redundancy/io/schema.py): {', '.join(missing)}"
    )


def test_the_walk_reaches_every_model_of_the_schema():
    """Every config model the schema defines is a section of the reference: none is missed by
    the walk, tagged unions' members included."""
    defined = {
        cls
        for cls in vars(schema).values()
        if isinstance(cls, type)
        and issubclass(cls, BaseModel)
        and cls.__module__ == schema.__name__
        and not cls.__name__.startswith("_")
    }
    reached = {s.model for s in reference.sections()}
    assert defined - reached == set()
    assert set(schema.TAGGED_MEMBERS) <= reached


def test_the_check_finds_a_field_without_description():
    """A made-up schema: a field without description, at depth, in a member of a tagged union."""

    class A(BaseModel):
        kind: Literal["a"] = Field(description="tag")
        size: float = Field(description="m")

    class B(BaseModel):
        kind: Literal["b"] = Field(description="tag")
        count: int = 1  # no description

    class Root(BaseModel):
        name: str = Field(description="the name")
        parts: list[Annotated[A | B, Field(discriminator="kind")]] = Field([], description="parts")

    assert reference.undocumented(Root) == ["parts[] (kind: b).count"]
    text = reference.render(Root)
    assert "{#parts-a}" in text and "{#parts-b}" in text and "[a](#parts-a)" in text


def test_the_config_reference_has_a_row_for_every_key():
    text = reference.render()
    for section in reference.sections():
        assert f"{{#{section.anchor}}}" in text
        for name in section.model.model_fields:
            assert f"| `{name}` |" in text, f"{section.title}.{name}"
    assert len({s.anchor for s in reference.sections()}) == len(reference.sections())  # anchors unique


def test_the_config_reference_shows_the_settings_defaults():
    """A key the schema leaves unset shows the value of the frozen settings it fills."""
    text = reference.render()
    row = next(line for line in text.splitlines() if line.startswith("| `max_iterations` | integer > 0 | `50`"))
    assert "iterations" in row  # scheme.shooting.max_iterations: ShootingSettings' 50
    assert "| `integrator` | `one-step` or `exact` | `exact` |" in text


# --- the command line -----------------------------------------------------------------------
def test_the_cli_reference_lists_every_command_and_option():
    text = cli_reference.render()
    commands = cli_reference.commands()
    assert {"redundancy run", "redundancy problems generate", "redundancy sweep", "redundancy check"} <= {
        prog for prog, _, _ in commands
    }
    for prog, _, parser in commands:
        assert f"`{prog}`" in text
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            for option in action.option_strings:
                assert f"`{option}`" in text, f"{prog} {option}"


def test_the_exit_codes_have_their_meanings():
    codes = cli_reference.exit_codes()
    assert [c for c, _, _ in codes] == sorted(c for c, _, _ in codes)
    assert all(meaning for _, _, meaning in codes)
    assert any(name == "COLLISION" and "obstacle" in meaning for _, name, meaning in codes)


# --- the pages ------------------------------------------------------------------------------
@needs_site
def test_every_scheme_has_a_page_in_the_nav():
    nav = yaml.safe_load(CONFIG.read_text())["nav"]
    pages = {
        p
        for section in nav
        if isinstance(section, dict)
        for value in section.values()
        if isinstance(value, list)
        for item in value
        for p in ([item] if isinstance(item, str) else item.values())
    }
    for name in SCHEMES:
        assert (ROOT / "docs" / "schemes" / f"{name}.md").exists(), name
        assert f"schemes/{name}.md" in pages, name


def _build(config: Path, out: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    return subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(config), "-d", str(out)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


@pytest.mark.slow
@needs_site
def test_the_site_builds_strict(tmp_path):
    done = _build(CONFIG, tmp_path / "site")
    assert done.returncode == 0, done.stdout + done.stderr
    site = tmp_path / "site"
    config_page = (site / "reference" / "config" / "index.html").read_text()
    assert "clearance_target" in config_page and "obstacles-sphere" in config_page
    cli_page = (site / "reference" / "cli" / "index.html").read_text()
    assert "redundancy sweep" in cli_page and "--horizon" in cli_page and "LIMITS_VIOLATED" in cli_page
    assert "check_motion" in (site / "reference" / "api" / "index.html").read_text()
    benchmarks = (site / "benchmarks" / "index.html").read_text()
    assert "Benchmarks" in benchmarks and (site / "benchmarks" / "scoreboard.png").exists()
    assert not list(site.rglob("*.py")), "the hooks are not published"
    concepts = (site / "concepts" / "index.html").read_text()
    assert "<math" in concepts and "arithmatex" not in concepts  # equations as MathML, no script


def _broken_site(tmp_path: Path, pages: dict[str, str]) -> Path:
    """The site's own settings (hooks, plugins, validation) on a docs folder of ``pages``."""
    settings = yaml.safe_load(CONFIG.read_text())
    docs = tmp_path / "docs"
    docs.mkdir()
    for name, text in pages.items():
        (docs / name).write_text(text)
    settings.pop("nav")
    settings["docs_dir"] = str(docs)
    settings["hooks"] = [str(ROOT / h) for h in settings["hooks"]]
    python = settings["plugins"][1]["mkdocstrings"]["handlers"]["python"]
    python["paths"] = [str(ROOT)]
    python["options"]["extensions"] = [str(ROOT / e) for e in python["options"]["extensions"]]
    config = tmp_path / "mkdocs.yml"
    config.write_text(yaml.safe_dump(settings))
    return config


@pytest.mark.slow
@needs_site
def test_a_broken_link_or_anchor_fails_the_build(tmp_path):
    config = _broken_site(tmp_path, {"index.md": "# Home\n\n[gone](nowhere.md) and [no anchor](#nowhere)\n"})
    done = _build(config, tmp_path / "site")
    assert done.returncode != 0
    assert "nowhere.md" in done.stderr and "#nowhere" in done.stderr


@pytest.mark.slow
@needs_site
@pytest.mark.parametrize("page", ["::: redundancy.no_such_module\n", "<!-- generated: no-such-block -->\n"])
def test_a_missing_reference_fails_the_build(tmp_path, page):
    config = _broken_site(tmp_path, {"index.md": "# Home\n\n" + page})
    done = _build(config, tmp_path / "site")
    assert done.returncode != 0
    assert "no_such_module" in done.stderr or "no-such-block" in done.stderr
