"""PI^nu loop-shaping design for DC servos (Lino & Maione [L]) and its exact analysis.

:func:`design_piv` applies eqs. 19-22 (formulas generated from ``fopid.derive.symbolic.tuning``).
:func:`analyse_piv` then measures the design on the exact fractional loop
G(j w) = K_I (1 + T_C (j w)^nu)/(j w)^nu * K_E/(j w (1 + j w T_E)): gain crossover and
phase margin by root-finding (Brent's method on log|G|, bracketed by a coarse scan),
the closed-loop -3 dB bandwidth likewise, and the same quantities on the loop with
s^nu replaced by Maione's rational approximation, cross-checked with python-control's
``margin``.

Why the measured margin differs from eq. 20: eq. 20 is pi + angle G at u_C = u_B/1.7,
where phi_1 = phi_3 by construction (eq. 21). But eq. 22 makes |G(j u_B/T_E)| =
1/sqrt(eps) (10 for eps = 0.01), so |G| >> 1 at u_C < u_B: the true crossover lies
above u_B, where the servo lag atan(u) has grown and the controller lead phi_1 has
not, and the real margin is smaller.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from fopid.generated import servo
from fopid.generated import tuning as tg

from ..fo.approx import maione
from . import DesignError


__all__ = ["PIvDesign", "design_piv", "Analysis", "rational_loop", "analyse_piv", "piv_bode"]

@dataclass(frozen=True)
class PIvDesign:
    """G_C = K_P + K_I/s^nu with T_C = K_P/K_I (eq. 9); plant K_E/(s (1 + T_E s)) (eq. 10)."""

    nu: float
    u_B: float
    eps: float
    K_E: float
    T_E: float
    a: float
    T_C: float  # s^nu
    K_I: float  # V s^nu/rad per the plant's unit of K_E (rad/(V s))
    K_P: float

    @property
    def formula_pm_deg(self) -> float:
        return math.degrees(tg.formula_pm(self.nu))

    def open_loop(self, w, gain: float = 1.0):
        """Exact G(j w) [w in rad/s]."""
        return gain * tg.open_loop(1j * np.asarray(w, dtype=float), self.nu, self.K_E, self.T_E, self.K_I, self.T_C)

    def phase(self, w) -> np.ndarray:
        """Continuous phase of the exact G(j w) [rad]: phi_1 - (1 + nu) pi/2 - phi_3 (eq. 15)."""
        w = np.atleast_1d(np.asarray(w, dtype=float))
        return np.array([tg.phi1(x * self.T_E, self.nu, self.T_E, self.T_C) - (1 + self.nu) * math.pi / 2
                         - tg.phi3(x * self.T_E) for x in w])


def design_piv(nu: float, u_B: float = 0.07, eps: float = 0.01, K_E: float | None = None,
               T_E: float | None = None) -> PIvDesign:
    """Lino & Maione's PI^nu rule, eqs. 19-22 of [L].

    Parameters
    ----------
    nu : float
        The integral's order, 0 < nu < 1.
    u_B : float
        u_B = w_B T_E, the normalized bandwidth.
    eps : float
        A(u_B) B(u_B) = eps, the rule's tolerance.
    K_E : float, optional
        The plant's gain [rad/(V s)] (default the paper's servo).
    T_E : float, optional
        The plant's time constant [s] (default the paper's servo).

    Returns
    -------
    PIvDesign
        K_P, K_I, T_C = K_P/K_I [s^nu] for G_C = K_P + K_I/s^nu.

    Raises
    ------
    DesignError
        An impossible design, naming the cause.
    """
    K_E = servo.DEFAULTS["K_E"] if K_E is None else float(K_E)
    T_E = servo.DEFAULTS["T_E"] if T_E is None else float(T_E)
    if not (math.isfinite(nu) and 0 < nu < 1):
        raise DesignError(f"nu: {nu!r} is out of range; allowed: 0 < nu < 1")
    # ranges inside which every formula of eqs. 19-22 stays finite in double precision
    for name, v, lo, hi, unit in (("eps", eps, 0.0, 1.0, ""), ("ub", u_B, 0.0, 10.0, ""),
                                  ("ke", K_E, 1e-6, 1e6, " rad/(V s)"), ("te", T_E, 1e-6, 1e4, " s")):
        if not (math.isfinite(v) and lo < v <= hi) and not (name != "eps" and v == lo and lo > 0):
            raise DesignError(f"{name}: {v!r} is out of range; allowed: {lo:g} {'<' if lo == 0 else '<='} "
                              f"{name} {'<' if name == 'eps' else '<='} {hi:g}{unit}")
        if name == "eps" and v == hi:
            raise DesignError(f"eps: {v!r} is out of range; allowed: 0 < eps < 1")
    denom = math.sin(nu * math.pi / 2) - u_B / tg.UC_RATIO * math.cos(nu * math.pi / 2)
    if denom <= 0:
        raise DesignError(f"a: eq. 21 has no positive solution for nu = {nu}, u_B = {u_B} "
                          f"(sin(nu pi/2) <= u_C cos(nu pi/2)); raise nu or lower u_B")
    a = tg.a_tilde(nu, u_B)
    if a <= 1:
        raise DesignError(f"a: a~ = {a:.4g} <= 1 for nu = {nu}, u_B = {u_B}; eq. 19 needs a > 1 "
                          "(lower nu or u_B)")
    T_C = tg.T_C(nu, u_B, T_E, a)
    K_I = tg.K_I(nu, u_B, T_E, K_E, eps, a)
    return PIvDesign(nu, u_B, eps, K_E, T_E, a, T_C, K_I, K_I * T_C)


def _root_log(fun, lo=1e-4, hi=1e5, n=400) -> float | None:
    """First sign change of fun(w) on a log grid, refined by Brent's method in log w."""
    lw = np.linspace(math.log10(lo), math.log10(hi), n)
    vals = np.array([fun(10**x) for x in lw])
    idx = np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))
    if idx.size == 0:
        return None
    i = idx[0]
    return 10 ** brentq(lambda x: fun(10**x), lw[i], lw[i + 1], xtol=1e-14, rtol=1e-15)


