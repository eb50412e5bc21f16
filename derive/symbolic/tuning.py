"""Loop-shaping tuning of PI^nu position controllers for DC servos (Lino & Maione [L], eqs. 9-22).

Plant (eq. 10) G_P = K_E/(s (1 + T_E s)); controller (eq. 9)
G_C = K_P + K_I/s^nu = K_I (1 + T_C s^nu)/s^nu, T_C = K_P/K_I [s^nu].

On the imaginary axis s = j w and with the non-dimensional frequency u = w T_E, the
paper writes (u/T_E) for w: every "(u/T_E)^x" of eqs. 14-22 is w^x in (rad/s)^x, so
that (u/T_E)^nu T_C is dimensionless (T_C carries s^nu). The rule:

- u_B is chosen with A(u_B) B(u_B) = |G^-1(j u_B/T_E)|^2 = eps (eq. 16);
- T_C = a u_B^(1-nu) T_E^nu (eq. 19), with a chosen so that phi_1(u_C) = phi_3(u_C) at
  u_C = u_B/1.7, which gives a = 1/(1.7^(1-nu) (sin theta - u_C cos theta)) (eq. 21) and
  the predicted margin M_phi = (1 - nu) pi/2 (eq. 20);
- K_I = (1/K_E) (u_B/T_E)^(1+nu) sqrt(B(u_B, T_C)/eps) (eq. 22), K_P = K_I T_C.

This module derives eq. 21 from the condition phi_1 = phi_3 and eq. 22 from eq. 16
(see :func:`derived_a`, :func:`derived_K_I`) and keeps the printed forms beside them.
"""
from __future__ import annotations

import sympy as sp

__all__ = ["A", "B", "CONTROLLER", "K_E", "K_I", "OPEN_LOOP", "PLANT", "T_C", "T_C0", "T_E", "UC_RATIO", "a",
           "derived_K_I", "derived_a", "eps", "formula_phase_margin", "inverse_loop_gain_squared", "margin_at",
           "nu", "open_loop_jw", "phi1", "phi3", "printed_K_I", "printed_a", "s", "theta", "u", "u_B", "u_C",
           "vartheta", "w", "x_of"]

nu = sp.Symbol("nu", positive=True)
u, u_B, u_C = sp.symbols("u u_B u_C", positive=True)
w = sp.Symbol("w", positive=True)  # rad/s
K_E, T_E, K_I, T_C, eps, a = sp.symbols("K_E T_E K_I T_C eps a", positive=True)
s = sp.Symbol("s")

#: theta(nu) and vartheta(nu) of eq. 12.
theta = nu * sp.pi / 2
vartheta = (1 + nu) * sp.pi / 2
#: u_C = u_B/1.7 (Section III, after [8], [9]).
UC_RATIO = sp.Rational(17, 10)

#: eq. 10 and eq. 9 as functions of s (s^nu kept symbolic as s**nu).
PLANT = K_E / (s * (1 + T_E * s))
CONTROLLER = K_I * (1 + T_C * s**nu) / s**nu
OPEN_LOOP = CONTROLLER * PLANT


def open_loop_jw() -> sp.Expr:
    """G(j w) with the principal branch (j w)^nu = w^nu e^(j nu pi/2) written out.

    Returns
    -------
    sympy.Expr
        The open loop (eqs. 9, 10) on the imaginary axis, a function of :data:`w` [rad/s].
    """
    return OPEN_LOOP.subs(s**nu, w**nu * sp.exp(sp.I * theta)).subs(s, sp.I * w)


def x_of(freq) -> sp.Expr:
    """w^nu T_C, the controller's frequency-dependent ratio (w = u/T_E in eqs. 14-22).

    Parameters
    ----------
    freq : sympy.Expr
        The frequency w [rad/s] (``u/T_E`` in the paper's writing).

    Returns
    -------
    sympy.Expr
        The dimensionless ratio (T_C carries [s^nu]).
    """
    return freq**nu * T_C


def phi1(freq=u / T_E) -> sp.Expr:
    """Controller phase lead, [L] eq. 15: atan(x sin theta/(1 + x cos theta)).

    Parameters
    ----------
    freq : sympy.Expr
        The frequency w [rad/s]; default u/T_E.

    Returns
    -------
    sympy.Expr
        The lead [rad].
    """
    x = x_of(freq)
    return sp.atan(x * sp.sin(theta) / (1 + x * sp.cos(theta)))


def phi3(uu=u) -> sp.Expr:
    """Servo lag atan(u), [L] eq. 15.

    Parameters
    ----------
    uu : sympy.Expr
        The non-dimensional frequency u = w T_E [-]; default :data:`u`.

    Returns
    -------
    sympy.Expr
        The lag [rad].
    """
    return sp.atan(uu)


