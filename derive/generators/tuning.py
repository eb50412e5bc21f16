"""What ``generated/tuning.py`` contains: eqs. 9-22 of Lino & Maione as numeric Python,
printed by SymPy from :mod:`fopid.derive.symbolic.tuning` (no C: these run once per design)."""
from __future__ import annotations

import casadi as ca
import sympy as sp

from ..symbolic import tuning as tu
from .description import Module
from .fo import pyexpr

__all__ = ["MODULE", "files", "formulas"]


def formulas() -> dict[str, str]:
    T_C_design = tu.a * tu.T_C0()
    return {
        "a_tilde": pyexpr(tu.printed_a().subs(tu.u_C, tu.u_B / tu.UC_RATIO)),
        "T_C": pyexpr(T_C_design),
        "K_I": pyexpr(tu.printed_K_I()),
        "A": pyexpr(tu.A()),
        "B": pyexpr(tu.B()),
        "formula_pm": pyexpr(tu.formula_phase_margin()),
        "phi1": pyexpr(tu.phi1()),
        "phi3": pyexpr(tu.phi3()),
        "open_loop": pyexpr(tu.OPEN_LOOP.subs(tu.s, sp.Symbol("s"))),
        "uc_ratio": pyexpr(tu.UC_RATIO),
    }


def files() -> dict[str, bytes]:
    return {"tuning.py": MODULE.render("tuning/tuning.py.j2", formulas=formulas(), casadi_version=ca.__version__)}


#: The description of the module (:class:`~fopid.derive.generators.description.Module`).
MODULE = Module(name="tuning",
                summary='The tuning formulas of Lino & Maione (eqs. 9-22) as numeric Python (no C).',
                templates={"tuning/tuning.py.j2": "{module}.py"},
                build=files,
                casadi=False)
