"""Time grids for the exact steps of a continuous plant with delays of any length (``tune freq --plant``).

fopid's step response (:func:`fopid.runtime.lti.step`) shifts by exact delays of whole time steps
only. The frequency-domain design uses every delay exactly; for the time responses
:func:`plant_step_grid` chooses the step h:

1. h0 = (12 periods of w_c)/4800, the grid without delays;
2. with delays, the largest h <= h0 of which every delay is a whole multiple (within 1e-7 of a
   step): h = tau_min/k for k = ceil(tau_min/h0), ... at most :data:`MAX_TRIES` values and at most
   :data:`MAX_GRID` (2^20) samples. One delay always has one (k = ceil(tau_min/h0)) unless it is shorter
   than 12 periods/MAX_GRID; the responses are then exact up to the quadrature (~1e-10);
3. otherwise (incommensurate delays, or a delay too short for MAX_GRID steps) the grid h0 (or
   tau_min/ceil(tau_min/h0) when that fits), and :func:`step_model` rounds each delay to the nearest
   whole step: every delay within h/2 of its value, and the response within about
   (h/2) max |y'| of the exact one (first order in the delay error). ``note`` says which, and
   ``tune freq`` reports the estimate from the computed response (:func:`error_estimate`).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["PERIODS", "PER_PERIOD", "MAX_TRIES", "MAX_GRID", "delays_of", "plant_step_grid", "step_model",
           "error_estimate"]

#: Span of the grid in periods of w_c, and samples per period without delays (the grid of
#: :func:`fopid.runtime.design.isodamping.step_grid`).
PERIODS = 12.0
PER_PERIOD = 400
#: Whole fractions tau_min/k tried for a common step of several delays.
MAX_TRIES = 1000
#: Most samples of a grid chosen for delays: the step's own limit (a step costs O(N log N), ~5 s at it).
from ..lti.timeresp import MAX_POINTS as MAX_GRID  # noqa: E402
_TOL = 1e-7


def delays_of(G) -> list[float]:
    """The distinct positive delays [s] of the terms of ``G`` (numerator and denominator), sorted."""
    return sorted({float(t) for _, t in (*G.num_poly, *G.den_poly) if t > 0})


def _whole(tau: float, h: float) -> bool:
    d = tau / h
    return abs(d - round(d)) <= _TOL * max(1.0, d)


def plant_step_grid(G, wc: float) -> tuple[np.ndarray, dict]:
    """(t, note): the uniform grid from 0 over :data:`PERIODS` periods of ``wc`` [rad/s] for the steps of
    loops around ``G`` (module docstring); ``note``: ``h_s``, ``exact`` (every delay a whole number of
    steps), ``rounded`` (delay and its grid value [s], for those rounded), ``max_delay_error_s``."""
    t_end = PERIODS * 2 * math.pi / wc
    n0 = int(PERIODS * PER_PERIOD)
    h0 = t_end / n0
    taus = delays_of(G)
    if not taus:
        return h0 * np.arange(n0 + 1), {"h_s": h0, "exact": True, "rounded": [], "max_delay_error_s": 0.0}
    tmin = taus[0]
    k0 = math.ceil(tmin / h0 - 1e-9)
    for k in range(k0, k0 + MAX_TRIES):
        h = tmin / k
        n = int(math.ceil(t_end / h - 1e-9))
        if n + 1 > MAX_GRID:
            break
        if all(_whole(tau, h) for tau in taus):
            return h * np.arange(n + 1), {"h_s": h, "exact": True, "rounded": [], "max_delay_error_s": 0.0}
    h = tmin / k0
    if math.ceil(t_end / h - 1e-9) + 1 > MAX_GRID:
        h = h0
    n = int(math.ceil(t_end / h - 1e-9))
    rounded = [[tau, round(tau / h) * h] for tau in taus if not _whole(tau, h)]
    return h * np.arange(n + 1), {"h_s": h, "exact": False, "rounded": rounded,
                                  "max_delay_error_s": max(abs(a - b) for a, b in rounded)}


def step_model(G, t):
    """``G`` with every delay rounded to a whole step of the grid ``t`` (``G`` itself when none moves)."""
    from ..lti.fotf import FOTF, term_key

    h = float(t[1] - t[0])
    if all(_whole(tau, h) for tau in delays_of(G)):
        return G

    def move(p):
        out = {}
        for (a, tau), c in p.items():
            k = term_key(a, round(tau / h) * h if tau > 0 else 0.0)
            out[k] = out.get(k, 0.0) + c
        return {k: c for k, c in out.items() if c != 0.0}

    return FOTF._make(move(dict(G.num_poly)), move(dict(G.den_poly)))


def error_estimate(t, y, note: dict) -> float:
    """(largest delay error) x max |y'| [units of y]: the first-order error of a response on a grid whose
    delays were rounded (0 when every delay is exact)."""
    if note["exact"]:
        return 0.0
    h = float(t[1] - t[0])
    return float(note["max_delay_error_s"] * np.max(np.abs(np.diff(y))) / h)
