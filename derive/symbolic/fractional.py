"""Exact fractional operators as SymPy operations.

- Riemann-Liouville integral of order lambda > 0, lower limit 0
  (Rojas-Moreno & Jara-Sandoval [R] eq. 9 with b = 0; eq. 21 with its misprint corrected):
      I^lambda f(t) = 1/Gamma(lambda) int_0^t (t - tau)^(lambda - 1) f(tau) dtau
- Riemann-Liouville derivative of order alpha > 0, m = ceil(alpha) ([R] eqs. 11, 12, 23):
      D^alpha f(t) = d^m/dt^m I^(m - alpha) f(t)
- Caputo derivative ([L] eq. 1, with the m-th derivative of f that the printed
  equation omits, see docs/errata.md):
      C_D^alpha f(t) = I^(m - alpha) f^(m)(t)

Closed forms are exact for the inputs a test can check: sums of c t^k (k > -1, any
real k, symbolic coefficients) and steps c Heaviside(t - a); anything else falls
back to SymPy's integration of the defining integral.
"""
from __future__ import annotations

import sympy as sp

__all__ = ["T", "caputo_derivative", "laplace_rule", "r_ref", "rl_derivative", "rl_derivative_m", "rl_integral",
           "rojas_Rd", "rojas_Rd_printed", "rojas_Ri", "rojas_Ri_printed", "rojas_exact_constants", "t", "tau"]

t = sp.Symbol("t", positive=True)
tau = sp.Symbol("tau", positive=True)


def _order(order, name: str = "order") -> sp.Expr:
    order = sp.sympify(order)
    if order.is_number and not (order > 0):
        raise ValueError(f"{name}: {order} is out of range; allowed: > 0")
    return order


def _terms(f: sp.Expr):
    """Split f into (c, k, a) with term = c (t - a)^k Heaviside(t - a) (a = 0: plain power)."""
    out = []
    for term in sp.Add.make_args(sp.expand(f)):
        c, rest = term.as_independent(t, as_Add=False)
        if rest == 1:
            out.append((c, sp.Integer(0), sp.Integer(0)))
        elif rest == t:
            out.append((c, sp.Integer(1), sp.Integer(0)))
        elif rest.is_Pow and rest.base == t and not rest.exp.has(t):
            out.append((c, rest.exp, sp.Integer(0)))
        elif isinstance(rest, sp.Heaviside) and sp.Poly(rest.args[0], t).degree() == 1 and rest.args[0].coeff(t) == 1:
            out.append((c, sp.Integer(0), -rest.args[0].subs(t, 0)))
        else:
            return None
    return out


def _power_rule(c, k, a, lam):
    """I^lam of c (t - a)^k H(t - a) = c Gamma(k + 1)/Gamma(k + 1 + lam) (t - a)^(k + lam) H(t - a)."""
    if k.is_number and not (k > -1):
        raise ValueError(f"power t^{k} is not integrable at 0; allowed: k > -1")
    val = c * sp.gamma(k + 1) / sp.gamma(k + 1 + lam)
    if a == 0:
        return val * t ** (k + lam)
    return val * (t - a) ** (k + lam) * sp.Heaviside(t - a)


def rl_integral(f, order) -> sp.Expr:
    """Riemann-Liouville integral I^order f(t) from 0 ([R] eq. 9 with b = 0).

    Exact for sums of c t^k (k > -1) and steps c Heaviside(t - a); any other ``f`` goes to SymPy's
    integration of the defining integral.

    Parameters
    ----------
    f : sympy.Expr
        A function of the module's time symbol :data:`t`.
    order : sympy.Expr or float
        The order lambda, > 0 (a symbol is taken as positive).

    Returns
    -------
    sympy.Expr
        I^order f, a function of :data:`t`.

    Raises
    ------
    ValueError
        If a numeric order is not > 0, or ``f`` has a power t^k with k <= -1.

    Examples
    --------
    >>> from fopid.derive.symbolic.fractional import rl_integral, t
    >>> import sympy as sp
    >>> rl_integral(1, sp.Rational(1, 2)) == 2 * sp.sqrt(t) / sp.sqrt(sp.pi)
    True
    """
    lam = _order(order)
    terms = _terms(sp.sympify(f))
    if terms is not None:
        return sp.Add(*[_power_rule(c, k, a, lam) for c, k, a in terms])
    integrand = (t - tau) ** (lam - 1) * sp.sympify(f).subs(t, tau)
    return sp.simplify(sp.integrate(integrand, (tau, 0, t)) / sp.gamma(lam))


