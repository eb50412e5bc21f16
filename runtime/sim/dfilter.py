"""The derivative filter of the joint controllers: the D term's high-frequency gain bounded at K_p N.

One form for every order alpha of the derivative (docs/controllers.md, "derivative filter and
setpoint weights")::

    D_f(s) = K_p T_d s^alpha / (1 + tau_f s)^alpha = K_d [s / (1 + tau_f s)]^alpha,
    tau_f = (T_d / N)^(1/alpha)  [s]

so that |D_f(j w)| rises as K_d w^alpha below 1/tau_f and tends to K_d tau_f^-alpha = K_p N above it.
alpha = 1 is the textbook K_p T_d s / (1 + (T_d/N) s). (The form K_p T_d s^alpha/(1 + (T_d/N) s)^alpha
would bound the gain at K_p T_d^(1-alpha) N^alpha, which is not K_p N unless alpha = 1.)

Its realizations, each the form above discretized (nothing else changes in the C law):

- integer order (P..PID, both modes): backward Euler of s/(1 + tau_f s),
  D_f,k = p D_f,k-1 + (1 - p) (e_k - e_k-1)/T with p = tau_f/(tau_f + T) (:func:`integer_pole`; the
  C law's ``d_p``, control_law.j2's ``d_filter``). Its gain at Nyquist is K_d 2/(T + 2 tau_f) < K_p N.
- Grunwald-Letnikov (feedback mode, ``gl``, ``gl-short``): the same backward-Euler substitution
  raised to alpha, [(1 - z^-1)/(T + tau_f (1 - z^-1))]^alpha = (T + tau_f)^-alpha (1 - z^-1)^alpha
  (1 - p z^-1)^-alpha: two binomial series whose product is new GL weights (:func:`filtered_gl`);
  gain at Nyquist K_d (2/(T + 2 tau_f))^alpha <= K_p N (less the memory's truncation).
- rational approximations (feedback mode, maione, oustaloup...): an approximation of s^alpha on
  [w_b, w_h] behaves as w_h^alpha [(1 + s/w_b)/(1 + s/w_h)]^alpha, i.e. as the form above with
  tau_f = 1/w_h inside the band; the filter is the band's upper edge lowered to min(w_h, 1/tau_f)
  (:func:`filtered_band`), and further where the discretized sections' gain at Nyquist still exceeds
  K_p N (:func:`rational_band`: Maione's high-frequency gain is not w_h^alpha). 1/tau_f at or below
  w_b is an error (no band is left).
- paper mode, fractional (the closed form R_d(t, r)): the closed form's output through the filter's
  own factor, (1 - p)^alpha (1 - p z^-1)^-alpha (DC gain 1), as a GL ring of weights
  g_j p^j (:func:`paper_lowpass`), truncated where p^j falls below :data:`TRUNCATION` (or at
  fo.GL_CAPACITY weights when p^GL_CAPACITY < :data:`PAPER_TAIL`; a longer tau_f is an error).
"""
from __future__ import annotations

import math

import numpy as np

from fopid.generated import fo

__all__ = ["TRUNCATION", "PAPER_TAIL", "BAND_ROUNDS", "filter_time_constant", "integer_pole", "lowpass_weights",
           "filtered_gl", "filtered_band", "sos_nyquist_gain", "rational_band", "paper_lowpass", "nyquist_gain"]

#: The paper-mode filter's series stops once p^j is below this (or at fo.GL_CAPACITY weights: then
#: its neglected tail is at most p^GL_CAPACITY / (1 - p) of a constant input, stated by paper_lowpass).
TRUNCATION = 1e-17


def filter_time_constant(td: float, alpha: float, n: float) -> float:
    """tau_f = (T_d/N)^(1/alpha) [s]: the time constant whose high-frequency gain K_d tau_f^-alpha is K_p N."""
    return (td / n) ** (1.0 / alpha)


def integer_pole(tau_f: float, period: float) -> float:
    """p = tau_f/(tau_f + T): the pole of s/(1 + tau_f s) by backward Euler."""
    return tau_f / (tau_f + period)


def lowpass_weights(alpha: float, p: float, n: int) -> np.ndarray:
    """The first n coefficients of (1 - p x)^-alpha: g_j p^j, g_j the GL weights of order -alpha."""
    return fo.gl_weights(-alpha, n) * p ** np.arange(n)


