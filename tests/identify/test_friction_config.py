"""The [friction] table of an identification's config.toml (runtime/identify/friction_table.py): identify
servo --friction writes the identified coulomb_v (and static_v) and the config runs with the plant's friction
from any folder; identify model writes the identified joints' values and keeps every other joint's (the
model file's defaults), raising a static_v that the identified coulomb_v would put below the kinetic one.

The logs are the tests' own: the servo from friction_rig.py (Heun on a 20x finer grid, its own stick logic);
the arm from planar2's inverse dynamics plus the test's Coulomb friction on joint 1 only."""
from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

from fopid.runtime.cli import main
from fopid.runtime.identify.data import write_csv
from fopid.runtime.sim.config import load_experiment

from friction_rig import friction_servo, multilevel, ramps

ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]
H = 1e-3


def test_identify_servo_friction_config_carries_the_values_and_runs_elsewhere(tmp_path, monkeypatch):
    rng = np.random.default_rng(3)
    u = np.r_[multilevel(1500, rng), ramps(2000, rng)]
    y = friction_servo(u, H, 0.9779, 0.0798, 0.3, 0.45, delay_samples=0, noise=2e-4)
    write_csv(tmp_path / "log.csv", np.arange(u.size) * H, u, y)
    out = tmp_path / "out"
    assert main(["identify", "servo", str(tmp_path / "log.csv"), "--friction", "--stiction",
                 "--out", str(out)]) == 0
    p = json.loads((out / "identified.json").read_text())["parameters"]
    fr = tomllib.loads((out / "config.toml").read_text())["friction"]
    assert fr == {"coulomb_v": [p["coulomb_v"]], "static_v": [p["static_v"]]}
    assert abs(p["coulomb_v"] - 0.3) < 0.01 and abs(p["static_v"] - 0.45) < 0.03  # the rig's, roughly
    other = tmp_path / "elsewhere"
    other.mkdir()
    monkeypatch.chdir(other)
    ex = load_experiment(out / "config.toml")
    assert ex.friction.coulomb_v == (p["coulomb_v"],) and ex.friction.static_v == (p["static_v"],)
    assert main(["simulate", str(out / "config.toml"), "--out", str(tmp_path / "sim")]) == 0
    metrics = json.loads((tmp_path / "sim" / "metrics.json").read_text())
    assert "hunting" in json.dumps(metrics)  # the friction figures of a run with friction


def _arm_log(m, n=5000):
    """planar2 on sums of sines, u = the model's inverse dynamics at each ZOH period's centre plus
    0.25 V sign(qd_1) on joint 1 only, 5 mV noise; 4096-count motor encoders (gear 65.5)."""
    t = np.arange(n) * H
    rng = np.random.default_rng(1)
    spec = (([0.3, 0.7, 1.1], [0.5, 0.2, 0.1]), ([0.4, 0.9, 1.3], [0.6, 0.2, 0.1]))
    ph = [rng.uniform(0, 2 * np.pi, 3) for _ in spec]

    def sines(tt, f, a, p):
        w = 2 * np.pi * np.asarray(f)[:, None]
        arg = w * tt[None, :] + np.asarray(p)[:, None]
        a = np.asarray(a)[:, None]
        return (a * np.sin(arg)).sum(0), (a * w * np.cos(arg)).sum(0), -(a * w * w * np.sin(arg)).sum(0)

    q = np.column_stack([sines(t, f, a, p)[0] for (f, a), p in zip(spec, ph)])
    qc, qdc, qddc = (np.column_stack(x) for x in zip(*[sines(t + H / 2, f, a, p) for (f, a), p in zip(spec, ph)]))
    par = m.parameters()
    u = np.array([m.inverse_dynamics(qc[i], qdc[i], qddc[i], par) for i in range(n)])
    u[:, 0] += 0.25 * np.sign(qdc[:, 0])
    u += 0.005 * rng.standard_normal(u.shape)
    step = 2 * np.pi / (4096 * 65.5)
    return t, u, np.floor(q / step) * step


def test_identify_model_keeps_the_model_files_friction_of_joints_not_identified(tmp_path, monkeypatch):
    from fopid.runtime import load_model

    src = (ROOT / "models" / "planar2.toml").read_text().replace('name = "planar2"', 'name = "planar2_fd"', 1)
    model_file = tmp_path / "planar2_fd.toml"
    # joint 2's friction is the model file's; joint 1's static_v (0.1) is below what the log will show
    model_file.write_text(src + "\n[friction]\ncoulomb_v = [0.05, 0.15]\nstatic_v = [0.1, 0.2]\n"
                                "viscous_v_s_per_rad = [0.0, 0.01]\n")
    m = load_model(model_file)
    t, u, y = _arm_log(m)
    write_csv(tmp_path / "arm.csv", t, u, y)
    out = tmp_path / "o"
    assert main(["identify", "model", str(model_file), str(tmp_path / "arm.csv"), "--params", "coulomb_v1",
                 "--out", str(out)]) == 0
    res = json.loads((out / "identified.json").read_text())
    fc1 = res["parameters"]["coulomb_v1"]
    assert fc1 == pytest.approx(0.25, rel=0.02)
    fr = tomllib.loads((out / "config.toml").read_text())["friction"]
    # coulomb_v: joint 1 identified, joint 2 the model file's; static_v of joint 1 raised to the identified
    # coulomb_v (0.1 < 0.25 would be refused), joint 2's kept; the viscous friction was not touched
    assert fr == {"coulomb_v": [fc1, 0.15], "static_v": [fc1, 0.2]}
    assert any("static_v of joint(s) 1 raised" in n for n in res["notes"])
    monkeypatch.chdir(tmp_path.parent)
    ex = load_experiment(out / "config.toml")
    assert ex.friction.coulomb_v == (fc1, 0.15) and ex.friction.static_v == (fc1, 0.2)
    assert ex.friction.viscous_v_s_per_rad == (0.0, 0.01)
