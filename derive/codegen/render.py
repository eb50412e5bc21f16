"""Rendering: the one Jinja2 environment of ``derive/templates/`` (strict undefined, the escaping
filters of :mod:`.escaping`, no autoescape: the filters are explicit)."""
from __future__ import annotations

from pathlib import Path

import jinja2

from .escaping import FILTERS

__all__ = ["TEMPLATES", "environment", "render"]

#: The templates, one folder per generated module (``<group>/<name>.j2``); ``control_law.j2``, the
#: macros of the control law shared by the fo and controller groups, at the top.
TEMPLATES = Path(__file__).resolve().parent.parent / "templates"


def _cindent(text: str, width: int) -> str:
    """Jinja's ``indent`` (all lines but the first) that leaves preprocessor lines at column 0."""
    first, *rest = str(text).split("\n")
    return "\n".join([first] + [ln if not ln or ln.startswith("#") else " " * width + ln for ln in rest])


def environment() -> jinja2.Environment:
    """The Jinja2 environment of ``derive/templates/``.

    Undefined names are errors, nothing is autoescaped (every value passes an explicit filter of
    :mod:`.escaping`); the filters and ``cindent`` and ``zip`` are installed.

    Returns
    -------
    jinja2.Environment
        A fresh environment.
    """
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATES)),
        keep_trailing_newline=True, trim_blocks=True, lstrip_blocks=True,
        undefined=jinja2.StrictUndefined, autoescape=False,
    )
    env.filters.update(FILTERS)
    env.filters["cindent"] = _cindent
    env.globals["zip"] = zip
    return env


def render(template: str, **ctx) -> bytes:
    """Render one template to bytes.

    Parameters
    ----------
    template : str
        The template's path under :data:`TEMPLATES` (``"<group>/<name>.j2"``).
    **ctx
        The template's variables.

    Returns
    -------
    bytes
        The rendered text, UTF-8.

    Raises
    ------
    jinja2.UndefinedError
        If the template uses a variable ``ctx`` lacks.
    """
    return environment().get_template(template).render(**ctx).encode()
