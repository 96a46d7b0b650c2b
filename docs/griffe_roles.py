"""A Griffe extension for the API pages: the docstrings' Sphinx roles (``:class:`~a.B```,
``:mod:`a.b```) shown as code (``B``, ``a.b``), since the docstrings are read as Markdown."""

from __future__ import annotations

import re

import griffe

_ROLE = re.compile(r":\w+:`(~?)([^`]+)`")


def _plain(text: str) -> str:
    return _ROLE.sub(lambda m: f"`{m.group(2).rsplit('.', 1)[-1] if m.group(1) else m.group(2)}`", text)


class SphinxRoles(griffe.Extension):
    def on_instance(self, *, obj: griffe.Object, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = _plain(obj.docstring.value)
