"""Servo identification: the exact ZOH responses and the fits on simulated rigs.

References: the Mittag-Leffler series in mpmath (60 digits) for the fractional step response,
scipy.linalg.expm and the closed-form step response for the integer discretization, the shipped
model's RK4 plant step through fopid's servo I/O and a Grunwald-Letnikov stepping
(tests/identify/ident_rig.py) for the round trips.
"""
from __future__ import annotations

import json

import mpmath
import numpy as np
import pytest
from scipy.linalg import expm
from scipy.signal import fftconvolve

from fopid.runtime.identify.data import Data, DataError, write_csv
from fopid.runtime.identify.servo import identify_servo
from fopid.runtime.identify.simulate import (expm_integer, fo_step_remainder, integer_pulse_response,
                                             simulate_fractional, simulate_integer)

from ident_rig import gl_fractional_servo, prbs, quantize, servo_rig

K_E, T_E = 0.9779, 0.0798     # models/lino_servo.toml ([L] Section IV)
H = 1e-3


def _ml_series_r(t: float, T: float, alpha: float) -> float:
    """r(t) = t E_{alpha,2}(-t^alpha/T) by its power series at enough digits for the cancellation."""
    z = t ** alpha / T
    dps = int(z ** (1 / alpha) / 2.3) + 40
    with mpmath.workdps(dps):
        s, k, zz, a = mpmath.mpf(0), 0, mpmath.mpf(z), mpmath.mpf(alpha)
        while True:
            term = (-zz) ** k / mpmath.gamma(a * k + 2)
            s += term
            k += 1
            if k > 5 and abs(term) < mpmath.mpf(10) ** (-dps + 10):
                break
        return float(mpmath.mpf(t) * s)


@pytest.mark.parametrize("alpha", [0.1, 0.3, 0.5, 0.8, 1.0, 1.3, 1.7])
@pytest.mark.parametrize("T", [0.01, 0.0798, 1.0])
def test_fractional_step_response_against_the_mittag_leffler_series(alpha, T):
    ts = [t for t in np.geomspace(1e-4, 10.0, 9) if (t ** alpha / T) ** (1 / alpha) < 120]
    got = fo_step_remainder(np.array(ts), T, alpha)
    for t, g in zip(ts, got):
        ref = _ml_series_r(t, T, alpha)
        assert abs(g - ref) <= 1e-10 * abs(ref), (t, g, ref)


def test_integer_discretization_is_the_matrix_exponential():
    for K, T, tau in ((K_E, T_E, H), (2.0, 0.5, 0.3), (1.0, 1e-3, 1e-3), (1.0, 0.08, 1e-7)):
        A = np.zeros((3, 3))
        A[0, 1], A[1, 1], A[1, 2] = 1.0, -1.0 / T, K / T
        E = expm(A * tau)
        Phi, G = expm_integer(K, T, tau)
        assert np.abs(Phi - E[:2, :2]).max() <= 1e-15 and np.abs(G - E[:2, 2]).max() <= 1e-15 * np.abs(E[:2, 2]).max()


@pytest.mark.parametrize("delay", [0.0, 1e-3, 2.4e-3])
def test_zoh_responses_against_the_closed_form_and_rk4(delay):
    rng = np.random.default_rng(5)
    u = prbs(3000, rng)
    ref = fftconvolve(u, integer_pulse_response(u.size, H, K_E, T_E, delay))[:u.size]
    scale = np.abs(ref).max()
    assert np.abs(simulate_integer(u, H, K_E, T_E, delay) - ref).max() <= 1e-10 * scale
    # alpha = 1 of the fractional solver is the integer model
    assert np.abs(simulate_fractional(u, H, K_E, T_E, 1.0, delay) - ref).max() <= 1e-10 * scale
    if delay == 0.0:  # the generated RK4 plant step (64 substeps) agrees to its own accuracy
        from fopid.runtime import load_model

        m = load_model("lino_servo")
        x, th = np.zeros(2), np.empty(u.size)
        for k in range(u.size):
            th[k] = x[0]
            x = m.plant_step(x, [u[k]], H, 64)
        assert np.abs(th - ref).max() <= 1e-9 * scale


@pytest.mark.parametrize("K, T, alpha, delay", [(1.0, 0.0798, 0.8, 0.0), (1.2, 0.05, 0.7, 3e-3),
                                                 (1.0, 0.2, 1.5, 1e-3), (1.0, 0.05, 0.3, 0.0)])
def test_fractional_zoh_response_agrees_with_the_fo_lti_solver(K, T, alpha, delay):
    """An independent method: fopid.runtime.lti's step response (Radau IIA convolution quadrature) of
    K e^{-s tau}/(s (T s^alpha + 1)), a ZOH input being the sum of its steps (whole-step delays)."""
    lti = pytest.importorskip("fopid.runtime.lti")
    rng = np.random.default_rng(13)
    u = prbs(4000, rng)
    t = np.arange(u.size) * H
    S = lti.step(lti.fotf([(K, 0)], [(T, 1 + alpha), (1, 1)], delay=delay), t)
    ref = fftconvolve(np.diff(np.r_[0.0, u]), S)[:u.size]
    got = simulate_fractional(u, H, K, T, alpha, delay)
    # each method errs by ~1e-10 of a step response; the PRBS sums ~40 steps of 4 V
    assert np.abs(got - ref).max() <= 1e-8 * np.abs(ref).max()


