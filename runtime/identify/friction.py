"""Exact simulation of the servo with Coulomb and static friction at its input, under a ZOH input.

The model (the servo of [L] eq. 10 with friction in input units, V):

    T omega' + omega = K (u(t - tau) - f),   theta' = omega,
    f = F_c sign(omega)                       while moving (omega != 0),
    stuck (omega = 0 exactly, f = u)          while omega = 0 and |u| <= F_s,
    breakaway with f = F_c sign(u)            when omega = 0 and |u| > F_s  (F_s >= F_c).

``F_s = F_c`` is Coulomb friction alone (with exact sticking). With w = omega/K the friction's switching
does not depend on K (sign w = sign omega, the stick test is on u), so theta - theta_0 = K g(u; T, F_c,
F_s, tau) and the fit projects K and theta_0 out as for the linear model
(:mod:`fopid.runtime.identify.servo`).

Between events the motion is the linear model with the input u - F_c s (s the direction), exactly
discretized: over a constant input b for a time dt, w -> b + (w - b) e^{-dt/T} and x = int w ->
x + b dt + (w - b) T (1 - e^{-dt/T}). With a delay tau = d h + eps h each period has two constant
parts (u_{k-d-1} over eps h, then u_{k-d}), composed exactly. The samples run as a linear filter
(scipy.signal.lfilter) in chunks of at most :data:`CHUNK` samples under the assumed direction; the first
sample in which w would reach zero (at the part boundary or the period's end) is stepped exactly
instead: the zero crossing located in closed form, t* = T ln((w - b)/(-b)), then the stick test,
sticking or the reversal for the rest of the part. A stuck joint stays until the first part whose
|u| exceeds F_s (a vectorized search). At most :data:`MAX_EVENTS_PER_SAMPLE` events per part (a stop
and a breakaway) -- a bounded run.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.signal import lfilter

__all__ = ["CHUNK", "MAX_EVENTS_PER_SAMPLE", "simulate_friction"]

#: Samples per chunk of the linear filter between events.
CHUNK = 256
#: Events (a stop, a breakaway) per constant part of a period, at most (two suffice: stop, then reverse).
MAX_EVENTS_PER_SAMPLE = 3


def _delayed(u: np.ndarray, d: int) -> np.ndarray:
    out = np.zeros_like(u)
    if d < u.size:
        out[d:] = u[:u.size - d]
    return out


def _part(x: float, w: float, v: float, dt: float, T: float, Fc: float, Fs: float) -> tuple[float, float]:
    """(x, w) after a constant input v for dt, with every stop and breakaway (exact)."""
    for _ in range(MAX_EVENTS_PER_SAMPLE):
        if dt <= 0.0:
            return x, w
        if w == 0.0:
            if abs(v) <= Fs:
                return x, 0.0                      # stuck: stays exactly at rest for the rest of the part
            s = 1.0 if v > 0 else -1.0             # breakaway in the direction of the input
        else:
            s = 1.0 if w > 0 else -1.0
        b = v - Fc * s
        if b * s < 0.0 and w != 0.0:
            # w decays towards b of the other sign: zero at t* = T ln((w - b)/(-b))
            ts = T * math.log((w - b) / (-b))
            if ts < dt:
                x += b * ts + (w - b) * T * (-math.expm1(-ts / T))
                w, dt = 0.0, dt - ts
                continue
        e = math.exp(-dt / T)
        x += b * dt + (w - b) * T * (1.0 - e)
        w = b + (w - b) * e
        if w * s <= 0.0:      # (rounding at a stop within the part's end) never a false reversal
            w = 0.0
        return x, w
    return x, w


def simulate_friction(u: np.ndarray, h: float, T: float, Fc: float, Fs: float | None = None,
                      delay: float = 0.0) -> np.ndarray:
    """g_k = int_0^{t_k} w dt [rad per rad/(V s)] at the samples of a ZOH input u [V] from rest (u = 0 before
    the record): theta_k = theta_0 + K g_k (module docstring).

    Parameters
    ----------
    u : ndarray
        The input at each sample [V].
    h : float
        The period [s].
    T : float
        The time constant [s].
    Fc : float
        The Coulomb friction [V], >= 0.
    Fs : float, optional
        The static friction [V] (default Fc), >= Fc.
    delay : float
        The input delay [s], >= 0.
    """
    u = np.asarray(u, float)
    n = u.size
    Fs = Fc if Fs is None else max(Fs, Fc)
    d = int(math.floor(delay / h + 1e-12))
    eps = delay / h - d
    if eps < 1e-12:
        eps = 0.0
    v0 = _delayed(u, d)                          # u_{k-d} over the second part
    v1 = _delayed(u, d + 1) if eps > 0 else v0   # u_{k-d-1} over the first (eps h)
    dt1, dt0 = eps * h, (1.0 - eps) * h
    e1, e0 = math.exp(-dt1 / T), math.exp(-dt0 / T)
    t1, t0 = T * (1.0 - e1), T * (1.0 - e0)
    E = e1 * e0
    # the composed period: w' = E w + (1 - e1) e0 b1 + (1 - e0) b0, x' = x + cw w + c1 b1 + c0 b0
    g1, g0 = (1.0 - e1) * e0, 1.0 - e0
    cw, c1, c0 = t1 + e1 * t0, dt1 - t1 + (1.0 - e1) * t0, dt0 - t0
    moving = (np.abs(v1) > Fs) | (np.abs(v0) > Fs)
    out = np.empty(n)
    x = w = 0.0
    k = 0
    while k < n:
        out[k] = x
        if w == 0.0:
            # at rest: the next period whose input breaks away
            if not moving[k]:
                nxt = np.flatnonzero(moving[k:])
                stop = n if nxt.size == 0 else k + int(nxt[0])
                out[k:stop] = x
                k = stop
                continue
            x, w = _part(x, w, v1[k], dt1, T, Fc, Fs)
            x, w = _part(x, w, v0[k], dt0, T, Fc, Fs)
            k += 1
            continue
        s = 1.0 if w > 0 else -1.0
        m = min(CHUNK, n - k)
        b1, b0 = v1[k:k + m] - Fc * s, v0[k:k + m] - Fc * s
        wn = lfilter([1.0], [1.0, -E], g1 * b1 + g0 * b0, zi=[E * w])[0]   # w at the ends of periods k..k+m-1
        wstart = np.r_[w, wn[:-1]]
        bad = wn * s <= 0.0
        if eps > 0:
            bad |= (e1 * wstart + (1.0 - e1) * b1) * s <= 0.0             # w at the part boundary
        j = int(np.argmax(bad)) if bad.any() else m
        if j > 0:
            xs = x + np.cumsum(cw * wstart[:j] + c1 * b1[:j] + c0 * b0[:j])
            out[k:k + j] = np.r_[x, xs[:-1]]
            x, w = float(xs[-1]), float(wn[j - 1])
            k += j
        if j < m:
            out[k] = x
            x, w = _part(x, w, v1[k], dt1, T, Fc, Fs)
            x, w = _part(x, w, v0[k], dt0, T, Fc, Fs)
            k += 1
    return out
