"""The excitation design: Swevers' Fourier trajectory, its limits, its condition number, its files."""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

from fopid.runtime import load_model
from fopid.runtime.identify.excite import Fourier, design_excitation, read_excitation
from fopid.runtime.identify.model import load_regressor, select


def _cond(m, names, four, n=400):
    reg = load_regressor(m)
    sel = select(reg, dict(m.DEFAULTS), names)
    t = np.arange(n) / (n * four.f0)
    q, qd, qdd = four.evaluate(t)
    A = (reg.regressor_rows(q, qd, qdd, m.parameters()) @ sel.combine).reshape(-1, len(sel.groups))
    A = A / np.linalg.norm(A, axis=0)
    s = np.linalg.svd(A, compute_uv=False)
    return s[0] / s[-1]


def test_fourier_series_starts_and_ends_at_rest_and_its_derivatives_are_exact():
    rng = np.random.default_rng(0)
    four = Fourier.from_free(0.2, rng.uniform(-1, 1, 2 * 2 * 4), [0.1, -0.3], 2, 5)
    for t in (0.0, 5.0, 10.0):                    # period 1/f0 = 5 s
        q, qd, qdd = four.evaluate(t)
        np.testing.assert_allclose(q[0], [0.1, -0.3], atol=1e-12)
        np.testing.assert_allclose(qd[0], 0.0, atol=1e-12)
        np.testing.assert_allclose(qdd[0], 0.0, atol=1e-12)
    t = np.linspace(0.3, 4.7, 50)
    h = 1e-5
    q, qd, qdd = four.evaluate(t)
    qp, qdp, _ = four.evaluate(t + h)
    qm, qdm, _ = four.evaluate(t - h)
    np.testing.assert_allclose((qp - qm) / (2 * h), qd, rtol=1e-7, atol=1e-8)
    np.testing.assert_allclose((qdp - qdm) / (2 * h), qdd, rtol=1e-6, atol=1e-7)


@pytest.mark.slow
def test_design_meets_its_limits_on_a_fine_grid_and_lowers_the_condition_number():
    m = load_model("rojas3dof")
    names = ["m3", "L3", "J_g", "B_g"]
    d = design_excitation(m, names, f0=0.25, harmonics=4, q_range=0.8, v_max=1.5, u_max=6.0, seed=3,
                          max_iterations=15)
    t = np.linspace(0, 1 / d.fourier.f0, 20001)
    q, qd, qdd = d.fourier.evaluate(t)
    u = np.array([m.inverse_dynamics(q[k], qd[k], qdd[k]) for k in range(0, t.size, 10)])
    assert np.abs(q - d.fourier.q_start).max() <= 0.8 + 1e-12
    assert np.abs(qd).max() <= 1.5 + 1e-12
    assert np.abs(u).max() <= 6.0 + 1e-9
    assert d.condition_number < d.start_condition_number
    # the reported number is the condition number of those columns (independent recomputation)
    assert _cond(m, names, d.fourier) == pytest.approx(d.condition_number, rel=0.05)
    # the same seed gives the same design
    d2 = design_excitation(m, names, f0=0.25, harmonics=4, q_range=0.8, v_max=1.5, u_max=6.0, seed=3,
                           max_iterations=15)
    np.testing.assert_array_equal(d.fourier.a, d2.fourier.a)


def test_structurally_dependent_columns_are_reported_not_optimized():
    m = load_model("rojas3dof")
    d = design_excitation(m, ["J_m", "J_g", "B_g"], f0=0.25, harmonics=3, max_iterations=2)
    # J_m and J_g enter only as n^2 J_m + J_g: one of them is dependent on any trajectory
    assert len(d.columns) == 2 and len(d.dependent) == 1


def test_bad_design_options_name_the_option():
    m = load_model("lino_servo")
    with pytest.raises(ValueError, match="--harmonics"):
        design_excitation(m, harmonics=1)
    with pytest.raises(ValueError, match="--f0"):
        design_excitation(m, f0=100.0)
    with pytest.raises(ValueError, match="--iterations"):
        design_excitation(m, max_iterations=0)
    with pytest.raises(ValueError, match="--v-max"):
        design_excitation(m, v_max=-1.0)
    with pytest.raises(ValueError, match="--range: expected one value, got 2"):
        design_excitation(m, q_range=[1.0, 2.0])
    r = load_model("rojas3dof")
    with pytest.raises(ValueError, match="--u-max: the start pose alone needs"):
        design_excitation(r, q_start=[0.0, 1.5, 1.5], u_max=0.01)
    with pytest.raises(ValueError, match="do not enter the regressor linearly"):
        design_excitation(r, ["L_a"])


def test_excitation_file_is_a_config_plus_a_table(tmp_path, capsys):
    from fopid.runtime.cli import main
    from fopid.runtime.sim.config import ConfigError, parse_experiment

    out = tmp_path / "e"
    assert main(["excite", "planar2", "--out", str(out), "--f0", "0.5", "--harmonics", "3", "--iterations", "2",
                 "--no-run"]) == 0
    doc = tomllib.loads((out / "excitation.toml").read_text())
    assert doc["excitation"]["harmonics"] == 3 and not (out / "data.csv").exists()
    ex = parse_experiment({k: v for k, v in doc.items() if k != "excitation"})
    assert ex.model.MODEL_NAME == "planar2" and ex.joints[0].family == "PD"
    header = (out / "excitation.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ["t", "r1", "r2"] and "u_ff2" in header
    bad = dict(doc)
    bad["excitation"] = {**doc["excitation"], "a": [[1.0, 2.0]]}
    from fopid.runtime.sim.config_writer import toml_text

    (tmp_path / "bad.toml").write_text(toml_text(bad))
    with pytest.raises(ValueError, match="excitation.a, .b, .q_start: expected 2 rows"):
        read_excitation(tmp_path / "bad.toml")
    bad["excitation"] = {**doc["excitation"], "gain": 2.0}
    (tmp_path / "bad1.toml").write_text(toml_text(bad))
    with pytest.raises(ValueError, match="excitation.gain: unknown key"):
        read_excitation(tmp_path / "bad1.toml")
    bad["excitation"] = doc["excitation"]
    bad["io"] = {**doc["io"], "dac_bits": 99}
    (tmp_path / "bad2.toml").write_text(toml_text(bad))
    with pytest.raises(ConfigError, match="io.dac_bits"):
        read_excitation(tmp_path / "bad2.toml")
    assert main(["excite", "--out", str(tmp_path / "x")]) == 2
    assert "MODEL: required" in capsys.readouterr().err
