"""The frequency-domain helpers the design uses, public in lti (issue 32 item 2): the supremum of
|f(j w)| over a band, the peak over a grid, FOTF's quasi-polynomials and largest delay; references
from closed forms."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fopid.runtime.lti import fotf
from fopid.runtime.lti.freq import freqresp, peak_magnitude, sup_magnitude

ZETA = 0.1
G2 = fotf("1", f"s^2+{2 * ZETA}s+1")
# the resonant peak of 1/(s^2 + 2 zeta s + 1): 1/(2 zeta sqrt(1 - zeta^2)) at w = sqrt(1 - 2 zeta^2)
PEAK, W_PEAK = 1 / (2 * ZETA * math.sqrt(1 - ZETA ** 2)), math.sqrt(1 - 2 * ZETA ** 2)


def test_the_supremum_over_a_band_finds_the_resonant_peak_between_grid_points():
    m, w = sup_magnitude(lambda x: freqresp(G2, x), 0.1, 10.0, per_decade=5)  # a grid far too coarse alone
    assert m == pytest.approx(PEAK, rel=1e-10) and w == pytest.approx(W_PEAK, rel=1e-5)


def test_the_supremum_of_a_band_that_excludes_the_peak_is_at_its_edge():
    # |G| decreases above the resonance: on [2, 10] rad/s the largest value is at 2 rad/s
    m, w = sup_magnitude(lambda x: freqresp(G2, x), 2.0, 10.0)
    assert w == pytest.approx(2.0) and m == pytest.approx(1 / abs(complex(1 - 4, 2 * ZETA * 2)), rel=1e-12)


def test_the_peak_over_a_grid_prefers_a_larger_limit():
    w = np.logspace(-2, 2, 400)
    m, wm = peak_magnitude(lambda x: freqresp(G2, x), w, (1.0, 0.0))
    assert m == pytest.approx(PEAK, rel=1e-10) and wm == pytest.approx(W_PEAK, rel=1e-5)
    # a limit at w -> 0 above every value on the grid is the supremum, located at 0
    assert peak_magnitude(lambda x: freqresp(G2, x), w, (2 * PEAK, 0.0)) == (2 * PEAK, 0.0)


def test_the_quasi_polynomials_are_read_only_and_the_largest_delay_is_every_terms():
    G = fotf("(2s^0.7 + 1)/(0.8s^2.2 + 0.5s^0.9 + 1)", delay=0.05)
    assert dict(G.num_poly) == {(0.7, 0.05): 2.0, (0.0, 0.05): 1.0}
    with pytest.raises(TypeError):
        G.den_poly[(1.0, 0.0)] = 3.0
    loop = fotf("1", "s") * fotf("1", "1", delay=0.3)
    closed = loop / (1 + loop)  # the delay enters the denominator
    assert closed.max_delay == pytest.approx(0.3) and fotf("1", "s+1").max_delay == 0.0
