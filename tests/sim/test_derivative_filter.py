"""The derivative filter ``controller.derivative_filter_n`` (docs/controllers.md): the D term's
high-frequency gain bounded at K_p N, form K_d [s/(1 + tau_f s)]^alpha, tau_f = (T_d/N)^(1/alpha).

References computed here: binomial series from scipy.special.binom (not fopid's GL weights), the
backward-Euler filter by scipy.signal.lfilter, frequency responses of the coefficients the C
controller is given evaluated with numpy (not fopid's lti), R_d from its formula.
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import lfilter
from scipy.special import binom, gamma

from fopid.generated import controller as gc
from fopid.runtime.sim.config import ConfigError, parse_experiment
from fopid.runtime.sim.controllers import Controllers, JointController, OperatorSpec, config_vector

ROOT = Path(__file__).resolve().parents[2]
H = 1e-3
O = gc.CONFIG


def joint(**kw) -> JointController:
    base = dict(family="PDa", mode="feedback", kp=20.0, td=0.5, alpha=0.5, u_min=-math.inf, u_max=math.inf)
    base.update(kw)
    return JointController(**base)


def drive(jc: JointController, e: np.ndarray, r: np.ndarray | None = None) -> np.ndarray:
    """The generated controller's u for y = r - e (r = 0 unless given), one joint."""
    ctl = Controllers([jc], H)
    r = np.zeros_like(e) if r is None else r
    u, out = np.zeros(1), np.empty(e.size)
    for k in range(e.size):
        ctl.step(k * H, r[k:k + 1], r[k:k + 1] - e[k:k + 1], u)
        out[k] = u[0]
    return out


def test_filtered_gl_weights_are_the_product_series_and_bound_the_nyquist_gain():
    alpha, td, n_f, mem = 0.5, 0.5, 5.0, 3000
    jc = joint(td=td, derivative_filter_n=n_f, operator=OperatorSpec(method="gl-short", memory=mem))
    cfg = config_vector(jc, H)
    n = int(cfg[O["d_len"]])
    scale, w = cfg[O["d_scale"]], cfg[O["d_coef"]:O["d_coef"] + n]
    tau = (td / n_f) ** (1 / alpha)
    p = tau / (tau + H)
    j = np.arange(n)
    # (1 - x)^alpha (1 - p x)^-alpha: binomial series, multiplied here
    ref = np.convolve(binom(alpha, j) * (-1.0) ** j, binom(-alpha, j) * (-p) ** j)[:n]
    np.testing.assert_allclose(w, ref, rtol=1e-12, atol=1e-15)
    assert scale == pytest.approx((H + tau) ** -alpha, rel=1e-15)
    # gain at Nyquist (z = -1) of the discrete law's coefficients: K_d (2/(T + 2 tau_f))^alpha <= K_p N
    kd = jc.kp * td
    nyq = abs(kd * scale * np.sum(w * (-1.0) ** j))
    bound = kd * (2 / (H + 2 * tau)) ** alpha
    assert nyq == pytest.approx(bound, rel=2e-3)  # the memory's truncation (3000 weights)
    assert nyq <= jc.kp * n_f
    # and against the unfiltered law's Nyquist gain K_d (2/T)^alpha, 3.2 x larger here
    assert kd * (2 / H) ** alpha > 3 * jc.kp * n_f
    # the discrete response at a few frequencies: K_d [(1 - z^-1)/(T + tau_f (1 - z^-1))]^alpha
    for wv in (30.0, 300.0, 1000.0):  # above the short memory's reach (1/(3000 T) = 0.3 rad/s)
        zi = np.exp(-1j * wv * H)
        got = kd * scale * np.sum(w * zi ** j)
        want = kd * ((1 - zi) / (H + tau * (1 - zi))) ** alpha
        assert abs(got - want) <= 2e-3 * abs(want)


