"""The specification's clauses (runtime/sim/spec.py) at their edges: paper 000's limits (overshoot
< 2 %, settling < 1 s, |e_ss| <= 1e-3 rad, Sections V and VIII) decide figures just either side of
them; the config's [spec] range (0, upper] per clause, typed here from the README's table; a limit
of 0 is refused. A changed limit or comparison gives another verdict on one of these."""
from __future__ import annotations

import pytest

from fopid.runtime.sim.config import ConfigError, parse_experiment
from fopid.runtime.sim.spec import Specification, check

GOOD = {"overshoot_pct": 1.0, "settling_time_s": 0.5, "steady_state_error_rad": 1e-4, "peak_command_v": 5.0,
        "peak_rate_v_per_s": 100.0}


@pytest.mark.parametrize("figure, value, holds", [
    ("overshoot_pct", 1.99, True), ("overshoot_pct", 2.0, False), ("overshoot_pct", 2.5, False),
    ("settling_time_s", 0.99, True), ("settling_time_s", 1.0, False), ("settling_time_s", 1.2, False),
    ("steady_state_error_rad", 1e-3, True), ("steady_state_error_rad", 1.1e-3, False),
    ("settling_time_s", None, False),
])
def test_paper_000s_limits_decide_figures_either_side_of_them(figure, value, holds):
    res = check(Specification(), {**GOOD, figure: value})
    assert res[figure]["holds"] is holds and res["meets_specification"] is holds
    assert res[figure]["limit"] == {"overshoot_pct": 2.0, "settling_time_s": 1.0, "steady_state_error_rad": 1e-3}[figure]


@pytest.mark.parametrize("key, upper", [("overshoot_pct", 1e4), ("settling_time_s", 1e6),
                                        ("steady_state_error_rad", 1e3), ("peak_voltage_v", 1e4),
                                        ("peak_rate_v_per_s", 1e9)])
def test_a_configs_spec_takes_limits_up_to_the_upper_end_and_not_beyond(key, upper):
    ex = parse_experiment({"experiment": {"duration": 0.1}, "spec": {key: upper}})
    assert getattr(ex.spec, key) == upper
    for bad in (1.5 * upper, 0.0):
        with pytest.raises(ConfigError, match=rf"^spec\.{key}: .* is out of range; allowed: 0 < value <= "):
            parse_experiment({"experiment": {"duration": 0.1}, "spec": {key: bad}})


def test_a_zero_or_negative_limit_is_refused_by_the_dataclass_too():
    for v in (0.0, -1.0):
        with pytest.raises(ValueError, match=r"^spec\.settling_time_s: .* out of range; allowed: > 0 s$"):
            Specification(settling_time_s=v)
    assert Specification(settling_time_s=1e-9).settling_time_s == 1e-9
