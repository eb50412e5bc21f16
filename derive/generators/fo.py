"""What ``generated/fo*`` contains: the fractional-operator formulas as numeric
Python (printed by SymPy from :mod:`fopid.derive.symbolic.approximations`) and C kernels that
step the discrete operators (second-order sections, Grunwald-Letnikov), with a
Python binding.
"""
from __future__ import annotations

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

from ..codegen import MODULE_TEMPLATES, Binding, scalar
from ..symbolic import approximations as ap
from .description import Module

__all__ = ["GL_CAPACITY", "HEADER_DOC", "MODULE", "SOS_MAX_SECTIONS", "files", "formulas", "pyexpr"]

SOS_MAX_SECTIONS = 64
GL_CAPACITY = 16384

HEADER_DOC = """Fractional operators: one step of the discrete approximations of s^nu.
State is caller-owned and updated in place; nothing is global."""


class _Printer(PythonCodePrinter):
    """Python printer with exact-integer binomials and rising factorials (helpers in fo.py)."""

    def _print_binomial(self, e):
        return f"math.comb({self._print(e.args[0])}, {self._print(e.args[1])})"

    def _print_RisingFactorial(self, e):
        return f"_rising({self._print(e.args[0])}, {self._print(e.args[1])})"


def pyexpr(e: sp.Expr) -> str:
    return _Printer({"fully_qualified_modules": True}).doprint(e)


def formulas() -> dict[str, str]:
    num, den = sp.fraction(sp.together(ap.REFINED_FACTOR))
    pn, pd = sp.Poly(num, ap.s), sp.Poly(den, ap.s)
    return {
        "maione_alpha": pyexpr(ap.MAIONE_ALPHA),
        "oustaloup_zero": pyexpr(ap.OUSTALOUP_ZERO),
        "oustaloup_pole": pyexpr(ap.OUSTALOUP_POLE),
        "oustaloup_gain": pyexpr(ap.OUSTALOUP_GAIN),
        "refined_num": "[" + ", ".join(pyexpr(c) for c in pn.all_coeffs()) + "]",
        "refined_den": "[" + ", ".join(pyexpr(c) for c in pd.all_coeffs()) + "]",
        "gl_ratio": pyexpr(ap.GL_WEIGHT_RATIO),
    }


def files() -> dict[str, bytes]:
    sos = {"name": "sos", "size": "6 * (Py_ssize_t)n_sections"}
    bindings = [
        Binding("sos_step", [sos], [{"name": "z", "size": "2 * (Py_ssize_t)n_sections"}, {"name": "y", "size": 1}],
                [scalar("n_sections", "int", 1, "FOPID_SOS_MAX_SECTIONS"), scalar("u", "double")], "One sample through the SOS cascade."),
        Binding("sos_filter", [sos, {"name": "u", "size": "n"}],
                [{"name": "z", "size": "2 * (Py_ssize_t)n_sections"}, {"name": "y", "size": "n"}],
                [scalar("n_sections", "int", 1, "FOPID_SOS_MAX_SECTIONS"), scalar("n", "int", 0)], "n samples through the SOS cascade."),
        Binding("gl_step", [{"name": "w", "size": "n_weights"}],
                [{"name": "hist", "size": GL_CAPACITY}, {"name": "y", "size": 1}],
                [scalar("n_weights", "int", 1, "FOPID_GL_CAPACITY"), scalar("k", "long long", 0), scalar("scale", "double"), scalar("u", "double")],
                "One sample of the Grunwald-Letnikov operator."),
        Binding("gl_filter", [{"name": "w", "size": "n_weights"}, {"name": "u", "size": "n"}],
                [{"name": "hist", "size": GL_CAPACITY}, {"name": "y", "size": "n"}],
                [scalar("n_weights", "int", 1, "FOPID_GL_CAPACITY"), scalar("n", "int", 0), scalar("k0", "long long", 0), scalar("scale", "double")],
                "n samples of the Grunwald-Letnikov operator."),
    ]
    ctx = dict(sos_max=SOS_MAX_SECTIONS, gl_capacity=GL_CAPACITY, refined_b=int(ap.REFINED_B),
               refined_d=int(ap.REFINED_D))
    return MODULE.sources(
        "fo", [], HEADER_DOC,
        extra_c=MODULE.render("fo/fo_kernels.c.j2", **ctx).decode(), extra_h=MODULE.render("fo/fo_kernels.h.j2", **ctx).decode(),
        extra_bindings=bindings, formulas=formulas(), **ctx,
    )


#: The description of the module (:class:`~fopid.derive.generators.description.Module`).
MODULE = Module(name="fo",
                summary='The fractional-operator formulas as numeric Python and the C kernels of the discrete operators (second-order sections, Grunwald-Letnikov).',
                templates={**MODULE_TEMPLATES, "fo/fo_kernels.c.j2": "{module}_api.c", "fo/fo_kernels.h.j2": "{module}_api.h", "fo/fo.py.j2": "{module}.py"},
                build=files,
                casadi=False)
