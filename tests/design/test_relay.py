"""Relay auto-tuning (runtime/design/relay.py, `fopid tune relay`).

References: the exact frequency response of the linear plant linearized from the generated Jacobians
(``lti.plant_tf``) with the hold and the delay written out here; the flat-phase conditions checked by a
complex formula typed here; the model-based design of the same joint.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fopid.runtime.cli import main
from fopid.runtime.design import DesignError
from fopid.runtime.design.relay import design_from_point, relay_test
from fopid.runtime.lti import plant_tf
from fopid.runtime.sim.config import load_experiment
from fopid.runtime.sim.shipped import shipped_config

CFG = shipped_config("rojas_fopid_feedback")
#: Stated tolerances of the estimates against the exact linear plant: the first harmonics, and the
#: describing function (square-wave approximation and switching on samples). The describing function's
#: magnitude error is bounded by its error on a pure integrator, whose relay output is a triangle of
#: peak d T/4 where the first harmonic predicts 4 d/(pi w): a ratio pi^2/8 = 1.234; a servo, between an
#: integrator and a double integrator (pi^3/32 = 0.969), errs less.
FOURIER_TOL = (0.01, 0.5)     # relative magnitude, phase [deg]
DF_TOL = (math.pi ** 2 / 8 - 1, 8.0)


def exact_sampled(ex, j, w):
    G = plant_tf(ex, j)
    h, d = ex.period, 1 if ex.io.delayed else 0
    return G.freqresp(np.array([w]))[0] * (1 - np.exp(-1j * w * h)) / (1j * w * h) * np.exp(-1j * w * h * d)


@pytest.mark.parametrize("joint, delay", [(0, 0), (0, 20), (2, 60)])
def test_relay_estimates_against_the_exact_response(joint, delay):
    ex = load_experiment(CFG)
    t = relay_test(ex, joint, 1.0, 5e-4, delay, None if delay == 0 else 40.0)
    ref = exact_sampled(ex, joint, t.w)
    for est, (rt, pt) in ((t.fourier, FOURIER_TOL), (t.df, DF_TOL)):
        assert abs(abs(est) / abs(ref) - 1) <= rt, (est, ref)
        assert abs(math.degrees(np.angle(est / ref))) <= pt, (est, ref)


def test_design_from_a_point_meets_the_three_equalities():
    K, T, wc, pm = 0.9779, 0.0798, 4.0, 45.0
    G = lambda w: K / (1j * w * (1j * T * w + 1))  # noqa: E731
    P = G(wc)
    sigma = wc * -T / (1 + (wc * T) ** 2)   # w d arg P/d w of the servo, by hand
    g = design_from_point(P, sigma, wc, pm, "PIl")
    C = lambda w: g.kp * (1 + 1 / (g.Ti * (1j * w) ** g.lam))  # noqa: E731
    L = lambda w: C(w) * G(w)  # noqa: E731
    assert abs(abs(L(wc)) - 1) < 1e-10
    assert math.degrees(np.angle(L(wc))) + 180 == pytest.approx(pm, abs=1e-8)
    dw = 1e-6 * wc
    assert abs((np.angle(L(wc + dw)) - np.angle(L(wc - dw))) / (2 * dw)) < 1e-6
    with pytest.raises(DesignError, match="no flat-phase"):
        design_from_point(G(40.0), 40.0 * -T / (1 + (40 * T) ** 2), 40.0, 60.0, "PIl")


@pytest.mark.slow
def test_tune_relay_three_joints_side_by_side(tmp_path, capsys):
    code = main(["tune", "relay", str(CFG), "--out", str(tmp_path), "--quiet"])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    text = (tmp_path / "design.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    dj = json.loads(text)
    assert len(dj["joints"]) == 3
    for jj in dj["joints"]:
        e, m = jj["estimate"], jj["model_at_wc"]
        assert abs(e["mag"] / m["mag"] - 1) < 0.01 and abs(e["phase_deg"] - m["phase_deg"]) < 0.5
        assert abs(e["slope_rad_per_rad_s"] / m["slope_rad_per_rad_s"] - 1) < 0.1
        r, mb = jj["controller"], jj["model_design"]["controller"]
        assert r["Kp"] == pytest.approx(mb["Kp"], rel=0.05) and r["lam"] == pytest.approx(mb["lam"], abs=0.05)
        assert jj["rig"]["overshoot_pct"] is not None and jj["model_rig"]["overshoot_pct"] is not None
    assert all(v["verdict"] == "holds" for v in dj["verdicts"])
    ex = load_experiment(tmp_path / "tuned.toml")
    assert ex.joints[0].family == "PIl" and ex.joints[0].mode == "feedback"


@pytest.mark.parametrize("argv, words", [
    (["--amplitude", "0"], ["--amplitude", "allowed"]),
    (["--hysteresis", "-1"], ["--hysteresis", "allowed"]),
    (["--pm", "190"], ["--pm", "allowed"]),
    (["--wc", "1,2"], ["--wc", "one value"]),
    (["--family", "PIlDa", "--lam", "1.5"], ["--lam", "allowed"]),
])
def test_relay_bad_flags(argv, words, tmp_path, capsys):
    code = main(["tune", "relay", str(CFG), "--out", str(tmp_path), "--quiet", *argv])
    err = capsys.readouterr().err
    assert code == 2
    for w in words:
        assert w in err


def test_relay_crossover_above_the_relay_frequency_is_refused(tmp_path, capsys):
    code = main(["tune", "relay", str(CFG), "--wc", "500", "--out", str(tmp_path), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "--wc" in err and "oscillation" in err
