"""Slow constant-velocity sweeps appended to an excitation: the segments that separate Coulomb from viscous
friction (``fopid excite --velocity-sweep V1,V2,...``).

A Fourier excitation's velocity passes every value on its way through zero, so F_c sign(qd) and B qd are
told apart only by how long it dwells at each speed. A sweep holds each speed: for every v of the list,
after the Fourier periods (which end at rest at the start pose), all joints move from q_start out by
D_j = :data:`SWEEP_FRACTION` of their range and back, joint j at v D_j / max D (so that they start and
stop together and the fastest moves at v), each leg a smooth velocity profile

    qd(t) = v_j s(t),  s = (1 - cos(pi t / t_a))/2 over the ramps of t_a = min(:data:`RAMP_S`, D/v), 1 between,

(distance v_j (T_leg - t_a) = D_j, T_leg = D_j/v_j + t_a), with :data:`PAUSE_S` at rest before each leg
(rest-to-motion transitions, which static friction needs). Each v must lie in (0, --v-max].
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SWEEP_FRACTION", "RAMP_S", "PAUSE_S", "MAX_SWEEPS", "MAX_SWEEP_S", "Sweep", "WithSweep", "make_sweep"]

#: Share of each joint's range a sweep covers; velocity ramps [s]; rest before each leg [s].
SWEEP_FRACTION = 0.8
RAMP_S = 0.2
PAUSE_S = 0.3
#: Velocities of a sweep, at most; its total duration, at most [s].
MAX_SWEEPS = 10
MAX_SWEEP_S = 600.0


@dataclass
class Sweep:
    """The legs of the module docstring: (start time [s], duration [s], +-1, speeds per joint [rad/s], ramp [s])."""

    q_start: np.ndarray
    legs: list
    duration: float
    velocities: list

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, qd, qdd (len(t), n) at the times t [s] from the sweep's start."""
        t = np.atleast_1d(np.asarray(t, float))
        n = self.q_start.size
        q = np.tile(self.q_start, (t.size, 1))
        qd = np.zeros((t.size, n))
        qdd = np.zeros((t.size, n))
        for t0, dur, sgn, v, ta in self.legs:
            tau = t - t0
            inside = (tau > 0) & (tau < dur)
            # position offset of the leg: integral of v s, closed form per phase
            x = np.clip(tau, 0.0, dur)
            up = np.minimum(x, ta)
            dist_up = 0.5 * (up - ta / math.pi * np.sin(math.pi * up / ta))
            cruise = np.clip(x - ta, 0.0, dur - 2 * ta)
            down = np.clip(x - (dur - ta), 0.0, ta)
            dist_down = 0.5 * (down + ta / math.pi * np.sin(math.pi * down / ta))
            s_dist = dist_up + cruise + dist_down           # in units of v: 0 .. dur - ta
            q += sgn * np.outer(s_dist, v)
            s = np.where(x < ta, 0.5 * (1 - np.cos(math.pi * x / ta)),
                         np.where(x > dur - ta, 0.5 * (1 + np.cos(math.pi * (x - dur + ta) / ta)), 1.0))
            ds = np.where(x < ta, 0.5 * math.pi / ta * np.sin(math.pi * x / ta),
                          np.where(x > dur - ta, -0.5 * math.pi / ta * np.sin(math.pi * (x - dur + ta) / ta), 0.0))
            qd += sgn * np.outer(np.where(inside, s, 0.0), v)
            qdd += sgn * np.outer(np.where(inside, ds, 0.0), v)
        return q, qd, qdd


def make_sweep(velocities, q_start, q_range, v_max) -> Sweep:
    """The sweep of ``velocities`` [rad/s] from ``q_start`` [rad] over SWEEP_FRACTION of ``q_range`` [rad]."""
    vs = [float(v) for v in velocities]
    vmax = float(np.min(v_max))
    if not 1 <= len(vs) <= MAX_SWEEPS:
        raise ValueError(f"--velocity-sweep: {len(vs)} velocities; allowed: 1 .. {MAX_SWEEPS}")
    for v in vs:
        if not (math.isfinite(v) and 0 < v <= vmax):
            raise ValueError(f"--velocity-sweep: {v!r} rad/s is out of range; allowed: 0 < v <= {vmax:g} (--v-max)")
    q_start = np.asarray(q_start, float)
    D = SWEEP_FRACTION * np.asarray(q_range, float) * np.ones_like(q_start)
    legs, t = [], 0.0
    for v in vs:
        vj = v * D / D.max()
        ta = min(RAMP_S, float(D.max() / v))
        dur = float(D.max() / v + ta)
        for sgn in (1.0, -1.0):
            t += PAUSE_S
            legs.append((t, dur, sgn, vj, ta))
            t += dur
    t += PAUSE_S
    if t > MAX_SWEEP_S:
        raise ValueError(f"--velocity-sweep: the sweep lasts {t:.4g} s; allowed: at most {MAX_SWEEP_S:g} s (faster "
                         "velocities or a smaller --range)")
    return Sweep(q_start, legs, t, vs)


@dataclass
class WithSweep:
    """A Fourier excitation of ``fourier_s`` seconds followed by a sweep: the trajectory's ``evaluate``."""

    fourier: object
    fourier_s: float
    sweep: Sweep

    @property
    def q_start(self):
        return self.fourier.q_start

    def evaluate(self, t):
        t = np.atleast_1d(np.asarray(t, float))
        q, qd, qdd = self.fourier.evaluate(np.minimum(t, self.fourier_s))
        late = t > self.fourier_s
        if late.any():
            qs, qds, qdds = self.sweep.evaluate(t[late] - self.fourier_s)
            q[late], qd[late], qdd[late] = qs, qds, qdds
        qd[t == self.fourier_s] = 0.0
        return q, qd, qdd
