"""The identification regressor of a chain model: u = Y(q, qd, qdd) phi(p), exactly.

Row j of the model ([R] eq. 48 for any chain, :mod:`fopid.derive.symbolic.chain`) is

    u_j = s_j tau_j,   s_j = R_a/(n K_m K_A) (1 without motors),
    tau  = sum_i Y_i(q, qd, qdd) pi_i                      (links, standard parameters)
         + sum_i sum_a Yg_ia(q) (pi_i g_a)                  (links under gravity)
         + (n^2 J_m + J_g)_j qdd_j + (n^2 B_m + B_g + n^2 K_m K_b / R_a + damping)_j qd_j

with the ten standard inertial parameters of each link about its joint origin, in the
joint frame (Atkeson, An & Hollerbach 1986; Khalil & Dombre, *Modeling, Identification and
Control of Robots*, ch. 12): pi_i = (m, m c_x, m c_y, m c_z, I^O_xx, I^O_xy, I^O_xz, I^O_yy,
I^O_yz, I^O_zz), I^O = I_c + m (c^T c 1 - c c^T). The dynamics are linear in pi_i for given
kinematics: each product s_j * factor above is a model expression in the model's
parameters, and expanding it gives a sum of *monomials* in them (products of powers, e.g.
R_a n^-1 K_m^-1 K_A^-1 m3 L3^2, or K_E^-1 T_E for the servo of [L] eq. 10). The regressor's
columns are those monomials: Y[j, k] is the sum of the slot columns times the (numeric)
remaining coefficients, so that u = Y phi with phi_k = monomial_k(p), for every parameter
value, exactly.

Which parameters are *linear* (may appear in monomials): every parameter that appears only
as a power factor of the expanded products. Not linear:

- kinematic parameters (in a joint's origin ``xyz``/``rpy``): they shape the slot columns
  (lengths of the chain) -- the runtime identifies them by output error only;
- parameters inside other functions or sums in a denominator (e.g. 1/(a + b)), in which
  the expression is not a Laurent polynomial; they become inputs of the columns.

Parameters that appear nowhere in eq. 48 (e.g. ``L_arm`` without inductance, ``r_d``)
are listed as *absent*. The state-dependent slot columns are built in CasADi by
differentiating a Newton-Euler pass written in the standard parameters
(:mod:`fopid.derive.generators.regressor`); :meth:`Regressor.symbolic_slot_columns` gives the same
columns from the Lagrangian in SymPy (the tests hold the two to each other and
Y phi to :meth:`ChainModel.inverse_dynamics_expr`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import sympy as sp

from .chain import ChainModel

__all__ = ["Column", "INERTIA_ENTRIES", "NotLaurent", "Regressor", "STANDARD", "Slot", "laurent_terms",
           "monomial_label", "standard_parameters"]

#: The standard inertial parameters of one link, in this order.
STANDARD = ("m", "hx", "hy", "hz", "Ixx", "Ixy", "Ixz", "Iyy", "Iyz", "Izz")
#: (row, column) of each inertia entry of STANDARD[4:] in the 3x3 matrix.
INERTIA_ENTRIES = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


@dataclass(frozen=True)
class Slot:
    """One term of the torque: a state-dependent column times a parameter factor.

    Parameters
    ----------
    kind : {"inertial", "gravity", "rotor", "damping"}
        What the column multiplies: a link's standard parameter, its first moment times a gravity
        component, or a joint's rotor inertia or damping.
    index : int
        The link's or joint's index, from 0.
    comp : int
        The standard parameter's index in :data:`STANDARD` (for ``gravity``: 0..3, m, hx, hy, hz).
    axis : int
        The gravity component (0, 1, 2 for x, y, z) of a ``gravity`` slot.
    factor : sympy.Expr
        The model expression the column multiplies (in the model's parameters).
    """

    kind: str
    index: int
    comp: int
    axis: int
    factor: sp.Expr

    @property
    def label(self) -> str:
        if self.kind == "inertial":
            return f"link{self.index + 1}.{STANDARD[self.comp]}"
        if self.kind == "gravity":
            return f"link{self.index + 1}.{STANDARD[self.comp]}*g_{'xyz'[self.axis]}"
        return f"joint{self.index + 1}.{self.kind}"


@dataclass
class Column:
    """One regressor column: a monomial in the linear parameters and the terms it gathers.

    Parameters
    ----------
    exponents : tuple of (str, sympy.Rational)
        The monomial prod p^e: each parameter's name and exponent, in the model's parameter order.
    terms : list of (int, int, sympy.Expr)
        Its terms: row j, slot index and coefficient in the non-linear parameters.
    """

    exponents: tuple[tuple[str, sp.Rational], ...]
    terms: list[tuple[int, int, sp.Expr]] = field(default_factory=list)

    def monomial(self, symbols: dict[str, sp.Symbol]) -> sp.Expr:
        return sp.Mul(*[symbols[k] ** e for k, e in self.exponents])

    @property
    def label(self) -> str:
        return monomial_label(self.exponents)


def monomial_label(exponents) -> str:
    """``R_a*n^-1*K_m^-1`` style text of a monomial (``1`` for the empty product).

    Parameters
    ----------
    exponents : iterable of (str, rational)
        Each parameter's name and exponent.

    Returns
    -------
    str
        The label.

    Examples
    --------
    >>> from fopid.derive.symbolic.regressor import monomial_label
    >>> import sympy as sp
    >>> monomial_label([("R_a", 1), ("n", -1), ("J1", sp.Rational(1, 2))])
    'R_a*n^-1*J1^(1/2)'
    """
    parts = []
    for k, e in exponents:
        parts.append(k if e == 1 else f"{k}^{e}" if sp.Rational(e).q == 1 else f"{k}^({e})")
    return "*".join(parts) or "1"


class NotLaurent(Exception):
    """An expression is not a sum of monomials in the given symbols; ``symbols`` are the culprits.

    Parameters
    ----------
    symbols : iterable of sympy.Symbol
        The symbols inside another function or a sum in a denominator.
    """

    def __init__(self, symbols):
        super().__init__(sorted(str(s) for s in symbols))
        self.symbols = set(symbols)


def laurent_terms(expr: sp.Expr, syms: set) -> dict[tuple, sp.Expr]:
    """``expr`` as a sum of monomials in ``syms``: {exponent tuple: coefficient free of syms}.

    Exponents may be any rational (``sqrt(J1)`` is J1^(1/2)).

    Parameters
    ----------
    expr : sympy.Expr
        The expression.
    syms : set of sympy.Symbol
        The symbols the monomials are in.

    Returns
    -------
    dict of tuple to sympy.Expr
        Keys are tuples ((symbol, exponent), ...) sorted by name; values the coefficients, non-zero.

    Raises
    ------
    NotLaurent
        Naming the symbols that sit inside another function or a sum in a denominator.

    Examples
    --------
    >>> from fopid.derive.symbolic.regressor import laurent_terms
    >>> import sympy as sp
    >>> a, b = sp.symbols("a b", positive=True)
    >>> laurent_terms(3 * a**2 / b + 1, {a, b})[((a, 2), (b, -1))]
    3
    """
    try:
        return _laurent(sp.expand(expr), syms)
    except NotLaurent:
        # e.g. a merged link: (m_a + m_b) (m_a c_a + m_b c_b)/(m_a + m_b)
        return _laurent(sp.expand(sp.cancel(sp.together(expr))), syms)


def _laurent(expr: sp.Expr, syms: set) -> dict[tuple, sp.Expr]:
    out: dict[tuple, sp.Expr] = {}
    bad = set()
    for term in sp.Add.make_args(expr):
        coeff, dep = [], {}
        for f in sp.Mul.make_args(term):
            fs = f.free_symbols & syms
            if not fs:
                coeff.append(f)
                continue
            b, e = f.as_base_exp()
            if b in syms and e.is_Rational:
                dep[b] = dep.get(b, 0) + e
            else:
                bad |= fs
        key = tuple(sorted(((s, sp.Rational(e)) for s, e in dep.items() if e != 0), key=lambda se: se[0].name))
        out[key] = out.get(key, sp.Integer(0)) + sp.Mul(*coeff)
    if bad:
        raise NotLaurent(bad)
    return {k: c for k, c in ((k, sp.expand(c)) for k, c in out.items()) if c != 0}


class Regressor:
    """Slots, parameter classes and monomial columns of one :class:`ChainModel`.

    Parameters
    ----------
    model : ChainModel
        The chain's symbolic model; its description's parameters are classed as linear,
        kinematic, non-linear or absent.
    """

    def __init__(self, model: ChainModel):
        self.model = model
        d = model.desc
        self.n = model.n
        self.parameter_names = [p.name for p in d.parameters]
        self.symbols = {p.name: p.symbol for p in d.parameters}
        self.slots = self._slots()
        kin = set()
        for j in d.joints:
            kin |= j.xyz.free_symbols | j.rotation.free_symbols | j.axis.free_symbols
        factors = [sp.Integer(1)] + [s.factor for s in self.slots] + list(model.voltage_scale)
        used = set().union(*[sp.sympify(f).free_symbols for f in factors]) | kin
        self.kinematic = [k for k in self.parameter_names if self.symbols[k] in kin]
        self.absent = [k for k in self.parameter_names if self.symbols[k] not in used]
        linear = {self.symbols[k] for k in self.parameter_names
                  if self.symbols[k] in used and self.symbols[k] not in kin}
        while True:  # drop the parameters in which some product is not a Laurent polynomial, until none fails
            try:
                self.columns = self._columns(linear)
                break
            except NotLaurent as exc:
                linear -= exc.symbols
        self.linear = [k for k in self.parameter_names if self.symbols[k] in linear]
        self.nonlinear = [k for k in self.parameter_names
                          if k not in self.linear and k not in self.kinematic and k not in self.absent]

    # --- slots --------------------------------------------------------------------------------
    def _slots(self) -> list[Slot]:
        m, d = self.model, self.model.desc
        out = []
        for i, jt in enumerate(d.joints):
            for c, f in enumerate(standard_parameters(jt.link)):
                if f != 0:
                    out.append(Slot("inertial", i, c, -1, f))
        for i, jt in enumerate(d.joints):
            pi = standard_parameters(jt.link)
            for a in range(3):
                if d.gravity[a] == 0:
                    continue
                for c in range(4):
                    if pi[c] != 0:
                        out.append(Slot("gravity", i, c, a, pi[c] * d.gravity[a]))
        for j in range(self.n):
            if m.rotor_inertia[j, j] != 0:
                out.append(Slot("rotor", j, -1, -1, m.rotor_inertia[j, j]))
            if m.damping[j, j] != 0:
                out.append(Slot("damping", j, -1, -1, m.damping[j, j]))
        return out

    def rows_of(self, slot: Slot) -> range:
        """Rows of the torque a slot acts on: every row for a link, its own joint's for a motor."""
        return range(self.n) if slot.kind in ("inertial", "gravity") else range(slot.index, slot.index + 1)

    def _columns(self, linear: set) -> list[Column]:
        cols: dict[tuple, Column] = {}
        order = {k: i for i, k in enumerate(self.parameter_names)}
        scale = self.model.voltage_scale
        for t, slot in enumerate(self.slots):
            for j in self.rows_of(slot):
                for key, coeff in laurent_terms(scale[j] * slot.factor, linear).items():
                    key = tuple(sorted(((s.name, e) for s, e in key), key=lambda ke: order[ke[0]]))
                    cols.setdefault(key, Column(key)).terms.append((j, t, coeff))
        return [cols[k] for k in sorted(cols, key=lambda k: tuple((order[n], float(e)) for n, e in k))]

    # --- the symbolic form (tests) -------------------------------------------------------------
    def monomials(self) -> list[sp.Expr]:
        return [c.monomial(self.symbols) for c in self.columns]

    @cached_property
    def _kinematics(self):
        m = self.model
        frames = m.frames
        Jo = [o.jacobian(m.q) for _, o in frames]
        Jw = [m.angular_jacobian(i) for i in range(self.n)]
        return frames, Jo, Jw

    def symbolic_slot_columns(self) -> list[sp.Matrix]:
        """Each slot's column (n x 1) from the Lagrangian in SymPy: the energy of one standard
        parameter, l(q, qd), gives d/dt dl/dqd - dl/dq (Lagrange's equations, [R] eqs. 24-29
        applied term by term). Independent of the Newton-Euler columns the C is generated from;
        costly for long chains (tests use it on the shipped 1-3 joint models)."""
        m = self.model
        q, qd, qdd = m.q, m.qd, m.qdd
        frames, Jo, Jw = self._kinematics
        out = []
        for s in self.slots:
            if s.kind == "rotor":
                col = sp.zeros(self.n, 1)
                col[s.index] = qdd[s.index]
                out.append(col)
                continue
            if s.kind == "damping":
                col = sp.zeros(self.n, 1)
                col[s.index] = qd[s.index]
                out.append(col)
                continue
            R, o = frames[s.index]
            v = Jo[s.index] * qd
            w = Jw[s.index] * qd
            if s.kind == "gravity":
                # potential part of L: + g_a (m o_a + (R h)_a); the slot's factor carries pi_c g_a
                ell = o[s.axis] if s.comp == 0 else (R[:, s.comp - 1])[s.axis]
                out.append(-sp.Matrix([ell]).jacobian(q).T)
                continue
            if s.comp == 0:
                ell = (v.T * v)[0] / 2
            elif s.comp < 4:
                ell = (v.T * w.cross(R[:, s.comp - 1]))[0]
            else:
                a, b = INERTIA_ENTRIES[s.comp - 4]
                E = sp.zeros(3, 3)
                E[a, b] = E[b, a] = 1
                ell = (w.T * R * E * R.T * w)[0] / 2
            dl_dqd = sp.Matrix([ell]).jacobian(qd).T
            ddt = dl_dqd.jacobian(q) * qd + dl_dqd.jacobian(qd) * qdd
            out.append(ddt - sp.Matrix([ell]).jacobian(q).T)
        return out

    def symbolic_matrix(self, slot_columns: list[sp.Matrix] | None = None) -> sp.Matrix:
        """Y (n x columns) in SymPy: sum over each column's terms of coefficient x slot column."""
        cols = self.symbolic_slot_columns() if slot_columns is None else slot_columns
        Y = sp.zeros(self.n, len(self.columns))
        for k, c in enumerate(self.columns):
            for j, t, coeff in c.terms:
                Y[j, k] += coeff * cols[t][j]
        return Y


def standard_parameters(link) -> list[sp.Expr]:
    """(m, m c, I^O entries) of a link about its joint origin, in the joint frame.

    Parameters
    ----------
    link : Link
        The link (:class:`fopid.derive.sources.model_file.Link`): mass [kg], centre of mass [m],
        inertia about the centre of mass [kg m^2].

    Returns
    -------
    list of sympy.Expr
        The ten values of :data:`STANDARD`: [kg], [kg m] x 3, [kg m^2] x 6.
    """
    m, c, Ic = link.mass, link.com, link.inertia
    IO = Ic + m * ((c.T * c)[0] * sp.eye(3) - c * c.T)
    return [m, m * c[0], m * c[1], m * c[2]] + [IO[a, b] for a, b in INERTIA_ENTRIES]
