"""Exact simulation of the servo models under a sampled zero-order-hold (ZOH) input.

Integer order ([L] eq. 10): theta/U = K e^{-s tau}/(s (T s + 1)), state x = (theta, omega),
x' = A x + B u(t - tau), A = [[0, 1], [0, -1/T]], B = [0, K/T]. With u held over each
period h and tau = d h + eps h (0 <= eps < 1), the exact discretization (Astrom &
Wittenmark, *Computer-Controlled Systems*, 3rd ed., Sec. 2.3, systems with time delay) is

    x_{k+1} = Phi x_k + Gamma_0 u_{k-d} + Gamma_1 u_{k-d-1},
    Phi = e^{A h},  Gamma_0 = int_0^{h - eps h} e^{A s} ds B,  Gamma_1 = e^{A (h - eps h)} int_0^{eps h} e^{A s} ds B,

each block of the exponential of the augmented matrix [[A, B], [0, 0]] tau (in closed form,
:func:`expm_integer`); the recursion runs as a linear filter (scipy.signal.lfilter).

Fractional order: theta/U = K e^{-s tau}/(s (T s^alpha + 1)), i.e. T D^{1+alpha} theta + D theta
= K u(t - tau) from rest (Caputo derivative, zero initial history). Its response to a unit
step is G(t) = L^-1[1/(s^2 (T s^alpha + 1))] = t - r(t), r(t) = t E_{alpha,2}(-t^alpha/T)
(the Laplace pair of the Mittag-Leffler function, Podlubny, *Fractional Differential
Equations*, 1999, eq. 1.80). A ZOH input is a sum of steps, so the samples are exactly the
discrete convolution theta_k = theta_0 + K sum_j u_j P_{k-j}, P_m = G(m h - tau) - G((m-1) h - tau)
(G = 0 for t <= 0), computed by FFT. r(t) is evaluated by the fixed-Talbot inversion of its
Laplace transform T s^{alpha-2}/(T s^alpha + 1) (Abate & Valko, Int. J. Numer. Meth. Engng
60, 2004) with :data:`TALBOT_NODES` nodes: measured against a 60-digit mpmath series of the
Mittag-Leffler function in the tests (relative error of r <= 1e-10 over 1e-4 <= t <= 10 s,
0.3 <= alpha <= 1.7, 0.01 <= T <= 1), and against the integer case (alpha = 1).

The FO LTI package (``fopid.runtime.lti``, a Radau IIA convolution quadrature, written in
parallel) gives the same ZOH responses to 1e-9 of their size over a 4 s PRBS (``tests/identify``); it takes
delays of whole steps only, and the delay refinement needs fractional ones, so the fit keeps
this solver.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.signal import fftconvolve, lfilter

__all__ = ["TALBOT_NODES", "expm_integer", "zoh_matrices", "simulate_integer", "fo_step_remainder",
           "fo_pulse_response", "simulate_fractional", "integer_pulse_response"]

#: Nodes of the fixed-Talbot inversion (accuracy ~1e-11 relative in double precision).
TALBOT_NODES = 24


def _x_minus_1_minus_exp(x: float) -> float:
    """x - (1 - e^-x) without cancellation (a series below x = 0.1)."""
    if x < 0.1:
        term, out = x * x / 2.0, 0.0
        for k in range(3, 20):
            out += term
            term *= -x / k
        return out
    return x + math.expm1(-x)


def expm_integer(K: float, T: float, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """(e^{A tau}, int_0^tau e^{A s} ds B) of the integer model: the exponential of the augmented
    matrix [[A, B], [0, 0]] tau in closed form (A is triangular, eigenvalues 0 and -1/T); the tests
    hold it to scipy.linalg.expm, which is slow on triangular input."""
    x = tau / T
    e1 = -math.expm1(-x)  # 1 - e^-x
    Phi = np.array([[1.0, T * e1], [0.0, 1.0 - e1]])
    return Phi, np.array([K * T * _x_minus_1_minus_exp(x), K * e1])


def zoh_matrices(K: float, T: float, h: float, eps: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Phi, Gamma_0, Gamma_1) of the integer model for a delay fraction eps in [0, 1)."""
    Phi, _ = expm_integer(K, T, h)
    E0, G0 = expm_integer(K, T, h - eps * h)
    _, Gi = expm_integer(K, T, eps * h)
    return Phi, G0, E0 @ Gi


def _delayed(u: np.ndarray, d: int) -> np.ndarray:
    if d <= 0:
        return u
    out = np.zeros_like(u)
    out[d:] = u[:-d]
    return out


def simulate_integer(u: np.ndarray, h: float, K: float, T: float, delay: float = 0.0,
                     theta0: float = 0.0) -> np.ndarray:
    """theta at the samples of a ZOH input u (from rest, u = 0 before the record), exactly."""
    d = int(math.floor(delay / h + 1e-12))
    eps = delay / h - d
    if eps < 1e-12:
        eps = 0.0
    Phi, G0, G1 = zoh_matrices(K, T, h, eps)
    # theta(z)/v(z) = C adj(zI - Phi) (G0 + G1 z^-1) / det(zI - Phi), C = [1, 0]
    num = lambda g: (g[0], Phi[0, 1] * g[1] - Phi[1, 1] * g[0])  # noqa: E731
    a0, a1 = num(G0)
    b0, b1 = num(G1)
    b = np.array([0.0, a0, a1 + b0, b1])
    a = np.array([1.0, -(Phi[0, 0] + Phi[1, 1]), Phi[0, 0] * Phi[1, 1] - Phi[0, 1] * Phi[1, 0]])
    return theta0 + lfilter(b, a, _delayed(np.asarray(u, float), d))


