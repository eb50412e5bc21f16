"""Step metrics against hand-computed responses (independent of runtime/sim/metrics.py's formulas).

First-order step y = q0 + S (1 - e^(-t/tau)): 10-90 % rise tau ln 9, 2 % settling tau ln 50,
IAE = S tau (1 - e^(-T/tau)), ITAE = S tau^2 (1 - (1 + T/tau) e^(-T/tau)), no overshoot; hand-made
responses on exact binary times where a rule's boundary (on the band's edge, on a rise level, the
sample after the last outside) decides the figure; every figure against tests/sim/metrics_reference.py.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from fopid.runtime.sim.config import parse_experiment
from fopid.runtime.sim.loop import Run
from fopid.runtime.sim.metrics import run_metrics, specification, step_metrics
from fopid.runtime.sim.spec import Specification, check, meets_each, violation

from metrics_reference import assert_figures_match, reference_figures

H = 1e-5
T_END = 2.0


def first_order(S: float, tau: float, q0: float = 0.0):
    t = np.arange(0.0, T_END + H / 2, H)
    return t, q0 + S * (1 - np.exp(-t / tau))


@pytest.mark.parametrize("S, tau, q0", [(0.5, 0.1, 0.0), (-0.8, 0.05, 0.2), (1.0, 0.2, -0.3)])
def test_first_order_rise_settling_iae_itae(S, tau, q0):
    t, q = first_order(S, tau, q0)
    m = step_metrics(t, q, q0 + S, q0, np.zeros_like(t))
    assert m["overshoot_pct"] == 0.0
    # the first samples at 10 % and 90 % lie in [tau ln(10/9), + H) and [tau ln 10, + H)
    assert abs(m["rise_time_s"] - tau * math.log(9)) < H * (1 + 1e-6)
    # the 2 % band: |e| = |S| e^(-t/tau) <= 0.02 |S| from t = tau ln 50 on (2.5 % would give tau ln 40); the
    # settling instant is the first sample at or after it (the sample before is still outside)
    t_s = tau * math.log(50)
    assert t_s - 1e-12 <= m["settling_time_s"] < t_s + H
    iae = abs(S) * tau * (1 - math.exp(-T_END / tau))
    itae = abs(S) * tau**2 * (1 - (1 + T_END / tau) * math.exp(-T_END / tau))
    assert m["iae"] == pytest.approx(iae, rel=H / tau)       # rectangle rule: error ~ h/(2 tau)
    assert m["itae"] == pytest.approx(itae, rel=H / tau)


@pytest.mark.parametrize("offset", [0.005, -0.005])
def test_steady_state_error_is_the_mean_offset_of_the_tail(offset):
    # q = 0.5 (1 - e^(-t/tau)) - offset: e = 0.5 e^(-t/tau) + offset; |e| <= 0.01 (2 % of 0.5) from
    # t = tau ln(0.5/(0.01 - |offset|)) = tau ln 100 on, for an offset on either side (|e| from above the band
    # for +, from its lower side for -, where e itself goes through 0: |e|, not e, decides)
    tau = 0.05
    t, q = first_order(0.5, tau)
    m = step_metrics(t, q - offset, 0.5, 0.0, np.zeros_like(t))
    assert m["steady_state_error_rad"] == pytest.approx(offset, abs=1e-15)
    t_s = tau * math.log(100)
    if offset > 0:
        assert t_s - 1e-12 <= m["settling_time_s"] < t_s + H
    else:  # e = 0.5 e^(-t/tau) - 0.005 >= -0.005: inside the band once 0.5 e^(-t/tau) - 0.005 <= 0.01
        t_s = tau * math.log(0.5 / 0.015)
        assert t_s - 1e-12 <= m["settling_time_s"] < t_s + H
    spec = specification(m)
    # the clause bounds |e_ss| <= 1e-3: 5e-3 on either side fails it by 4e-3
    assert spec["steady_state_error_rad"]["value"] == pytest.approx(0.005, abs=1e-15)
    assert not spec["steady_state_error_rad"]["holds"] and not spec["meets_specification"]
    assert spec["steady_state_error_rad"]["margin"] == pytest.approx(1e-3 - 0.005, abs=1e-15)


@pytest.mark.parametrize("ess, holds", [(-5e-4, True), (5e-4, True), (-2e-3, False), (2e-3, False), (-1e-3, True)])
def test_the_steady_state_clause_bounds_the_magnitude_of_a_negative_error(ess, holds):
    m = {"overshoot_pct": 1.0, "settling_time_s": 0.5, "steady_state_error_rad": ess, "peak_command_v": 1.0}
    spec = Specification()
    assert check(spec, m)["steady_state_error_rad"]["holds"] is holds
    assert check(spec, m)["meets_specification"] is holds
    assert violation(spec, m, 9.0)["steady_state_error_rad"] == pytest.approx(max(0.0, abs(ess) / 1e-3 - 1))
    figs = {k: np.array([v, v]) for k, v in m.items()}
    assert meets_each(spec, figs).tolist() == [holds, holds]


def test_figures_at_sample_boundaries_on_a_hand_made_response():
    # a step down from q0 = 1 to r = 0 on a grid of exact binary times (h = 1/8 s); |e| = |q|
    h = 0.125
    q = np.array([1.0, 0.5, 0.1, 0.05, 0.02, 0.01, -0.005, 0.0] + [0.0] * 40 + [0.0003, 0.0005])
    t = h * np.arange(q.size)
    u = np.array([0.0, 2.0, -1.0] + [0.5] * (q.size - 3))
    m = step_metrics(t, q, 0.0, 1.0, u)
    assert 1.0 - 0.1 == 0.9 and 0.02 * 1.0 == 0.02  # the boundaries below are exact in doubles
    # 10 %: the first sample at 1 - q >= 0.1 is k = 1; 90 %: 1 - q = 0.9 exactly at k = 2 (on the level counts)
    assert m["rise_time_s"] == 0.125
    # |e| = 0.02 at k = 4 is on the band's edge (inside): the last sample outside is k = 3 (0.05), and the
    # settling instant is the next one, k = 4 (t = 0.5 s); 'outside' taken as >= would give 0.625 s
    assert m["settling_time_s"] == 0.5
    assert m["overshoot_pct"] == pytest.approx(0.5, rel=1e-12)            # q = -0.005 past r = 0
    # e = r - q = -q: the tail is the last int(0.05 * 50) = 2 samples, both below r: e_ss < 0
    assert m["steady_state_error_rad"] == pytest.approx(-0.0004, rel=1e-12)
    assert m["peak_rate_v_per_s"] == pytest.approx(3.0 / h, rel=1e-12)   # |-1 - 2| in one period
    assert m["iae"] == pytest.approx(h * np.abs(q).sum(), rel=1e-12)
    assert m["itae"] == pytest.approx(h * (np.abs(q) * t).sum(), rel=1e-12)
    assert m["control_energy_v2s"] == pytest.approx(h * (u * u).sum(), rel=1e-12)
    assert_figures_match(m, reference_figures(t, q, 0.0, 1.0, u), rel=1e-12)


def test_rise_levels_hit_exactly_and_negative_peaks_of_the_command():
    # a step up from 0 to 1: the fraction of the step is q itself, 0.1 and 0.9 exact at k = 1 and k = 3
    h = 0.125
    q = np.array([0.0, 0.1, 0.5, 0.9, 1.0, 1.0, 1.0, 1.0])
    u = np.array([0.0, -3.0, 1.0, 0.5, 0.0, 0.0, 0.0, 0.0])
    ua = np.array([0.0, -2.5, 1.0, 0.5, 0.0, 0.0, 0.0, 0.0])
    m = step_metrics(h * np.arange(q.size), q, 1.0, 0.0, u, ua)
    assert m["rise_time_s"] == 0.25                  # t(0.9) - t(0.1), both reached on the level
    assert m["peak_command_v"] == 3.0 and m["peak_applied_v"] == 2.5   # |u|: the peaks are negative
    assert m["peak_rate_v_per_s"] == pytest.approx(4.0 / h, rel=1e-12)
    assert m["settling_time_s"] == 0.5               # outside until k = 3 (e = 0.1), inside from k = 4


def test_only_the_first_sample_outside_settles_at_the_second_and_a_one_sample_run():
    h = 0.125
    m = step_metrics(h * np.arange(6), np.array([0.0, 1.0, 1.0, 1.0, 1.0, 1.0]), 1.0, 0.0, np.ones(6))
    assert m["settling_time_s"] == 0.125             # not 0: the first sample (e = 1) is outside
    m = step_metrics(h * np.arange(6), np.ones(6), 1.0, 0.0, np.ones(6))
    assert m["settling_time_s"] == 0.0               # inside from the start
    # a response that starts past 90 % of the step: both levels at the first sample, rise time 0
    m = step_metrics(h * np.arange(6), np.array([0.95, 0.97, 1.0, 1.0, 1.0, 1.0]), 1.0, 0.0, np.ones(6))
    assert m["rise_time_s"] == 0.0 and m["settling_time_s"] == 0.25
    one = step_metrics(np.zeros(1), np.array([0.5]), 1.0, 0.0, np.array([2.0]))
    assert one["peak_rate_v_per_s"] == 0.0 and one["peak_command_v"] == 2.0 and one["settling_time_s"] is None
    assert_figures_match(one, reference_figures(np.zeros(1), [0.5], 1.0, 0.0, [2.0]))


def test_a_response_that_leaves_the_band_at_its_last_sample_has_no_settling_time():
    h = 0.125
    q = np.array([0.0, 0.9, 1.0, 1.0, 1.0, 0.97])
    m = step_metrics(h * np.arange(q.size), q, 1.0, 0.0, np.zeros(q.size))
    assert m["settling_time_s"] is None
    q[-1] = 1.0
    m = step_metrics(h * np.arange(q.size), q, 1.0, 0.0, np.zeros(q.size))
    assert m["settling_time_s"] == 0.25  # inside from k = 2 on (0.9 is 10 % out, 1 - 0.9 > 0.02)


def test_overshoot_of_an_underdamped_response_against_its_peak():
    z, wn = 0.5, 20.0
    wd = wn * math.sqrt(1 - z**2)
    t = np.arange(0, 3, 1e-5)
    q = 0.4 * (1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / math.sqrt(1 - z**2) * np.sin(wd * t)))
    m = step_metrics(t, q, 0.4, 0.0, np.zeros_like(t))
    assert m["overshoot_pct"] == pytest.approx(100 * math.exp(-z * math.pi / math.sqrt(1 - z**2)), rel=1e-6)
    assert specification(m)["overshoot_pct"]["holds"] is False


def test_peak_command_and_peak_applied_are_separate():
    t, q = first_order(0.5, 0.1)
    u = 30.0 * np.exp(-t)           # command peaks at 30 V
    ua = np.clip(u, -10.0, 10.0)    # the DAC applies at most 10 V
    m = step_metrics(t, q, 0.5, 0.0, u, ua)
    assert m["peak_command_v"] == pytest.approx(30.0) and m["peak_applied_v"] == pytest.approx(10.0)


def test_a_run_without_samples_has_no_figures_and_fails_the_specification():
    ex = parse_experiment({"experiment": {"duration": 0.1}})
    e = np.zeros((0, 3))
    run = Run(ex, np.zeros(0), e, e, e, e, e, e, "stopped at once")
    m = run_metrics(run)
    assert m["samples"] == 0 and m["stopped"] == "stopped at once"
    for j in m["joints"]:
        assert j["overshoot_pct"] is None and j["iae"] is None and j["peak_applied_v"] is None
        assert j["specification"]["meets_specification"] is False
