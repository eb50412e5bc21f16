"""One runtime for any plant: configs name their model; both runtimes run any joint count;
the servo I/O is one C implementation, checked here against an independent reference of its
rules (written in this file from the documented model, not from the C)."""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from fopid.runtime.sim.c_runtime import run_c
from fopid.runtime.sim.config import ConfigError, load_experiment, parse_experiment
from fopid.runtime.sim.loop import run_python
from fopid.runtime.sim.metrics import run_metrics
from fopid.runtime.sim.servo_io import Fault, IOSettings, ServoIO

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("config, n", [("planar2_fopid.toml", 2), ("lino_servo_piv.toml", 1), ("arm6_pid.toml", 6)])
def test_shipped_model_configs_run_alike_in_both_runtimes(config, n):
    data = tomllib.loads((ROOT / "configs" / config).read_text())
    data["experiment"]["duration"] = 0.4
    ex = parse_experiment(data, base=ROOT / "configs")
    assert ex.n_joints == n == ex.model.n_joints
    a, b = run_python(ex), run_c(ex)
    assert a.stopped is None and b.stopped is None
    assert a.q.shape == b.q.shape == (ex.samples + 1, n)
    assert np.abs(a.q - b.q).max() <= 1e-9 and np.array_equal(a.ua, b.ua)
    m = run_metrics(a)
    assert len(m["joints"]) == n and all(j["peak_applied_v"] <= 10.0 + 1e-12 for j in m["joints"])
    # the loop moved every joint toward its reference
    assert np.all(np.abs(a.q[-1] - np.array(ex.r)) < np.abs(np.array(ex.q0) - np.array(ex.r)))


def test_per_joint_lists_have_the_models_length():
    with pytest.raises(ConfigError, match=r"controller\.Kp: expected a list of 2 \(one per joint\) or a single number, got a list of 3"):
        parse_experiment({"experiment": {"model": "planar2"}, "controller": {"Kp": [1.0, 2.0, 3.0]}})
    with pytest.raises(ConfigError, match=r"plant\.m3: unknown key; allowed: l1, c1"):
        parse_experiment({"experiment": {"model": "planar2"}, "plant": {"m3": 1.0}})
    with pytest.raises(ConfigError, match=r"faults\[0\]\.joint: 3 is out of range; allowed: 1 <= value <= 2"):
        parse_experiment({"experiment": {"model": "planar2"},
                          "faults": [{"kind": "encoder_stuck", "joint": 3, "t_start": 0.0}]})
    with pytest.raises(ConfigError, match=r"experiment\.model: 'nope' is not a shipped model"):
        parse_experiment({"experiment": {"model": "nope"}})
    with pytest.raises(ConfigError, match=r"experiment\.inductance: model 'arm6' has no armature inductance"):
        parse_experiment({"experiment": {"model": "arm6", "inductance": True}})


@pytest.mark.slow
def test_a_config_may_name_a_model_file_beside_it(tmp_path, monkeypatch):
    monkeypatch.setenv("FOPID_CACHE_DIR", str(tmp_path / "cache"))
    (tmp_path / "rig.toml").write_text((ROOT / "models" / "planar2.toml").read_text()
                                       .replace('name = "planar2"', 'name = "rig"').replace('"1.2"', '"1.5"'))
    (tmp_path / "exp.toml").write_text('[experiment]\nmodel = "rig.toml"\nduration = 0.05\n'
                                       '[controller]\nfamily = "PD"\nKp = [30.0, 20.0]\nTd = [0.05, 0.05]\n')
    ex = load_experiment(tmp_path / "exp.toml")
    assert ex.model.MODEL_NAME == "rig" and ex.model.DEFAULTS["m1"] == 1.5 and ex.n_joints == 2
    a, b = run_python(ex), run_c(ex)   # the C runtime links the derived folder's C
    assert a.t.size == b.t.size == ex.samples + 1 and np.abs(a.q - b.q).max() <= 1e-9