def rl_derivative(f, order) -> sp.Expr:
    """Riemann-Liouville derivative D^order f(t) = d^m/dt^m I^(m - order) f ([R] eqs. 11-12, 23).

    Parameters
    ----------
    f : sympy.Expr
        A function of the module's time symbol :data:`t`.
    order : sympy.Expr or float
        The order alpha, a number > 0 (m = ceil(alpha)); for a symbolic order use
        :func:`rl_derivative_m`.

    Returns
    -------
    sympy.Expr
        D^order f, a function of :data:`t`.

    Raises
    ------
    ValueError
        If the order is not > 0 or is symbolic.

    Examples
    --------
    >>> from fopid.derive.symbolic.fractional import rl_derivative, t
    >>> import sympy as sp
    >>> rl_derivative(t, sp.Rational(1, 2)) == 2 * sp.sqrt(t) / sp.sqrt(sp.pi)
    True
    """
    alpha = _order(order)
    m = sp.ceiling(alpha) if alpha.is_number else None
    if m is None:
        raise ValueError("order: a symbolic order needs rl_derivative_m(f, order, m) with m = ceil(order)")
    return rl_derivative_m(f, alpha, int(m))


def rl_derivative_m(f, alpha, m: int) -> sp.Expr:
    """D^alpha f = d^m/dt^m I^(m - alpha) f for a given integer m with m - 1 < alpha <= m.

    Parameters
    ----------
    f : sympy.Expr
        A function of the module's time symbol :data:`t`.
    alpha : sympy.Expr or float
        The order (may be symbolic).
    m : int
        The integer order of the outer derivative, m - 1 < alpha <= m (not checked).

    Returns
    -------
    sympy.Expr
        D^alpha f, a function of :data:`t` (the plain m-th derivative when alpha = m).
    """
    if m - alpha == 0:
        return sp.diff(sp.sympify(f), t, m)
    return sp.expand(sp.diff(rl_integral(f, m - alpha), t, m))


def caputo_derivative(f, order, m: int | None = None) -> sp.Expr:
    """Caputo derivative I^(m - order) f^(m)(t) ([L] eq. 1, corrected: docs/errata.md).

    Parameters
    ----------
    f : sympy.Expr
        A function of the module's time symbol :data:`t`.
    order : sympy.Expr or float
        The order nu, > 0.
    m : int, optional
        ceil(order); required when the order is symbolic.

    Returns
    -------
    sympy.Expr
        The Caputo derivative, a function of :data:`t`.

    Raises
    ------
    ValueError
        If a numeric order is not > 0, or a symbolic order comes without ``m``.

    Examples
    --------
    >>> from fopid.derive.symbolic.fractional import caputo_derivative
    >>> caputo_derivative(5, 0.5)
    0
    """
    alpha = _order(order)
    if m is None:
        if not alpha.is_number:
            raise ValueError("order: a symbolic order needs m = ceil(order)")
        m = int(sp.ceiling(alpha))
    fm = sp.diff(sp.sympify(f), t, m)
    if m - alpha == 0:
        return fm
    if fm == 0:
        return sp.Integer(0)
    return sp.expand(rl_integral(fm, m - alpha))


