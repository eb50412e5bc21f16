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
   tau_min/ceil(tau_min/h0) when that fits), and :func:`step_model` interpolates each delay between
   its neighbouring whole steps, tau = (k + f) h, 0 < f < 1:

       e^{-s tau} ~ (1 - f) e^{-s k h} + f e^{-s (k + 1) h},

   the delayed signal linearly interpolated (in every term, so inside a loop too). Its error is
   f (1 - f) (w h)^2/2 at frequency w, and in time f (1 - f) h^2/2 max |y''|, or f (1 - f) h times a
   jump of y' (a kink, e.g. the delayed step of a first-order lag); :func:`error_estimate` gives
   max f (1 - f) x max |second difference of y|, which covers both, and ``tune freq`` reports it.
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
MAX_GRID = 2 ** 20  # = fopid.runtime.lti.timeresp.MAX_POINTS (tests/cli/test_design_path.py checks)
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
    inter = [[tau, math.floor(tau / h) * h, tau / h - math.floor(tau / h)] for tau in taus if not _whole(tau, h)]
    return h * np.arange(n + 1), {"h_s": h, "exact": False, "interpolated": inter,
                                  "max_f1f": max(f * (1 - f) for _, _, f in inter)}


def step_model(G, t):
    """``G`` with every delay that is not a whole step of the grid ``t`` interpolated between its
    neighbouring whole steps (module docstring); ``G`` itself when every delay is whole."""
    from ..lti.fotf import FOTF, term_key

    h = float(t[1] - t[0])
    if all(_whole(tau, h) for tau in delays_of(G)):
        return G

    def move(p):
        out = {}

        def add(a, tau, c):
            k = term_key(a, tau)
            out[k] = out.get(k, 0.0) + c

        for (a, tau), c in p.items():
            if tau <= 0 or _whole(tau, h):
                add(a, round(tau / h) * h if tau > 0 else 0.0, c)
                continue
            k = math.floor(tau / h)
            f = tau / h - k
            add(a, k * h, c * (1 - f))
            add(a, (k + 1) * h, c * f)
        return {k: c for k, c in out.items() if c != 0.0}

    return FOTF._make(move(dict(G.num_poly)), move(dict(G.den_poly)))


def error_estimate(t, y, note: dict) -> float:
    """max f (1 - f) x max |y_{n+1} - 2 y_n + y_{n-1}| [units of y]: the error of a response whose delays were
    interpolated (module docstring); 0 when every delay is a whole number of steps."""
    if note["exact"] or len(y) < 3:
        return 0.0
    return float(note["max_f1f"] * np.max(np.abs(np.diff(y, 2))))
