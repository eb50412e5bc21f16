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
    """Riemann-Liouville integral I^order f(t) from 0 ([R] eq. 9, b = 0), order > 0."""
    lam = _order(order)
    terms = _terms(sp.sympify(f))
    if terms is not None:
        return sp.Add(*[_power_rule(c, k, a, lam) for c, k, a in terms])
    integrand = (t - tau) ** (lam - 1) * sp.sympify(f).subs(t, tau)
    return sp.simplify(sp.integrate(integrand, (tau, 0, t)) / sp.gamma(lam))


def rl_derivative(f, order) -> sp.Expr:
    """Riemann-Liouville derivative D^order f(t) = d^m/dt^m I^(m - order) f ([R] eqs. 11-12, 23)."""
    alpha = _order(order)
    m = sp.ceiling(alpha) if alpha.is_number else None
    if m is None:
        raise ValueError("order: a symbolic order needs rl_derivative_m(f, order, m) with m = ceil(order)")
    return rl_derivative_m(f, alpha, int(m))


def rl_derivative_m(f, alpha, m: int) -> sp.Expr:
    """D^alpha f = d^m/dt^m I^(m - alpha) f for a given integer m with m - 1 < alpha <= m."""
    if m - alpha == 0:
        return sp.diff(sp.sympify(f), t, m)
    return sp.expand(sp.diff(rl_integral(f, m - alpha), t, m))


def caputo_derivative(f, order, m: int | None = None) -> sp.Expr:
    """Caputo derivative I^(m - order) f^(m) (t) ([L] eq. 1, corrected), m = ceil(order)."""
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
    """Right-hand side of [L] eq. 2: s^nu F(s) - sum_{k<m} f^(k)(0) s^(nu - k - 1)."""
    return s**order * F - sum(sp.diff(f, t, k).subs(t, 0) * s ** (order - k - 1) for k in range(m))


# --- the closed forms of [R] Section IV -------------------------------------------------
r_ref, T = sp.symbols("r T", positive=True)


def rojas_Rd(alpha) -> sp.Expr:
    """What [R]'s DFRL.m computes: d/dT int_0^T (T - y)^(-alpha)/Gamma(1 - alpha) (r - y) dy.

    The program integrates over y, the symbol it also uses for the controlled output;
    so the result is the RL derivative of f(tau) = r - tau at time T: a function of T
    and r only, i.e. feedforward, not fractional feedback of the measured error.
    """
    return rl_derivative_m(r_ref - t, sp.sympify(alpha), 1).subs(t, T)


def rojas_Ri(lam) -> sp.Expr:
    """What [R]'s IFRL.m computes: int_0^T (T - y)^(lam - 1)/Gamma(lam) (r - y) dy = I^lam (r - tau)(T)."""
    return rl_integral(r_ref - t, lam).subs(t, T)


def rojas_Rd_printed() -> sp.Expr:
    """[R] Section IV and V, alpha = 0.5: Rd = 0.1880 (3r - 2T)/sqrt(T) - 0.7522 sqrt(T)."""
    return sp.Float("0.1880") * (3 * r_ref - 2 * T) / sp.sqrt(T) - sp.Float("0.7522") * sp.sqrt(T)


def rojas_Ri_printed() -> sp.Expr:
    """[R] Section IV and V, lambda = 0.5: Ri = 0.3761 sqrt(T) (3r - 2T)."""
    return sp.Float("0.3761") * sp.sqrt(T) * (3 * r_ref - 2 * T)


def rojas_exact_constants() -> dict[str, sp.Expr]:
    """The printed four-digit constants as exact numbers: 1/(3 sqrt(pi)), 4/(3 sqrt(pi)), 2/(3 sqrt(pi))."""
    return {"0.1880": 1 / (3 * sp.sqrt(sp.pi)), "0.7522": 4 / (3 * sp.sqrt(sp.pi)),
            "0.3761": 2 / (3 * sp.sqrt(sp.pi))}
