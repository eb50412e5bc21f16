"""A reference that ends where it starts has no step (|r_final - q0| <= 1e-9 rad): overshoot, rise and
settling time have no value, and the step clauses are not applicable (neither met nor failed), while the
tracking and steady-state clauses still apply.

References: the csv written here (0.3 sin(pi t), whose last sample numpy puts a rounding error away from
0, and the same with an exact 0), the tracking figures and the steady-state error recomputed with numpy
from trajectory.csv, the verdicts from those figures and the file's limits."""
from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from fopid.runtime.cli import main
from fopid.runtime.sim.config import load_experiment
from fopid.runtime.sim.loop import run_python
from fopid.runtime.sim.metrics import run_metrics
from fopid.runtime.sim.spec import Specification, check, has_step, meets_each

ROOT = Path(__file__).resolve().parents[2]
STEP_KEYS = ("overshoot_pct", "rise_time_s", "settling_time_s")
#: The [spec] of the csv runs: the paper's step clauses, a tracking clause and a loose steady-state error.
SPEC = {"overshoot_pct": 2.0, "settling_time_s": 1.0, "steady_state_error_rad": 0.5, "tracking_max_rad": 0.5}


def _csv_config(tmp_path: Path, exact_zero: bool) -> Path:
    t = np.linspace(0.0, 2.0, 201)
    r = 0.3 * np.sin(np.pi * t)
    if exact_zero:
        r[-1] = 0.0
    else:
        assert r[-1] != 0.0 and abs(r[-1]) < 1e-15  # the case of the report: a rounding error, not a step
    np.savetxt(tmp_path / "r.csv", np.column_stack([t, r]), delimiter=",", header="t,r1", comments="")
    data = tomllib.loads((ROOT / "configs" / "lino_servo_piv.toml").read_text())
    data["experiment"]["duration"] = 2.5
    data["reference"] = {"kind": "csv", "file": "r.csv", "q0": 0.0}
    data["spec"] = dict(SPEC)
    path = tmp_path / "c.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def _judged_here(jm: dict, traj) -> None:
    """The figures and verdicts of a no-step joint recomputed from trajectory.csv and SPEC."""
    for k in STEP_KEYS:
        assert jm[k] is None
    e = traj["r1"] - traj["q1"]
    assert jm["tracking_rms_rad"] == pytest.approx(math.sqrt(np.mean(e ** 2)), rel=1e-12)
    assert jm["tracking_max_rad"] == pytest.approx(np.abs(e).max(), rel=1e-12)
    tail = max(1, int(0.05 * traj.size))
    ess = np.mean(traj["r1"][-1] - traj["q1"][-tail:])
    assert jm["steady_state_error_rad"] == pytest.approx(ess, rel=1e-9, abs=1e-15)
    sp = jm["specification"]
    for k in ("overshoot_pct", "settling_time_s"):  # not applicable: neither met nor failed
        assert sp[k]["applicable"] is False and sp[k]["holds"] is None
    assert sp["tracking_max_rad"]["holds"] == bool(np.abs(e).max() <= SPEC["tracking_max_rad"])
    assert sp["steady_state_error_rad"]["holds"] == bool(abs(ess) <= SPEC["steady_state_error_rad"])
    assert sp["meets_specification"] == (sp["tracking_max_rad"]["holds"] and sp["steady_state_error_rad"]["holds"])
    assert sp["meets_specification"]  # this slow PI^0.5 trails by < 0.5 rad: no clause fails for lack of a figure


def test_a_csv_back_at_its_start_by_a_rounding_error_has_no_step(tmp_path, capsys):
    cfg = _csv_config(tmp_path, exact_zero=False)
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "o")]) == 0
    printed = capsys.readouterr().out
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    traj = np.genfromtxt(tmp_path / "o" / "trajectory.csv", delimiter=",", names=True)
    assert traj["r1"][-1] != 0.0 and abs(traj["r1"][-1]) < 1e-15
    _judged_here(m["joints"][0], traj)
    # the console: no absurd figure, no failed clause for a figure that does not exist
    assert "overshoot n/a, rise n/a, settling n/a" in printed and "spec met" in printed
    assert "not applicable: overshoot_pct, settling_time_s (no step" in printed and "NOT met" not in printed


