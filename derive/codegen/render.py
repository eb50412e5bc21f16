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
    return environment().get_template(template).render(**ctx).encode()
