"""Exact fractional operators (fopid.derive.symbolic.fractional) against mpmath quadrature of
their defining integrals, the Laplace rule of Lino & Maione eq. 2, and the closed
forms behind Rojas-Moreno & Jara-Sandoval's Section IV programs."""
from __future__ import annotations

import mpmath
import pytest
import sympy as sp

from fopid.derive.symbolic import fractional as fr

t = fr.t


@pytest.fixture(autouse=True)
def _precision():
    with mpmath.workdps(30):
        yield


def quad_rl_integral(f, lam, x):
    """1/Gamma(lam) int_0^x (x - tau)^(lam - 1) f(tau) dtau by tanh-sinh quadrature, after the
    substitution v = (x - tau)^lam that removes the kernel's endpoint singularity."""
    return mpmath.quad(lambda v: f(x - v ** (1 / lam)), [0, x**lam]) / (lam * mpmath.gamma(lam))


def quad_rl_derivative(f, alpha, x):
    m = int(mpmath.ceil(alpha))
    return mpmath.diff(lambda y: quad_rl_integral(f, m - alpha, y), x, m)


def quad_caputo(f, alpha, x):
    m = int(mpmath.ceil(alpha))
    fm = lambda u: mpmath.diff(f, u, m)  # noqa: E731
    return quad_rl_integral(fm, m - alpha, x)


def as_mp(expr):
    return sp.lambdify(t, expr, modules="mpmath")


FUNCS = {
    "const": sp.Integer(3),
    "t": t,
    "t^2": t**2,
    "sqrt t": sp.sqrt(t),
    "poly": 2 - 3 * t + sp.Rational(1, 2) * t**3,
    "t^-1/2": t ** sp.Rational(-1, 2),
}
ORDERS = [sp.Rational(3, 10), sp.Rational(1, 2), sp.Rational(4, 5), sp.Rational(7, 5)]


@pytest.mark.parametrize("name", FUNCS)
@pytest.mark.parametrize("lam", ORDERS)
def test_rl_integral_matches_quadrature(name, lam):
    f = FUNCS[name]
    closed = as_mp(fr.rl_integral(f, lam))
    for x in (mpmath.mpf("0.5"), mpmath.mpf(2)):
        ref = quad_rl_integral(as_mp(f), mpmath.mpf(lam), x)
        assert abs(closed(x) - ref) <= 1e-15 * max(1, abs(ref))


@pytest.mark.parametrize("name", ["const", "t", "t^2", "sqrt t", "poly"])
@pytest.mark.parametrize("alpha", ORDERS)
def test_rl_derivative_matches_quadrature(name, alpha):
    f = FUNCS[name]
    closed = as_mp(fr.rl_derivative(f, alpha))
    for x in (mpmath.mpf("0.5"), mpmath.mpf(2)):
        ref = quad_rl_derivative(as_mp(f), mpmath.mpf(alpha), x)
        assert abs(closed(x) - ref) <= 1e-12 * max(1, abs(ref))


@pytest.mark.parametrize("name", ["const", "t", "t^2", "poly"])
@pytest.mark.parametrize("alpha", ORDERS)
def test_caputo_derivative_matches_quadrature(name, alpha):
    f = FUNCS[name]
    closed = as_mp(fr.caputo_derivative(f, alpha))
    x = mpmath.mpf("1.5")
    ref = quad_caputo(as_mp(f), mpmath.mpf(alpha), x)
    assert abs(closed(x) - ref) <= 1e-12 * max(1, abs(ref))


def test_known_values():
    half = sp.Rational(1, 2)
    assert sp.simplify(fr.rl_derivative(1, half) - 1 / sp.sqrt(sp.pi * t)) == 0
    assert fr.caputo_derivative(5, half) == 0
    assert sp.simplify(fr.rl_derivative(t ** sp.Rational(-1, 2), half)) == 0  # D^1/2 t^-1/2 = 0
    assert sp.simplify(fr.rl_integral(t, 1) - t**2 / 2) == 0  # integer order = ordinary integral
    assert sp.simplify(fr.rl_derivative(fr.rl_integral(t**2, half), half) - t**2) == 0


def test_step_input():
    """I^lam H(t - 1) = (t - 1)^lam H(t - 1)/Gamma(lam + 1), against quadrature at t = 2.5."""
    lam = sp.Rational(2, 5)
    closed = fr.rl_integral(3 * sp.Heaviside(t - 1), lam)
    # the step's jump at tau = 1 is an interval end for the quadrature: split there
    x, lam_mp = mpmath.mpf("2.5"), mpmath.mpf(lam)
    ref = 3 * mpmath.quad(lambda v: 1, [0, (x - 1) ** lam_mp]) / (lam_mp * mpmath.gamma(lam_mp))
    assert abs(closed.subs(t, sp.Rational(5, 2)).evalf(30) - ref) < 1e-20
    assert closed.subs(t, sp.Rational(1, 2)) == 0


def test_symbolic_order():
    nu = sp.Symbol("nu", positive=True)
    e = fr.rl_integral(t, nu)
    assert sp.simplify(e - t ** (1 + nu) / sp.gamma(2 + nu)) == 0
    d = fr.rl_derivative_m(t**2, nu, 1)
    assert sp.simplify(d - 2 * t ** (2 - nu) / sp.gamma(3 - nu)) == 0


