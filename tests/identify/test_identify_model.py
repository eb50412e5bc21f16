"""Model identification round trips on the simulated realistic rig, for every shipped model.

The rig: the model's generated plant at *true* parameter values that differ from the model's
(``[plant]`` of the excitation), 4096-count encoders on the motor shafts, a 16-bit DAC, the
one-sample delay and encoder noise; the experiment: the optimized excitation of ``fopid excite``
under feed-forward + PD. The identified model must recover the true values (stated tolerances)
and predict a second, different run -- the model's shipped closed-loop step experiment -- better
than the model's own values do.
"""
from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from fopid.runtime import load_model
from fopid.runtime.identify.data import Data
from fopid.runtime.identify.excite import design_excitation, excitation_config, run_excitation
from fopid.runtime.identify.model import IdentificationError, identify_model
from fopid.runtime.identify.report import shipped_config_for
from fopid.runtime.sim.config import load_experiment, parse_experiment
from fopid.runtime.sim.kernel import run_kernel

IO = {"ideal": False, "dac_bits": 16, "dac_range_v": 10.0, "encoder_counts_per_rev": 4096, "delay": True,
      "noise_std_rad": 5e-5, "seed": 5}

# model -> (parameters, true values, relative tolerance, optimizer iterations of the excitation design)
CASES = {
    "rojas3dof": (["m3", "L3", "J_g", "B_g"], {"m3": 0.30, "L3": 0.13, "J_g": 0.050, "B_g": 0.012}, 0.01, 8),
    "planar2": (["m2", "c2", "I2", "J_g"], {"m2": 0.95, "c2": 0.13, "I2": 0.0045, "J_g": 0.0022}, 0.01, 8),
    "lino_servo": (["K_E", "T_E"], {"K_E": 1.05, "T_E": 0.09}, 0.005, 8),
    "arm6": (["K_A", "J_big", "J_small"], {"K_A": 4.3, "J_big": 3.3e-5, "J_small": 5.6e-6}, 0.01, 2),
}


def excitation_log(name, true, iterations, seed=1, f0=0.25, noise_seed=5):
    m = load_model(name)
    d = design_excitation(m, f0=f0, harmonics=4, seed=seed, max_iterations=iterations)
    cfg = excitation_config(name, d, 1, 1e-3, {**IO, "seed": noise_seed}, {"Kp": 10.0, "Td": 0.02}, 10.0, true)
    cfg.pop("excitation")
    run = run_excitation(parse_experiment(cfg), d.fourier)
    assert run.stopped is None
    return m, Data(run.t, run.u, run.y, 1e-3, f"{name} excitation"), d


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.slow
def test_round_trip_recovers_the_rigs_parameters_and_predicts_another_run(name):
    names, true, rtol, iters = CASES[name]
    m, data, _ = excitation_log(name, true, iters)
    res = identify_model(m, data, names)
    got, std = res.parameters(), res.std()
    for k in names:
        err = abs(got[k] - true[k])
        assert err <= rtol * true[k], (k, got[k], true[k])
        assert err <= max(4 * std[k], 1e-3 * true[k]), (k, got[k], true[k], std[k])   # honest error bars
    lf = res.linear
    assert all(x["fit_pct"] > 98 for x in lf.fits["validation"]["voltage"])
    if name == "planar2":
        # I2 and m2 c2^2 act only together (the link's inertia about its joint): 5 monomials, rank 4, and
        # the four parameters are still identifiable (m2, m2 c2 separate them)
        assert lf.rank == 4 and any("I2" in b and "m2*c2^2" in b for b in lf.base)
    else:
        assert lf.rank == len(lf.labels)
    # a second, different run: the model's shipped step experiment (closed loop, batch kernel)
    ex = load_experiment(shipped_config_for(name))
    ideal = replace(ex.io, noise_std_rad=0.0)
    q_true = run_kernel(replace(ex, params=true, io=ideal)).q
    q_ident = run_kernel(replace(ex, params=got, io=ideal)).q
    q_model = run_kernel(replace(ex, params={}, io=ideal)).q
    span = np.abs(q_true - q_true[0]).max()
    e_ident, e_model = np.abs(q_ident - q_true).max() / span, np.abs(q_model - q_true).max() / span
    assert e_ident <= 2e-3 and e_ident < 0.2 * e_model, (e_ident, e_model)


