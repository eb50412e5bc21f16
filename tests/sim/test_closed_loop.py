"""The closed-loop runtimes: Python vs C, an independent fine-step integration, servo I/O,
faults, divergence, configuration errors, determinism, and the CLI outputs."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from fopid.derive.symbolic import manipulator as sym
from fopid.generated import manipulator as plant
from fopid.runtime.sim.c_runtime import run_c
from fopid.runtime.sim.config import ConfigError, load_experiment, parse_experiment
from fopid.runtime.sim.loop import run_python
from fopid.runtime.sim.metrics import step_metrics

from reference_controller import ReferenceController

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = sorted((ROOT / "configs").glob("rojas_*.toml"))


def base(**over):
    """A short experiment as a TOML-like mapping, with overrides per section."""
    data = {
        "experiment": {"name": "t", "duration": 0.6, "period": 1e-3, "substeps": 10},
        "reference": {"r": [0.5, 0.4, -0.3], "q0": [0.0, 0.1, 0.0]},
        "controller": {"family": "PD", "Kp": [40.0, 52.0, 70.0], "Td": [0.01, 0.01, 0.01], "saturation_v": 10.0},
        "io": {"ideal": False, "delay": True},
    }
    for sec, vals in over.items():
        if isinstance(vals, dict):
            data.setdefault(sec, {}).update(vals)
        else:
            data[sec] = vals
    return parse_experiment(data)


def test_shipped_configs_are_the_papers_experiments():
    names = {p.stem for p in CONFIGS}
    assert {"rojas_fopd", "rojas_fopid", "rojas_fopd_ideal", "rojas_fopd_feedback", "rojas_fopid_feedback",
            "rojas_fopd_ideal_feedback"} <= names
    fopd, fopid = load_experiment(ROOT / "configs/rojas_fopd.toml"), load_experiment(ROOT / "configs/rojas_fopid.toml")
    assert [j.kp for j in fopd.joints] == [40, 52, 70] and [j.td for j in fopd.joints] == [0.0001, 0.0005, 0.0006]
    assert [j.kp for j in fopid.joints] == [40, 56, 70] and all(j.ti == 120 for j in fopid.joints)
    assert all(j.alpha == 0.5 and j.lam == 0.5 for j in fopid.joints)
    ideal = load_experiment(ROOT / "configs/rojas_fopd_ideal.toml")
    assert ideal.io.ideal and math.isinf(ideal.joints[0].u_max) and ideal.duration == 3.0


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.stem)
def test_python_and_c_runtimes_agree_on_shipped_configs(path):
    ex = load_experiment(path)
    a, b = run_python(ex), run_c(ex)
    assert a.stopped is None and b.stopped is None
    assert a.q.shape == b.q.shape == (ex.samples + 1, 3)
    # the same generated C in the same order: the same bits (the CSV prints 17 digits)
    for k in ("t", "q", "qd", "y", "u", "ua"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)


def test_runtimes_agree_with_noise_faults_and_inductance():
    ex = base(io={"noise_std_rad": 1e-3, "seed": 42, "amplifier_limit_v": 24.0},
              experiment={"inductance": True, "substeps": 20},
              faults=[{"kind": "encoder_stuck", "joint": 1, "t_start": 0.1, "t_end": 0.2},
                      {"kind": "load_torque", "joint": 2, "t_start": 0.3, "value": 0.5},
                      {"kind": "dac_saturated", "joint": 3, "t_start": 0.4, "t_end": 0.45},
                      {"kind": "encoder_dropout", "joint": 3, "t_start": 0.5, "t_end": 0.52}])
    a, b = run_python(ex), run_c(ex)
    assert np.abs(a.q - b.q).max() <= 1e-9
    assert np.abs(a.y - b.y).max() <= 1e-9


def test_ideal_loop_reproduces_an_independent_fine_step_integration(sym_model):
    """Ideal I/O, FOPD paper law: the loop's RK4 plant step against scipy's DOP853 (rtol 1e-11)
    on the lambdified SymPy model, both with the zero-order-held reference controller."""
    ex = base(io={"ideal": True}, controller={"family": "PDa", "mode": "paper", "Td": [1e-4, 5e-4, 6e-4]},
              experiment={"duration": 0.4})
    run = run_python(ex)
    m = sym_model  # derived once per session (tests/conftest.py)
    x, u = list(m.state()), list(sym.u)
    p = [sym.P[k] for k in sym.PARAMETER_NAMES]
    f = sp.lambdify(x + u + p, list(m.state_derivative()), "numpy")
    pv = list(plant.parameters())
    ctrls = [ReferenceController(j, ex.period) for j in ex.joints]
    state = np.r_[ex.q0, ex.qd0]
    qs = [state[:3].copy()]
    for k in range(ex.samples):
        t = k * ex.period
        uk = [ctrls[j].step(t, ex.r[j], state[j]) for j in range(3)]
        uk = [min(max(v, -10.0), 10.0) if math.isfinite(ex.io.dac_range_v) else v for v in uk]
        sol = solve_ivp(lambda _t, z: f(*z, *uk, *pv), (t, t + ex.period), state, method="DOP853",
                        rtol=1e-11, atol=1e-12)
        state = sol.y[:, -1]
        qs.append(state[:3].copy())
    assert np.abs(run.q - np.array(qs)).max() < 1e-8


def test_dac_quantization_and_encoder_resolution():
    ex = base(experiment={"duration": 0.05})
    run = run_python(ex)
    lsb = 20.0 / 65535
    codes = (run.ua[1:] + 10.0) / lsb  # sample 0 applies the delay line's initial 0 V
    assert np.abs(codes - np.round(codes)).max() < 1e-6  # applied voltages sit on DAC levels
    step = 2 * np.pi / (65.5 * 4096)  # joint resolution through the gear ratio
    counts = run.y / step
    assert np.abs(counts - np.round(counts)).max() < 1e-6
    assert np.abs(run.y - run.q).max() <= step


def test_one_sample_delay():
    a = run_python(base(io={"ideal": True, "delay": False}, controller={"saturation_v": False}))
    b = run_python(base(io={"ideal": False, "delay": True, "dac_bits": 0, "encoder_counts_per_rev": 0,
                            "dac_range_v": 1e3}, controller={"saturation_v": False}))
    assert np.all(b.ua[0] == 0.0)  # nothing applied during the first period
    np.testing.assert_allclose(b.ua[1], b.u[0], rtol=1e-12)
    assert np.abs(a.q - b.q).max() > 1e-4


def test_faults():
    ex = base(faults=[{"kind": "encoder_dropout", "joint": 1, "t_start": 0.2, "t_end": 0.25},
                      {"kind": "encoder_stuck", "joint": 2, "t_start": 0.2, "t_end": 0.3},
                      {"kind": "dac_saturated", "joint": 3, "t_start": 0.1, "t_end": 0.15, "value": -10.0}])
    run = run_python(ex)
    t = run.t
    win = (t >= 0.2) & (t < 0.25)
    assert np.all(run.y[win, 0] == 0.0)
    stuck = (t >= 0.2) & (t < 0.3)
    assert np.all(run.y[stuck, 1] == run.y[np.flatnonzero(stuck)[0] - 1, 1])
    sat = (t >= 0.1) & (t < 0.15)
    assert np.allclose(run.ua[np.flatnonzero(sat)[1:], 2], -10.0)  # one-sample delay


def test_load_torque_step_shifts_the_pd_equilibrium():
    """PD, no integral: a load torque tau on the base moves its equilibrium by
    tau R_a/(n K_m K_A)/K_p (eq. 48 at rest; the base has no gravity term)."""
    tau = 0.8
    ex = base(io={"ideal": True}, experiment={"duration": 2.0},
              faults=[{"kind": "load_torque", "joint": 1, "t_start": 1.0, "value": tau}])
    run = run_python(ex)
    p = plant.DEFAULTS
    shift = tau * p["R_a"] / (p["n"] * p["K_m"] * p["K_A"]) / 40.0
    before, after = run.q[990, 0], run.q[-1, 0]
    assert after - before == pytest.approx(-shift, rel=1e-3)


def test_diverging_run_stops_with_a_report_and_keeps_the_samples():
    ex = base(controller={"Kp": [4000.0, 52.0, 70.0], "Td": [0.0, 0.0, 0.0], "saturation_v": False},
              io={"ideal": False, "delay": True, "dac_range_v": 1e3,
                  "joint_limits_rad": [[-3, 3], [-3, 3], [-3, 3]]},
              experiment={"duration": 2.0})
    run = run_python(ex)
    assert run.stopped is not None and "joint 1" in run.stopped
    assert 1 < run.t.size < ex.samples + 1
    assert np.all(np.isfinite(run.q))
    c = run_c(ex)
    assert c.stopped is not None and "joint 1" in c.stopped and c.t.size == run.t.size


def test_same_seed_same_output_other_seed_other_output():
    def go(seed):
        return run_python(base(io={"noise_std_rad": 1e-3, "seed": seed}, experiment={"duration": 0.2}))
    a, b, c = go(7), go(7), go(8)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.y, b.y)
    assert not np.array_equal(a.y, c.y)


def test_noise_has_the_configured_standard_deviation():
    ex = base(io={"noise_std_rad": 2e-3, "seed": 3, "encoder_counts_per_rev": 0}, experiment={"duration": 1.0})
    run = run_python(ex)
    resid = (run.y - run.q).ravel()
    assert abs(resid.mean()) < 3 * 2e-3 / math.sqrt(resid.size) * 2
    assert abs(resid.std() / 2e-3 - 1) < 0.05


@pytest.mark.parametrize("over, key", [
    ({"experiment": {"durations": 3.0}}, r"experiment\.durations: unknown key"),
    ({"io": {"dac_bit": 16}}, r"io\.dac_bit: unknown key"),
    ({"plant": {"mass": 1.0}}, r"plant\.mass: unknown key"),
    ({"extra": {}}, r"extra: unknown key; allowed: experiment, plant"),
    ({"experiment": {"period": -1e-3}}, r"experiment\.period: -0\.001 is out of range; allowed: 1e-06 <= value"),
    ({"experiment": {"substeps": 0}}, r"experiment\.substeps"),
    ({"controller": {"Kp": [1.0, 2.0]}}, r"controller\.Kp: expected a list of 3"),
    ({"controller": {"family": "PIX"}}, r"controller\.family"),
    ({"controller": {"alpha": 1.5}}, r"controller\.alpha: 1\.5 is out of range; allowed: 0 < value < 1"),
    ({"controller": {"alpha": [0.5, 1.5, 0.5]}}, r"controller\.alpha\[1\]: 1\.5 is out of range; allowed: 0 < value < 1"),
    ({"reference": {"r": [0.5, 0.5, 9.0]}}, r"reference\.r\[2\]: 9\.0 is out of range"),
    ({"io": {"dac_bits": 40}}, r"io\.dac_bits: 40 is out of range"),
    ({"io": {"ideal": "yes"}}, r"io\.ideal: input should be a valid boolean, got 'yes'"),
    ({"plant": {"n": -2.0}}, r"plant\.n: -2\.0 is out of range; allowed: 0 < value"),
    ({"faults": [{"kind": "meteor", "joint": 1, "t_start": 0.0}]}, r"faults\[0\]\.kind"),
    ({"faults": [{"kind": "load_torque", "joint": 4, "t_start": 0.0, "value": 1.0}]}, r"faults\[0\]\.joint"),
    ({"controller": {"operator": {"method": "bogus"}}}, r"operator\.method"),
])
def test_bad_configs_name_the_key(over, key):
    with pytest.raises(ConfigError, match=key):
        base(**over)


def test_cli_simulate_writes_trajectory_metrics_and_plots(tmp_path):
    cfg = tmp_path / "short.toml"
    cfg.write_text((ROOT / "configs/rojas_fopd.toml").read_text().replace("duration = 3.0", "duration = 0.5"))
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "fopid.runtime.cli", "simulate", str(cfg), "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert len(m["joints"]) == 3
    keys = {"overshoot_pct", "rise_time_s", "settling_time_s", "steady_state_error_rad", "peak_voltage_v", "iae",
            "itae", "specification"}
    assert keys <= set(m["joints"][0])
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[:13] == ["t", "r1", "r2", "r3", "q1", "q2", "q3", "qd1", "qd2", "qd3", "u1", "u2", "u3"]
    for png in ("positions_voltages.png", "joint1.png", "joint2.png", "joint3.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bad = tmp_path / "bad.toml"
    bad.write_text("[controller]\nKp = -1\n")
    r = subprocess.run([sys.executable, "-m", "fopid.runtime.cli", "simulate", str(bad), "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "controller.Kp" in r.stderr


def test_step_metrics_of_an_analytic_second_order_response():
    """y = 1 - e^(-z w t)(cos(wd t) + z/sqrt(1-z^2) sin(wd t)): overshoot exp(-z pi/sqrt(1-z^2))."""
    z, wn = 0.3, 10.0
    wd = wn * math.sqrt(1 - z**2)
    t = np.arange(0, 5, 1e-4)
    y = 1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / math.sqrt(1 - z**2) * np.sin(wd * t))
    m = step_metrics(t, y, 1.0, 0.0, np.zeros_like(t))
    assert m["overshoot_pct"] == pytest.approx(100 * math.exp(-z * math.pi / math.sqrt(1 - z**2)), rel=1e-4)
    # settling: the envelope e^(-z wn t)/sqrt(1-z^2) bounds the last 2 % crossing from above
    assert m["settling_time_s"] <= -math.log(0.02 * math.sqrt(1 - z**2)) / (z * wn) + 1e-3
    assert m["settling_time_s"] > 0.5 * -math.log(0.02) / (z * wn)
    assert m["iae"] == pytest.approx(np.sum(np.abs(1 - y)) * 1e-4)
    assert abs(m["steady_state_error_rad"]) < 1e-6


def test_the_paper_note_is_said_only_of_a_shipped_config_run_as_shipped(tmp_path):
    import tomllib

    from fopid.runtime.cli.simulate import spec_note
    from fopid.runtime.sim.config import load_experiment, parse_experiment

    path = ROOT / "configs" / "rojas_fopd.toml"
    note = spec_note(load_experiment(path), path)
    assert "Section VIII gains" in note and "rojas_fopd_tuned.toml" in note
    data = tomllib.loads(path.read_text())
    data["controller"]["Kp"][0] = 35.0  # a user's copy with another gain: not the paper's gains any more
    changed = parse_experiment(data, "rojas_fopd", path.parent)
    note = spec_note(changed, tmp_path / "my.toml")
    assert "Section VIII" not in note and "_tuned" not in note
    assert f"fopid tune spec {tmp_path / 'my.toml'} --out DIR" in note
    # the copy runs the paper's law (rojas_fopd's mode): said, with the other mode; not of a feedback
    # law nor of an integer-order family, whose mode changes nothing
    assert 'controller.mode = "paper"' in note and 'mode = "feedback"' in note
    for controller in ({"mode": "feedback"}, {"family": "PD", "Td": [0.05] * 3}):
        data2 = {**data, "controller": {**data["controller"], **controller}}
        assert 'controller.mode = "paper"' not in spec_note(parse_experiment(data2, "mine", path.parent), tmp_path)
