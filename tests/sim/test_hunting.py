"""The limit-cycle figures of runtime/sim/hunting.py on signals whose cycle is known by construction."""
import numpy as np
import pytest

from fopid.runtime.sim.hunting import limit_cycle

T = 1e-3


def test_sine_amplitude_and_period():
    t = np.arange(0, 6.0, T)
    e = 0.01 + 2e-3 * np.sin(2 * np.pi * t / 0.37)  # offset, 2 mrad, 0.37 s
    lc = limit_cycle(t, e, threshold_rad=1e-4)
    assert lc["limit_cycle_amplitude_rad"] == pytest.approx(2e-3, rel=1e-4)
    assert lc["limit_cycle_period_s"] == pytest.approx(0.37, abs=2 * T)
    assert lc["hunting"] is True


def test_stick_slip_square_wave_with_quantization_and_noise():
    # stick at +a for 0.2 s, slip, stick at -a: a square wave of period 0.4 s, on encoder counts
    t = np.arange(0, 8.0, T)
    a, q = 1.5e-3, 2 * np.pi / 4096 / 30  # counts at the joint of a 30:1 gear
    e = np.where((t % 0.4) < 0.2, a, -a) + np.random.default_rng(0).normal(0, 0.1 * a, t.size)
    e = np.round(e / q) * q
    lc = limit_cycle(t, e, threshold_rad=3 * q)
    assert lc["limit_cycle_period_s"] == pytest.approx(0.4, abs=2 * T)  # noise makes no extra crossings
    assert lc["limit_cycle_amplitude_rad"] == pytest.approx(a, rel=0.5)
    assert lc["hunting"] is True


def test_settled_loop_does_not_hunt():
    t = np.arange(0, 3.0, T)
    e = 0.5 * np.exp(-t / 0.1) * np.cos(40 * t)  # a decaying transient, gone by the tail
    lc = limit_cycle(t, e, threshold_rad=1e-4)
    assert lc["hunting"] is False
    assert lc["limit_cycle_amplitude_rad"] < 1e-4


def test_small_cycle_is_quantization_not_hunting():
    t = np.arange(0, 4.0, T)
    e = 5e-5 * np.sign(np.sin(2 * np.pi * t / 0.1))
    lc = limit_cycle(t, e, threshold_rad=1e-4)
    assert lc["limit_cycle_period_s"] == pytest.approx(0.1, abs=2 * T)
    assert lc["hunting"] is False


def test_one_period_is_not_a_sustained_cycle():
    t = np.arange(0, 2.0, T)
    e = 1e-3 * np.sin(2 * np.pi * t / 1.5)  # the 1 s window holds less than two periods
    assert limit_cycle(t, e, threshold_rad=1e-4)["limit_cycle_period_s"] is None


@pytest.mark.parametrize("kw, key", [({"threshold_rad": 0.0}, "threshold_rad"), ({"threshold_rad": 1e-3, "tail": 0.0}, "tail")])
def test_bad_input_names_the_argument(kw, key):
    with pytest.raises(ValueError, match=key):
        limit_cycle(np.arange(10.0), np.zeros(10), **kw)


def test_three_up_crossings_are_two_periods_and_the_window_is_the_last_half():
    # the window (the last half) holds 2.4 periods of -cos: up-crossings at 0.29, 1.29 and 2.29 periods,
    # two whole periods between them: the fewest that count as a sustained cycle
    P = 0.5
    t = np.arange(-2.4 * P, 2.4 * P + T / 2, T)
    lc = limit_cycle(t, -1e-3 * np.cos(2 * np.pi * t / P), threshold_rad=1e-4)
    assert lc["limit_cycle_period_s"] == pytest.approx(P, abs=2 * T)
    assert lc["window_s"] == pytest.approx(2.4 * P, abs=T)
    t2 = t[t <= 2.2 * P]  # two up-crossings only (0.29 and 1.29 periods into a window of 2.2): no period
    assert limit_cycle(t2, -1e-3 * np.cos(2 * np.pi * t2 / P), threshold_rad=1e-4)["limit_cycle_period_s"] is None


def test_an_amplitude_at_the_threshold_is_not_hunting():
    a = 2.0 ** -10  # exact in binary: the balanced square wave's amplitude is a to the bit
    t = np.arange(0, 4.0, T)
    e = np.where((np.arange(t.size) // 50) % 2 == 0, a, -a)
    lc = limit_cycle(t, e, threshold_rad=a)
    assert lc["limit_cycle_amplitude_rad"] == a and lc["limit_cycle_period_s"] == pytest.approx(0.1, abs=2 * T)
    assert lc["hunting"] is False
    assert limit_cycle(t, e, threshold_rad=a * (1 - 1e-12))["hunting"] is True