def test_output_error_through_the_batch_kernel_for_the_voltage_scale_and_a_length():
    """rojas_fopd (paper 000's FOPD steps) recorded on a rig whose K_A and L_a differ: L_a is a kinematic
    parameter (outside the regressor's monomials) and needs the closed loop; K_A is refined there too."""
    ex = load_experiment(shipped_config_for("rojas3dof"))
    true = {"K_A": 9.0, "L_a": 0.26}
    run = run_kernel(replace(ex, params=true, io=replace(ex.io, noise_std_rad=1e-5, seed=7)))
    data = Data(run.t, run.ua, run.y, ex.period, "rojas_fopd")
    res = identify_model(ex.model, data, ["K_A", "L_a"], config=ex)
    got = res.parameters()
    for k in true:
        assert abs(got[k] - true[k]) <= 2e-3 * true[k], (k, got[k])
    assert res.output_error is not None and res.output_error.fits["fit"]["position"][1]["fit_pct"] > 99
    with pytest.raises(IdentificationError, match="L_a .kinematic.*give --config"):
        identify_model(ex.model, data, ["L_a"])


def test_requests_that_cannot_be_answered_are_refused():
    m, data, _ = excitation_log("lino_servo", {}, 2)
    with pytest.raises(ValueError, match="'nope' is not a parameter of lino_servo; known: K_E, T_E"):
        identify_model(m, data, ["nope"])
    with pytest.raises(ValueError, match="named twice"):
        identify_model(m, data, ["K_E", "K_E"])
    r = load_model("rojas3dof")
    d3 = Data(data.t, np.repeat(data.u, 3, axis=1), np.repeat(data.y, 3, axis=1), data.period, "x")
    with pytest.raises(IdentificationError, match="r_d does not enter the dynamics"):
        identify_model(r, d3, ["r_d"])
    with pytest.raises(IdentificationError, match="m1 does not enter the dynamics"):
        identify_model(r, d3, ["m1"])          # the base's mass sits on its axis: no column
    with pytest.raises(ValueError, match="--validation"):
        identify_model(m, data, ["K_E"], validation=0.8)
    with pytest.raises(ValueError, match="--cutoff"):
        identify_model(m, data, ["K_E"], cutoff_hz=400.0)


def test_an_experiment_that_does_not_excite_a_parameter_is_refused():
    """A constant-velocity motion of the servo does not excite its inertia T_E/K_E."""
    m = load_model("lino_servo")
    t = np.arange(3000) * 1e-3
    u = np.full(t.size, 2.0)
    y = 1.05 * 2.0 * t                    # qd constant, qdd = 0
    with pytest.raises(IdentificationError, match=r"do not excite K_E\^-1\*T_E"):
        identify_model(m, Data(t, u[:, None], y[:, None], 1e-3, "ramp"), ["K_E", "T_E"])


def test_model_cli_writes_strict_json_a_model_file_and_a_config(tmp_path, capsys):
    from fopid.runtime.cli import main

    exc = tmp_path / "exc"
    assert main(["excite", "lino_servo", "--out", str(exc), "--f0", "0.5", "--harmonics", "3", "--iterations", "3",
                 "--plant", "K_E=1.05,T_E=0.09", "--noise", "5e-5"]) == 0
    out = tmp_path / "id"
    assert main(["identify", "model", "lino_servo", str(exc / "data.csv"), "--params", "K_E,T_E", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "K_E = 1.0" in printed
    r = json.loads((out / "identified.json").read_text(), parse_constant=lambda c: pytest.fail(f"non-JSON {c}"))
    assert set(r["parameters"]) == {"K_E", "T_E"} and set(r["std"]) == {"K_E", "T_E"}
    assert abs(r["parameters"]["K_E"] - 1.05) <= 0.01 * 1.05 and abs(r["parameters"]["T_E"] - 0.09) <= 0.01 * 0.09
    assert r["condition_number"] > 1 and r["least_squares"]["rank"] == 2
    for f in ("report.md", "voltage.png", "model.toml", "config.toml"):
        assert (out / f).is_file(), f
    from fopid.derive.model_reader import load

    vals = {p.name: float(p.value) for p in load(out / "model.toml").parameters}
    assert vals["K_E"] == r["parameters"]["K_E"]
    # the excitation file reruns the same experiment, bit for bit
    assert main(["excite", "--run", str(exc / "excitation.toml"), "--out", str(tmp_path / "rerun")]) == 0
    assert (tmp_path / "rerun" / "data.csv").read_bytes() == (exc / "data.csv").read_bytes()
