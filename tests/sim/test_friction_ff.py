"""The friction-compensating feedforward ``[controller.friction_compensation]`` (docs/controllers.md):
u_ff = F_c tanh(v/v_eps), v = (r_k - r_k-1)/T + e_k/tau_e, added before saturation; and the three loops
(Python runtime, batch kernel, C program) equal bit for bit with every new term on."""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from fopid.runtime.sim.batch import run_batch
from fopid.runtime.sim.c_runtime import run_c
from fopid.runtime.sim.config import ConfigError, parse_experiment
from fopid.runtime.sim.controllers import Controllers, FrictionCompensation, JointController
from fopid.runtime.sim.kernel import run_kernel
from fopid.runtime.sim.loop import run_python

ROOT = Path(__file__).resolve().parents[2]
H = 1e-3


def run(jc: JointController, r: np.ndarray, y: np.ndarray) -> np.ndarray:
    ctl = Controllers([jc], H)
    u, out = np.zeros(1), np.empty(r.size)
    for k in range(r.size):
        ctl.step(k * H, r[k:k + 1], y[k:k + 1], u)
        out[k] = u[0]
    return out


@pytest.mark.parametrize("tau_e", [None, 0.05])
def test_feedforward_on_a_known_reference_against_the_formula(tau_e):
    fc, veps = 0.35, 0.02
    t = np.arange(600) * H
    r = 0.4 * np.sin(6.0 * t) + 0.05 * t            # reverses twice: the feedforward changes sign
    y = r - 0.003 * np.cos(11.0 * t)
    ff = FrictionCompensation(fc, veps, tau_e)
    # K_p = 0 (so K_d = 0): the controller's output is the feedforward alone
    u = run(JointController("PD", "feedback", kp=0.0, td=0.0, u_min=-math.inf, u_max=math.inf, friction=ff), r, y)
    v = np.concatenate([[0.0], np.diff(r) / H]) + (0.0 if tau_e is None else (r - y) / tau_e)
    want = fc * np.tanh(v / veps)
    np.testing.assert_allclose(u, want, rtol=1e-12, atol=1e-15)
    assert u.max() > 0.99 * fc and u.min() < -0.99 * fc


def test_after_a_step_the_error_term_acts_and_the_sum_is_saturated():
    """r steps (r' = 0 after the first sample): with tau_e the feedforward is F_c tanh(e/(v_eps tau_e));
    it is added to K_p e before saturation."""
    fc, veps, tau_e, kp = 0.5, 0.01, 0.1, 5.0
    ff = FrictionCompensation(fc, veps, tau_e)
    jc = JointController("P", "feedback", kp=kp, u_min=-0.8, u_max=0.8, friction=ff)
    r = np.full(4, 0.1)
    y = np.array([0.0, 0.02, 0.09, 0.0999])
    u = run(jc, r, y)
    e = r - y
    want = np.clip(kp * e + fc * np.tanh(e / tau_e / veps), -0.8, 0.8)
    np.testing.assert_allclose(u, want, rtol=1e-13)
    assert u[1] == 0.8 and kp * e[1] < 0.8  # saturated only with the feedforward on


def experiment(name: str, **ctrl):
    data = tomllib.loads((ROOT / "configs" / f"{name}.toml").read_text())
    data["experiment"]["duration"] = 0.4
    data["controller"].update(ctrl)
    return parse_experiment(data)


ALL_ON = dict(derivative_filter_n=8.0, setpoint_weight_p=0.7, setpoint_weight_d=0.0,
              friction_compensation={"coulomb_v": [0.3, 0.2, 0.25], "velocity_rad_s": 0.02, "error_time_s": 0.05})


@pytest.mark.parametrize("name", ["rojas_pid_tuned", "rojas_fopid_feedback", "rojas_fopd"])
def test_three_loops_are_equal_bit_for_bit_with_filter_weights_and_feedforward(name):
    ex = experiment(name, **ALL_ON)
    p = run_python(ex)
    for other in (run_kernel(ex), run_c(ex)):
        for k in ("u", "q", "y"):
            np.testing.assert_array_equal(getattr(other, k), getattr(p, k), err_msg=k)
    res = run_batch([ex, experiment(name)])
    plain = run_python(experiment(name))
    assert not np.array_equal(plain.u, p.u)  # the terms act
    assert res.run_metrics(0) == run_batch([ex]).run_metrics(0)


@pytest.mark.parametrize("table, words", [
    ({"coulomb_v": -0.1}, r"controller\.friction_compensation\.coulomb_v.*allowed"),
    ({"coulomb_v": 0.2, "velocity_rad_s": 0.0}, r"controller\.friction_compensation\.velocity_rad_s.*allowed"),
    ({"coulomb_v": 0.2, "error_time_s": -1.0}, r"controller\.friction_compensation\.error_time_s.*allowed"),
    ({"velocity_rad_s": 0.1}, r"controller\.friction_compensation\.coulomb_v"),
    ({"coulomb_v": 0.2, "vel": 0.1}, r"controller\.friction_compensation\.vel: unknown key"),
    (True, r"controller\.friction_compensation: .*\[friction\]"),
])
def test_bad_feedforward_tables_are_refused_naming_the_key(table, words):
    with pytest.raises(ConfigError, match=words) as exc:
        experiment("rojas_pid_tuned", friction_compensation=table)
    assert "\n" not in str(exc.value)
