"""Every JSON output is strict JSON (issue 16, item 6): no bare NaN or Infinity, which Python writes
by default and JSON parsers of other languages refuse; an infinite figure is null."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fopid.runtime.cli import main
from fopid.runtime.sim.outputs import json_text


def _refuse(name):
    raise ValueError(f"not strict JSON: {name}")


def strict_load(text):
    return json.loads(text, parse_constant=_refuse)


def test_a_denormal_reference_writes_strict_metrics(tmp_path):
    cfg = tmp_path / "denormal.toml"
    # joint 1 steps by 1e-320 rad: its overshoot (a ratio to the step) overflows to infinity
    cfg.write_text("[experiment]\nduration = 0.2\n[reference]\nr = [1e-320, 1e-310, 0.5]\n")
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "o")]) == 0
    m = strict_load((tmp_path / "o" / "metrics.json").read_text())
    j1, j3 = m["joints"][0], m["joints"][2]
    assert j1["overshoot_pct"] is None                      # was Infinity
    # 1e-320 rad is no step (|r - q0| <= 1e-9 rad, docs/simulate.md): the step clauses are not applicable
    assert j1["specification"]["overshoot_pct"]["holds"] is None
    assert j1["specification"]["overshoot_pct"]["applicable"] is False
    assert j3["overshoot_pct"] is not None and math.isfinite(j3["overshoot_pct"])
    # the other figures stay numbers: joint 1's IAE against the trajectory's rectangle rule h sum |r - q|
    traj = np.genfromtxt(tmp_path / "o" / "trajectory.csv", delimiter=",", names=True)
    iae = float(np.sum(np.abs(traj["r1"] - traj["q1"])) * (traj["t"][1] - traj["t"][0]))
    assert iae > 1e-6 and j1["iae"] == pytest.approx(iae, rel=1e-9)


def test_json_text_turns_numpy_and_non_finite_values_into_json():
    out = {"a": np.float64("inf"), "b": [np.float32(1.5), -math.inf, math.nan], "c": np.arange(3), "d": np.int64(7)}
    text = json_text(out)
    assert strict_load(text) == {"a": None, "b": [1.5, None, None], "c": [0, 1, 2], "d": 7}
