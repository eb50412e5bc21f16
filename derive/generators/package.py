"""What the package files of ``generated/`` contain: ``fopid_status.h`` (status and stop codes, the
work limits), ``fopid_pybind.h`` (the bindings' shared argument checks), ``_clib.py`` (building and
loading every module's C, with the modules it calls) and ``__init__.py`` (the package's docstring):
written once for all the modules, from their descriptions."""
from __future__ import annotations

import casadi as ca
import sympy as sp

from ..codegen import CFLAGS, LIMITS, STATUS_CODES
from .description import Module
from .loop import STATUS_FIELDS, STOP_CODES

__all__ = ["MODULE", "files"]


def files(modules: list[str], depends: dict[str, list[str]]) -> dict[str, bytes]:
    """The package files for the generated modules ``modules`` (in the order of the package's
    docstring) and ``depends`` (module -> the modules whose C its C calls)."""
    ctx = dict(casadi_version=ca.__version__, sympy_version=sp.__version__, modules=modules, cflags=CFLAGS,
               depends=depends, limits=LIMITS, status_codes=STATUS_CODES, stop_codes=STOP_CODES,
               status_size=len(STATUS_FIELDS))
    return {out: MODULE.render(template, **ctx) for template, out in MODULE.templates.items()}


#: The description of the package files; ``fopid`` (the package, and the prefix of every C name)
#: is reserved.
MODULE = Module(name="fopid",
                summary="The package files: status codes and limits, the bindings' checks, the C loader, the docstring.",
                templates={"package/fopid_status.h.j2": "fopid_status.h", "package/fopid_pybind.h.j2": "fopid_pybind.h",
                           "package/_clib.py.j2": "_clib.py", "package/__init__.py.j2": "__init__.py"},
                build=files, casadi=False)