def filtered_gl(alpha: float, tau_f: float, period: float, n: int) -> tuple[float, np.ndarray]:
    """(scale, weights) of the filtered GL derivative, n weights: scale (T + tau_f)^-alpha and the first n
    coefficients of (1 - x)^alpha (1 - p x)^-alpha."""
    p = integer_pole(tau_f, period)
    w = np.convolve(fo.gl_weights(alpha, n), lowpass_weights(alpha, p, n))[:n]
    return (period + tau_f) ** (-alpha), w


def filtered_band(band: tuple, tau_f: float, where: str = "controller.derivative_filter_n") -> tuple[float, float]:
    """The operator band with its upper edge lowered to 1/tau_f [rad/s] (when below it)."""
    lo, hi = float(band[0]), float(band[1])
    wf = 1.0 / tau_f
    if wf <= lo:
        raise ValueError(f"{where}: the filter's corner 1/tau_f = {wf:.6g} rad/s is at or below the operator "
                         f"band's lower edge {lo:g} rad/s (no band is left); raise N or lower "
                         "controller.operator.band[0]")
    return lo, min(hi, wf)


#: The paper-mode series may stop at fo.GL_CAPACITY weights only where p^GL_CAPACITY is below this
#: (the relative tail it neglects of a constant input); a longer tau_f is refused.
PAPER_TAIL = 1e-6
#: Rounds of :func:`rational_band`'s search for the upper edge, at most.
BAND_ROUNDS = 8


def sos_nyquist_gain(sos: np.ndarray) -> float:
    """|H(z = -1)| of second-order sections (rows b0 b1 b2 a0 a1 a2)."""
    sos = np.asarray(sos, dtype=float).reshape(-1, 6)
    return float(abs(np.prod((sos[:, 0] - sos[:, 1] + sos[:, 2]) / (sos[:, 3] - sos[:, 4] + sos[:, 5]))))


def rational_band(method: str, nu: float, order: int, band: tuple, tau_f: float, period: float,
                  prewarp: float | None = None) -> tuple[float, float]:
    """The band of a rational approximation of the filtered D^nu: upper edge lowered to 1/tau_f
    (:func:`filtered_band`), then, for approximations whose high-frequency gain is not w_h^nu (Maione's
    is up to twice that), lowered further by (bound/gain)^(1/nu) until the discretized sections' gain at
    Nyquist is at most tau_f^-nu (= K_p N / K_d); at most :data:`BAND_ROUNDS` rounds."""
    from ..fo.approx import approximate

    lo, hi = filtered_band(band, tau_f)
    bound = tau_f ** (-nu)
    for _ in range(BAND_ROUNDS):
        g = sos_nyquist_gain(approximate(method, nu, order, (lo, hi)).discretize(period, prewarp).sos)
        if g <= bound * (1 + 1e-9):
            break
        hi = hi * (bound / g) ** (1.0 / nu)
        if hi <= lo:
            raise ValueError(f"controller.derivative_filter_n: the {method} operator's gain at Nyquist cannot be held "
                             f"to K_p N above the band's lower edge {lo:g} rad/s; raise N or lower "
                             "controller.operator.band[0]")
    return lo, hi


def paper_lowpass(alpha: float, tau_f: float, period: float) -> tuple[float, np.ndarray]:
    """(scale, weights) of (1 - p)^alpha (1 - p z^-1)^-alpha for the paper mode's closed form, truncated
    where p^j < :data:`TRUNCATION` or at fo.GL_CAPACITY weights."""
    p = integer_pole(tau_f, period)
    need = 1 if p == 0.0 else int(math.ceil(math.log(TRUNCATION) / math.log(p))) + 1
    if need > fo.GL_CAPACITY and p ** fo.GL_CAPACITY > PAPER_TAIL:
        raise ValueError(f"controller.derivative_filter_n: in paper mode the filter's time constant tau_f = "
                         f"{tau_f:.6g} s "
                         f"needs more than {fo.GL_CAPACITY} weights at T = {period:g} s (p^{fo.GL_CAPACITY} = "
                         f"{p ** fo.GL_CAPACITY:.3g} > {PAPER_TAIL:g}); allowed: tau_f up to "
                         f"{-fo.GL_CAPACITY * period / math.log(PAPER_TAIL):.4g} s; raise N")
    n = max(2, min(fo.GL_CAPACITY, need))
    return (1.0 - p) ** alpha, lowpass_weights(alpha, p, n)


def nyquist_gain(kd: float, alpha: float, tau_f: float, period: float) -> float:
    """|K_d [(1 - z^-1)/(T + tau_f (1 - z^-1))]^alpha| at z = -1: K_d (2/(T + 2 tau_f))^alpha (< K_p N)."""
    return kd * (2.0 / (period + 2.0 * tau_f)) ** alpha
