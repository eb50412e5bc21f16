"""Finite-dimensional approximations of s^nu, derived symbolically.

- Maione's continued-fraction approximation, Lino & Maione [L] eqs. 3-8:
  s^nu ~ alpha_N(nu, s)/beta_N(nu, s), both of degree N, with
  alpha_Nj(nu) = (-1)^j B(N, j) (nu + j + 1)_(N - j) (nu - N)_(j) and
  beta_Nj = alpha_N,N-j; exact polynomials in nu. As printed it is centred at
  1 rad/s; :func:`maione` adds a frequency-scaling centre w0 (s -> s/w0, gain w0^nu).
- Oustaloup's recursive distribution of 2N + 1 zeros and poles on [w_b, w_h]:
  s^nu ~ w_h^nu prod_k (s + w'_k)/(s + w_k), w'_k = w_b (w_h/w_b)^((k + N + (1 - nu)/2)/(2N + 1)),
  w_k = w_b (w_h/w_b)^((k + N + (1 + nu)/2)/(2N + 1)), k = -N..N.
- The refined (modified) Oustaloup filter of Xue, Zhao & Chen (2006): the
  Oustaloup product times (d s^2 + b w_h s)/(d (1 - nu) s^2 + b w_h s + d nu) with
  b = 10, d = 9. That correction is stated for a band symmetric about 1 rad/s;
  here it is applied on the band normalised by its geometric centre w_c and scaled
  back (s -> s/w_c, gain w_c^nu), so that it works on any band; for nu < 0 it is the
  reciprocal of the filter for -nu (the correction needs 0 < nu < 1).
- Grunwald-Letnikov weights w_j = (-1)^j binomial(nu, j), by the recursion
  w_0 = 1, w_j = w_(j-1) (1 - (nu + 1)/j).
"""
from __future__ import annotations

import sympy as sp

__all__ = ["GL_WEIGHT_RATIO", "MAIONE_ALPHA", "N_sym", "OUSTALOUP_GAIN", "OUSTALOUP_POLE", "OUSTALOUP_ZERO",
           "REFINED_B", "REFINED_D", "REFINED_FACTOR", "gl_weights", "j_sym", "k_sym", "maione",
           "maione_coefficients", "nu", "oustaloup", "refined_oustaloup", "s", "w_0", "w_b", "w_h"]

nu = sp.Symbol("nu", real=True)
s = sp.Symbol("s")
N_sym, j_sym, k_sym = sp.symbols("N j k", integer=True)
w_b, w_h, w_0 = sp.symbols("w_b w_h w_0", positive=True)

#: [L] eq. 6 with Pochhammer symbols (eqs. 7, 8) as rising factorials.
MAIONE_ALPHA = (-1) ** j_sym * sp.binomial(N_sym, j_sym) * sp.RisingFactorial(nu + j_sym + 1, N_sym - j_sym) \
    * sp.RisingFactorial(nu - N_sym, j_sym)

#: Oustaloup zero w'_k and pole w_k.
OUSTALOUP_ZERO = w_b * (w_h / w_b) ** ((k_sym + N_sym + (1 - nu) / 2) / (2 * N_sym + 1))
OUSTALOUP_POLE = w_b * (w_h / w_b) ** ((k_sym + N_sym + (1 + nu) / 2) / (2 * N_sym + 1))
OUSTALOUP_GAIN = w_h**nu

#: Xue-Zhao-Chen correction factor of the refined Oustaloup filter (band symmetric about 1 rad/s).
REFINED_B, REFINED_D = sp.Integer(10), sp.Integer(9)
REFINED_FACTOR = (REFINED_D * s**2 + REFINED_B * w_h * s) / (
    REFINED_D * (1 - nu) * s**2 + REFINED_B * w_h * s + REFINED_D * nu)

#: Ratio w_j / w_(j-1) of the Grunwald-Letnikov weights.
GL_WEIGHT_RATIO = 1 - (nu + 1) / j_sym


