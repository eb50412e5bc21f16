"""A prismatic joint is in m everywhere (issue 16, item 10): the console, metrics, errors, stop
messages, the design steps of fopid tune spec. The model: a linear axis on a 5 mm lead screw
(tests/sim/data/linear_axis.toml), derived on first use."""
from __future__ import annotations

from pathlib import Path

import pytest

from fopid.runtime.cli import main
from fopid.runtime.design.search import PRISMATIC_STEPS, design_cases
from fopid.runtime.sim.config import ConfigError, parse_experiment
from fopid.runtime.sim.kernel import run_kernel
from fopid.runtime.sim.loop import run_python
from fopid.runtime.sim.units import position_units

AXIS = Path(__file__).parent / "data" / "linear_axis.toml"


def axis_config(**io):
    return {"experiment": {"model": str(AXIS), "duration": 0.6}, "reference": {"r": 0.05},
            "controller": {"family": "PD", "mode": "feedback", "Kp": 300.0, "Td": 0.02},
            "io": {"joint_limits_rad": [[-0.2, 0.2]], **io}}


def test_console_metrics_and_errors_say_m(tmp_path, capsys):
    ex = parse_experiment(axis_config())
    assert ex.model.joint_kinds == ("prismatic",) and position_units(ex.model) == ["m"]
    import tomli_w

    cfg = tmp_path / "axis.toml"
    cfg.write_text(tomli_w.dumps(axis_config()))
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "o")]) in (0, 3)
    out = capsys.readouterr().out
    assert " m, peak command" in out and " rad" not in out.split("joint 1:")[1].split("\n")[0]
    with pytest.raises(ConfigError, match=r"^reference\.r: 5\.0 is out of range; allowed: .* m$"):
        parse_experiment({**axis_config(), "reference": {"r": 5.0}})  # a scalar: named as written
    with pytest.raises(ConfigError, match=r"^reference\.r\[0\]: 5\.0 is out of range; allowed: .* m$"):
        parse_experiment({**axis_config(), "reference": {"r": [5.0]}})
    with pytest.raises(ConfigError, match=r"^controller\.Kp: .* V/m$"):
        parse_experiment({**axis_config(), "controller": {"Kp": -1.0}})


def test_a_joint_limit_stop_says_m_in_both_runtimes():
    ex = parse_experiment({**axis_config(joint_limits_rad=[[-0.01, 0.01]])})
    a, b = run_python(ex), run_kernel(ex)
    assert a.stopped == b.stopped
    assert a.stopped.startswith("joint 1 beyond its limit [-0.01, 0.01] m at t = ") and a.stopped.endswith(" m)")


def test_default_design_steps_fit_a_prismatic_joint():
    ex = parse_experiment(axis_config())
    cases = design_cases(None, ex)
    assert [c[0] for c in cases[:6]] == list(PRISMATIC_STEPS)  # cm, not the revolute +-1 (m)
    short = parse_experiment(axis_config(joint_limits_rad=[[-0.1, 0.1]]))
    assert max(abs(c[0]) for c in design_cases(None, short)) == pytest.approx(0.05)  # a quarter of 0.2 m


def test_an_exported_controller_of_a_prismatic_joint_says_m(tmp_path):
    import tomli_w

    from fopid.runtime.export.controller import describe, render_sources
    from fopid.runtime.sim.config import load_experiment

    cfg = tmp_path / "axis.toml"
    cfg.write_text(tomli_w.dumps(axis_config()))
    d = describe(load_experiment(cfg), "double", "ax_", False, cfg)
    header = render_sources(d)["ax_controller.h"]
    assert "r and y [m]" in header and "/* V/m */" in header and "[rad]" not in header
