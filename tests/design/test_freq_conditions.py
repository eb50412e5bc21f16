"""The conditions of a frequency design judged from the written gains (runtime/design/frequency.py,
``evaluate``) on gains that miss each target from BELOW (|L(j w_c)| < 1, PM under phi_m, a falling
phase): the error is |achieved - target|, so a miss on either side fails its tolerance. The reference:
the PI law and the servo typed here, the phase slope by central differences."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fopid.runtime.design.frequency import TOLERANCES, DesignPlant, Spec, design_freq, evaluate
from fopid.runtime.lti import fotf

K_E, T_E = 0.9779, 0.0798


def loop(g, w):
    jw = 1j * np.asarray(w, dtype=float)
    return (g.kp + g.ki / jw) * K_E / (jw * (T_E * jw + 1))


def test_conditions_missed_from_below_do_not_hold():
    plant = DesignPlant(fotf(f"{K_E}/(s*({T_E}*s+1))"))
    g = design_freq(plant, "PI", Spec(4.0, 50.0, flat=False)).gains
    wc, pm_target = 5.0, 60.0
    L = loop(g, [wc])[0]
    mag_db = 20 * math.log10(abs(L))
    pm = math.degrees(np.angle(L)) + 180
    d = 1e-5 * wc
    ph = np.unwrap(np.angle(loop(g, [wc - d, wc + d])))
    slope_dec = math.degrees((ph[1] - ph[0]) / (2 * d) * wc * math.log(10))
    assert mag_db < -0.5 and pm < pm_target - 1 and abs(slope_dec) > 1   # misses, the first two from below
    ev = evaluate(g, plant, Spec(wc, pm_target, flat=True))
    got = {c["condition"]: c for c in ev["conditions"]}
    for name, achieved, error, tol in (("crossover", mag_db, abs(mag_db), TOLERANCES["crossover_db"]),
                                       ("phase_margin", pm, abs(pm - pm_target), TOLERANCES["phase_deg"]),
                                       ("flat_phase", slope_dec, abs(slope_dec), TOLERANCES["slope_deg_per_decade"])):
        c = got[name]
        assert c["achieved"] == pytest.approx(achieved, abs=1e-6), name
        assert c["error"] == pytest.approx(error, abs=1e-6) and c["error"] > tol, name
        assert c["verdict"] == "does not hold", name
    assert ev["meets"] is False
    # the same gains at their own design point hold every condition
    own = evaluate(g, plant, Spec(4.0, 50.0, flat=False))
    assert own["meets"] is True and all(c["verdict"] == "holds" for c in own["conditions"])
