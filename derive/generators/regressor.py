"""CasADi kernels of a chain model's identification regressor: ``generated/regressor_<model>*``.

The columns are those of :class:`fopid.derive.symbolic.regressor.Regressor` (monomials of the model's
parameters). Their state-dependent parts (slot columns) come from a recursive Newton-Euler
pass written in the ten standard inertial parameters of each link (Khalil & Dombre, ch. 9 and
12): with those parameters as CasADi symbols, the generalized forces are linear in them, so
their Jacobian with respect to the parameters is exactly the slot columns (no
approximation: differentiation of a linear function). Gravity is the base acceleration
-g of the pass and enters through separate slot columns (unit gravity components), so that
its parameters (g) may be identified too. Rotor and damping slots are qdd_j and qd_j.

A column whose every entry is structurally zero in CasADi is not generated (its monomial
does not enter the dynamics; the module lists it in ``ZERO_COLUMNS``).

Kernels: ``regressor(q, qd, qdd, p) -> Y`` (n x columns, row-major) with u = Y phi, and
``monomials(p) -> phi`` (the columns' monomials at the parameter vector p).
"""
from __future__ import annotations

import casadi as ca
import sympy as sp

from ..codegen import MODULE_TEMPLATES, Binding, Kernel, ident, scalar
from ..codegen.sym2casadi import SympyToCasadi
from ..symbolic.chain import ChainModel
from ..symbolic.newton_euler import backward_pass, joint_motions
from ..symbolic.regressor import STANDARD, INERTIA_ENTRIES, Regressor
from .description import MODEL, Module

__all__ = ["MODULE", "RegressorKernels", "files"]


def _rnea_standard(model: ChainModel, conv, Q, QD, QDD, pi: list[ca.SX], gravity: ca.SX) -> ca.SX:
    """Generalized forces of the links for the standard parameters ``pi`` (per link: m, h (3),
    I^O (6) about the joint origin in the joint frame) and base gravity ``gravity``: Newton-Euler
    in joint frames, F = m a + dw x h + w x (w x h), N = I^O dw + w x (I^O w) + h x a (moments
    about the joint origin); coordinates q map to joint motions theta = T q, forces back by T^T."""
    d = model.desc
    T = ca.DM(sp.matrix2numpy(model.coordinate_map, dtype=float))
    th, thd, thdd = ca.mtimes(T, Q), ca.mtimes(T, QD), ca.mtimes(T, QDD)
    Rs, ps, Fs, Ns, axes = [], [], [], [], []
    for i, (jt, R, p, ax, w, dw, a) in enumerate(joint_motions(d, conv, th, thd, thdd, -gravity)):
        m, h = pi[i][0], ca.vertcat(*pi[i][1:4])
        IO = ca.SX(3, 3)
        for k, (r, c) in enumerate(INERTIA_ENTRIES):
            IO[r, c] = pi[i][4 + k]
            IO[c, r] = pi[i][4 + k]
        Fs.append(m * a + ca.cross(dw, h) + ca.cross(w, ca.cross(w, h)))
        Ns.append(ca.mtimes(IO, dw) + ca.cross(w, ca.mtimes(IO, w)) + ca.cross(h, a))
        Rs.append(R)
        ps.append(p)
        axes.append(ax)
    return backward_pass(d, T, Rs, ps, Fs, Ns, axes)


class RegressorKernels:
    """The SX graphs: slot columns, the regressor Y and the monomials phi."""

    def __init__(self, model: ChainModel, reg: Regressor | None = None):
        self.model = model
        self.reg = reg or Regressor(model)
        d, n = model.desc, model.n
        self.p = ca.SX.sym("p", len(d.parameters))
        self.Q, self.QD, self.QDD = ca.SX.sym("q", n), ca.SX.sym("qd", n), ca.SX.sym("qdd", n)
        mapping = {p.symbol: self.p[j] for j, p in enumerate(d.parameters)}
        for vec, sx in ((model.q, self.Q), (model.qd, self.QD), (model.qdd, self.QDD)):
            mapping.update({vec[j]: sx[j] for j in range(n)})
        self.conv = SympyToCasadi(mapping)
        pis = [[ca.SX.sym(f"pi{i + 1}_{s}") for s in STANDARD] for i in range(n)]
        flat = ca.vertcat(*[x for row in pis for x in row])
        zero = ca.SX.zeros(n)
        inertial = ca.jacobian(_rnea_standard(model, self.conv, self.Q, self.QD, self.QDD, pis, ca.SX.zeros(3)), flat)
        grav = [ca.jacobian(_rnea_standard(model, self.conv, self.Q, zero, zero, pis, ca.SX(ca.DM.eye(3)[:, a])), flat)
                for a in range(3)]
        self.slot_columns = []
        for s in self.reg.slots:
            if s.kind == "inertial":
                col = inertial[:, 10 * s.index + s.comp]
            elif s.kind == "gravity":
                col = grav[s.axis][:, 10 * s.index + s.comp]
            else:
                col = ca.SX.zeros(n)
                col[s.index] = self.QDD[s.index] if s.kind == "rotor" else self.QD[s.index]
            self.slot_columns.append(col)
        cols, self.kept, self.zero = [], [], []
        for c in self.reg.columns:
            y = ca.SX.zeros(n)
            for j, t, coeff in c.terms:
                y[j] = y[j] + self.conv(coeff) * self.slot_columns[t][j]
            if all(y[j].is_zero() for j in range(n)):
                self.zero.append(c)
            else:
                self.kept.append(c)
                cols.append(y)
        self.Y = ca.horzcat(*cols) if cols else ca.SX(n, 0)
        syms = self.reg.symbols
        self.phi = ca.vertcat(*[self.conv(c.monomial(syms)) for c in self.kept])


