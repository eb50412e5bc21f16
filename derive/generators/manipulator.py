"""CasADi kernels of the manipulator model (what ``generated/manipulator*`` contains).

Each kernel is a SymPy expression of :class:`~fopid.derive.symbolic.manipulator.ManipulatorModel`
translated to CasADi, with the parameter vector ``p`` (order
:data:`~fopid.derive.symbolic.manipulator.PARAMETER_NAMES`) as an input so that parameters
can be changed without re-deriving.
"""
from __future__ import annotations

import casadi as ca
import sympy as sp

from ..codegen import MODULE_TEMPLATES, Binding, Kernel, scalar
from ..codegen.sym2casadi import SympyToCasadi
from ..sources.parameters import load_table
from ..symbolic.manipulator import N_JOINTS, PARAMETER_NAMES, P, ManipulatorModel, i_a, q, qd, qdd, u
from .description import Module

__all__ = ["BOUNDS", "HEADER_DOC", "MODULE", "files", "kernels", "parameter_table", "rk4", "scalar_formulas"]

#: Physical lower bounds (value, excluded?) of each parameter; checked by the generated API.
BOUNDS = {
    **{k: (0.0, True) for k in ("m1", "m2", "m3", "L_a", "L2", "L3", "J1", "J2", "J3",
                                "n", "R_a", "L_arm", "K_A", "K_m")},
    **{k: (0.0, False) for k in ("d", "b", "d1", "L1", "J_m", "J_g", "B_m", "B_g", "K_b", "g")},
}

HEADER_DOC = """3-DOF angular manipulator with geared DC motors (Rojas-Moreno & Jara-Sandoval,
eq. 48): M(q) qdd + P(q, qd) qd + d(q) = u, u in volts. Inputs q [rad],
qd [rad/s], qdd [rad/s^2], u [V], x = (q, qd) or (q, qd, i_a [A]) with armature
inductance, p = parameter vector (order in manipulator.py, PARAMETER_NAMES)."""


def rk4(f, x, h):
    """One classical Runge-Kutta step of dx/dt = f(x) with step h."""
    k1 = f(x)
    k2 = f(x + h / 2 * k1)
    k3 = f(x + h / 2 * k2)
    k4 = f(x + h * k3)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def kernels(model: ManipulatorModel | None = None) -> list[Kernel]:
    model = model or ManipulatorModel()
    sx = {name: ca.SX.sym(name, N_JOINTS) for name in ("q", "qd", "qdd", "u", "i_a")}
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    mapping = {P[k]: p[j] for j, k in enumerate(PARAMETER_NAMES)}
    for name, vec in (("q", q), ("qd", qd), ("qdd", qdd), ("u", u), ("i_a", i_a)):
        mapping.update({vec[j]: sx[name][j] for j in range(N_JOINTS)})
    conv = SympyToCasadi(mapping)
    Q, QD, QDD, U = sx["q"], sx["qd"], sx["qdd"], sx["u"]
    out = [
        Kernel("mass_matrix", [("q", Q), ("p", p)], [("M", conv(model.mass_matrix))],
               "M(q) of eq. 48 [V s^2/rad], row-major 3x3."),
        Kernel("coriolis_matrix", [("q", Q), ("qd", QD), ("p", p)], [("P", conv(model.coriolis_matrix))],
               "P(q, qd) of eq. 48 [V s/rad], row-major 3x3 (Christoffel part + damping)."),
        Kernel("gravity_vector", [("q", Q), ("p", p)], [("d", conv(model.gravity_vector))],
               "d(q) of eq. 48 [V]."),
        Kernel("forward_dynamics", [("q", Q), ("qd", QD), ("u", U), ("p", p)],
               [("qdd", conv(model.forward_dynamics))], "qdd = M^-1 (u - P qd - d) [rad/s^2]."),
        Kernel("inverse_dynamics", [("q", Q), ("qd", QD), ("qdd", QDD), ("p", p)],
               [("u", conv(model.inverse_dynamics))], "u = M qdd + P qd + d [V]."),
        Kernel("energy", [("q", Q), ("qd", QD), ("p", p)],
               [("E", conv(sp.Matrix([model.kinetic, model.potential])))],
               "(kinetic incl. rotors and gears, potential) energy [J]."),
    ]
    for inductance, sfx in ((False, ""), (True, "_inductance")):
        xs = model.state(inductance)
        x = ca.SX.sym("x", xs.shape[0])
        xmap = SympyToCasadi({**mapping, **{xs[j]: x[j] for j in range(xs.shape[0])}})
        f = xmap(model.state_derivative(inductance))
        fun = ca.Function("f", [x, U, p], [f])
        h = ca.SX.sym("h")
        label = "x = (q, qd, i_a)" if inductance else "x = (q, qd)"
        out += [
            Kernel("state_derivative" + sfx, [("x", x), ("u", U), ("p", p)], [("xdot", f)],
                   f"dx/dt = f(x, u), {label}."),
            Kernel("state_jacobians" + sfx, [("x", x), ("u", U), ("p", p)],
                   [("A", ca.jacobian(f, x)), ("B", ca.jacobian(f, U))],
                   "df/dx and df/du, row-major."),
            Kernel("rk4_substep" + sfx, [("x", x), ("u", U), ("p", p), ("h", h)],
                   [("x_next", rk4(lambda z: fun(z, U, p), x, h))],
                   f"One RK4 step of length h [s], {label}."),
        ]
    return out


