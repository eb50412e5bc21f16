"""Frequency domain of FOTFs: exact response, Bode data, margins, sensitivity peaks, bandwidth.

Everything is computed on the exact response G(j w): (j w)^a on the principal branch,
|w|^a e^{i sign(w) a pi/2}, delays as e^{-j w tau}. Crossings (gain and phase crossover,
bandwidth) are bracketed on a dense logarithmic grid -- :data:`PER_DECADE` points per decade,
refined where the phase turns by more than 45 degrees or the magnitude changes by more
than 1 dB between neighbours -- and then solved by Brent's method on the exact response
(relative tolerance 4 machine epsilons in log w), never read off the grid. Peaks (Ms, Mt)
are maximized by a bounded scalar search around every local maximum of the grid.

The search range (``w_range``, rad/s) defaults to :func:`frequency_range`: two decades
beyond the corner frequencies of the terms (where two terms of N or D are equal in
magnitude), the unity crossings of the low- and high-frequency asymptotes, and 1/tau of
the delays. A delay makes the phase fall without bound, so there are infinitely many
phase crossovers; those inside ``w_range`` are returned.

**Delays.** A log grid aliases e^{-j w tau} (a step of 2 pi k plus a little looks small), so
with a delay the grid is first sized by it (evenly spaced points 45 degrees of its phase apart)
and then refined; more than :data:`MANY_BRACKETS` crossings are solved together by a
vectorized bisection. That work grows with tau w_hi, which is limited to
:data:`MAX_DELAY_PHASE` (refused past it, naming the delay allowed), so every analysis ends
within seconds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .fotf import FOTF, as_system, eval_jw, unit_phase

__all__ = ["PER_DECADE", "MAX_GRID", "RANGE_LIMITS", "MAX_DELAY_PHASE", "BANDWIDTH_FLOOR", "MAX_PEAK_CANDIDATES",
           "freqresp", "frequency_range", "check_delay_phase", "refine_grid", "analysis_grid",
           "continuous_phase", "Bode", "bode", "Margins", "solve_bracket", "MANY_BRACKETS",
           "margins", "margins_of_response", "Peaks", "peak_magnitude", "sensitivity_peaks",
           "peaks_of_response", "bandwidth", "log_derivative", "hold_response",
           "hold_log_derivative", "sup_magnitude"]

#: Points per decade of the search grid (before refinement).
PER_DECADE = 100
#: Largest number of grid points after refinement.
MAX_GRID = 400_000
#: Widest default search range [rad/s].
RANGE_LIMITS = (1e-8, 1e8)
#: Largest phase a delay may turn over the analysis range, tau x w_hi [rad] (about 16 000 turns): the
#: refined grid needs about 4/pi points per radian of it (~130 000 points here, below MAX_GRID), and every
#: turn is a phase crossover to solve; past it an analysis would take minutes (or under-resolve the grid).
MAX_DELAY_PHASE = 1e5
#: Lowest frequency [rad/s] a bandwidth is searched down to when the gain has dropped below the level at
#: the bottom of the analysis range (a very low fractional order keeps |G| flat over many decades).
BANDWIDTH_FLOOR = 1e-100
#: Local maxima of the grid refined by the peak search (the largest ones): a delay makes |S| ripple with
#: a maximum per turn of phase; the supremum is at one of the largest grid maxima.
MAX_PEAK_CANDIDATES = 50


def _check_w(w, name: str = "w", positive: bool = False) -> np.ndarray:
    try:
        w = np.asarray(w, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected real frequencies [rad/s]") from None
    if not np.all(np.isfinite(w)):
        raise ValueError(f"{name}: frequencies must be finite [rad/s]")
    if positive:
        if w.ndim != 1 or w.size < 1:
            raise ValueError(f"{name}: expected a 1-D array of frequencies [rad/s]")
        if not (np.all(w > 0) and np.all(np.diff(w) > 0)):
            raise ValueError(f"{name}: frequencies must be positive and increasing [rad/s]")
    return w


def freqresp(G, w) -> np.ndarray:
    """Exact frequency response G(j w).

    Parameters
    ----------
    G : FOTF
        The system: an FOTF, or anything :func:`~fopid.runtime.lti.fotf.as_system` takes (a number, an
        expression string, a python-control transfer function).
    w : array_like
        Frequencies [rad/s], any shape, finite; negative w give the conjugate (the mirror
        branch of a Nyquist plot).

    Returns
    -------
    ndarray of complex
        N(j w)/D(j w), with (j w)^a = |w|^a exp(i sign(w) a pi/2) (principal branch) and
        e^{-j w tau} exact; an exact integer power is exact (j^2 = -1, not -1 + 1e-16 j).
    """
    G = as_system(G)
    w = _check_w(w)
    with np.errstate(divide="ignore", invalid="ignore"):
        return eval_jw(G._num, w) / eval_jw(G._den, w)


# --- ranges and grids -------------------------------------------------------------------------------

def _unity_frequency(c1: float, a1: float, c2: float, a2: float) -> float | None:
    """w > 0 where |c1| w^a1 = |c2| w^a2, computed in logs (a tiny a2 - a1 such as s^0.0001 puts it
    at 10^(+-thousands), which a float power overflows on); None beyond 1e+-300 rad/s."""
    if a1 == a2 or not c1 or not c2:
        return None
    lw = (math.log(abs(c1)) - math.log(abs(c2))) / (a2 - a1)
    return math.exp(lw) if abs(lw) < 690.0 else None


def _corners(p: dict) -> list[float]:
    items = [(a, c) for (a, _), c in p.items()]
    out = []
    for i, (a1, c1) in enumerate(items):
        for a2, c2 in items[i + 1:]:
            w = _unity_frequency(c1, a1, c2, a2)
            if w is not None:
                out.append(w)
    return out


def _edge(p: dict, lowest: bool) -> tuple[float, float]:
    a = (min if lowest else max)(a for a, _ in p)
    return a, sum(c for (aa, _), c in p.items() if aa == a)


def frequency_range(G) -> tuple[float, float]:
    """Default analysis range [rad/s]: two decades beyond every corner frequency, asymptote
    unity crossing and 1/delay of G, within [1e-8, 1e8] rad/s ([1e-2, 1e2] if G has none)."""
    G = as_system(G)
    pts = _corners(G._num) + _corners(G._den)
    if G._num:
        for lowest in (True, False):
            an, cn = _edge(G._num, lowest)
            ad, cd = _edge(G._den, lowest)
            w = _unity_frequency(cn, an, cd, ad)
            if w is not None:
                pts.append(w)
    pts += [1.0 / t for _, t in (*G._num, *G._den) if t > 0]
    if not pts:
        pts = [1.0]
    lo = max(min(pts) / 100.0, RANGE_LIMITS[0])
    hi = min(max(pts) * 100.0, RANGE_LIMITS[1])
    if not lo < hi:
        lo, hi = min(lo, hi) / 10, max(lo, hi) * 10
    return lo, hi


def check_delay_phase(tau: float, w_hi: float, name: str = "delay", what: str = "the analysis range") -> None:
    """Refuse a delay tau [s] whose phase tau w_hi [rad] up to w_hi [rad/s] exceeds :data:`MAX_DELAY_PHASE`
    (the grid and the count of phase crossovers grow with it), naming ``name`` and the largest delay allowed."""
    if tau > 0 and tau * w_hi > MAX_DELAY_PHASE:
        raise ValueError(f"{name}: {tau:g} s turns the phase by {tau * w_hi:.3g} rad over {what} (up to "
                         f"{w_hi:.4g} rad/s); allowed: delay x top frequency <= {MAX_DELAY_PHASE:g} rad, i.e. a "
                         f"delay <= {MAX_DELAY_PHASE / w_hi:.4g} s here (a longer delay needs minutes of analysis)")


def _nonzero(G: FOTF, what: str) -> None:
    if G.is_zero:
        raise ValueError(f"G: the transfer function is 0 (|G| = -inf dB, no phase): {what} needs a nonzero G")


def _check_range(w_range, G) -> tuple[float, float]:
    if w_range is None:
        lo, hi = frequency_range(G)
    else:
        try:
            lo, hi = (float(x) for x in w_range)
        except (TypeError, ValueError):
            raise ValueError(f"w_range: {w_range!r} is not a pair (w_lo, w_hi) in rad/s") from None
        if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
            raise ValueError(f"w_range: ({lo}, {hi}) rad/s; allowed: 0 < w_lo < w_hi, finite")
    check_delay_phase(G.max_delay, hi)
    return lo, hi


def _delay_points(w: np.ndarray, delay: float, max_phase: float) -> np.ndarray:
    """Evenly spaced frequencies over [w[0], w[-1]] at which a delay [s] turns by at most max_phase [rad]
    between neighbours: a log grid aliases e^{-j w tau} (a step of 2 pi k + small looks small), so the
    grid is sized by the delay before it is refined (at most MAX_DELAY_PHASE/max_phase points)."""
    if not delay or w.size < 2:
        return np.zeros(0)
    check_delay_phase(delay, float(w[-1]))
    n = int(math.ceil(delay * (w[-1] - w[0]) / max_phase)) + 1
    return np.linspace(w[0], w[-1], n)[1:-1]


def refine_grid(fun, w: np.ndarray, max_phase: float = np.pi / 4, max_log_mag: float = 0.115, delay: float = 0.0):
    """Insert log-midpoints where the wrapped phase of fun turns by more than max_phase [rad] or
    ln|fun| changes by more than max_log_mag (1 dB) between neighbours. Returns (w, fun(w), orig)
    with ``orig`` marking the points of the input grid. ``delay`` [s]: the largest delay in fun, whose
    phase the grid resolves first (:func:`_delay_points`)."""
    w = np.asarray(w, dtype=float)
    extra = _delay_points(w, delay, max_phase)
    orig = np.ones(w.size, dtype=bool)
    if extra.size:
        w = np.concatenate([w, extra])
        orig = np.concatenate([orig, np.zeros(extra.size, dtype=bool)])
        order = np.argsort(w, kind="stable")
        w, orig = w[order], orig[order]
    v = fun(w)
    for _ in range(40):
        with np.errstate(all="ignore"):
            ratio = v[1:] / v[:-1]
            bad = (np.abs(np.angle(ratio)) > max_phase) | (np.abs(np.log(np.abs(ratio))) > max_log_mag)
        bad &= np.isfinite(ratio) & (ratio != 0) & (w[1:] / w[:-1] > 1 + 1e-9)
        if not bad.any() or w.size + bad.sum() > MAX_GRID:
            break
        idx = np.nonzero(bad)[0]
        mid = np.sqrt(w[idx] * w[idx + 1])
        vm = fun(mid)
        w = np.insert(w, idx + 1, mid)
        v = np.insert(v, idx + 1, vm)
        orig = np.insert(orig, idx + 1, False)
    return w, v, orig


def analysis_grid(G, w_range=None, per_decade: int = PER_DECADE):
    """The refined search grid of ``G`` over w_range: (w [rad/s], G(j w))."""
    G = as_system(G)
    lo, hi = _check_range(w_range, G)
    w, v, _ = refine_grid(lambda x: freqresp(G, x), _log_grid(lo, hi, per_decade), delay=G.max_delay)
    return w, v


def _anchor_phase(G: FOTF) -> float:
    """Phase [rad] of G(j w) as w -> 0+: (a_n - a_d) pi/2 from the lowest terms, + pi for a negative ratio."""
    an, cn = _edge(G._num, True)
    ad, cd = _edge(G._den, True)
    return (an - ad) * np.pi / 2 + (np.pi if cn * cd < 0 else 0.0)


def _anchor_frequency(G: FOTF) -> float:
    """A frequency below which the lowest term of N and of D outweighs the others by 2 x (their count)."""
    logs = []
    for p in (G._num, G._den):
        a0, c0 = _edge(p, True)
        for (a, _), c in p.items():
            if a > a0 and c0:
                logs.append(math.log(abs(c0) / (2 * len(p) * abs(c))) / (a - a0))
        logs += [math.log(0.1 / t) for _, t in p if t > 0]
    return math.exp(max(min(logs, default=0.0), -600.0))


def continuous_phase(G, w) -> np.ndarray:
    """Unwrapped phase [rad] of G(j w) at increasing positive w, anchored at w -> 0+ to the
    low-frequency asymptote (so that 1/s^3 has -270 deg, not +90 deg)."""
    G = as_system(G)
    _nonzero(G, "a phase")
    w = _check_w(w, positive=True)
    wa = min(_anchor_frequency(G), w[0])
    prefix = np.logspace(np.log10(wa), np.log10(w[0]), max(int(np.log10(w[0] / wa) * 20), 2))[:-1] \
        if wa < w[0] else np.zeros(0)
    ww, v, orig = refine_grid(lambda x: freqresp(G, x), np.concatenate([prefix, w]), delay=G.max_delay)
    with np.errstate(all="ignore"):
        d = np.angle(v[1:] / v[:-1])
    d = np.where(np.isfinite(d), d, 0.0)
    ph = np.angle(v[0]) + np.concatenate([[0.0], np.cumsum(d)])
    ph += 2 * np.pi * np.round((_anchor_phase(G) - ph[0]) / (2 * np.pi))
    return ph[orig][prefix.size:]


class Bode(NamedTuple):
    """Bode data: w [rad/s], magnitude [dB], unwrapped phase [deg]."""

    w: np.ndarray
    mag_db: np.ndarray
    phase_deg: np.ndarray


def bode(G, w=None) -> Bode:
    """Magnitude [dB] and unwrapped phase [deg] of G(j w).

    Parameters
    ----------
    G : FOTF
        The system: an FOTF, or anything :func:`~fopid.runtime.lti.fotf.as_system` takes (a number, an
        expression string, a python-control transfer function).
    w : array_like, optional
        Increasing positive frequencies [rad/s]; default: :data:`PER_DECADE` points per
        decade over :func:`frequency_range`.

    Returns
    -------
    Bode
        (w, mag_db, phase_deg). The phase is continuous (unwrapped on a grid refined to
        steps below 45 degrees) and anchored to the low-frequency asymptote
        (a_n - a_d) 90 deg (+180 deg for a negative gain).
    """
    G = as_system(G)
    _nonzero(G, "a Bode plot")
    if w is None:
        lo, hi = frequency_range(G)
        w = np.logspace(np.log10(lo), np.log10(hi), int(np.log10(hi / lo) * PER_DECADE) + 1)
    w = _check_w(w, positive=True)
    check_delay_phase(G.max_delay, float(w[-1]))
    with np.errstate(divide="ignore"):
        mag = 20 * np.log10(np.abs(freqresp(G, w)))
    return Bode(w, mag, np.degrees(continuous_phase(G, w)))


# --- margins -------------------------------------------------------------------------------------

def _json(x):
    if isinstance(x, (list, tuple)):
        return [_json(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


@dataclass(frozen=True)
class Margins:
    """Stability margins of an open loop L (unity negative feedback).

    Attributes
    ----------
    gain_margin_db : float
        Worst-case gain margin [dB]: among the phase crossovers, the one with the smallest
        |GM| (python-control's rule); +inf when there is no phase crossover.
    phase_margin_deg : float
        Worst-case phase margin [deg]: among the gain crossovers, the smallest |PM|, with
        PM = (phase mod 360) - 180; +inf when |L| never crosses 1.
    phase_crossover, gain_crossover : float or None
        Their frequencies [rad/s]; None when there is no crossing.
    delay_margin_s : float
        Smallest PM [rad] / w_gc over the gain crossovers [s] (0 if a PM <= 0; inf if none).
    gain_margins_db, phase_crossovers, phase_margins_deg, gain_crossovers : tuple of float
        Every crossing found in ``w_range`` [rad/s], increasing frequency.
    w_range : tuple of float
        The search range (w_lo, w_hi) [rad/s].
    """

    gain_margin_db: float
    phase_margin_deg: float
    phase_crossover: float | None
    gain_crossover: float | None
    delay_margin_s: float
    gain_margins_db: tuple = ()
    phase_crossovers: tuple = ()
    phase_margins_deg: tuple = ()
    gain_crossovers: tuple = ()
    w_range: tuple = field(default=(), repr=False)

    def to_dict(self) -> dict:
        """JSON-ready: infinities become None (null)."""
        return {k: _json(list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


def solve_bracket(f, a: float, b: float, xtol: float = 1e-15) -> float:
    """The root of the scalar f in [a, b] whose samples changed sign, by Brent's method.

    The samples that found the bracket may come from another evaluation of the same quantity (a
    vectorized grid against this scalar f at exp(log w)), so at a root on, or within rounding of, an
    end the signs of f(a), f(b) can agree: then the end with the smaller |f| is the root (it is zero
    to rounding), where brentq would refuse the bracket."""
    fa, fb = float(f(a)), float(f(b))
    if fa == 0.0 or not math.isfinite(fb):
        return float(a)
    if fb == 0.0 or not math.isfinite(fa):
        return float(b)
    if (fa < 0) == (fb < 0):
        return float(a if abs(fa) <= abs(fb) else b)
    from scipy import optimize  # here: importing lti stays cheap

    return float(optimize.brentq(f, a, b, xtol=xtol, rtol=4 * np.finfo(float).eps, maxiter=200))


#: Above this many brackets (the phase crossovers of a delay) they are solved together by a vectorized
#: bisection to the same tolerance, not one brentq each (16 000 brentq calls take about 6 s).
MANY_BRACKETS = 64


def _bisect_all(fvec, a: np.ndarray, b: np.ndarray, xtol: float = 1e-15) -> np.ndarray:
    """Roots of the vectorized fvec in every bracket [a_k, b_k] at once, by bisection until each
    bracket is below xtol + 4 eps |a_k| (at most 60 halvings of a grid step)."""
    fa = fvec(a)
    for _ in range(60):
        if np.all(b - a <= xtol + 4 * np.finfo(float).eps * np.abs(a)):
            break
        m = 0.5 * (a + b)
        fm = fvec(m)
        left = (fm < 0) == (fa < 0)  # the root is right of m
        a, fa = np.where(left, m, a), np.where(left, fm, fa)
        b = np.where(left, b, m)
    return 0.5 * (a + b)


def _bracket_roots(f, u: np.ndarray, fu: np.ndarray, ok=None, fvec=None) -> list[float]:
    """Roots of f(u) bracketed by sign changes of the samples fu (and exact zeros), by brentq
    (or all at once by :func:`_bisect_all` with the vectorized ``fvec`` when there are many)."""
    out = []
    s = np.sign(fu)
    for i in np.nonzero(s == 0)[0]:
        out.append(float(u[i]))
    idx = [i for i in np.nonzero(s[:-1] * s[1:] < 0)[0] if ok is None or ok(i)]
    if fvec is not None and len(idx) > MANY_BRACKETS:
        idx = np.array(idx)
        out += [float(x) for x in _bisect_all(fvec, u[idx], u[idx + 1])]
        idx = []
    for i in idx:
        out.append(solve_bracket(f, float(u[i]), float(u[i + 1])))
    # a root at a grid point may close two brackets (or be an exact zero too): one root
    out = sorted(out)
    return [x for k, x in enumerate(out) if k == 0 or x > out[k - 1]]


def margins(L, w_range=None) -> Margins:
    """Gain and phase margins of the open loop L in unity negative feedback.

    Every gain crossover (|L| = 1) and phase crossover (L real negative) in ``w_range`` is
    bracketed on the refined grid and solved by Brent's method on the exact L(j w); the
    worst cases follow python-control's ``stability_margins`` (smallest |GM| in dB,
    smallest |PM|). GM = -20 log10 |L(j w_pc)|; PM = (phase mod 360) - 180 at w_gc.

    Parameters
    ----------
    L : FOTF
        The open loop (e.g. ``C * G``).
    w_range : (float, float), optional
        Search range [rad/s]; default :func:`frequency_range`.

    Returns
    -------
    Margins
        The worst gain and phase margins, their crossovers, the delay margin, every crossing.
    """
    L = as_system(L)
    lo, hi = _check_range(w_range, L)
    return margins_of_response(lambda x: freqresp(L, x), lo, hi, L.max_delay)


def _log_grid(lo: float, hi: float, per_decade: int = PER_DECADE) -> np.ndarray:
    n = max(int(math.ceil(np.log10(hi / lo) * per_decade)) + 1, 2)
    return np.logspace(np.log10(lo), np.log10(hi), n)


def margins_of_response(resp, lo: float, hi: float, delay: float = 0.0) -> Margins:
    """:func:`margins` of any open loop given by its vectorized frequency response ``resp(w)``
    over [lo, hi] rad/s (e.g. a sampled loop L(e^{j w h}) up to the Nyquist frequency); ``delay``
    [s]: the largest delay in it (the grid resolves its phase; limited by :data:`MAX_DELAY_PHASE`)."""
    check_delay_phase(delay, hi)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # |L| = 0 or inf at a point (a zero or pole on the axis) is a value here, not a warning
        return _margins(resp, lo, hi, delay)


def _margins(resp, lo: float, hi: float, delay: float) -> Margins:
    w, v, _ = refine_grid(resp, _log_grid(lo, hi), delay=delay)
    u = np.log(w)
    r = lambda uu: resp(np.array([math.exp(uu)]))[0]  # noqa: E731
    mag = np.log(np.abs(v))
    wgc = [math.exp(x) for x in _bracket_roots(lambda uu: float(np.log(np.abs(r(uu)))), u, mag,
                                               fvec=lambda uu: np.log(np.abs(resp(np.exp(uu)))))]
    arg = np.angle(-v)  # 0 at a phase crossover; +-pi where L crosses the positive real axis
    wpc = [math.exp(x) for x in _bracket_roots(lambda uu: float(np.angle(-r(uu))), u, arg,
                                               ok=lambda i: abs(arg[i]) < np.pi / 2 and abs(arg[i + 1]) < np.pi / 2,
                                               fvec=lambda uu: np.angle(-resp(np.exp(uu))))]
    # L at the crossings, at exp(log w) as the solver saw them (one vectorized call)
    lpc, lgc = (resp(np.exp(np.log(np.array(x, dtype=float)))) if x else np.zeros(0, complex) for x in (wpc, wgc))
    gms = tuple(float(x) for x in -20 * np.log10(np.abs(lpc)))
    pms = [float(x) for x in np.remainder(np.degrees(np.angle(lgc)), 360.0) - 180.0]
    gm, wp = math.inf, None
    if gms:
        i = int(np.argmin(np.abs(gms)))
        gm, wp = gms[i], wpc[i]
    pm, wg, dm = math.inf, None, math.inf
    if pms:
        i = int(np.argmin(np.abs(pms)))
        pm, wg = pms[i], wgc[i]
        dm = min(max(np.radians(p), 0.0) / x for p, x in zip(pms, wgc))
    return Margins(gm, pm, wp, wg, float(dm), gms, tuple(wpc), tuple(pms), tuple(wgc), (lo, hi))


# --- sensitivity peaks and bandwidth ---------------------------------------------------------------

@dataclass(frozen=True)
class Peaks:
    """Peaks of the sensitivity S = 1/(1 + L) and complementary sensitivity T = L/(1 + L).

    Attributes
    ----------
    ms : float
        max |S(j w)| (absolute, not dB; :attr:`ms_db` in dB).
    ms_frequency : float
        Where it occurs [rad/s] (0 or inf when the supremum is a limit at w -> 0 or w -> inf).
    mt : float
        max |T(j w)| (absolute; :attr:`mt_db` in dB).
    mt_frequency : float
        Where it occurs [rad/s].
    """

    ms: float
    ms_frequency: float
    mt: float
    mt_frequency: float

    @property
    def ms_db(self) -> float:
        return _db(self.ms)

    @property
    def mt_db(self) -> float:
        return _db(self.mt)

    def to_dict(self) -> dict:
        return {k: _json(v) for k, v in {**self.__dict__, "ms_db": self.ms_db, "mt_db": self.mt_db}.items()}


def _db(x: float) -> float:
    """20 log10 x [dB]; -inf for 0 (Mt of a zero loop), inf for inf."""
    return -math.inf if x == 0 else math.inf if math.isinf(x) else 20 * math.log10(x)


def peak_magnitude(fun, w: np.ndarray, limits: tuple[float, float]) -> tuple[float, float]:
    """max |fun(j w)| over w > 0: bounded maximization (in log w) around each grid maximum,
    compared with the limits at w -> 0 and w -> inf."""
    from scipy import optimize  # here: importing lti stays cheap

    u = np.log(w)
    m = np.abs(fun(w))
    best, wbest = -math.inf, math.nan
    cand = [i for i in range(1, m.size - 1) if m[i] >= m[i - 1] and m[i] >= m[i + 1]]
    cand = sorted(cand, key=lambda i: -m[i])[:MAX_PEAK_CANDIDATES]
    for i in cand:
        r = optimize.minimize_scalar(lambda uu: -float(np.abs(fun(np.exp(uu)))), bounds=(u[i - 1], u[i + 1]),
                                     method="bounded", options={"xatol": 1e-12})
        val = max(-r.fun, m[i])
        if val > best:
            best, wbest = val, (math.exp(r.x) if -r.fun >= m[i] else float(w[i]))
    for val, where in ((limits[0], 0.0), (limits[1], math.inf), (m[0], w[0]), (m[-1], w[-1])):
        if not np.isnan(val) and val > best * (1 + 1e-12):  # an infinite limit (L(0) = -1) is the supremum
            best, wbest = float(val), where
    if best == -math.inf:
        return math.inf, math.nan
    return float(best), float(wbest)


def sensitivity_peaks(L, w_range=None) -> Peaks:
    """Ms = max |1/(1 + L(j w))| and Mt = max |L/(1 + L)| of the unity-feedback loop around L.

    Maximized by a bounded search (Brent, in log w, to 1e-12) around every local maximum of
    the refined grid, and compared with the exact limits at w -> 0 and w -> inf.

    Parameters
    ----------
    L : FOTF
        The open loop (e.g. ``C * G``).
    w_range : (float, float), optional
        Search range [rad/s]; default :func:`frequency_range`.

    Returns
    -------
    Peaks
    """
    L = as_system(L)
    lo, hi = _check_range(w_range, L)
    l0 = L.dcgain()
    linf = math.nan if L.delay or L.has_internal_delay else L.limit_at_infinity()  # no limit with a delay
    return peaks_of_response(lambda x: freqresp(L, x), lo, hi, l0, linf, L.max_delay)


def peaks_of_response(resp, lo: float, hi: float, l0: float = math.nan, linf: float = math.nan,
                      delay: float = 0.0) -> Peaks:
    """:func:`sensitivity_peaks` of any open loop given by ``resp(w)`` over [lo, hi] rad/s; ``l0``,
    ``linf``: its limits at w -> 0 and w -> inf when known (nan: not used); ``delay`` [s] as in
    :func:`margins_of_response`."""
    check_delay_phase(delay, hi)
    w, _, _ = refine_grid(resp, _log_grid(lo, hi), delay=delay)

    def limits(f):
        # |f(L)| as w -> 0 and w -> inf; an infinite L gives f's limit at infinity; L -> -1 gives inf
        with np.errstate(divide="ignore", invalid="ignore"):
            return tuple(math.nan if np.isnan(x) else float(abs(f(np.float64(x)))) if np.isfinite(x)
                         else float(abs(f(np.float64(math.copysign(1e300, x))))) for x in (l0, linf))

    def S(x):
        with np.errstate(divide="ignore", invalid="ignore"):
            return 1.0 / (1.0 + resp(x))

    def T(x):
        with np.errstate(divide="ignore", invalid="ignore"):
            v = resp(x)
            return v / (1.0 + v)

    ms, wms = peak_magnitude(S, w, limits(lambda x: 1.0 / (1.0 + x)))
    mt, wmt = peak_magnitude(T, w, limits(lambda x: x / (1.0 + x)))
    return Peaks(ms, wms, mt, wmt)


def bandwidth(G, drop_db: float = -3.0, w_range=None) -> float | None:
    """Bandwidth [rad/s]: the first frequency at which |G(j w)| falls ``drop_db`` below the DC gain
    |G(0)| (MATLAB's definition), found by Brent's method on the exact magnitude. For a loop L, the
    closed-loop bandwidth is ``bandwidth(feedback(L))``.

    Parameters
    ----------
    G : FOTF
        The system.
    drop_db : float
        The drop below |G(0)| [dB], negative.
    w_range : (float, float), optional
        Search range [rad/s]; default :func:`frequency_range`.

    Returns
    -------
    float or None
        The bandwidth [rad/s]; None when G(0) is 0 or infinite (no reference level); inf when the gain
        stays above the level over ``w_range``; 0.0 when it is below the level already at
        :data:`BANDWIDTH_FLOOR` (a crossing below any frequency analysed, as for 1/(s^0.0001 + 2)).

    Examples
    --------
    >>> from fopid.runtime.lti import bandwidth, fotf
    >>> round(bandwidth(fotf("1", "s+1")), 6)  # |1/(j w + 1)|^2 = 10^-0.3: w = sqrt(10^0.3 - 1)
    0.997628
    """
    G = as_system(G)
    drop_db = float(drop_db)
    if not (np.isfinite(drop_db) and drop_db < 0):
        raise ValueError(f"drop_db: {drop_db!r} dB; allowed: a finite negative number")
    g0 = G.dcgain()
    if not np.isfinite(g0) or g0 == 0:
        return None
    level = 20 * math.log10(abs(g0)) + drop_db
    lo, hi = _check_range(w_range, G)
    w, v = analysis_grid(G, (lo, hi))
    with np.errstate(divide="ignore"):
        f = 20 * np.log10(np.abs(v)) - level
    below = np.nonzero(f < 0)[0]
    if below.size == 0:
        return math.inf
    i = int(below[0])
    fun = lambda uu: float(20 * np.log10(np.abs(freqresp(G, math.exp(uu)))) - level)  # noqa: E731
    if i == 0:
        # already below the level at the range's bottom: the crossing is lower, found by decades down to
        # BANDWIDTH_FLOOR (returning w[0] reported the range's edge as the bandwidth)
        hi_u = math.log(w[0])
        with np.errstate(all="ignore"):
            for lo_w in 10.0 ** np.arange(math.floor(math.log10(w[0])) - 1, math.log10(BANDWIDTH_FLOOR) - 1, -1):
                if fun(math.log(lo_w)) >= 0:
                    return math.exp(solve_bracket(fun, math.log(lo_w), hi_u))
                hi_u = math.log(lo_w)
        return 0.0
    return math.exp(solve_bracket(fun, math.log(w[i - 1]), math.log(w[i])))


# --- the sampled hold, log-derivatives and suprema over a band (used by the frequency design) --------

def _poly_and_derivative(p: dict, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """sum c (j w)^a e^{-j w tau} and its derivative d/dw = sum c (j w)^a e^{-j w tau} (a/w - j tau)."""
    v = np.zeros(w.shape, dtype=complex)
    dv = np.zeros(w.shape, dtype=complex)
    for (a, t), c in p.items():
        term = c * np.power(w, a) * unit_phase(a) if a else np.full(w.shape, complex(c))
        if t:
            term = term * np.exp(-1j * w * t)
        v += term
        dv += term * (a / w - 1j * t)
    return v, dv


def log_derivative(G: FOTF, w) -> np.ndarray:
    """d/dw log G(j w) = N'/N - D'/D at w > 0 [1/(rad/s)], exact for every term c s^a e^{-tau s}:
    d/dw [c (j w)^a e^{-j w tau}] = c (j w)^a e^{-j w tau} (a/w - j tau). Its imaginary part is
    d arg G/d w [rad/(rad/s)], its real part d ln|G|/d w."""
    w = np.asarray(w, dtype=float)
    if np.any(w <= 0) or not np.all(np.isfinite(w)):
        raise ValueError("w: frequencies must be positive and finite [rad/s]")
    n, dn = _poly_and_derivative(G.num_poly, w)
    d, dd = _poly_and_derivative(G.den_poly, w)
    with np.errstate(divide="ignore", invalid="ignore"):
        return dn / n - dd / d


def hold_response(w, h: float) -> np.ndarray:
    """The zero-order hold of period h [s] seen in continuous time, (1 - e^{-j w h})/(j w h) (exact;
    1 at w = 0)."""
    x = np.asarray(w, dtype=float) * h
    with np.errstate(divide="ignore", invalid="ignore"):
        v = -np.expm1(-1j * x) / (1j * x)
    return np.where(x == 0, 1.0 + 0j, v)


def hold_log_derivative(w, h: float) -> np.ndarray:
    """d/dw log of :func:`hold_response`: j h/(e^{j w h} - 1) - 1/w (-> -j h/2 as w -> 0)."""
    w = np.asarray(w, dtype=float)
    x = w * h
    with np.errstate(divide="ignore", invalid="ignore"):
        v = h * (1j / np.expm1(1j * x) - 1.0 / x)
    return np.where(x < 1e-4, -0.5j * h - h * x / 12.0, v)  # series below 1e-4: j/(e^{jx}-1) - 1/x = -j/2 - x/12 + ...


def sup_magnitude(fun, lo: float, hi: float, per_decade: int = 200) -> tuple[float, float]:
    """max |fun(w)| over [lo, hi] [rad/s]: a log grid, then a bounded search around its largest point."""
    from scipy import optimize  # here: importing lti stays cheap

    n = max(int(math.ceil(math.log10(hi / lo) * per_decade)) + 1, 3)
    w = np.logspace(math.log10(lo), math.log10(hi), n)
    m = np.abs(fun(w))
    i = int(np.nanargmax(m))
    best, wb = float(m[i]), float(w[i])
    a, b = math.log(w[max(i - 1, 0)]), math.log(w[min(i + 1, n - 1)])
    if b > a:
        r = optimize.minimize_scalar(lambda u: -float(np.abs(fun(np.array([math.exp(u)])))[0]), bounds=(a, b),
                                     method="bounded", options={"xatol": 1e-12})
        if -r.fun > best:
            best, wb = float(-r.fun), math.exp(r.x)
    return best, wb
