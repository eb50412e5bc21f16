"""The manipulator model exactly as Rojas-Moreno & Jara-Sandoval print it.

Typed from eqs. 35, 36 and 48 term by term (same symbols as
:mod:`fopid.derive.symbolic.manipulator`), so that the derivation can be compared with
the paper entry by entry. ``docs/errata.md`` lists every difference.

Two readings are needed to make the printed text an expression at all:
- eq. 48, M22: the prefactor is printed ``K_a/(n K_m K_A)``; ``K_a`` is defined
  nowhere, every other entry has ``R_a``. It is kept as its own symbol
  :data:`K_a_printed`; :func:`evident_reading` substitutes R_a.
- eq. 48, M11: the first line ends in ``+ u_2`` before continuing with
  ``m_3 L_a^2 sin^2 q_2``; a voltage cannot appear in an inertia, so this is read as
  a line-break artefact and dropped.
"""
from __future__ import annotations

import sympy as sp

from .manipulator import P, q, qd

__all__ = ["K_a_printed", "evident_reading", "printed_V2", "printed_V3", "printed_coriolis_matrix",
           "printed_gravity_vector", "printed_mass_matrix"]

K_a_printed = sp.Symbol("K_a", positive=True)


def _trig():
    q1, q2, q3 = q
    return sp.sin(q2), sp.cos(q2), sp.sin(q3), sp.cos(q3)


def printed_V2() -> sp.Expr:
    """[R] eq. 35 as printed: the arm's kinetic energy [J].

    Returns
    -------
    sympy.Expr
        V2 in the symbols of :mod:`fopid.derive.symbolic.manipulator`.
    """
    s2, _, _, _ = _trig()
    m2, L2, J2 = P["m2"], P["L2"], P["J2"]
    return sp.Rational(1, 2) * J2 * qd[1] ** 2 + sp.Rational(1, 2) * m2 * (
        qd[0] ** 2 + L2**2 * qd[1] ** 2 + L2**2 * qd[0] ** 2 * s2**2 + 2 * L2 * qd[0] ** 2 * s2
    )


def printed_V3() -> sp.Expr:
    """[R] eq. 36 as printed: the forearm's kinetic energy [J].

    Returns
    -------
    sympy.Expr
        V3 in the symbols of :mod:`fopid.derive.symbolic.manipulator`.
    """
    s2, _, s3, _ = _trig()
    m3, La, L3, J3 = P["m3"], P["L_a"], P["L3"], P["J3"]
    half = sp.Rational(1, 2)
    return (
        half * J3 * qd[2] ** 2
        + half * m3 * (La**2 * qd[1] ** 2 + L3**2 * qd[2] ** 2)
        + half * m3 * (2 * L3 * La * qd[1] * qd[2] * sp.cos(q[1] - q[2]) + La**2 * s2**2 * qd[0] ** 2)
        + half * m3 * (L3**2 * s3**2 * qd[0] ** 2 + 2 * L3 * La * s2 * s3 * qd[0] ** 2)
    )


def _k():
    return P["R_a"] / (P["n"] * P["K_m"] * P["K_A"])


def printed_mass_matrix() -> sp.Matrix:
    """M of [R] eq. 48 as printed [V s^2/rad].

    Returns
    -------
    sympy.Matrix
        3x3; M22 keeps the printed :data:`K_a_printed` (see :func:`evident_reading`).
    """
    s2, c2, s3, c3 = _trig()
    k = _k()
    Jeq = P["n"] ** 2 * P["J_m"] + P["J_g"]
    m2, m3, L2, L3, La = P["m2"], P["m3"], P["L2"], P["L3"], P["L_a"]
    M11 = k * (P["J1"] + Jeq + m2 * L2**2 * s2**2 + m3 * La**2 * s2**2 + m3 * L3**2 * s3**2 + 2 * m3 * La * L3 * s2 * s3)
    M22 = K_a_printed / (P["n"] * P["K_m"] * P["K_A"]) * (P["J2"] + Jeq + m2 * L2**2 + m3 * La**2)
    M23 = k * (m3 * L3 * La * sp.cos(q[1] - q[2]))
    M33 = k * (P["J3"] + Jeq + m3 * L3**2)
    return sp.Matrix([[M11, 0, 0], [0, M22, M23], [0, M23, M33]])


def printed_coriolis_matrix() -> sp.Matrix:
    """P of [R] eq. 48 as printed [V s/rad].

    Returns
    -------
    sympy.Matrix
        3x3, in q and qd.
    """
    s2, c2, s3, c3 = _trig()
    k = _k()
    m2, m3, L2, L3, La = P["m2"], P["m3"], P["L2"], P["L3"], P["L_a"]
    n, Km, Kb, Ra = P["n"], P["K_m"], P["K_b"], P["R_a"]
    Beq = n**2 * P["B_m"] + P["B_g"]
    emf = n**2 * Km * Kb / Ra
    q1d, q2d, q3d = qd
    P11 = k * (Beq + emf)
    P12 = k * (2 * m2 * L2**2 * s2 * c2 * q1d + emf + 2 * m3 * L3 * La * c2 * s3 * q1d + 2 * m3 * La**2 * s2 * c2 * q1d)
    P13 = k * (2 * m3 * L3**2 * s3 * c3 * q1d + 2 * m3 * L3 * La * s2 * c3 * q1d)
    P21 = -k * (m2 * L2**2 * s2 * q1d + m3 * La**2 * s2 * c2 * q1d + m3 * La * L3 * s3 * c2 * q1d)
    P22 = k * (Beq + emf)
    P23 = k * (m3 * L3 * La * q3d * sp.sin(q[1] - q[2]))
    P31 = -k * (m3 * L3**2 * s3 * c3 * q1d + m3 * L3 * La * s2 * c3 * q1d)
    P32 = k * (m3 * L3 * La * q3d * sp.sin(q[2] - q[1]))
    P33 = k * (Beq + emf)
    return sp.Matrix([[P11, P12, P13], [P21, P22, P23], [P31, P32, P33]])


def printed_gravity_vector() -> sp.Matrix:
    """d of [R] eq. 48 as printed [V].

    Returns
    -------
    sympy.Matrix
        3x1, in q.
    """
    k = _k()
    g = P["g"]
    d21 = -k * (P["m2"] * g * P["L2"] * sp.sin(q[1]) + P["m3"] * g * P["L_a"] * sp.sin(q[1]))
    d31 = -k * (P["m3"] * g * P["L3"] * sp.sin(q[2]))
    return sp.Matrix([0, d21, d31])


def evident_reading(expr):
    """Replace the undefined K_a of printed M22 by R_a.

    Parameters
    ----------
    expr : sympy.Expr or sympy.Matrix
        A printed expression (e.g. :func:`printed_mass_matrix`).

    Returns
    -------
    sympy.Expr or sympy.Matrix
        The same with :data:`K_a_printed` replaced by the symbol R_a.
    """
    return expr.subs(K_a_printed, P["R_a"])
