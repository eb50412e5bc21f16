"""The amplifier's dead zone (``io.amplifier_dead_zone_v``, the generated servoio rule) by formula, and
its current limit (``io.amplifier_current_limit_a``, the drive plant's projection) against the analytic
steady states of tests/sim/data/geared_joint.toml (docs/backlash.md)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from fopid.runtime.sim.config import ConfigError, parse_experiment
from fopid.runtime.sim.drive import initial_state, plant_vector, variant
from fopid.runtime.sim.kernel import run_kernel
from fopid.runtime.sim.loop import run_python
from fopid.runtime.sim.servo_io import IOSettings, ServoIO

JOINT = str(Path(__file__).parent / "data" / "geared_joint.toml")
# geared_joint.toml: n, K_m, K_b, K_A, R_a; mechanical damping n^2 B_m + B_g + b_l [N m s/rad]
N, K_M, K_B, K_A, R_A = 50.0, 0.05, 0.05, 1.0, 2.0
D_MECH = N**2 * 1e-6 + 0.0 + 0.5


def dead_zone(o, dz):
    """The symmetric dead zone, written here: 0 inside +-dz, shifted toward 0 by dz outside."""
    return np.where(np.abs(o) <= dz, 0.0, o - np.sign(o) * dz)


@pytest.mark.parametrize("k_a, dz, limit", [(1.0, 0.4, math.inf), (2.5, 0.3, math.inf), (2.0, 0.5, 3.0)])
def test_the_dead_zone_maps_the_amplifiers_output_by_its_formula(k_a, dz, limit):
    s = IOSettings(dac_bits=0, dac_range_v=100.0, amplifier_dead_zone_v=dz, amplifier_limit_v=limit)
    io = ServoIO(s, 1.0, k_a, 1.0, channels=1)
    u = np.linspace(-3.0, 3.0, 601)
    out = np.empty(1)
    got = []
    for v in u:
        io.actuate(np.array([v]), 0.0, out)
        got.append(out[0])
    o = np.clip(dead_zone(k_a * u, dz), -limit, limit)
    np.testing.assert_allclose(np.array(got) * k_a, o, rtol=0, atol=1e-12)
    inside = np.abs(k_a * u) <= dz
    assert inside.any() and np.all(np.array(got)[inside] == 0.0)


def test_no_dead_zone_is_todays_amplifier_bit_for_bit_and_ideal_io_has_none():
    u = np.linspace(-3.0, 3.0, 61)
    outs = []
    for s in (IOSettings(amplifier_limit_v=2.0), IOSettings(amplifier_limit_v=2.0, amplifier_dead_zone_v=0.0),
              IOSettings(ideal=True, amplifier_dead_zone_v=0.5)):
        io, out, got = ServoIO(s, 1.0, 1.7, 1.0, channels=1), np.empty(1), []
        for v in u:
            io.actuate(np.array([v]), 0.0, out)
            got.append(out[0])
        outs.append(np.array(got))
    assert np.array_equal(outs[0], outs[1])
    assert np.array_equal(outs[2], u)


def test_a_dead_zone_stops_a_p_loop_short_of_the_reference():
    """A P loop on the geared joint (ideal encoders, no DAC): it stops where K_A Kp e = dz, so the
    steady error is dz / (K_A Kp)."""
    dz, kp = 0.5, 10.0
    ex = parse_experiment({"experiment": {"model": JOINT, "duration": 6.0},
                           "controller": {"family": "P", "Kp": kp, "saturation_v": False},
                           "reference": {"r": 0.5},
                           "io": {"dac_bits": 0, "encoder_counts_per_rev": 0, "amplifier_dead_zone_v": dz}})
    run = run_python(ex)
    e = run.r[:, 0] - run.q[:, 0]
    assert e[-1] == pytest.approx(dz / (K_A * kp), rel=1e-6)  # overdamped: it creeps to the zone's edge
    assert np.all(e >= dz / (K_A * kp) - 1e-12)
    assert np.all(np.abs(run.ua[:, 0]) == np.maximum(np.abs(K_A * kp * e) - dz, 0.0) / K_A)
    assert np.array_equal(run_kernel(ex).q, run.q)


def current_run(limit, u=10.0, duration=1.0):
    data = {"experiment": {"model": JOINT, "inductance": True, "duration": duration}}
    if limit is not None:
        data["io"] = {"amplifier_current_limit_a": limit}
    ex = parse_experiment(data)
    nx, sfx = variant(ex)
    step = getattr(ex.model._ext(), "plant_step" + sfx)
    p, x = plant_vector(ex), initial_state(ex)
    xs = np.empty((ex.samples + 1, nx))
    xs[0] = x
    for k in range(ex.samples):
        xn = np.empty(nx)
        step(x, np.array([u]), p, ex.period, ex.substeps, xn)
        x = xs[k + 1] = xn
    return ex, xs


def test_the_current_never_exceeds_the_limit_and_settles_at_it():
    """Clamped: i = I, so n K_m I = D v at steady state: v = n K_m I / D (the back-EMF leaves the
    unclamped current (K_A u - K_b n v)/R_a above I there, so the limit holds)."""
    limit = 0.5
    ex, xs = current_run(limit, duration=4.0)  # 27 mechanical time constants J/D = 0.15 s
    assert variant(ex)[1] == "_inductance_drive"
    i, v = xs[:, 2], xs[:, 1]
    assert np.all(np.abs(i) <= limit)
    v_ss = N * K_M * limit / D_MECH
    assert (K_A * 10.0 - K_B * N * v_ss) / R_A > limit
    assert i[-1] == limit
    assert v[-1] == pytest.approx(v_ss, rel=1e-8)


def test_under_the_limit_the_steady_state_is_the_unclamped_one():
    """Unclamped steady state: n K_m i = D v and K_A u = R_a i + K_b n v, so v = K_A u / (R_a D/(n K_m) + K_b n)."""
    ex, xs = current_run(1.0)
    v_ss = K_A * 10.0 / (R_A * D_MECH / (N * K_M) + K_B * N)
    i_ss = D_MECH * v_ss / (N * K_M)
    assert i_ss < 1.0
    assert xs[-1, 1] == pytest.approx(v_ss, rel=1e-9) and xs[-1, 2] == pytest.approx(i_ss, rel=1e-9)
    assert np.abs(xs[:, 2]).max() <= 1.0
    _, free = current_run(None)
    assert np.abs(free[:, 2]).max() > 1.0  # without the limit the starting current exceeds it
    assert free[-1, 1] == pytest.approx(v_ss, rel=1e-9)


def test_the_current_limit_through_the_loops_is_equal_to_the_bit():
    ex = parse_experiment({"experiment": {"model": JOINT, "inductance": True, "duration": 0.3},
                           "controller": {"family": "PD", "Kp": 40.0, "Td": 0.01},
                           "io": {"amplifier_current_limit_a": 0.4}})
    a, b = run_python(ex), run_kernel(ex)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.ua, b.ua)


@pytest.mark.parametrize("data, key", [
    ({"experiment": {"model": JOINT}, "io": {"amplifier_current_limit_a": 1.0}}, "io.amplifier_current_limit_a"),
    ({"experiment": {"model": "lino_servo"}, "io": {"amplifier_current_limit_a": 1.0}}, "io.amplifier_current_limit_a"),
    ({"experiment": {"model": JOINT, "inductance": True}, "io": {"amplifier_current_limit_a": -1.0}},
     "io.amplifier_current_limit_a"),
    ({"experiment": {"model": JOINT}, "io": {"amplifier_dead_zone_v": -0.1}}, "io.amplifier_dead_zone_v"),
])
def test_bad_amplifier_settings_are_refused_naming_the_key(data, key):
    with pytest.raises(ConfigError) as exc:
        parse_experiment(data)
    msg = str(exc.value)
    assert msg.startswith(key + ":") and "allowed" in msg and "\n" not in msg, msg


def test_a_model_without_inductance_says_so():
    with pytest.raises(ConfigError, match="no armature inductance"):
        parse_experiment({"experiment": {"model": "lino_servo"}, "io": {"amplifier_current_limit_a": 1.0}})