def test_the_c_step_runs_the_filtered_gl_weights():
    """The impulse response of the generated step's D term is K_d scale w_j (K_p e at k = 0 aside)."""
    jc = joint(kp=2.0, derivative_filter_n=4.0, operator=OperatorSpec(method="gl-short", memory=200))
    e = np.zeros(50)
    e[0] = 1.0
    u = drive(jc, e)
    tau = (0.5 / 4.0) ** 2
    p = tau / (tau + H)
    j = np.arange(50)
    c = np.convolve(binom(0.5, j) * (-1.0) ** j, binom(-0.5, j) * (-p) ** j)[:50]
    want = jc.kd * (H + tau) ** -0.5 * c
    want[0] += jc.kp
    np.testing.assert_allclose(u, want, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("method", ["oustaloup", "maione"])
def test_rational_operator_band_is_lowered_and_the_nyquist_gain_is_near_kp_n(method):
    alpha, td, n_f = 0.5, 0.5, 5.0
    jc = joint(td=td, derivative_filter_n=n_f, operator=OperatorSpec(method=method, order=5, band=(0.1, 1000.0)))
    cfg = config_vector(jc, H)
    n = int(cfg[O["d_len"]])
    sos = cfg[O["d_coef"]:O["d_coef"] + 6 * n].reshape(n, 6)

    def gain(rows, wv):
        zi = np.exp(-1j * wv * H)
        v = np.prod([(b0 + b1 * zi + b2 * zi * zi) / (a0 + a1 * zi + a2 * zi * zi) for b0, b1, b2, a0, a1, a2 in rows])
        return abs(jc.kd * v)

    nyq = gain(sos, math.pi / H)
    # tau_f = (T_d/N)^2 = 0.01 s: the band's upper edge 1000 -> 100 rad/s, high-frequency gain K_p N
    assert nyq == pytest.approx(jc.kp * n_f, rel=0.1)
    raw = config_vector(joint(td=td, operator=jc.operator), H)
    m = int(raw[O["d_len"]])
    assert gain(raw[O["d_coef"]:O["d_coef"] + 6 * m].reshape(m, 6), math.pi / H) > 2.5 * jc.kp * n_f
    # inside the band, well below the corner: still K_d w^alpha
    assert gain(sos, 3.0) == pytest.approx(jc.kd * 3.0 ** alpha, rel=0.1)


def test_integer_d_filter_is_backward_euler_of_s_over_1_plus_tau_s():
    td, n_f = 0.02, 8.0
    jc = JointController(family="PD", mode="feedback", kp=30.0, td=td, derivative_filter_n=n_f,
                         u_min=-math.inf, u_max=math.inf)
    tau = td / n_f
    p = config_vector(jc, H)[O["d_p"]]
    assert p == pytest.approx(tau / (tau + H), rel=1e-15)
    # Nyquist gain of K_d (1 - p)(1 - z^-1)/T/(1 - p z^-1) from p: K_d 2/(T + 2 tau) <= K_p N
    nyq = jc.kd * (1 - p) * 2 / H / (1 + p)
    assert nyq == pytest.approx(jc.kd * 2 / (H + 2 * tau), rel=1e-12) and nyq <= jc.kp * n_f
    e = np.random.default_rng(3).normal(0, 0.01, 400)
    u = drive(jc, e)
    d_raw = np.concatenate([[0.0], np.diff(e) / H])  # the law's difference: 0 at the first sample
    want = jc.kp * e + jc.kd * lfilter([1 - p], [1, -p], d_raw)
    np.testing.assert_allclose(u, want, rtol=1e-9, atol=1e-9)


def test_paper_mode_filters_the_closed_form_with_the_filters_own_factor():
    """Paper mode: D = R_d(T, r) (RL derivative of r - tau at T) through (1 - p)^alpha (1 - p z^-1)^-alpha."""
    alpha, td, n_f, r = 0.5, 0.5, 5.0, 0.5
    jc = joint(mode="paper", kp=2.0, td=td, derivative_filter_n=n_f)
    k = np.arange(300)
    T = np.maximum(k * H, H)
    rd = r * T ** -alpha / gamma(1 - alpha) - T ** (1 - alpha) / gamma(2 - alpha)
    tau = (td / n_f) ** (1 / alpha)
    p = tau / (tau + H)
    g = (1 - p) ** alpha * binom(-alpha, k) * (-p) ** k
    want = jc.kp * r + jc.kd * np.convolve(rd, g)[:k.size]
    u = drive(jc, np.full(k.size, r), np.full(k.size, r))  # y = 0: e = r
    np.testing.assert_allclose(u, want, rtol=1e-9)
    unfiltered = drive(joint(mode="paper", kp=2.0, td=td), np.full(3, r), np.full(3, r))
    assert unfiltered[0] == pytest.approx(jc.kp * r + jc.kd * rd[0], rel=1e-12)
    assert abs(u[0] - jc.kp * r) < 0.5 * abs(unfiltered[0] - jc.kp * r)  # the kick of R_d(T = h) is filtered


def test_no_filter_key_is_the_old_law_bit_for_bit():
    data = tomllib.loads((ROOT / "configs" / "rojas_pid_tuned.toml").read_text())
    data["experiment"]["duration"] = 0.3
    old = parse_experiment(data)
    data["controller"].update(setpoint_weight_p=1.0, setpoint_weight_d=1.0, friction_compensation=False)
    explicit = parse_experiment(data)
    a, b = (Controllers(list(x.joints), x.period) for x in (old, explicit))
    np.testing.assert_array_equal(a.cfg, b.cfg)
    cfg = a.cfg.reshape(old.n_joints, gc.CONFIG_SIZE)
    assert np.all(cfg[:, O["d_p"]] == 0) and np.all(cfg[:, O["ff_fc"]] == 0)
    assert np.all(cfg[:, O["b"]] == 1) and np.all(cfg[:, O["c"]] == 1)
    # the law of the generated step with the new fields at their defaults: u = K_p e + K_i I + K_d D, here
    jc = old.joints[0]
    e = np.random.default_rng(5).normal(0, 0.01, 100)
    one = JointController(jc.family, jc.mode, jc.kp, jc.ti, jc.td, u_min=-math.inf, u_max=math.inf)
    np.testing.assert_array_equal(drive(one, e), _pid(one, e))


def _pid(jc, e):
    """The integer PID law written here, summed in the C law's order: K_p e, then + K_i I, then + K_d D."""
    out = np.empty(e.size)
    integ, prev = 0.0, 0.0
    for k in range(e.size):
        integ += H * e[k]
        d = (e[k] - prev) / H if k else 0.0
        v = jc.kp * e[k]
        v += jc.ki * integ
        v += jc.kd * d
        out[k] = v
        prev = e[k]
    return out


@pytest.mark.parametrize("value, words", [
    (0.0, "controller.derivative_filter_n"), (-2.0, "controller.derivative_filter_n"),
    (True, "controller.derivative_filter_n")])
def test_bad_filter_n_is_refused_naming_the_key(value, words):
    data = tomllib.loads((ROOT / "configs" / "rojas_pid_tuned.toml").read_text())
    data["controller"]["derivative_filter_n"] = value
    with pytest.raises(ConfigError, match=words) as exc:
        parse_experiment(data)
    assert "\n" not in str(exc.value) and ("allowed" in str(exc.value) or "number" in str(exc.value))


def test_a_filter_corner_below_the_operator_band_is_refused():
    data = tomllib.loads((ROOT / "configs" / "rojas_fopid_feedback.toml").read_text())
    data["controller"].update(Td=0.5, derivative_filter_n=0.01)  # tau_f = 2500 s: corner 4e-4 rad/s
    with pytest.raises(ConfigError, match=r"controller.derivative_filter_n: .*below the operator band"):
        parse_experiment(data)


@pytest.mark.parametrize("method", [None, "gl-short", "oustaloup"])
def test_lti_implemented_and_exact_tfs_have_the_filter(method):
    """implemented_tf's discrete response and state space against the coefficients evaluated here;
    controller_tf exact for the integer order, K_p + K_d s/(1 + tau_f s), with a warning for alpha < 1."""
    import warnings

    from fopid.runtime import lti

    name = "rojas_pid_tuned" if method is None else "rojas_fopd_feedback"
    data = tomllib.loads((ROOT / "configs" / f"{name}.toml").read_text())
    c = data["controller"]
    c.update(derivative_filter_n=5.0, Td=0.05)
    if method is None:
        c["family"] = "PD"
        del c["Ti"]
    else:
        c.setdefault("operator", {})["method"] = method
    ex = parse_experiment(data)
    jc = ex.joints[0]
    im = lti.implemented_tf(ex, 0)
    w = np.array([3.0, 300.0, math.pi / H * (1 - 1e-12)])
    zi = np.exp(-1j * w * H)
    cfg = config_vector(jc, H)
    if method is None:
        p = cfg[O["d_p"]]
        want = jc.kp + jc.kd * (1 - p) * (1 - zi) / H / (1 - p * zi)
    elif method == "gl-short":
        n = int(cfg[O["d_len"]])
        wts = cfg[O["d_coef"]:O["d_coef"] + n] * cfg[O["d_scale"]]
        want = jc.kp + jc.kd * np.array([np.sum(wts * z ** np.arange(n)) for z in zi])
    else:
        n = int(cfg[O["d_len"]])
        rows = cfg[O["d_coef"]:O["d_coef"] + 6 * n].reshape(n, 6)
        want = jc.kp + jc.kd * np.array([np.prod([(r[0] + r[1] * z + r[2] * z * z) / (r[3] + r[4] * z + r[5] * z * z)
                                                  for r in rows]) for z in zi])
    np.testing.assert_allclose(im.controller_response(w), want, rtol=1e-9)
    A, B, C, D = im.state_space()
    z = np.exp(1j * w[-1] * H)
    ss = (C @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B))[0, 0] + D[0, 0]
    assert abs(ss - want[-1]) <= 1e-9 * abs(want[-1])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        exact = lti.controller_tf(ex, 0)
    if method is None:
        tau = 0.05 / 5.0
        s = 1j * 40.0
        assert complex(exact(s)) == pytest.approx(jc.kp + jc.kd * s / (1 + tau * s), rel=1e-12)
        assert not caught
    else:
        assert any("derivative_filter_n" in str(x.message) for x in caught)


def test_paper_mode_filter_past_its_ring_is_refused_and_a_paper_config_ignores_the_band():
    data = tomllib.loads((ROOT / "configs" / "rojas_fopd.toml").read_text())
    data["controller"].update(Td=0.5, derivative_filter_n=1.0)  # tau_f = 0.25 s: 16384 weights hold it
    assert parse_experiment(data).joints[0].tau_f == pytest.approx(0.25)
    data["controller"]["derivative_filter_n"] = 0.01  # tau_f = 2500 s: the ring would cut the series
    with pytest.raises(ConfigError, match=r"controller\.derivative_filter_n: in paper mode .* allowed: tau_f up to"):
        parse_experiment(data)