def _exponent_text(e) -> str:
    e = sp.Rational(e)
    return str(e.p) if e.q == 1 else f"{e.p}/{e.q}"


def files(model: ChainModel, module: str, reg: Regressor | None = None) -> dict[str, bytes]:
    """The regressor module of one model (module name ``regressor_<model>``)."""
    module = ident(module)  # it is spelled into the C below
    rk = RegressorKernels(model, reg)
    reg, d, n = rk.reg, model.desc, model.n
    unit = "V" if d.has_motors else "N m"
    ks = [
        Kernel("regressor", [("q", rk.Q), ("qd", rk.QD), ("qdd", rk.QDD), ("p", rk.p)], [("Y", rk.Y)],
               f"Y(q, qd, qdd) [{unit} per unit of each monomial], row-major {n}x{len(rk.kept)}: u = Y phi."),
        Kernel("monomials", [("p", rk.p)], [("phi", rk.phi)], "phi(p): the columns' monomials at p."),
    ]
    columns = [{"label": c.label, "exponents": [(k, _exponent_text(e)) for k, e in c.exponents]} for c in rk.kept]
    header = (f"Identification regressor of {d.name} ({n} joints): u = Y(q, qd, qdd) phi(p), exact; "
              f"{len(rk.kept)} columns, monomials of the linear parameters (fopid.derive.regressor).")
    nc = len(rk.kept)
    rows_c = (f"/* Y at n_rows states (q, qd, qdd: n_rows x {n}, row-major) into Y (n_rows x {n * nc}). */\n"
              f"int fopid_{module}_regressor_rows(const double *q, const double *qd, const double *qdd, "
              f"const double *p,\n        long long n_rows, double *Y)\n{{\n    long long k;\n    int rc;\n"
              f"    for (k = 0; k < n_rows; ++k) {{\n"
              f"        rc = fopid_{module}_regressor(q + k * {n}, qd + k * {n}, qdd + k * {n}, p, Y + k * {n * nc});\n"
              f"        if (rc) return rc;\n    }}\n    return FOPID_OK;\n}}\n")
    rows_h = (f"int fopid_{module}_regressor_rows(const double *q, const double *qd, const double *qdd, "
              f"const double *p,\n        long long n_rows, double *Y);\n")
    rows_b = Binding("regressor_rows", [{"name": k, "size": f"(Py_ssize_t)n_rows * {n}"} for k in ("q", "qd", "qdd")]
                     + [{"name": "p", "size": len(d.parameters)}],
                     [{"name": "Y", "size": f"(Py_ssize_t)n_rows * {n * nc}"}],
                     [scalar("n_rows", "long long", 0, 10_000_000)], doc="Y at many states, one C loop.")
    return MODULE.sources(module, ks, header, extra_c=rows_c, extra_h=rows_h, extra_bindings=[rows_b],
                          model_name=d.name, n_joints=n,
                          n_columns=len(rk.kept), columns=columns, input_unit=unit,
                          parameter_names=reg.parameter_names, linear=reg.linear, kinematic=reg.kinematic,
                          nonlinear=reg.nonlinear, absent=reg.absent, zero_columns=[c.label for c in rk.zero])


#: The description of the module (:class:`~fopid.derive.generators.description.Module`).
MODULE = Module(name="regressor_" + MODEL,
                summary='The identification regressor of a chain model: u = Y(q, qd, qdd) phi(p), exact.',
                templates={**MODULE_TEMPLATES, "regressor/regressor.py.j2": "{module}.py"},
                build=files)