def laplace_rule(F, f, order, m: int, s) -> sp.Expr:
    """Right-hand side of [L] eq. 2: s^nu F(s) - sum_{k<m} f^(k)(0) s^(nu - k - 1).

    Parameters
    ----------
    F : sympy.Expr
        The Laplace transform of ``f``.
    f : sympy.Expr
        The function of :data:`t` (its derivatives at 0 are the initial conditions).
    order : sympy.Expr or float
        The order nu.
    m : int
        The number of initial conditions, ceil(nu).
    s : sympy.Symbol
        The Laplace variable [1/s].

    Returns
    -------
    sympy.Expr
        The transform of the Riemann-Liouville derivative of ``f``, by the rule.
    """
    return s**order * F - sum(sp.diff(f, t, k).subs(t, 0) * s ** (order - k - 1) for k in range(m))


# --- the closed forms of [R] Section IV -------------------------------------------------
r_ref, T = sp.symbols("r T", positive=True)


def rojas_Rd(alpha) -> sp.Expr:
    """What [R]'s DFRL.m computes: d/dT int_0^T (T - y)^(-alpha)/Gamma(1 - alpha) (r - y) dy.

    The program integrates over y, the symbol it also uses for the controlled output; so the result
    is the RL derivative of f(tau) = r - tau at time T: a function of T and r only, i.e.
    feedforward, not fractional feedback of the measured error.

    Parameters
    ----------
    alpha : sympy.Expr or float
        The derivative's order, 0 < alpha <= 1.

    Returns
    -------
    sympy.Expr
        A function of the symbols :data:`r_ref` and :data:`T`.
    """
    return rl_derivative_m(r_ref - t, sp.sympify(alpha), 1).subs(t, T)


def rojas_Ri(lam) -> sp.Expr:
    """What [R]'s IFRL.m computes: int_0^T (T - y)^(lam - 1)/Gamma(lam) (r - y) dy = I^lam (r - tau)(T).

    Parameters
    ----------
    lam : sympy.Expr or float
        The integral's order, > 0.

    Returns
    -------
    sympy.Expr
        A function of the symbols :data:`r_ref` and :data:`T`.

    Raises
    ------
    ValueError
        If a numeric order is not > 0.
    """
    return rl_integral(r_ref - t, lam).subs(t, T)


def rojas_Rd_printed() -> sp.Expr:
    """[R] Sections IV and V, alpha = 0.5: Rd = 0.1880 (3r - 2T)/sqrt(T) - 0.7522 sqrt(T).

    Returns
    -------
    sympy.Expr
        The printed closed form, with its four-digit constants, in :data:`r_ref` and :data:`T`.
    """
    return sp.Float("0.1880") * (3 * r_ref - 2 * T) / sp.sqrt(T) - sp.Float("0.7522") * sp.sqrt(T)


def rojas_Ri_printed() -> sp.Expr:
    """[R] Sections IV and V, lambda = 0.5: Ri = 0.3761 sqrt(T) (3r - 2T).

    Returns
    -------
    sympy.Expr
        The printed closed form, with its four-digit constant, in :data:`r_ref` and :data:`T`.
    """
    return sp.Float("0.3761") * sp.sqrt(T) * (3 * r_ref - 2 * T)


def rojas_exact_constants() -> dict[str, sp.Expr]:
    """The printed four-digit constants as exact numbers: 1/(3 sqrt(pi)), 4/(3 sqrt(pi)), 2/(3 sqrt(pi)).

    Returns
    -------
    dict of str to sympy.Expr
        Each printed constant (``"0.1880"``, ``"0.7522"``, ``"0.3761"``) and its exact value.

    Examples
    --------
    >>> from fopid.derive.symbolic.fractional import rojas_exact_constants
    >>> round(float(rojas_exact_constants()["0.3761"]), 4)
    0.3761
    """
    return {"0.1880": 1 / (3 * sp.sqrt(sp.pi)), "0.7522": 4 / (3 * sp.sqrt(sp.pi)),
            "0.3761": 2 / (3 * sp.sqrt(sp.pi))}
