"""A griffe extension for the API pages: numpydoc's reST roles (``:func:`~a.b.c` ``) as Markdown code.

fopid's docstrings follow numpydoc, whose cross-references are reST roles; mkdocstrings renders
Markdown, where a role would show as raw text. Each role becomes inline code of what a reader of
the reST would see: the last component for ``~target``, the explicit title of ``title <target>``,
the target otherwise.
"""
from __future__ import annotations

import re

from griffe import Extension, Object

ROLE = re.compile(r":(?:py:)?(?:func|class|mod|meth|attr|data|obj|exc|const|ref|term):`([^`]+)`")


def _title(target: str) -> str:
    m = re.fullmatch(r"(.*?)\s*<([^>]+)>", target)
    if m:
        return m.group(1)
    if target.startswith("~"):
        return target[1:].rsplit(".", 1)[-1]
    return target


def markdown_roles(text: str) -> str:
    """``text`` with every reST role replaced by inline code of its title."""
    return ROLE.sub(lambda m: f"`{_title(m.group(1))}`", text)


class RolesToMarkdown(Extension):
    """Rewrites every object's docstring once it is loaded."""

    def on_instance(self, *, obj: Object, **kwargs) -> None:  # noqa: D102
        if obj.docstring is not None:
            obj.docstring.value = markdown_roles(obj.docstring.value)