# --- the servo I/O against an independent reference of its rules ------------------------------

MASK = (1 << 64) - 1


def splitmix_normals(seed: int, count: int) -> list[float]:
    """splitmix64 (Steele, Lea & Flood 2014), 53-bit uniforms offset by half a unit, Box-Muller cosine."""
    s, out = seed & MASK, []

    def uniform():
        nonlocal s
        s = (s + 0x9E3779B97F4A7C15) & MASK
        z = s
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        z ^= z >> 31
        return ((z >> 11) + 0.5) / 2.0**53

    for _ in range(count):
        u1, u2 = uniform(), uniform()
        out.append(math.sqrt(-2 * math.log(u1)) * math.cos(2 * math.pi * u2))
    return out


def test_encoders_quantize_through_the_gear_and_add_seeded_noise():
    s = IOSettings(encoder_counts_per_rev=4096, noise_std_rad=1e-3, seed=12345)
    io = ServoIO(s, [65.5, 10.0], 1.0, 0.0, channels=2)
    q = np.array([0.123456789, -0.987654321])
    y = np.zeros(2)
    io.measure(q, 0.0, y)
    noise = splitmix_normals(12345, 2)
    for j, n in enumerate((65.5, 10.0)):
        c = n * 4096 / (2 * math.pi)
        assert y[j] == pytest.approx(math.floor(q[j] * c) / c + 1e-3 * noise[j], abs=1e-15)


def test_dac_delay_amplifier_and_faults_follow_the_documented_order():
    faults = (Fault("load_torque", 1, 0.0, math.inf, 2.0), Fault("dac_saturated", 0, 0.5, 1.0, -3.0),
              Fault("encoder_stuck", 0, 0.5, 1.0))
    s = IOSettings(dac_bits=12, dac_range_v=10.0, amplifier_limit_v=40.0, delay=True, faults=faults)
    io = ServoIO(s, 1.0, [8.5, 8.5], [0.1, 0.25], channels=2)
    levels, R = 4095.0, 10.0
    dac = lambda v: math.floor((min(max(v, -R), R) + R) / (2 * R) * levels + 0.5) * 2 * R / levels - R  # noqa: E731
    ua = np.zeros(2)
    io.actuate(np.array([12.0, 3.3]), 0.0, ua)       # delayed: the pending (zero) command comes out
    assert ua[0] == 0.0 and ua[1] == pytest.approx(0.0 - 2.0 * 0.25)
    io.actuate(np.array([4.0, -20.0]), 0.001, ua)    # now the first command, clipped and quantized
    assert ua[0] == pytest.approx(min(8.5 * dac(12.0), 40.0) / 8.5, abs=1e-12)
    assert ua[1] == pytest.approx(dac(3.3) - 0.5, abs=1e-12)
    io.actuate(np.array([4.0, 0.0]), 0.6, ua)         # dac_saturated forces -3 V (then delayed)
    io.actuate(np.array([4.0, 0.0]), 0.7, ua)
    assert ua[0] == pytest.approx(-3.0)
    y = np.zeros(2)
    io.measure(np.array([0.2, 0.3]), 0.4, y)
    io.measure(np.array([0.25, 0.3]), 0.6, y)         # stuck: the last reading
    c = 4096 / (2 * math.pi)
    assert y[0] == pytest.approx(math.floor(0.2 * c) / c)


def test_ideal_io_is_transparent():
    io = ServoIO(IOSettings(ideal=True, amplifier_limit_v=1.0), 65.5, 8.5, 0.1, channels=3)
    u, ua = np.array([37.0, -0.123456789, 1e-9]), np.zeros(3)
    io.actuate(u, 0.0, ua)
    np.testing.assert_array_equal(ua, u)
    q, y = np.array([0.1234567, 2.0, -1.0]), np.zeros(3)
    io.measure(q, 0.0, y)
    np.testing.assert_array_equal(y, q)
