"""A geared servo with Coulomb and static friction, simulated independently of fopid (the tests' rig).

T omega' + omega = K (u - f) with f = F_c sign(omega) while moving, exact sticking (omega = 0) while
|u| <= F_s at rest, breakaway in the direction of u: Heun's method (explicit trapezoid) on a grid
``sub`` times finer than the log, a zero crossing of omega located by linear interpolation inside
the substep (the rest of the substep then stuck or reversed). Not the fit's simulator (closed-form
parts, lfilter chunks) nor fopid's plant. The logged input is the command; the plant sees it
``delay_samples`` periods later (the rig's I/O delay); the encoder quantizes the position (with
noise before the quantizer, as a real encoder's jitter).
"""
from __future__ import annotations

import math

import numpy as np


def friction_servo(u_cmd, h, K, T, Fc, Fs=None, delay_samples=1, sub=20, noise=0.0, counts=4096, seed=1,
                   return_true=False):
    """Measured positions y_k [rad] (and the true theta_k with ``return_true``) under the commands u_cmd [V]."""
    Fs = Fc if Fs is None else Fs
    u_cmd = np.asarray(u_cmd, float)
    n = u_cmd.size
    ua = np.zeros(n)
    ua[delay_samples:] = u_cmd[:n - delay_samples]
    dt = h / sub
    th = om = 0.0
    true = np.empty(n)

    def acc(w, v, s):
        return (K * (v - Fc * s) - w) / T

    for k in range(n):
        true[k] = th
        v = ua[k]
        for _ in range(sub):
            step = dt
            while step > 0:
                if om == 0.0:
                    if abs(v) <= Fs:
                        step = 0.0          # stuck
                        break
                    s = math.copysign(1.0, v)
                else:
                    s = math.copysign(1.0, om)
                a1 = acc(om, v, s)
                w_pred = om + step * a1
                w_new = om + 0.5 * step * (a1 + acc(w_pred, v, s))
                if om != 0.0 and w_new * s < 0.0:
                    frac = om / (om - w_new)        # the zero crossing inside the substep
                    th += 0.5 * (om + 0.0) * frac * step
                    om = 0.0
                    step *= 1.0 - frac
                    continue
                th += 0.5 * (om + w_new) * step
                om = w_new
                step = 0.0
    rng = np.random.default_rng(seed)
    meas = true + (noise * rng.standard_normal(n) if noise else 0.0)
    if counts:
        q = 2 * math.pi / counts
        meas = np.floor(meas / q) * q
    return (meas, true) if return_true else meas


def multilevel(n, rng, levels=(0.6, 3.0), hold=(150, 400), rest=0.3):
    """Steps of random sign and size in +-[levels], a share ``rest`` of them at 0 V (rest-to-motion
    transitions), each held a random number of samples."""
    out = np.empty(n)
    k = 0
    while k < n:
        m = int(rng.integers(*hold))
        out[k:k + m] = 0.0 if rng.random() < rest else rng.choice([-1, 1]) * rng.uniform(*levels)
        k += m
    return out


def ramps(n, rng, top=2.0, ramp=(300, 700), hold=(100, 250)):
    """Slow ramps from 0 V to +-top and back, with rests between: breakaway at a well-defined input."""
    out = np.zeros(n)
    k = 0
    while k < n:
        m = int(rng.integers(*ramp))
        sgn = rng.choice([-1, 1])
        seg = sgn * top * np.minimum(np.arange(m) / (0.6 * m), 1.0)
        out[k:k + m] = seg[:max(0, min(m, n - k))]
        k += m + int(rng.integers(*hold))
    return out
