"""What ``generated/servo*`` contains: the DC servo of Lino & Maione [L] eq. 10,
G_P(s) = K_E/(s (1 + T_E s)), as the state-space model x = (theta [rad], omega [rad/s]),
theta' = omega, omega' = (K_E u - omega)/T_E, u [V], with the RK4 plant step."""
from __future__ import annotations

import casadi as ca
import sympy as sp

from ..codegen import MODULE_TEMPLATES, Binding, Kernel, scalar
from ..codegen.sym2casadi import SympyToCasadi
from ..sources.parameters import load_table
from ..symbolic import tuning
from .description import Module
from .manipulator import rk4

__all__ = ["HEADER_DOC", "MODULE", "PARAMETER_NAMES", "files", "state_space"]

PARAMETER_NAMES = ("K_E", "T_E")
HEADER_DOC = """DC servo of Lino & Maione (eq. 10): G_P = K_E/(s (1 + T_E s)); x = (theta [rad],
omega [rad/s]), u [V], p = (K_E [rad/(V s)], T_E [s])."""


def state_space() -> tuple[sp.Matrix, sp.Matrix, sp.Symbol]:
    """(x, f(x, u), u) realising eq. 10; checked against the transfer function in the tests."""
    th, om, uu = sp.symbols("theta omega u", real=True)
    x = sp.Matrix([th, om])
    f = sp.Matrix([om, (tuning.K_E * uu - om) / tuning.T_E])
    return x, f, uu


def files() -> dict[str, bytes]:
    x_s, f_s, u_s = state_space()
    x, u, p, h = ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("p", 2), ca.SX.sym("h")
    conv = SympyToCasadi({x_s[0]: x[0], x_s[1]: x[1], u_s: u[0], tuning.K_E: p[0], tuning.T_E: p[1]})
    f = conv(f_s)
    fun = ca.Function("f", [x, u, p], [f])
    ks = [
        Kernel("state_derivative", [("x", x), ("u", u), ("p", p)], [("xdot", f)], "dx/dt of eq. 10."),
        Kernel("rk4_substep", [("x", x), ("u", u), ("p", p), ("h", h)], [("x_next", rk4(lambda z: fun(z, u, p), x, h))],
               "One RK4 step of length h [s]."),
    ]
    table = load_table("lino_servo")
    step = Binding("plant_step", [{"name": "x", "size": 2}, {"name": "u", "size": 1}, {"name": "p", "size": 2}],
                   [{"name": "x_next", "size": 2}], [scalar("period", "double"), scalar("substeps", "int", 1, "FOPID_MAX_SUBSTEPS")],
                   doc="State after one period by RK4 substeps.")
    return MODULE.sources(
        "servo", ks, HEADER_DOC,
        extra_c=MODULE.render("module/plant_step.c.j2", module="servo", nx=2, suffix="").decode(),
        extra_h="int fopid_servo_plant_step(const double *x, const double *u, const double *p,\n"
                "        double period, int substeps, double *x_next);\n",
        extra_bindings=[step], defaults={k: float(table[k].value) for k in PARAMETER_NAMES},
        units={k: table[k].unit for k in PARAMETER_NAMES},
    )


#: The description of the module (:class:`~fopid.derive.generators.description.Module`).
MODULE = Module(name="servo",
                summary='The DC servo of Lino & Maione [L] eq. 10 as a state-space model with the RK4 plant step.',
                templates={**MODULE_TEMPLATES, "module/plant_step.c.j2": "{module}_api.c", "servo/servo.py.j2": "{module}.py"},
                build=files)