def maione_coefficients(N: int, order=nu) -> tuple[list[sp.Expr], list[sp.Expr]]:
    """Maione's coefficients ([L] eqs. 6-8): numerator and denominator, highest power first.

    Parameters
    ----------
    N : int
        The degree, >= 1.
    order : sympy.Expr or float
        The order nu (default the symbol :data:`nu`: polynomials in nu).

    Returns
    -------
    alpha : list of sympy.Expr
        alpha_N0..alpha_NN, the numerator's coefficients.
    beta : list of sympy.Expr
        beta_N0..beta_NN = alpha reversed, the denominator's.

    Raises
    ------
    ValueError
        If ``N`` is not an integer >= 1.

    Examples
    --------
    >>> from fopid.derive.symbolic.approximations import maione_coefficients
    >>> import sympy as sp
    >>> maione_coefficients(1, sp.Rational(1, 2))
    ([3/2, 1/2], [1/2, 3/2])
    """
    if int(N) != N or N < 1:
        raise ValueError(f"N: {N!r} is out of range; allowed: integer >= 1")
    alpha = [sp.expand(sp.expand_func(MAIONE_ALPHA.subs({N_sym: N, j_sym: j}).subs(nu, order)))
             for j in range(N + 1)]
    return alpha, alpha[::-1]


def maione(N: int, order=nu, center=1) -> sp.Expr:
    """Maione's approximation of s^order ([L] eqs. 3-8) as a rational function of s.

    Parameters
    ----------
    N : int
        The degree of numerator and denominator, >= 1.
    order : sympy.Expr or float
        The order nu (default the symbol :data:`nu`).
    center : sympy.Expr or float
        The centre frequency [rad/s] (s -> s/center, gain center^order); [L] prints it at 1.

    Returns
    -------
    sympy.Expr
        A rational function of the module's symbol :data:`s`.

    Raises
    ------
    ValueError
        If ``N`` is not an integer >= 1.
    """
    a, b = maione_coefficients(N, order)
    x = s / center
    num = sum(c * x ** (N - i) for i, c in enumerate(a))
    den = sum(c * x ** (N - i) for i, c in enumerate(b))
    return center**order * num / den


def oustaloup(N: int, order, band) -> sp.Expr:
    """Oustaloup's approximation of s^order on a band, 2N + 1 zeros and poles.

    Parameters
    ----------
    N : int
        The number of zero-pole pairs on each side of the centre (2N + 1 in all).
    order : sympy.Expr or float
        The order nu.
    band : tuple of (float, float)
        The band (w_b, w_h) [rad/s].

    Returns
    -------
    sympy.Expr
        w_h^nu prod_k (s + w'_k)/(s + w_k), in the module's symbol :data:`s`.
    """
    lo, hi = band
    subs = {N_sym: N, nu: order, w_b: lo, w_h: hi}
    prod = sp.Integer(1)
    for k in range(-N, N + 1):
        prod *= (s + OUSTALOUP_ZERO.subs(subs).subs(k_sym, k)) / (s + OUSTALOUP_POLE.subs(subs).subs(k_sym, k))
    return OUSTALOUP_GAIN.subs(subs) * prod


def refined_oustaloup(N: int, order, band) -> sp.Expr:
    """Refined Oustaloup filter (Xue, Zhao & Chen) of s^order on a band (see the module docstring).

    Parameters
    ----------
    N : int
        The number of zero-pole pairs on each side of the centre.
    order : sympy.Expr or float
        The order nu, |nu| < 1 (nu < 0: the reciprocal of the filter of -nu).
    band : tuple of (float, float)
        The band (w_b, w_h) [rad/s]; the correction is applied about its geometric centre.

    Returns
    -------
    sympy.Expr
        A rational function of the module's symbol :data:`s`.
    """
    order = sp.sympify(order)
    if order < 0:
        return 1 / refined_oustaloup(N, -order, band)
    lo, hi = (sp.sympify(b) for b in band)
    wc = sp.sqrt(lo * hi)
    core = REFINED_FACTOR.subs({nu: order, w_h: hi / wc}) * oustaloup(N, order, (lo / wc, hi / wc))
    return wc**order * core.subs(s, s / wc)


def gl_weights(L: int, order=nu) -> list[sp.Expr]:
    """w_0..w_L of the Grunwald-Letnikov operator, w_j = (-1)^j binomial(order, j).

    Parameters
    ----------
    L : int
        The memory length (number of past samples), >= 0.
    order : sympy.Expr or float
        The order nu (default the symbol :data:`nu`).

    Returns
    -------
    list of sympy.Expr
        L + 1 weights, by the recursion w_j = w_(j-1) (1 - (nu + 1)/j).

    Examples
    --------
    >>> from fopid.derive.symbolic.approximations import gl_weights
    >>> gl_weights(2, 1)
    [1, -1, 0]
    """
    w = [sp.Integer(1)]
    for j in range(1, L + 1):
        w.append(sp.expand(w[-1] * GL_WEIGHT_RATIO.subs({nu: order, j_sym: j})))
    return w