def _talbot_nodes(M: int) -> tuple[np.ndarray, np.ndarray]:
    """Fixed-Talbot nodes c_k and weights w_k for t = 1: s_k(t) = c_k / t and
    f(t) ~ (2/(5 t)) sum_k Re(w_k F(c_k / t)), k = 0..M-1 (r = 2M/(5t), theta_k = k pi/M)."""
    th = np.arange(1, M) * math.pi / M
    cot = np.cos(th) / np.sin(th)
    c = np.empty(M, dtype=complex)
    w = np.empty(M, dtype=complex)
    c[0], w[0] = 2.0 * M / 5.0, 0.5 * math.exp(2.0 * M / 5.0)
    c[1:] = (2.0 * M / 5.0) * th * (cot + 1j)
    w[1:] = np.exp(c[1:]) * (1.0 + 1j * (th + (th * cot - 1.0) * cot))
    return c, w


def fo_step_remainder(t: np.ndarray, T: float, alpha: float, nodes: int = TALBOT_NODES) -> np.ndarray:
    """r(t) = t E_{alpha,2}(-t^alpha/T) = L^-1[T s^(alpha-2)/(T s^alpha + 1)] for t >= 0 (0 at t = 0).

    With s = c_k/t, F(s) = T c^(alpha-2) t^(2-alpha) / (T c^alpha t^-alpha + 1): the nodes' powers
    are computed once, so one evaluation costs a complex division per (t, node)."""
    t = np.asarray(t, dtype=float)
    out = np.zeros_like(t)
    pos = t > 0
    if not pos.any():
        return out
    tp = t[pos][:, None]
    c, w = _talbot_nodes(nodes)
    Cw = T * c ** (alpha - 2.0) * w          # per node: T c^(alpha-2) w
    B = T * c ** alpha                        # per node: T c^alpha
    x = tp ** (-alpha)
    # Re(Cw / (B x + 1)) in real arithmetic (the bulk of the cost)
    dr = B.real * x + 1.0
    di = B.imag * x
    acc = ((Cw.real * dr + Cw.imag * di) / (dr * dr + di * di)).sum(axis=1)
    acc *= tp[:, 0] ** (2.0 - alpha)
    poles = 0.0
    if alpha > 1.0:
        # the poles s0 = T^(-1/alpha) e^(+-i pi/alpha) of 1/(T s^alpha + 1) lie on the principal sheet. Where
        # the contour (it crosses the imaginary axis at r pi/2, r = 2M/(5t)) passes below twice their
        # height, invert F minus its pole parts c0/(s - s0), c0 = 1/(alpha s0), and add c0 e^(s0 t) exactly;
        # for small t the poles lie deep inside the contour and F is inverted as it is
        s0 = T ** (-1.0 / alpha) * np.exp(1j * math.pi / alpha)
        c0 = 1.0 / (alpha * s0)
        far = (math.pi / 4) * (2.0 * nodes / 5.0) / tp[:, 0] <= s0.imag
        if far.any():
            tf = tp[far]
            acc[far] -= ((c0 * tf / (c - s0 * tf) + c0.conjugate() * tf / (c - s0.conjugate() * tf)) * w).real.sum(axis=1)
            poles = np.zeros(tp.shape[0])
            poles[far] = 2.0 * (c0 * np.exp(s0 * tf[:, 0])).real
    out[pos] = (0.4 / tp[:, 0]) * acc + poles
    return out


def fo_pulse_response(n: int, h: float, T: float, alpha: float, delay: float = 0.0) -> np.ndarray:
    """P_m, m = 0..n-1: theta at sample m for a unit input held over the first period (K = 1)."""
    t = np.arange(n + 1) * h - delay
    G = np.where(t > 0, t, 0.0) - fo_step_remainder(np.maximum(t, 0.0), T, alpha)
    P = np.zeros(n)
    P[1:] = np.diff(G)[:n - 1]
    return P


def simulate_fractional(u: np.ndarray, h: float, K: float, T: float, alpha: float, delay: float = 0.0,
                        theta0: float = 0.0) -> np.ndarray:
    """theta at the samples of a ZOH input u of K/(s (T s^alpha + 1)) from rest (see the module)."""
    u = np.asarray(u, float)
    P = fo_pulse_response(u.size, h, T, alpha, delay)
    return theta0 + K * fftconvolve(u, P)[:u.size]


def integer_pulse_response(n: int, h: float, K: float, T: float, delay: float = 0.0) -> np.ndarray:
    """The integer model's pulse response from its closed-form step response
    G(t) = K (t - T (1 - e^{-t/T})): a reference for :func:`simulate_integer` (tests)."""
    t = np.arange(n + 1) * h - delay
    tp = np.maximum(t, 0.0)
    G = K * (tp - T * (1.0 - np.exp(-tp / T)))
    P = np.zeros(n)
    P[1:] = np.diff(G)[:n - 1]
    return P
