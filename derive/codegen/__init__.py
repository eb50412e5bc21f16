"""fopid.derive.codegen: from CasADi expressions to the files of one generated module.

Holds :class:`Kernel` and :class:`Binding` (one generated C function and its Python signature),
:func:`module_sources` (a module's CasADi C, C API, binding and Python wrapper), the work limits and
status codes of every generated call (:mod:`.limits`), the SymPy -> CasADi translator
(:mod:`.sym2casadi`), the escaping filters of every template value (:mod:`.escaping`) and the one
Jinja2 environment (:mod:`.render`).

May import: nothing of fopid.derive (the bottom layer; see the table ``DERIVE_LAYERS`` quoted in
:mod:`fopid.derive`).
"""
from __future__ import annotations

from .escaping import FILTERS, ccomment, cfloat, cprefix, cstr, ident, oneline, pydoc, pyrepr
from .kernel import MODULE_TEMPLATES, Binding, Kernel, binding, casadi_sources, module_sources, scalar, silence_unused
from .limits import CFLAGS, LIMITS, STATUS_CODES
from .render import TEMPLATES, environment, render
from .sym2casadi import SympyToCasadi

__all__ = ["Binding", "CFLAGS", "FILTERS", "Kernel", "LIMITS", "MODULE_TEMPLATES", "STATUS_CODES", "SympyToCasadi", "TEMPLATES",
           "binding", "casadi_sources", "ccomment", "cfloat", "cprefix", "cstr", "environment", "ident",
           "module_sources", "oneline", "pydoc", "pyrepr", "render", "scalar", "silence_unused"]
