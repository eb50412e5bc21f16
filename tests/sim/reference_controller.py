"""A straightforward Python reference of the joint control laws ([R] eqs. 13-20, 49-50),
written from the papers alone, independently of fopid's runtime and generated C:

- the families and their terms typed here from [R] Section III (P, PD, PID, PD^alpha,
  PI^lambda, PI^lambda D^alpha), K_i = K_p/T_i and K_d = K_p T_d ([R] eqs. 15-20);
- the paper-mode closed forms typed from the paper's general-order expressions;
- Grunwald-Letnikov by explicit binomial sums;
- rational operators from the symbolic formulas of the derive stage (SymPy, exact in the
  order: [L] eqs. 3-8, Oustaloup, refined Oustaloup), turned into polynomials by SymPy,
  their roots found by mpmath at 40 digits, each mapped by Tustin's rule in mpmath, and
  run as second-order sections (scipy's pairing) by scipy.signal.sosfilt.

Only the controller's settings (the JointController dataclass: its fields, no methods or
tables) come from the runtime.
"""
from __future__ import annotations

import functools
import math

import mpmath
import numpy as np
import sympy as sp
from scipy import signal
from scipy.special import binom

from fopid.derive.symbolic import approximations as ap

#: [R] Section III: which terms each family has, and whether they are fractional.
TERMS = {"P": (False, False, False), "PD": (False, True, False), "PID": (True, True, False),
         "PDa": (False, True, True), "PIl": (True, False, True), "PIlDa": (True, True, True)}


@functools.lru_cache(maxsize=64)
def rational_sos(method: str, nu: float, order: int, band: tuple, period: float, prewarp) -> np.ndarray:
    """Second-order sections of the Tustin-discretized approximation of s^nu (from SymPy)."""
    lo, hi = band
    if method == "maione":
        expr = ap.maione(order, sp.Float(nu, 30), sp.sqrt(sp.Float(lo, 30) * sp.Float(hi, 30)))
    elif method == "oustaloup":
        expr = ap.oustaloup(order, sp.Float(nu, 30), (sp.Float(lo, 30), sp.Float(hi, 30)))
    else:
        expr = ap.refined_oustaloup(order, sp.Float(nu, 30), (sp.Float(lo, 30), sp.Float(hi, 30)))
    num, den = sp.fraction(sp.cancel(sp.together(expr)))
    with mpmath.workdps(40):
        b = [mpmath.mpf(str(c)) for c in sp.Poly(num, ap.s).all_coeffs()]
        a = [mpmath.mpf(str(c)) for c in sp.Poly(den, ap.s).all_coeffs()]
        zs = mpmath.polyroots(b, maxsteps=400, extraprec=200) if len(b) > 1 else []
        ps = mpmath.polyroots(a, maxsteps=400, extraprec=200) if len(a) > 1 else []
        k = b[0] / a[0]
        # Tustin: s = c (z - 1)/(z + 1), c = 2/T, or w_p/tan(w_p T/2) with prewarping; a root r of s
        # maps to (c + r)/(c - r) with gain factor (c - r); each missing zero sits at z = -1
        c = 2 / mpmath.mpf(period) if prewarp is None else mpmath.mpf(prewarp) / mpmath.tan(prewarp * mpmath.mpf(period) / 2)
        kd = k * mpmath.fprod(c - r for r in zs) / mpmath.fprod(c - r for r in ps)
        zd = [(c + r) / (c - r) for r in zs] + [mpmath.mpf(-1)] * (len(ps) - len(zs))
        pd = [(c + r) / (c - r) for r in ps]
        to_c = lambda v: np.array([complex(x) for x in v])  # noqa: E731
        return signal.zpk2sos(to_c(zd), to_c(pd), float(mpmath.re(kd)))


class ReferenceOperator:
    def __init__(self, spec, nu, period):
        self.nu, self.h = nu, period
        if spec.method in ("gl", "gl-short"):
            self.kind = "gl"
            self.L = None if spec.method == "gl" else spec.memory
            self.hist = []
        else:
            self.kind = "sos"
            self.sos = rational_sos(spec.method, nu, spec.order, tuple(spec.band), period, spec.prewarp)
            self.zi = np.zeros((self.sos.shape[0], 2))

    def __call__(self, x):
        if self.kind == "gl":
            self.hist.append(x)
            k = len(self.hist) - 1
            jmax = k if self.L is None else min(k, self.L)
            return self.h ** (-self.nu) * sum((-1) ** j * binom(self.nu, j) * self.hist[k - j] for j in range(jmax + 1))
        y, self.zi = signal.sosfilt(self.sos, [x], zi=self.zi)
        return float(y[0])


class ReferenceController:
    def __init__(self, c, period: float):
        self.c, self.h = c, period
        self.has_i, self.has_d, self.fractional = TERMS[c.family]
        self.ki = c.kp / c.ti if self.has_i else 0.0   # [R] eqs. 15-20
        self.kd = c.kp * c.td if self.has_d else 0.0
        self.e_prev, self.integ, self.sat, self.k = 0.0, 0.0, 0, 0
        if self.fractional and c.mode == "feedback":
            if self.has_d:
                self.dop = ReferenceOperator(c.operator, c.alpha, period)
            if self.has_i:
                self.iop = ReferenceOperator(c.operator, -c.lam, period)

    def step(self, t, r, y):
        c, h = self.c, self.h
        e = r - y
        # conditional integration: no integration while saturated and e drives further into the limit
        e_int = 0.0 if (self.sat > 0 and e > 0) or (self.sat < 0 and e < 0) else e
        D = I = 0.0
        if self.fractional and c.mode == "paper":
            T = max(t, h)
            a, lam = c.alpha, c.lam
            D = r * T**-a / math.gamma(1 - a) - T ** (1 - a) / math.gamma(2 - a)
            I = r * T**lam / math.gamma(1 + lam) - T ** (1 + lam) / math.gamma(2 + lam)
        elif self.fractional:
            if self.has_d:
                D = self.dop(e)
            if self.has_i:
                I = self.iop(e_int)
        else:
            if self.has_d:
                D = (e - self.e_prev) / h if self.k > 0 else 0.0
            if self.has_i:
                self.integ += h * e_int
                I = self.integ
        u = c.kp * e + self.ki * I + self.kd * D
        self.sat = 1 if u > c.u_max else -1 if u < c.u_min else 0
        u = min(max(u, c.u_min), c.u_max)
        self.e_prev, self.k = e, self.k + 1
        return u