def _rig_data(rng, n=4000, delay=True, noise=2e-4, K=K_E, T=T_E):
    u = prbs(n, rng)
    y = servo_rig(u, H, K, T, delay=delay, noise=noise)
    return Data(np.arange(n) * H, u[:, None], y[:, None], H, "rig")


def test_integer_servo_round_trip_with_quantization_noise_and_delay():
    """Rig: 4096-count encoder, 16-bit DAC, 2e-4 rad noise, one-sample delay; logged: the command.
    Tolerances: K, T within 0.3 %, each within 4 standard deviations; the delay within 0.1 sample."""
    data = _rig_data(np.random.default_rng(1))
    f = identify_servo(data, delay=True)
    for k, true in (("K", K_E), ("T", T_E)):
        err = abs(f.parameters[k] - true)
        assert err <= 3e-3 * true and err <= 4 * f.std[k], (k, f.parameters[k], f.std[k])
    assert abs(f.delay_s - H) <= 0.1 * H
    assert f.fits["validation"]["fit_pct"] > 99.0
    # without --delay the same log is fitted worse
    f0 = identify_servo(data, delay=False)
    assert f0.fits["fit"]["rms"] > 1.5 * f.fits["fit"]["rms"]


def test_identified_servo_predicts_a_second_different_run():
    f = identify_servo(_rig_data(np.random.default_rng(2)), delay=True)
    t = np.arange(5000) * H
    u2 = 1.5 * np.sin(2 * np.pi * (0.2 + 1.5 * t) * t)            # a chirp, not a PRBS
    q2 = servo_rig(u2, H, K_E, T_E, delay=True, noise=0.0, counts=0)   # the rig's true position (no encoder)
    pred = simulate_integer(u2, H, f.parameters["K"], f.parameters["T"], f.delay_s)
    nrmse = np.linalg.norm(q2 - pred) / np.linalg.norm(q2 - q2.mean())
    assert nrmse < 2e-3


def test_fractional_servo_round_trip():
    """A fractional servo simulated by Grunwald-Letnikov on a 5x finer grid (first order: its error,
    about 2e-3 in alpha here, sets the tolerances), quantized: alpha within 0.01, K and T within 1 %."""
    rng = np.random.default_rng(4)
    u = prbs(2000, rng)
    K, T, alpha = 1.2, 0.05, 0.7
    y = quantize(gl_fractional_servo(u, H, K, T, alpha, sub=5)) + 1e-4 * rng.standard_normal(u.size)
    f = identify_servo(Data(np.arange(u.size) * H, u[:, None], y[:, None], H, "gl"), fractional=True)
    assert abs(f.parameters["alpha"] - alpha) <= 0.01
    assert abs(f.parameters["K"] - K) <= 0.01 * K and abs(f.parameters["T"] - T) <= 0.01 * T
    # on the integer rig the fractional fit finds alpha = 1
    g = identify_servo(_rig_data(np.random.default_rng(6), n=2000, delay=False), fractional=True)
    assert abs(g.parameters["alpha"] - 1.0) <= 4 * g.std["alpha"] + 2e-3


def test_servo_cli_outputs(tmp_path):
    data = _rig_data(np.random.default_rng(8), n=3000)
    write_csv(tmp_path / "log.csv", data.t, data.u, data.y)
    out = tmp_path / "out"
    from fopid.runtime.cli import main

    assert main(["identify", "servo", str(tmp_path / "log.csv"), "--delay", "--out", str(out)]) == 0
    res = json.loads((out / "identified.json").read_text(), parse_constant=lambda c: pytest.fail(f"non-JSON {c}"))
    assert set(res["parameters"]) == {"K", "T"} and set(res["std"]) == {"K", "T"}
    assert res["fits"]["fit"]["fit_pct"] > 99 and "validation" in res["fits"]
    assert (out / "fit.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and (out / "delay.png").is_file()
    assert "K/(s (T s + 1))" in (out / "report.md").read_text()
    import tomllib

    from fopid.derive.model_file import load
    from fopid.runtime.sim.config import parse_experiment

    desc = load(out / "model.toml")           # paper 002's servo model with the identified K_E, T_E
    values = {p.name: float(p.value) for p in desc.parameters}
    assert values["K_E"] == res["parameters"]["K"] and values["T_E"] == res["parameters"]["T"]
    cfg = tomllib.loads((out / "config.toml").read_text())
    assert cfg["experiment"]["model"] == "model.toml"
    cfg["experiment"]["model"] = "lino_servo"  # the rest of the config is valid for the servo
    parse_experiment(cfg)


def test_servo_bad_requests_name_the_option():
    data = _rig_data(np.random.default_rng(9), n=1000)
    with pytest.raises(ValueError, match="--validation"):
        identify_servo(data, validation=0.9)
    with pytest.raises(DataError, match="--joint"):
        identify_servo(data, joint=1)
    with pytest.raises(ValueError, match="--max-delay"):
        identify_servo(data, delay=True, max_delay=5000)
    z = Data(data.t, np.zeros_like(data.u), data.y, H, "zero")
    with pytest.raises(DataError, match="u1 is zero"):
        identify_servo(z)
