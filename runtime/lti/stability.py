"""Stability of FOTFs: the commensurate order, Matignon's test, and the argument principle.

BIBO stability of G = N/D (N, D coprime) is decided by the zeros of D on the principal
Riemann sheet |arg s| < pi: stable iff none has Re s >= 0.

**Matignon's test** (Matignon 1996; Monje et al. 2010, Sec. 2.4). If every exponent of D
is an integer multiple of one order q (the commensurate order, 0 < q <= 1), D(s) = P(s^q)
is a polynomial P(w) in w = s^q, and G is stable iff every root w_k of P has
|arg w_k| > q pi/2. Roots with |arg w_k| >= q pi lie on other sheets and are harmless;
the others are the poles s_k = w_k^(1/q). The result carries q, the roots w_k, the poles
s_k and the smallest angular margin min_k |arg w_k| - q pi/2 [rad] (> 0: stable).

**Commensurate order.** Each exponent a is written as a fraction n/m with m <= 100
(``max_denominator``) and |a - n/m| <= 1e-9 (``tol``); q is the greatest common divisor
of these fractions (the largest q that divides every exponent), reduced to q/ceil(q) when
above 1. Exponents that have no such fraction, or a q below ``q_min`` = 0.01 (a polynomial
of degree above max exponent / q_min), are "not commensurate": :func:`commensurate_order`
raises ``ValueError``; :func:`is_stable` falls back to the argument principle.

**Argument principle** (the second method, for any exponents and for delays in D; e.g.
Monje et al. 2010, Sec. 2.4.3): D has no zeros in Re s >= 0 iff D(0) != 0, D(j w) != 0
and the phase of D(j w) increases by exactly a_max pi/2 from w = 0 to w -> inf, a_max the
highest exponent (the large half-circle contributes a_max pi). The number of zeros in
the closed right half-plane is N = a_max/2 - Delta arg D(j w)/pi. The phase is unwrapped
on a grid refined to steps below 45 degrees, from where the lowest term dominates to
where the highest one outweighs the rest tenfold, plus the exact remainder to the
asymptotes. With a delay in D the system must be of retarded type: the highest exponent
carries no delay (a neutral system -- a delayed term of the highest order -- is refused).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from .fotf import FOTF, as_system, eval_jw

__all__ = ["Q_MIN", "MAX_DENOMINATOR", "TOL", "MAX_DEGREE", "SWEEP_DECADES", "commensurate_order",
           "Stability", "winding_count", "is_stable"]

#: Smallest commensurate order accepted.
Q_MIN = 0.01
#: Largest denominator of an exponent written as a fraction, and the tolerance of that fraction.
MAX_DENOMINATOR = 100
TOL = 1e-9
#: Largest degree of the polynomial in w = s^q that Matignon's test roots.
MAX_DEGREE = 1000
#: The argument principle sweeps w within 10^-SWEEP_DECADES .. 10^SWEEP_DECADES rad/s.
SWEEP_DECADES = 100


def _fraction(a: float, tol: float, max_den: int) -> Fraction | None:
    f = Fraction(a).limit_denominator(max_den)
    return f if abs(float(f) - a) <= tol else None


def commensurate_order(G, which: str = "all", tol: float = TOL, max_denominator: int = MAX_DENOMINATOR,
                       q_min: float = Q_MIN) -> float:
    """Commensurate order q of G: the largest q <= 1 of which every exponent is an integer multiple.

    Parameters
    ----------
    G : FOTF
        The system: an FOTF, or anything :func:`~fopid.runtime.lti.fotf.as_system` takes (a number, an
        expression string, a python-control transfer function).
    which : {"all", "den", "num"}
        Exponents of both N and D (default), or of one of them.
    tol, max_denominator, q_min : float, int, float
        Each exponent must be within ``tol`` of a fraction n/m with m <= ``max_denominator``,
        and q >= ``q_min``.

    Returns
    -------
    float
        q, 0 < q <= 1 (1 for integer exponents).

    Raises
    ------
    ValueError
        When the exponents are not commensurate within these limits (the message names the
        exponent).
    """
    G = as_system(G)
    if which not in ("all", "den", "num"):
        raise ValueError(f"which: {which!r}; allowed: 'all', 'den', 'num'")
    fr = []
    for a in G.exponents(which):
        if a == 0.0:
            continue
        f = _fraction(a, tol, max_denominator)
        if f is None:
            raise ValueError(f"exponents: {a!r} is not within {tol:g} of a fraction n/m with m <= "
                             f"{max_denominator}: not commensurate (q >= {q_min:g})")
        fr.append(abs(f))
    if not fr:
        return 1.0
    lcm = 1
    for f in fr:
        lcm = lcm * f.denominator // math.gcd(lcm, f.denominator)
    g = 0
    for f in fr:
        g = math.gcd(g, int(f * lcm))
    q = Fraction(g, lcm)
    if q > 1:
        q = q / math.ceil(q)
    if float(q) < q_min * (1 - 1e-12):
        raise ValueError(f"exponents: {', '.join(f'{a:g}' for a in G.exponents(which))} have commensurate order "
                         f"{float(q):.6g} < q_min = {q_min:g}: not commensurate")
    return float(q)


@dataclass(frozen=True)
class Stability:
    """Stability verdict of a FOTF: ``bool(result)`` is True iff G is (BIBO) stable.

    Attributes
    ----------
    stable : bool
        The verdict: every pole in the open left half-plane (and no delay-induced instability).
    method : str
        ``"matignon"`` or ``"argument principle"``.
    q : float or None
        Commensurate order (Matignon).
    roots : ndarray or None
        Roots w_k of the polynomial in w = s^q (Matignon).
    poles : ndarray
        Poles on the principal sheet, s_k = w_k^(1/q) for |arg w_k| < q pi (Matignon); empty
        for the argument principle.
    margin_rad : float or None
        Smallest angular margin min |arg w_k| - q pi/2 [rad] (Matignon); None otherwise.
    unstable_count : int
        Zeros of D in the closed right half-plane (counted with multiplicity).
    reason : str
        One line saying why.
    """

    stable: bool
    method: str
    q: float | None = None
    roots: np.ndarray | None = field(default=None, repr=False)
    poles: np.ndarray = field(default_factory=lambda: np.zeros(0, complex), repr=False)
    margin_rad: float | None = None
    unstable_count: int = 0
    reason: str = ""

    def __bool__(self) -> bool:
        return bool(self.stable)

    @property
    def margin_deg(self) -> float | None:
        return None if self.margin_rad is None else math.degrees(self.margin_rad)

    def to_dict(self) -> dict:
        cplx = lambda z: [[float(x.real), float(x.imag)] for x in z]  # noqa: E731
        return {"stable": self.stable, "method": self.method, "q": self.q,
                "margin_rad": self.margin_rad, "margin_deg": self.margin_deg,
                "unstable_count": self.unstable_count, "reason": self.reason,
                "roots_w": None if self.roots is None else cplx(self.roots), "poles": cplx(self.poles)}


def _matignon(G: FOTF, q: float) -> Stability:
    den = G._den
    deg = {a: int(round(a / q)) for a, _ in den}
    n = max(deg.values())
    if n > MAX_DEGREE:
        raise ValueError(f"q: {q:g} gives a polynomial of degree {n} in s^q; allowed: at most {MAX_DEGREE}")
    coef = np.zeros(n + 1)
    for (a, _), c in den.items():
        coef[n - deg[a]] += c
    # the lowest power is w^0 (normal form); roots of the polynomial in w, highest power first
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        roots = np.roots(coef) if n > 0 else np.zeros(0, complex)
        if roots.size:
            roots = _polish(coef, roots)  # a Newton step that overflows is not kept (its residual is inf)
    if not np.all(np.isfinite(roots)):
        raise ValueError(f"den: the roots of the polynomial in s^{q:g} overflow (its coefficients span "
                         f"{np.max(np.abs(coef[coef != 0])) / np.min(np.abs(coef[coef != 0])):.3g}); rescale the time unit")
    ang = np.abs(np.angle(roots))
    if roots.size and np.any(np.abs(roots) == 0):
        ang = np.where(np.abs(roots) == 0, 0.0, ang)
    margin = float(np.min(ang) - q * np.pi / 2) if roots.size else math.inf
    on_sheet = ang < q * np.pi
    poles = np.abs(roots[on_sheet]) ** (1 / q) * np.exp(1j * np.angle(roots[on_sheet]) / q)
    bad = int(np.sum(ang <= q * np.pi / 2))
    stable = bad == 0
    if roots.size == 0:
        return Stability(True, "matignon", q, roots, poles, math.inf, 0, "no poles (the denominator is a constant)")
    reason = (f"all {roots.size} roots of the polynomial in w = s^{q:g} have |arg w| > q pi/2 (margin "
              f"{math.degrees(margin):.4g} deg)" if stable else
              f"{bad} root(s) of the polynomial in w = s^{q:g} with |arg w| <= q pi/2 (margin "
              f"{math.degrees(margin):.4g} deg)")
    return Stability(stable, "matignon", q, roots, poles, margin, bad, reason)


def _polish(coef: np.ndarray, roots: np.ndarray) -> np.ndarray:
    """Two Newton steps on the polynomial, kept only where they reduce the residual."""
    d = np.polyder(coef)
    r = roots.astype(complex)
    for _ in range(2):
        f, fp = np.polyval(coef, r), np.polyval(d, r)
        with np.errstate(all="ignore"):
            nr = np.where(fp != 0, r - f / fp, r)
        better = np.abs(np.polyval(coef, nr)) < np.abs(f)
        r = np.where(better & np.isfinite(nr), nr, r)
    return r


def winding_count(G) -> int:
    """Zeros of the denominator D of G in the closed right half-plane Re s >= 0, by the argument
    principle along the imaginary axis (see the module docstring). Raises ``ValueError`` for a
    neutral-type delayed D."""
    G = as_system(G)
    den = G._den
    amax = max(a for a, _ in den)
    if any(t > 0 for (a, t) in den if a == amax):
        raise ValueError("den: a delayed term carries the highest exponent (a neutral-type system); the argument "
                         "principle needs a retarded-type denominator")
    d0 = sum(c for (a, _), c in den.items() if a == 0.0)
    if d0 == 0.0:
        return 1  # a zero at s = 0 (marginal): not asymptotically stable
    from .freq import refine_grid

    # from where D(j w) ~ D(0) (every other term below 5 % of |D(0)|) to where the top term outweighs the rest;
    # in logs: exponents close together (s^1.0001 against s) put these ends at 10^(+-thousands) rad/s
    others = [(a, abs(c)) for (a, _), c in den.items() if a > 0]
    log_lo = min([math.log10(0.05 * abs(d0) / (len(den) * c)) / a for a, c in others] +
                 [math.log10(0.05 / t) for _, t in den if t > 0] + [0.0])
    ctop = abs(sum(c for (a, t), c in den.items() if a == amax))
    log_hi = max([math.log10(10 * len(den) * c / ctop) / (amax - a) for a, c in
                  [(a, abs(c)) for (a, _), c in den.items() if a < amax]] + [0.0])
    if log_lo < -SWEEP_DECADES or log_hi > SWEEP_DECADES:
        raise ValueError(f"den: the argument principle would sweep w from 1e{log_lo:.0f} to 1e{log_hi:.0f} rad/s "
                         f"(exponents {', '.join(f'{a:g}' for a in sorted({a for a, _ in den}))} too close together "
                         f"or too small for their coefficients); allowed: within 1e-{SWEEP_DECADES} .. "
                         f"1e{SWEEP_DECADES} rad/s (exponents at least 0.01 apart usually are)")
    w = np.logspace(log_lo, log_hi, max(int((log_hi - log_lo) * 50), 50))
    with np.errstate(over="ignore", invalid="ignore"):
        ww, v, _ = refine_grid(lambda x: eval_jw(den, x), w, max_phase=np.pi / 8, max_log_mag=np.inf,
                           delay=max(t for _, t in den))
        scale = sum(abs(c) * ww ** a for (a, _), c in den.items())
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(scale))):
        raise ValueError(f"den: D(j w) overflows on the sweep up to 1e{log_hi:.0f} rad/s (exponents up to {amax:g}); "
                         "the argument principle cannot decide (rescale the time unit)")
    if np.any(np.abs(v) <= 1e-12 * scale):
        return 1  # a zero on (or within rounding of) the imaginary axis: not asymptotically stable
    d = np.angle(v[1:] / v[:-1])
    if np.max(np.abs(d)) > np.pi / 2:
        raise ValueError("den: the phase of D(j w) could not be resolved (a zero too close to the imaginary axis)")
    total = float(np.sum(d))
    # exact remainders: from w = 0 (phase arg D(0)) and to the asymptote arg c_top + a_max pi/2
    total += _wrap(np.angle(v[0]) - (0.0 if d0 > 0 else np.pi))
    top = np.angle(sum(c for (a, _), c in den.items() if a == amax)) + amax * np.pi / 2
    total += _wrap(top - np.angle(v[-1]))
    n = amax / 2 - total / np.pi
    k = int(round(n))
    if abs(n - k) > 0.05:
        raise ValueError(f"den: the argument principle gave a non-integer count {n:.3f}")
    return k


def _wrap(x: float) -> float:
    return float((x + np.pi) % (2 * np.pi) - np.pi)


def is_stable(G, method: str = "auto", **kw) -> Stability:
    """Stability of G: Matignon's test when the denominator is commensurate and delay-free,
    else the argument principle on the exact D(j w).

    Parameters
    ----------
    G : FOTF
        The system: an FOTF, or anything :func:`~fopid.runtime.lti.fotf.as_system` takes (a number, an
        expression string, a python-control transfer function).
    method : {"auto", "matignon", "argument"}
        ``"matignon"`` raises ``ValueError`` when D is not commensurate (or has delays).
    **kw
        ``tol``, ``max_denominator``, ``q_min`` of :func:`commensurate_order`.

    Returns
    -------
    Stability
        ``bool()`` is the verdict.
    """
    G = as_system(G)
    if method not in ("auto", "matignon", "argument"):
        raise ValueError(f"method: {method!r}; allowed: 'auto', 'matignon', 'argument'")
    key = ("stability", method, tuple(sorted(kw.items())))
    if key not in G._memo:
        G._memo[key] = _is_stable(G, method, **kw)
    return G._memo[key]


def _is_stable(G: FOTF, method: str, **kw) -> Stability:
    delayed = any(t > 0 for _, t in G._den)
    if method != "argument":
        try:
            if delayed:
                raise ValueError("den: delays in the denominator; Matignon's test needs a polynomial in s^q")
            q = commensurate_order(G, "den", **kw)
            return _matignon(G, q)
        except ValueError:
            if method == "matignon":
                raise
    n = winding_count(G)
    reason = ("the phase of D(j w) rises by a_max pi/2: no zeros of D in Re s >= 0" if n == 0 else
              f"{n} zero(s) of D in Re s >= 0 (argument principle)")
    return Stability(n == 0, "argument principle", unstable_count=n, reason=reason)
