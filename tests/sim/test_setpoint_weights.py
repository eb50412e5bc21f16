"""Setpoint weights ``controller.setpoint_weight_p`` (b) and ``setpoint_weight_d`` (c) (docs/controllers.md):
u = K_p (b r - y) + K_i I[e] + K_d D[c r - y]. The first samples of a step are written out by hand."""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.special import gamma

from fopid.runtime.sim.config import ConfigError, parse_experiment
from fopid.runtime.sim.controllers import Controllers, JointController, OperatorSpec
from fopid.runtime.sim.loop import run_python

ROOT = Path(__file__).resolve().parents[2]
H = 1e-3


def steps(jc: JointController, r: list[float], y: list[float]) -> list[float]:
    ctl = Controllers([jc], H)
    u, out = np.zeros(1), []
    for k, (rk, yk) in enumerate(zip(r, y)):
        ctl.step(k * H, np.array([rk]), np.array([yk]), u)
        out.append(float(u[0]))
    return out


def pid(b: float, c: float, **kw) -> JointController:
    return JointController("PID", "feedback", kp=50.0, ti=0.4, td=0.02, setpoint_weight_p=b, setpoint_weight_d=c,
                           u_min=-math.inf, u_max=math.inf, **kw)


@pytest.mark.parametrize("b, c", [(1.0, 1.0), (0.6, 1.0), (0.6, 0.0), (0.0, 0.3)])
def test_integer_pid_first_samples_of_a_step_by_hand(b, c):
    """r steps from 0 to 0.4 rad at k = 1 while y moves 0.01 -> 0.012 -> 0.015 rad."""
    jc = pid(b, c)
    r, y = [0.0, 0.4, 0.4], [0.01, 0.012, 0.015]
    u = steps(jc, r, y)
    kp, ki, kd = 50.0, 50.0 / 0.4, 50.0 * 0.02
    i0, i1 = H * (r[0] - y[0]), H * (r[0] - y[0]) + H * (r[1] - y[1])
    assert u[0] == pytest.approx(kp * (b * r[0] - y[0]) + ki * i0, rel=1e-13)  # D = 0 at the first sample
    kick = kd * ((c * r[1] - y[1]) - (c * r[0] - y[0])) / H  # c r jumps by c x 0.4 rad: the derivative kick
    assert u[1] == pytest.approx(kp * (b * r[1] - y[1]) + ki * i1 + kick, rel=1e-12)
    assert u[2] == pytest.approx(kp * (b * r[2] - y[2]) + ki * (i1 + H * (r[2] - y[2])) - kd * (y[2] - y[1]) / H,
                                 rel=1e-12)


def test_c_zero_removes_the_derivative_kick():
    r, y = [0.0, 0.4], [0.0, 0.0]
    with_kick, without = steps(pid(1.0, 1.0), r, y)[1], steps(pid(1.0, 0.0), r, y)[1]
    assert with_kick - without == pytest.approx(50.0 * 0.02 * 0.4 / H, rel=1e-12)  # K_d r / T = 400 V
    assert without == pytest.approx(50.0 * 0.4 + 125.0 * H * 0.4, rel=1e-12)


@pytest.mark.parametrize("b, c", [(1.0, 1.0), (0.5, 0.0), (0.8, 0.5)])
def test_fractional_gl_first_sample(b, c):
    """GL D^alpha at k = 0 is T^-alpha (c r - y0): the FO kick on the very first sample."""
    jc = JointController("PDa", "feedback", kp=30.0, td=0.01, alpha=0.6, setpoint_weight_p=b, setpoint_weight_d=c,
                         u_min=-math.inf, u_max=math.inf, operator=OperatorSpec(method="gl-short", memory=100))
    r0, y0 = 0.5, 0.02
    u0 = steps(jc, [r0], [y0])[0]
    assert u0 == pytest.approx(30.0 * (b * r0 - y0) + 30.0 * 0.01 * H ** -0.6 * (c * r0 - y0), rel=1e-13)


@pytest.mark.parametrize("c", [1.0, 0.0, 0.4])
def test_paper_mode_d_term_is_the_closed_form_in_c_r(c):
    """Paper mode: D = R_d(T, c r) = c r T^-alpha/Gamma(1 - alpha) - T^(1 - alpha)/Gamma(2 - alpha) at T = h."""
    a = 0.5
    jc = JointController("PDa", "paper", kp=40.0, td=1e-3, alpha=a, setpoint_weight_p=0.7, setpoint_weight_d=c,
                         u_min=-math.inf, u_max=math.inf)
    r0, y0 = 0.5, 0.0
    rd = c * r0 * H ** -a / gamma(1 - a) - H ** (1 - a) / gamma(2 - a)
    assert steps(jc, [r0], [y0])[0] == pytest.approx(40.0 * 0.7 * r0 + 40.0 * 1e-3 * rd, rel=1e-12)


def test_without_integral_b_sets_the_equilibrium_at_b_r():
    """PD on the servo (no load at rest): K_p (b r - y) + K_d D[c r - y] = 0 at rest, so y -> b r; the
    first command is smaller with b < 1."""
    data = tomllib.loads((ROOT / "configs" / "rojas_pid_tuned.toml").read_text())
    data["experiment"]["duration"] = 2.0
    data["controller"]["family"] = "PD"
    del data["controller"]["Ti"]
    base = run_python(parse_experiment(data))
    data["controller"].update(setpoint_weight_p=0.5, setpoint_weight_d=0.0)
    weighted = run_python(parse_experiment(data))
    assert np.all(np.abs(weighted.u[0]) <= np.abs(base.u[0]))
    np.testing.assert_allclose(base.q[-1], 0.5, atol=5e-4)
    np.testing.assert_allclose(weighted.q[-1], 0.25, atol=5e-4)


@pytest.mark.parametrize("key, value", [("setpoint_weight_p", -0.1), ("setpoint_weight_p", 1.5),
                                        ("setpoint_weight_d", -1.0), ("setpoint_weight_d", 2.0)])
def test_bad_weights_are_refused_naming_the_key(key, value):
    data = tomllib.loads((ROOT / "configs" / "rojas_pid_tuned.toml").read_text())
    data["controller"][key] = value
    with pytest.raises(ConfigError, match=rf"controller\.{key}.*allowed: 0 <= value <= 1") as exc:
        parse_experiment(data)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("key, value", [("derivative_filter_n", 10.0), ("setpoint_weight_d", 0.0)])
def test_a_d_term_key_on_a_family_without_d_is_refused_not_ignored(key, value):
    """A fresh-clone trial found `derivative_filter_n` accepted on a PI^lambda and its run byte-identical
    to the run without it: the key is refused, naming it and the families that have a D term."""
    from fopid.runtime.sim.config import ConfigError, parse_experiment
    from fopid.runtime.sim.shipped import shipped_config
    from fopid.runtime.sim.tomlfile import load_toml

    data = load_toml(shipped_config("lino_servo_piv"), "config")
    assert data["controller"]["family"] == "PIl"
    data["controller"][key] = value
    with pytest.raises(ConfigError, match=rf"controller\.{key}: family 'PIl' has no derivative term.*PD"):
        parse_experiment(data, "t", shipped_config("lino_servo_piv").parent)
    del data["controller"][key]
    parse_experiment(data, "t", shipped_config("lino_servo_piv").parent)  # the same config without it loads
