"""Simulated rigs for the identification tests, independent of the identification code.

- the DC servo of [L] eq. 10 stepped by the shipped model's generated RK4 plant step
  (``lino_servo``) through fopid's servo I/O (encoder, DAC, one-sample delay, noise): the
  logged input is the controller's command, the plant sees it after the DAC and the delay;
- a fractional servo K/(s (T s^alpha + 1)) by a Grunwald-Letnikov time stepping on a grid ten
  times finer than the log (first order in the step: an independent, cruder method).
"""
from __future__ import annotations

import math

import numpy as np

from fopid.runtime import load_model
from fopid.runtime.sim.servo_io import IOSettings, ServoIO


def prbs(n: int, rng, amplitude=2.0, hold=(40, 200)) -> np.ndarray:
    """A random binary input holding each level for a random number of samples."""
    out = np.empty(n)
    k, level = 0, amplitude
    while k < n:
        m = int(rng.integers(*hold))
        out[k:k + m] = level
        level = -level if rng.random() < 0.8 else level
        k += m
    return out


def servo_rig(u_cmd: np.ndarray, h: float, K: float, T: float, delay: bool = True, noise: float = 0.0,
              counts: int = 4096, seed: int = 1) -> np.ndarray:
    """Measured positions y_k of the lino_servo model (K_E = K, T_E = T) under the commands u_cmd."""
    m = load_model("lino_servo")
    p = m.parameters(K_E=K, T_E=T)
    io = ServoIO(IOSettings(ideal=False, dac_bits=16, dac_range_v=10.0, encoder_counts_per_rev=counts, delay=delay,
                            noise_std_rad=noise, seed=seed), m.gear_ratio(p), m.amplifier_gain(p), m.voltage_scale(p),
                 channels=1)
    x = np.zeros(2)
    y, ua = np.zeros(1), np.zeros(1)
    out = np.empty(u_cmd.size)
    for k, uk in enumerate(u_cmd):
        io.measure(x, k * h, y)
        out[k] = y[0]
        io.actuate(np.array([uk]), k * h, ua)
        x = m.plant_step(x, ua, h, 8, p)
    return out


def gl_fractional_servo(u: np.ndarray, h: float, K: float, T: float, alpha: float, sub: int = 10) -> np.ndarray:
    """theta_k of T D^(1+alpha) theta + D theta = K u (ZOH u, from rest) by Grunwald-Letnikov on omega = D theta:
    T d^-alpha sum_j w_j omega_(k-j) + omega_k = K u_k, w_j = (-1)^j binom(alpha, j), step d = h/sub;
    theta by the trapezoidal rule."""
    d = h / sub
    n = u.size * sub
    w = np.empty(n + 1)
    w[0] = 1.0
    for j in range(1, n + 1):
        w[j] = w[j - 1] * (1.0 - (alpha + 1.0) / j)
    c = T * d ** (-alpha)
    rev = np.zeros(n + 1)            # omega_j at index n - j: the history sum is a contiguous dot product
    uu = np.repeat(u, sub)
    for k in range(1, n + 1):
        hist = np.dot(w[1:k + 1], rev[n - k + 1:])
        rev[n - k] = (K * uu[k - 1] - c * hist) / (c * w[0] + 1.0)
    om = rev[::-1]
    th = np.concatenate([[0.0], np.cumsum(0.5 * (om[1:] + om[:-1]) * d)])
    return th[::sub][:u.size]


def quantize(theta: np.ndarray, counts: int = 4096) -> np.ndarray:
    q = 2 * math.pi / counts
    return np.floor(theta / q) * q