@pytest.mark.parametrize("f, order, m", [
    (1 + t, sp.Rational(1, 3), 1),
    (t**2 + 3 * t, sp.Rational(1, 2), 1),
    (1 + t + t**2, sp.Rational(3, 2), 2),
    (2 - t**3, sp.Rational(4, 5), 1),
])
def test_laplace_rule_of_lino_maione_eq2(f, order, m):
    s = sp.Symbol("s", positive=True)
    lhs = sp.laplace_transform(fr.caputo_derivative(f, order), t, s, noconds=True)
    F = sp.laplace_transform(f, t, s, noconds=True)
    assert sp.simplify(lhs - fr.laplace_rule(F, f, order, m, s)) == 0


def test_bad_orders_are_rejected():
    with pytest.raises(ValueError, match="order"):
        fr.rl_integral(t, 0)
    with pytest.raises(ValueError, match="order"):
        fr.rl_derivative(t, -sp.Rational(1, 2))
    with pytest.raises(ValueError, match="k > -1"):
        fr.rl_integral(t**-2, sp.Rational(1, 2))


# --- Rojas-Moreno & Jara-Sandoval, Section IV -------------------------------------------

def test_printed_Rd_is_the_rl_half_derivative_of_r_minus_tau():
    exact = fr.rojas_Rd(sp.Rational(1, 2))
    c = fr.rojas_exact_constants()
    # exact form: (1/(3 sqrt(pi))) (3r - 2T)/sqrt(T) - (4/(3 sqrt(pi))) sqrt(T)
    form = c["0.1880"] * (3 * fr.r_ref - 2 * fr.T) / sp.sqrt(fr.T) - c["0.7522"] * sp.sqrt(fr.T)
    assert sp.simplify(exact - form) == 0
    for printed, value in c.items():  # the printed digits are the exact constants truncated (not rounded)
        assert mpmath.floor(sp.N(value, 20) * 10**4) / 10**4 == mpmath.mpf(printed)


def test_printed_Ri_is_the_rl_half_integral_of_r_minus_tau():
    exact = fr.rojas_Ri(sp.Rational(1, 2))
    c = fr.rojas_exact_constants()
    assert sp.simplify(exact - c["0.3761"] * sp.sqrt(fr.T) * (3 * fr.r_ref - 2 * fr.T)) == 0
    num = {fr.r_ref: sp.Rational(1, 2), fr.T: sp.Rational(3, 10)}
    assert abs(float(exact.subs(num)) - float(fr.rojas_Ri_printed().subs(num))) < 1e-4


def test_matlab_programs_literally():
    """DFRL.m: diff(int((T - y)^-a (r - y)/gamma(1 - a), y, 0, T)) for its orders Vd; IFRL.m likewise for Vi,
    by quadrature, against the closed forms for general order."""
    r, T = mpmath.mpf("0.7"), mpmath.mpf("0.4")
    for a in (".1", ".2", ".3", ".4", ".5", ".6", ".7", ".8", ".98"):
        a_mp = mpmath.mpf(a)
        # int_0^T (T - y)^-a (r - y) dy with v = (T - y)^(1 - a) removing the endpoint singularity
        lit = mpmath.diff(lambda TT: mpmath.quad(lambda v: r - TT + v ** (1 / (1 - a_mp)), [0, TT ** (1 - a_mp)])
                          / ((1 - a_mp) * mpmath.gamma(1 - a_mp)), T)
        closed = fr.rojas_Rd(sp.Rational(a)).subs({fr.r_ref: sp.Rational("0.7"), fr.T: sp.Rational("0.4")})
        assert abs(lit - sp.N(closed, 30)) < 1e-12
    for lam in (".1", ".3", ".5", ".7", ".9", "1"):
        l_mp = mpmath.mpf(lam)
        lit = mpmath.quad(lambda v: r - T + v ** (1 / l_mp), [0, T**l_mp]) / (l_mp * mpmath.gamma(l_mp))
        closed = fr.rojas_Ri(sp.Rational(lam)).subs({fr.r_ref: sp.Rational("0.7"), fr.T: sp.Rational("0.4")})
        assert abs(lit - sp.N(closed, 30)) < 1e-15


def test_paper_terms_depend_on_time_and_reference_only():
    """The printed Rd, Ri contain no measured output: they are feedforward functions of (T, r)."""
    for e in (fr.rojas_Rd(sp.Rational(1, 2)), fr.rojas_Ri(sp.Rational(1, 2)), fr.rojas_Rd_printed(),
              fr.rojas_Ri_printed()):
        assert e.free_symbols == {fr.r_ref, fr.T}
    # the true half-derivative of an error e(t) = r - y(t) with y = r (1 - exp(-t)) differs
    r = sp.Rational(1, 2)
    y = lambda u: r * (1 - mpmath.exp(-u))  # noqa: E731
    true = quad_rl_derivative(lambda u: r - y(u), mpmath.mpf("0.5"), mpmath.mpf(1))
    paper = fr.rojas_Rd(sp.Rational(1, 2)).subs({fr.r_ref: r, fr.T: 1})
    assert abs(true - sp.N(paper)) > 0.1


def test_printed_integral_term_changes_sign_at_T_equal_1_5_r():
    """Ri = (2/(3 sqrt(pi))) sqrt(T) (3r - 2T) turns negative for T > 3r/2, whatever the error."""
    Ri = fr.rojas_Ri(sp.Rational(1, 2))
    r = sp.Rational(1, 2)
    assert Ri.subs({fr.r_ref: r, fr.T: sp.Rational(3, 4)}) == 0
    assert Ri.subs({fr.r_ref: r, fr.T: 1}) < 0 < Ri.subs({fr.r_ref: r, fr.T: sp.Rational(1, 2)})
