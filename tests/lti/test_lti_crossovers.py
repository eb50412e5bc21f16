"""Margins of a loop with three gain crossovers (runtime/lti/freq.py, ``margins``), where taking the
first, the last or the largest |PM| instead of the documented worst case gives another answer.

L = (K/s) (s^2/w_z^2 + 2 z_z s/w_z + 1) / ((s^2/w_p^2 + 2 z_p s/w_p + 1)(s/a + 1)): |L| crosses 1 near K,
then a light resonance at w_p lifts it above 1 again, and it falls back before the zeros at w_z. The
phase margins there are about +86, +44 and -86 deg: the worst case (smallest |PM|, python-control's
rule, as documented) is the MIDDLE crossover, and the delay margin (smallest max(PM, 0)/w_gc) is 0 from
the last one. The reference: |L| on a dense log grid by numpy's polyval, crossings by linear
interpolation of log|L| in log w (error ~ (grid step)^2).
"""
from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from fopid.runtime.lti import fotf, margins

K, WP, ZP, WZ, ZZ, A = 3.3, 26.6, 0.016, 49.5, 0.09, 43.0
NUM = np.polymul([K / WZ**2], [1.0, 2 * ZZ * WZ, WZ**2])
DEN = np.polymul(np.polymul([1.0, 0.0], [1 / WP**2, 2 * ZP / WP, 1.0]), [1 / A, 1.0])


def poly_text(c) -> str:
    n = len(c) - 1
    return " + ".join(f"{float(x)!r}*s^{n - i}" for i, x in enumerate(c) if x != 0)


@functools.lru_cache(maxsize=None)
def reference():
    w = np.logspace(-1, 3, 1_000_001)
    v = np.polyval(NUM, 1j * w) / np.polyval(DEN, 1j * w)
    m, u = np.log(np.abs(v)), np.log(w)
    i = np.flatnonzero(np.sign(m[:-1]) != np.sign(m[1:]))
    wc = np.exp(u[i] - m[i] * (u[i + 1] - u[i]) / (m[i + 1] - m[i]))
    L = np.polyval(NUM, 1j * wc) / np.polyval(DEN, 1j * wc)
    pm = np.remainder(np.degrees(np.angle(L)), 360.0) - 180.0
    return wc, pm


def test_three_gain_crossovers_and_the_worst_phase_margin_among_them():
    wc, pm = reference()
    assert wc.size == 3 and int(np.argmin(np.abs(pm))) == 1 and pm[2] < 0  # the case is what it claims
    m = margins(fotf(f"({poly_text(NUM)})/({poly_text(DEN)})"))
    assert np.allclose(m.gain_crossovers, wc, rtol=1e-8)
    assert np.allclose(m.phase_margins_deg, pm, rtol=0, atol=1e-6)
    # the worst case: the middle crossover's 44 deg, not the first's 86 or the last's -86
    assert m.gain_crossover == pytest.approx(wc[1], rel=1e-8)
    assert m.phase_margin_deg == pytest.approx(pm[1], abs=1e-6)
    assert 40 < m.phase_margin_deg < 50
    # the delay margin: a negative margin is none (0 s), and it is the smallest over the crossovers
    assert m.delay_margin_s == 0.0
    assert min(math.radians(p) / w for p, w in zip(pm[:2], wc[:2])) == pytest.approx(math.radians(pm[1]) / wc[1])


def test_the_same_loop_without_its_last_crossover_keeps_the_middle_one():
    # a search range that ends between the second and the third crossover: two crossovers, and the
    # worst (and the delay margin's) is the second, the last one of the range
    wc, pm = reference()
    m = margins(fotf(f"({poly_text(NUM)})/({poly_text(DEN)})"), w_range=(0.1, 0.5 * (wc[1] + wc[2])))
    assert np.allclose(m.gain_crossovers, wc[:2], rtol=1e-8)
    assert m.phase_margin_deg == pytest.approx(pm[1], abs=1e-6)
    assert m.delay_margin_s == pytest.approx(math.radians(pm[1]) / wc[1], rel=1e-7)


def test_two_phase_crossovers_of_a_conditionally_stable_loop_and_the_worst_gain_margin():
    # L = 8 (s + 1)^2 / (s^3 (s/20 + 1)^2): the phase rises through -180 deg at ~1.1 rad/s, where |L| is
    # large (GM -22 dB: less gain destabilizes), and falls through it again at ~18 rad/s (GM +12 dB).
    # The worst case is the smallest |GM|, the second; the most negative GM would be the first.
    num = 8.0 * np.polymul([1.0, 1.0], [1.0, 1.0])
    den = np.polymul([1.0, 0.0, 0.0, 0.0], np.polymul([0.05, 1.0], [0.05, 1.0]))
    w = np.logspace(-2, 3, 1_000_001)
    v = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    u, im = np.log(w), v.imag
    i = np.flatnonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (v.real[:-1] < 0))  # L real and negative
    wp = np.exp(u[i] - im[i] * (u[i + 1] - u[i]) / (im[i + 1] - im[i]))
    gm = -20 * np.log10(np.abs(np.polyval(num, 1j * wp) / np.polyval(den, 1j * wp)))
    assert wp.size == 2 and gm[0] < -20 and 10 < gm[1] < 14
    m = margins(fotf(f"({poly_text(num)})/({poly_text(den)})"))
    assert np.allclose(m.phase_crossovers, wp, rtol=1e-8)
    assert np.allclose(m.gain_margins_db, gm, rtol=0, atol=1e-7)
    assert m.phase_crossover == pytest.approx(wp[1], rel=1e-8)
    assert m.gain_margin_db == pytest.approx(gm[1], abs=1e-7)
