"""fopid tune spec on a user's two-joint plant (issue 16, items 9 and 12): the config's own step
(different per joint) is always a design case, steps are set per joint, "meets the specification"
is what `fopid simulate tuned.toml` measures, and tuned.toml names its model relative to itself."""
from __future__ import annotations

import json
import shutil
import tomllib
from pathlib import Path

import pytest

from fopid.runtime.cli import main
from fopid.runtime.cli.tune import parse_steps
from fopid.runtime.design.search import DEFAULT_STEPS, DesignError, design_cases, make_problem
from fopid.runtime.sim.config import parse_experiment

ROOT = Path(__file__).resolve().parents[2]


def planar2(r=(0.5, -0.4)):
    return {"experiment": {"model": "planar2", "duration": 1.5},
            "reference": {"q0": [0.0, 0.0], "r": list(r)},
            "controller": {"family": "PD", "mode": "feedback", "Kp": [60.0, 30.0], "Td": [0.05, 0.05]}}


def test_the_configs_own_step_is_always_a_design_case():
    ex = parse_experiment(planar2())
    assert design_cases(None, ex) == tuple((s, s) for s in DEFAULT_STEPS) + ((0.5, -0.4),)
    assert design_cases([0.1, -0.1], ex) == ((0.1, 0.1), (-0.1, -0.1), (0.5, -0.4))
    # already among the steps: not twice
    assert design_cases([[0.5, 0.1], [-0.4, 0.1]], ex) == ((0.5, -0.4), (0.1, 0.1))


def test_steps_per_joint_from_the_command_line():
    assert parse_steps("0.1,-0.1,0.5") == [0.1, -0.1, 0.5]
    assert parse_steps("0.1,-0.1;0.05,-0.05") == [[0.1, -0.1], [0.05, -0.05]]
    ex = parse_experiment(planar2())
    assert design_cases(parse_steps("0.1,-0.1;0.05,-0.05"), ex) == ((0.1, 0.05), (-0.1, -0.05), (0.5, -0.4))
    with pytest.raises(DesignError, match=r"--steps: the joints' lists have \[2, 1\] steps"):
        design_cases(parse_steps("0.1,-0.1;0.05"), ex)
    with pytest.raises(DesignError, match=r"--steps: 3 lists of steps; allowed: one \(every joint\) or 2"):
        design_cases(parse_steps("0.1;0.1;0.1"), ex)
    with pytest.raises(DesignError, match=r"--steps: the step \(\+0\.1, \+3\.5\) rad from the start pose: reference\.r\[1\]"):
        make_problem(planar2(), ROOT / "configs", steps=[[0.1], [3.5]])


@pytest.mark.slow
def test_meets_means_what_simulate_measures_and_the_model_path_is_relative(tmp_path, monkeypatch, capsys):
    (tmp_path / "models").mkdir()
    shutil.copy(ROOT / "models" / "planar2.toml", tmp_path / "models" / "my_arm.toml")
    (tmp_path / "cfg").mkdir()
    import tomli_w

    data = planar2()
    data["experiment"]["model"] = "../models/my_arm.toml"
    (tmp_path / "cfg" / "c.toml").write_text(tomli_w.dumps(data))
    out = tmp_path / "out"
    code = main(["tune", "spec", str(tmp_path / "cfg" / "c.toml"), "--out", str(out), "--family", "PD",
                 "--steps", "0.2;0.1", "--budget", "12", "--workers", "1", "--quiet", "--spec-overshoot", "5",
                 "--spec-settling", "1.2", "--spec-ess", "0.01"])
    printed = capsys.readouterr()
    result = json.loads((out / "tuning.json").read_text())
    assert [0.5, -0.4] in result["steps"] and [0.2, 0.1] in result["steps"]
    tuned = tomllib.loads((out / "tuned.toml").read_text())
    assert tuned["experiment"]["model"] == "../models/my_arm.toml"  # relative to tuned.toml
    # what the user runs next, from another folder
    monkeypatch.chdir(tmp_path / "models")
    assert main(["simulate", str(out / "tuned.toml"), "--out", str(tmp_path / "sim")]) in (0, 3)
    m = json.loads((tmp_path / "sim" / "metrics.json").read_text())
    simulate_meets = m["stopped"] is None and all(j["specification"]["meets_specification"] for j in m["joints"])
    assert result["simulate_tuned_toml_meets"] == simulate_meets
    if result["meets_specification"]:
        assert code == 0 and simulate_meets and "meets it (run on the written file)" in printed.out
    else:
        assert code == 3 and "no feasible gains found" in printed.err
