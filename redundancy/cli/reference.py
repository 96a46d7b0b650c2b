"""The command-line reference, read off the parser (:func:`redundancy.cli.main._parser`): every
command and subcommand with its usage, arguments, help strings and defaults, and the exit
codes of :class:`redundancy.errors.ExitCode` with their comments, as Markdown. The docs site's
command-line page is this text, rendered at build time.
"""

from __future__ import annotations

import argparse
import inspect
import re

from ..errors import ExitCode

__all__ = ["commands", "render", "exit_codes", "render_exit_codes"]


def commands(parser: argparse.ArgumentParser | None = None) -> list[tuple[str, str, argparse.ArgumentParser]]:
    """(``redundancy run``, its help line, its parser) for every command, depth first."""
    if parser is None:
        from .main import _parser

        parser = _parser()
    out = []

    def visit(p: argparse.ArgumentParser) -> None:
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                helps = {a.dest: a.help or "" for a in action._choices_actions}
                for name, sub in action.choices.items():
                    out.append((sub.prog, helps.get(name, ""), sub))
                    visit(sub)

    visit(parser)
    return out


def render(parser: argparse.ArgumentParser | None = None, *, heading_level: int = 2) -> str:
    """One section per command: its help line, its usage and a table of its arguments."""
    h = "#" * heading_level
    lines = []
    for prog, help_line, sub in commands(parser):
        anchor = re.sub(r"[^a-z0-9]+", "-", prog.lower()).strip("-")
        lines += [f"{h} `{prog}` {{#{anchor}}}", "", _sentence(help_line), ""]
        usage = sub.format_usage().strip().removeprefix("usage: ")
        lines += ["```text", " ".join(usage.split()), "```", ""]
        rows = [_row(a) for a in sub._actions if not isinstance(a, argparse._HelpAction)]
        if any(rows):
            lines += ["| argument | value | default | description |", "|---|---|---|---|"]
            lines += [r for r in rows if r]
            lines.append("")
    return "\n".join(lines)


def _row(action: argparse.Action) -> str | None:
    if isinstance(action, argparse._SubParsersAction):
        names = ", ".join(f"`{n}`" for n in action.choices)
        return f"| `{action.metavar or action.dest}` | one of {names} | required | the subcommand |"
    name = ", ".join(f"`{o}`" for o in action.option_strings) or f"`{action.metavar or action.dest}`"
    if action.nargs == 0:
        value = "flag"
    else:
        value = f"`{action.metavar}`" if action.metavar else ("" if action.option_strings else "text")
        if action.choices:
            value = "one of " + ", ".join(f"`{c}`" for c in action.choices)
        elif action.type is not None:
            kind = {int: "integer", float: "number"}.get(action.type, getattr(action.type, "__name__", ""))
            kind = {"Path": "path"}.get(kind, kind)
            value = f"{value} ({kind})" if value else kind
        if action.nargs in ("+", "*"):
            value += ", one or more" if action.nargs == "+" else ", any number"
        if isinstance(action, argparse._AppendAction):
            value += ", repeatable"
    if action.required or not action.option_strings:
        default = "required"
    elif action.default in (None, False, [], argparse.SUPPRESS):
        default = ""
    else:
        default = f"`{action.default}`"
    return f"| {name} | {value} | {default} | {_escape(action.help or '')} |"


def exit_codes() -> list[tuple[int, str, str]]:
    """(code, name, meaning) of every exit code, the meaning from its ``#:`` comment."""
    comments = {}
    for line in inspect.getsource(ExitCode).splitlines():
        match = re.match(r"^\s+(\w+)\s*=\s*\d+\s*(?:#:\s*(.*))?$", line)
        if match:
            comments[match.group(1)] = match.group(2) or ""
    return [(int(code), code.name, comments.get(code.name) or code.name.lower().replace("_", " ")) for code in ExitCode]


def render_exit_codes() -> str:
    lines = ["| code | name | meaning |", "|---|---|---|"]
    lines += [f"| {code} | `{name}` | {_escape(meaning)} |" for code, name, meaning in exit_codes()]
    return "\n".join(lines) + "\n"


def _sentence(text: str) -> str:
    text = " ".join(text.split())
    return (text[:1].upper() + text[1:] + ("" if text.endswith(".") else ".")) if text else ""


def _escape(text: str) -> str:
    parts = re.split(r"(`+[^`]*`+)", " ".join(text.split()))
    return "".join(p if p.startswith("`") else p.replace("|", "\\|").replace("<", "&lt;") for p in parts)