def test_a_csv_back_at_exactly_its_start_has_no_step(tmp_path):
    ex = load_experiment(_csv_config(tmp_path, exact_zero=True))
    run = run_python(ex)
    jm = run_metrics(run)["joints"][0]
    traj = np.zeros(run.t.size, dtype=[("r1", float), ("q1", float)])
    traj["r1"], traj["q1"] = run.r[:, 0], run.q[:, 0]
    assert traj["r1"][-1] == 0.0
    _judged_here(jm, traj)


def test_the_step_tolerance_and_the_batch_verdict_agree_with_check():
    # 1e-9 rad is no step, 1e-8 rad is one (both far below a count, far above a rounding error)
    assert not has_step(1e-9, 0.0) and has_step(1e-8, 0.0) and has_step(-0.5, 0.0) and not has_step(0.3, 0.3)
    spec = Specification(tracking_max_rad=0.1)
    # two joints with no overshoot or settling figure; one of them steps: only the other is excused
    fig = {"overshoot_pct": None, "settling_time_s": None, "steady_state_error_rad": 1e-4, "tracking_max_rad": 0.05}
    assert check(spec, fig, step=False)["meets_specification"] is True
    assert check(spec, fig, step=True)["meets_specification"] is False
    assert check(spec, {**fig, "tracking_max_rad": 0.2}, step=False)["meets_specification"] is False  # tracking applies
    arrays = {k: np.array([[np.nan if v is None else v] * 2]) for k, v in fig.items()}
    got = meets_each(spec, arrays, np.array([[False, True]]))
    assert got.tolist() == [[True, False]]


def test_a_joint_held_at_its_pose_in_a_step_config_has_its_step_clauses_not_applicable():
    """rojas_fopd_feedback with joint 2 at r = q0: its step clauses are not applicable (search.py already
    skips such a joint when it tunes); the others are judged as before."""
    data = tomllib.loads((ROOT / "configs" / "rojas_fopd_feedback.toml").read_text())
    data["experiment"]["duration"] = 0.3
    data["reference"] = {"q0": [0.0, 0.1, 0.0], "r": [0.5, 0.1, 0.3]}
    from fopid.runtime.sim.config import parse_experiment

    m = run_metrics(run_python(parse_experiment(data, "held", ROOT / "configs")))
    held, moved = m["joints"][1], m["joints"][0]
    assert held["overshoot_pct"] is None and held["specification"]["overshoot_pct"]["applicable"] is False
    assert "applicable" not in moved["specification"]["overshoot_pct"]
    assert moved["specification"]["overshoot_pct"]["holds"] == (moved["overshoot_pct"] < 2.0)
    ess = held["specification"]["steady_state_error_rad"]
    assert ess["holds"] == (abs(held["steady_state_error_rad"]) <= 1e-3)
    assert held["specification"]["meets_specification"] == ess["holds"]


def test_a_step_that_never_settles_says_so_on_the_console(tmp_path, capsys):
    """The second trial found "settling n/a" printed for a step that does not settle within the run,
    where report.md says "not within the run": the console says the same (n/a stays for no step)."""
    from fopid.runtime.cli import main
    from fopid.runtime.sim.shipped import shipped_config
    from fopid.runtime.sim.tomlfile import load_toml
    from fopid.runtime.sim.config_writer import write_config

    data = load_toml(shipped_config("rojas_fopd"), "config")
    data["experiment"]["duration"] = 0.05  # 50 ms: no joint settles within 2 % of a 0.5 rad step
    data["experiment"]["model"] = "rojas3dof"  # the shipped model, by name
    cfg = tmp_path / "short.toml"
    write_config(cfg, data, "a run too short to settle")
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "o")]) in (0, 3)
    printed = capsys.readouterr().out
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert all(j["settling_time_s"] is None for j in m["joints"])
    assert printed.count("settling not within the run") == 3 and "settling n/a" not in printed
