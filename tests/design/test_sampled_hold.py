"""The sampled loop's hold in the frequency design (runtime/design/frequency.py, DesignPlant), on a
coarse period where the hold's phase w_c T/2 is visible (0.1 rad = 5.7 deg at w_c = 4 rad/s, T = 50 ms).

References typed here: the zero-order hold (1 - e^{-j w T})/(j w T) = e^{-j w T/2} sinc(w T/2), the
computation delay e^{-j w d T}, the PI law K_p + K_i/(j w) and the servo K/(j w (tau j w + 1)).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from fopid.runtime.design.frequency import DesignPlant, Spec, design_freq
from fopid.runtime.lti import fotf

K_E, T_E = 0.9779, 0.0798
T, D = 0.05, 1


def servo(w):
    return K_E / (1j * w * (T_E * 1j * w + 1))


def test_the_hold_is_half_a_period_of_phase_and_a_sinc_of_gain():
    P = DesignPlant(fotf(f"{K_E}/(s*({T_E}*s+1))"), period=T, delay_samples=D)
    w = np.array([0.5, 4.0, 20.0, 60.0])
    ratio = P.response(w) / servo(w)
    x = w * T / 2
    # phase -w T/2 - w d T (not -w T, not 0), gain sin(x)/x
    assert np.allclose(ratio, np.sin(x) / x * np.exp(-1j * (x + w * D * T)), rtol=1e-12, atol=1e-12)
    # the time-domain model: the hold as half a sample more delay, e^{-s T (d + 1/2)} (its gain left out)
    tm = P.time_model().freqresp(w) / servo(w)
    assert np.allclose(tm, np.exp(-1j * w * T * (D + 0.5)), rtol=1e-12, atol=1e-12)
    assert P.max_delay == pytest.approx(T * (D + 0.5), rel=1e-15)


def test_a_design_on_the_sampled_plant_puts_the_margin_on_the_loop_with_the_hold():
    wc, pm = 4.0, 50.0
    d = design_freq(DesignPlant(fotf(f"{K_E}/(s*({T_E}*s+1))"), period=T, delay_samples=D), "PI", Spec(wc, pm, flat=False))
    g = d.gains
    C = g.kp + g.ki / (1j * wc)
    hold = (1 - np.exp(-1j * wc * T)) / (1j * wc * T) * np.exp(-1j * wc * T * D)
    L = C * servo(wc) * hold
    assert abs(L) == pytest.approx(1.0, rel=1e-9)
    assert math.degrees(np.angle(L)) + 180 == pytest.approx(pm, abs=1e-7)
    # without the hold and delay the same gains would show w_c T (d + 1/2) = 0.3 rad = 17.2 deg more margin
    lead = math.degrees(np.angle(C * servo(wc))) + 180 - pm
    assert lead == pytest.approx(math.degrees(wc * T * (D + 0.5)), abs=1e-6)