def parameter_table() -> list[dict]:
    table = load_table("rojas_table1")
    return [
        {"name": k, "value": table[k].value, "unit": table[k].unit,
         "description": table[k].description, "lower": BOUNDS[k][0], "strict": BOUNDS[k][1]}
        for k in PARAMETER_NAMES
    ]


def scalar_formulas(model: ManipulatorModel | None = None) -> dict[str, str]:
    """Scalar formulas of the derivation printed as Python over the mapping ``p`` of parameters."""
    from .fo import pyexpr
    from ..symbolic.printed import printed_coriolis_matrix

    model = model or ManipulatorModel()
    # the qd2 coefficient of row 1 of (printed P - derived P) qd: the spurious back-EMF term of P12
    excess = sp.expand(((printed_coriolis_matrix() - model.coriolis_matrix) * qd)[0]).coeff(qd[1])
    by_name = {P[k]: sp.Symbol(f'p["{k}"]') for k in PARAMETER_NAMES}
    return {"voltage_scale": pyexpr(model.voltage_scale.subs(by_name)),
            "printed_p12_excess": pyexpr(sp.simplify(excess).subs(by_name))}


def files() -> dict[str, bytes]:
    ks = kernels()
    plant_c = "".join(
        MODULE.render("module/plant_step.c.j2", module="manipulator", nx=nx, suffix=sfx).decode()
        for nx, sfx in ((6, ""), (9, "_inductance"))
    )
    plant_h = "".join(
        f"int fopid_manipulator_plant_step{sfx}(const double *x, const double *u, const double *p,\n"
        f"        double period, int substeps, double *x_next);  /* {nx} states; see api.c */\n"
        for nx, sfx in ((6, ""), (9, "_inductance"))
    )
    steps = [
        Binding("plant_step" + sfx,
                [{"name": "x", "size": nx}, {"name": "u", "size": N_JOINTS}, {"name": "p", "size": len(PARAMETER_NAMES)}],
                [{"name": "x_next", "size": nx}],
                [scalar("period", "double"), scalar("substeps", "int", 1, "FOPID_MAX_SUBSTEPS")],
                doc=f"State after one period by RK4 substeps ({nx} states).")
        for nx, sfx in ((6, ""), (9, "_inductance"))
    ]
    return MODULE.sources("manipulator", ks, HEADER_DOC, extra_c=plant_c, extra_h=plant_h,
                          extra_bindings=steps, parameters=parameter_table(),
                          scalars=scalar_formulas())


#: The description of the module (:class:`~fopid.derive.generators.description.Module`).
MODULE = Module(name="manipulator",
                summary="The paper's three-joint manipulator (Rojas-Moreno & Jara-Sandoval [R] eq. 48): its dynamics kernels and the RK4 plant step.",
                templates={**MODULE_TEMPLATES, "module/plant_step.c.j2": "{module}_api.c", "manipulator/manipulator.py.j2": "{module}.py"},
                build=files)