def A(uu=u) -> sp.Expr:
    """[L] eq. 17: (u/T_E)^(2 (1 + nu))/(K_E K_I)^2.

    Parameters
    ----------
    uu : sympy.Expr
        The non-dimensional frequency u = w T_E [-]; default :data:`u`.

    Returns
    -------
    sympy.Expr
        The factor A of |G^-1|^2 = A B.
    """
    return (uu / T_E) ** (2 * (1 + nu)) / (K_E * K_I) ** 2


def B(uu=u, Tc=T_C) -> sp.Expr:
    """[L] eq. 18: (1 + u^2)/(1 + x^2 + 2 x cos theta), x = (u/T_E)^nu T_C.

    Parameters
    ----------
    uu : sympy.Expr
        The non-dimensional frequency u = w T_E [-]; default :data:`u`.
    Tc : sympy.Expr
        The controller's T_C [s^nu]; default :data:`T_C`.

    Returns
    -------
    sympy.Expr
        The factor B of |G^-1|^2 = A B.
    """
    x = (uu / T_E) ** nu * Tc
    return (1 + uu**2) / (1 + x**2 + 2 * x * sp.cos(theta))


def inverse_loop_gain_squared(freq=w) -> sp.Expr:
    """|G^-1(j w)|^2 of [L] eq. 13, printed form.

    Parameters
    ----------
    freq : sympy.Expr
        The frequency w [rad/s]; default :data:`w`.

    Returns
    -------
    sympy.Expr
        The squared inverse loop gain.
    """
    return freq ** (2 * (1 + nu)) * (1 + freq**2 * T_E**2) / (
        (K_E * K_I) ** 2 * (1 + freq ** (2 * nu) * T_C**2 + 2 * freq**nu * T_C * sp.cos(theta)))


def T_C0() -> sp.Expr:
    """u_B^(1-nu) T_E^nu of [L] eq. 19 [s^nu].

    Returns
    -------
    sympy.Expr
        T_C/a.
    """
    return u_B ** (1 - nu) * T_E**nu


def printed_a() -> sp.Expr:
    """a~ of [L] eq. 21 as printed, u_C = u_B/1.7.

    Returns
    -------
    sympy.Expr
        1/(1.7^(1-nu) (sin theta - u_C cos theta)).
    """
    return 1 / (UC_RATIO ** (1 - nu) * (sp.sin(theta) - u_C * sp.cos(theta)))


def derived_a() -> sp.Expr:
    """a from phi_1(u_C) = phi_3(u_C), i.e. x sin theta = u_C (1 + x cos theta), x = (u_C/T_E)^nu a T_C0.

    Returns
    -------
    sympy.Expr
        a as a function of nu, u_B and u_C (to compare with :func:`printed_a`).
    """
    x = sp.Symbol("x", positive=True)
    xs = sp.solve(sp.Eq(x * sp.sin(theta), u_C * (1 + x * sp.cos(theta))), x)[0]
    # x = (u_C/T_E)^nu a u_B^(1-nu) T_E^nu = a u_C^nu u_B^(1-nu)
    return sp.simplify(xs / (u_C**nu * u_B ** (1 - nu)))


def printed_K_I() -> sp.Expr:
    """K_I of [L] eq. 22 with T_C = a T_C0.

    Returns
    -------
    sympy.Expr
        (1/K_E) (u_B/T_E)^(1+nu) sqrt(B(u_B)/eps).
    """
    return (u_B / T_E) ** (1 + nu) * sp.sqrt(B(u_B, a * T_C0()) / eps) / K_E


def derived_K_I() -> sp.Expr:
    """K_I solving A(u_B) B(u_B) = eps ([L] eq. 16) for K_I > 0.

    Returns
    -------
    sympy.Expr
        K_I (to compare with :func:`printed_K_I`).
    """
    k2 = sp.Symbol("k2", positive=True)  # K_I^2
    sol = sp.solve(sp.Eq(A(u_B).subs(K_I, sp.sqrt(k2)) * B(u_B, a * T_C0()), eps), k2)
    return sp.sqrt(sol[0])


def formula_phase_margin() -> sp.Expr:
    """M_phi = (1 - nu) pi/2 ([L] eq. 20) [rad].

    Returns
    -------
    sympy.Expr
        The predicted phase margin [rad], a function of :data:`nu`.
    """
    return (1 - nu) * sp.pi / 2


def margin_at(uu) -> sp.Expr:
    """pi + angle G(j u/T_E) = phi_1 + (1 - nu) pi/2 - phi_3 ([L] eq. 15).

    Parameters
    ----------
    uu : sympy.Expr
        The non-dimensional frequency u = w T_E [-].

    Returns
    -------
    sympy.Expr
        The phase margin if u is the gain crossover [rad].
    """
    return phi1(uu / T_E) + (1 - nu) * sp.pi / 2 - phi3(uu)
