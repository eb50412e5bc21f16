"""Iso-damping (runtime/design/isodamping.py) on cases where a near-miss rule gives another answer.

References: the closed-form overshoot of a second-order loop, exp(-zeta pi / sqrt(1 - zeta^2)), and
verdicts written out by hand from the documented rule (spread <= 5 pp and smaller than the PID's).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from fopid.runtime.design.isodamping import GAINS, SPREAD_PP, lti_overshoots, spread, verdict
from fopid.runtime.lti import fotf


def second_order_overshoot(k: float) -> float:
    """k L/(1 + k L) for L = 1/(s (s + 1)): k/(s^2 + s + k), w_n = sqrt k, zeta = 1/(2 sqrt k) [%]."""
    z = 1 / (2 * math.sqrt(k))
    return 100 * math.exp(-z * math.pi / math.sqrt(1 - z * z))


def test_overshoots_are_measured_against_the_unit_final_value_not_the_last_sample():
    # the grid ends 5 % after the slowest loop's (k = 0.5) peak, at t_p = pi / w_d = 2 pi s: there the
    # response is still near its peak, so an overshoot taken against y[-1] would be ~0 % instead of 4.3 %
    L = fotf("1/(s^2 + s)")
    t = 1e-3 * np.arange(int(1.05 * 2 * math.pi / 1e-3) + 1)
    got = lti_overshoots(L, t)
    want = [second_order_overshoot(k) for k in GAINS]
    assert got == pytest.approx(want, rel=2e-3)
    assert want[0] == pytest.approx(4.32, abs=0.01) and want[-1] == pytest.approx(30.5, abs=0.1)


def test_an_unstable_gain_has_no_overshoot():
    # L = 1.9/(s (s + 1)^2): k L closes stably iff 1.9 k < 2 (Routh on s^3 + 2 s^2 + s + 1.9 k), so
    # x0.5 ... x1 are stable and x1.19 ... x2 unstable
    L = fotf("1.9/(s^3 + 2*s^2 + s)")
    got = lti_overshoots(L, 0.01 * np.arange(3001))
    assert [v is None for v in got] == [1.9 * k >= 2 for k in GAINS]


@pytest.mark.parametrize("fo, pid, holds, failed", [
    ([10.0, 12.0, 14.9], [1.0, 10.0], True, ""),                                  # 4.9 pp < 9 pp
    ([10.0, 12.0, 10.0 + SPREAD_PP], [1.0, 10.0], True, ""),                     # 5 pp: on the limit holds
    ([10.0, 12.0, 15.1], [1.0, 10.0], False, " (spread)"),                       # 5.1 pp > 5 pp
    ([10.0, 13.0], [4.0, 7.0], False, " (smaller than the PID's)"),              # 3 pp, equal to the PID's
    ([10.0, 12.5], [4.0, 6.0], False, " (smaller than the PID's)"),              # 2.5 pp > 2 pp
    ([10.0, None, 11.0], [1.0, 10.0], False, " (spread, smaller than the PID's)"),  # unstable at one gain
])
def test_the_verdict_follows_the_documented_rule(fo, pid, holds, failed):
    row = verdict("FO design", fo, pid, "exact FO loop")
    assert row["verdict"] == ("iso-damping holds" if holds else "iso-damping does not hold" + failed)
    assert row["spread_pp"] == (None if None in fo else pytest.approx(max(fo) - min(fo)))
    assert row["pid_spread_pp"] == pytest.approx(max(pid) - min(pid))


def test_spread_is_max_minus_min_and_none_with_a_missing_value():
    assert spread([3.0, -1.0, 2.0]) == 4.0 and spread([5.0]) == 0.0
    assert spread([1.0, None]) is None and spread([]) is None