@dataclass(frozen=True)
class Analysis:
    crossover_rad_s: float
    pm_exact_deg: float
    bandwidth_rad_s: float
    crossover_approx_rad_s: float
    pm_approx_deg: float
    pm_control_deg: float
    crossover_control_rad_s: float
    approx_order: int
    approx_center_rad_s: float
    closed_loop_poles_max_real: float


def rational_loop(d: PIvDesign, order: int = 5, center: float = 1.0, gain: float = 1.0):
    """(num, den) of G with s^nu -> Maione's approximation of order N (highest power first)."""
    ap = maione(d.nu, order, center)
    nap, dap = ap.num, ap.den  # s^nu ~ nap/dap
    num = gain * d.K_E * d.K_I * np.polyadd(dap, d.T_C * nap)
    den = np.polymul(nap, [d.T_E, 1.0, 0.0])
    return num, den


def analyse_piv(d: PIvDesign, order: int = 5, center: float = 1.0, gain: float = 1.0) -> Analysis:
    """Crossover, margins and bandwidth of the exact loop and of its rational approximation."""
    import control

    wc = _root_log(lambda w: math.log(abs(d.open_loop(w, gain))))
    if wc is None:
        raise DesignError("loop: |G(j w)| never crosses 1 between 1e-4 and 1e5 rad/s")
    pm = 180.0 + math.degrees(d.phase(wc)[0])
    bw = _root_log(lambda w: abs(d.open_loop(w, gain) / (1 + d.open_loop(w, gain))) - 1 / math.sqrt(2))
    num, den = rational_loop(d, order, center, gain)
    g = lambda w: np.polyval(num, 1j * w) / np.polyval(den, 1j * w)  # noqa: E731
    wca = _root_log(lambda w: math.log(abs(g(w))))
    pma = 180.0 + math.degrees(np.angle(g(wca)))
    tf = control.tf(num, den)
    _, pm_ctrl, _, wcp = control.margin(tf)
    poles = np.roots(np.polyadd(den, num))
    maxre = float(poles.real.max())
    if pm <= 0 or maxre >= 0:
        raise DesignError(f"loop: the tuned loop is unstable (exact phase margin {pm:.2f} deg, "
                          f"max closed-loop pole real part {maxre:.3g} with the approximation)")
    if pm < 10:
        warnings.warn(f"loop: phase margin only {pm:.1f} deg", stacklevel=2)
    return Analysis(wc, pm, bw if bw is not None else math.nan, wca, pma, float(pm_ctrl), float(wcp), order,
                    center, maxre)


def piv_bode(d: PIvDesign, w, order: int = 5, center: float = 1.0) -> dict:
    """Open- and closed-loop magnitude [dB] and phase [deg], exact and approximated, at w [rad/s]."""
    w = np.asarray(w, dtype=float)
    G = d.open_loop(w)
    num, den = rational_loop(d, order, center)
    Ga = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    F, Fa = G / (1 + G), Ga / (1 + Ga)
    return {"w": w, "u": w * d.T_E, "G_db": 20 * np.log10(np.abs(G)), "G_deg": np.degrees(d.phase(w)),
            "Ga_db": 20 * np.log10(np.abs(Ga)), "Ga_deg": np.degrees(np.unwrap(np.angle(Ga))),
            "F_db": 20 * np.log10(np.abs(F)), "Fa_db": 20 * np.log10(np.abs(Fa))}
