"""A sweep that varies only [plant] values patches the base experiment instead of validating the
whole config for every run: the result must be the experiment the full validation gives, and a
value out of range must be refused with the full validation's own message."""
from __future__ import annotations

from pathlib import Path

import pytest

from fopid.runtime.sim.config import ConfigError, parse_experiment
from fopid.runtime.sweep.runner import Sweep

ROOT = Path(__file__).resolve().parents[2]


def _sweep(tmp_path, vary: str, samples: int = 6) -> Sweep:
    f = tmp_path / "s.toml"
    f.write_text(f'[sweep]\nbase = "{ROOT / "configs" / "rojas_fopd.toml"}"\nmethod = "random"\n'
                 f"samples = {samples}\nseed = 3\n{vary}")
    return Sweep(f)


def test_plant_only_sweep_patches_exactly_what_validation_gives(tmp_path):
    sw = _sweep(tmp_path, '[[sweep.vary]]\npath = "plant.m3"\nlow = 0.2\nhigh = 0.5\n'
                          '[[sweep.vary]]\npath = "plant.K_A"\nlow = 7.5\nhigh = 9.5\n')
    assert sw._plant_bounds is not None
    for run in range(sw.n_runs):
        fast = sw.experiment(run)
        full = parse_experiment(sw.config(run), f"run{run}", sw.base_path.parent)
        assert fast == full
        assert fast.params["m3"] == sw.columns[0][run] and fast.params["K_A"] == sw.columns[1][run]


def test_a_draw_out_of_range_gets_the_schemas_message(tmp_path):
    # a normal centred at 0.001 kg with sigma 1 kg: most draws are negative masses
    sw = _sweep(tmp_path, '[[sweep.vary]]\npath = "plant.m3"\nnormal = [0.001, 1.0]\n', samples=20)
    bad = [run for run in range(sw.n_runs) if sw.columns[0][run] <= 0]
    assert bad
    for run in bad:
        with pytest.raises(ConfigError) as fast:
            sw.experiment(run)
        with pytest.raises(ConfigError) as full:
            parse_experiment(sw.config(run), f"run{run}", sw.base_path.parent)
        assert str(fast.value) == str(full.value)


def test_a_sweep_of_other_keys_validates_every_run(tmp_path):
    sw = _sweep(tmp_path, '[[sweep.vary]]\npath = "io.noise_std_rad"\nlow = 0.0\nhigh = 1e-4\n')
    assert sw._plant_bounds is None
    assert sw.experiment(2).io.noise_std_rad == sw.columns[0][2]


def test_controller_and_plant_sweeps_validate_the_controller_as_the_whole_config_does(tmp_path):
    # gains of one joint and of all, the FO order (paper mode builds the operator too) and the payload;
    # a normal on alpha whose tail leaves (0, 1) and a Kp whose tail is negative: refused draws
    sw = _sweep(tmp_path, '[[sweep.vary]]\npath = "controller.Kp[1]"\nnormal = [52.0, 40.0]\n'
                          '[[sweep.vary]]\npath = "controller.Td"\nlow = 0.01\nhigh = 0.2\n'
                          '[[sweep.vary]]\npath = "controller.alpha[0]"\nnormal = [0.8, 0.3]\n'
                          '[[sweep.vary]]\npath = "plant.m3"\nlow = 0.2\nhigh = 0.5\n', samples=40)
    assert sw._plant_bounds is not None
    refused = 0
    for run in range(sw.n_runs):
        try:
            fast = sw.experiment(run)
        except ConfigError as exc:
            fast = f"ConfigError: {exc}"
            refused += 1
        try:
            full = parse_experiment(sw.config(run), f"run{run}", sw.base_path.parent)
        except ConfigError as exc:
            full = f"ConfigError: {exc}"
        assert fast == full, run
    assert 0 < refused < sw.n_runs


@pytest.mark.parametrize("base,vary,note", [
    ("rojas_fopd", "controller.operator.order", "paper mode uses paper 000's closed forms"),  # paper law
    ("rojas_fopd", "controller.Ti", "family PDa has no Ti"),
    ("rojas_fopd_feedback", "controller.operator.order", None),   # the feedback law runs the operator
    ("rojas_fopd", "controller.alpha[1]", None),
])
def test_a_varied_key_the_base_law_does_not_read_is_noted(tmp_path, base, vary, note):
    f = tmp_path / "s.toml"
    values = "[3, 5]" if vary.endswith("order") else ("[0.5, 2.0]" if vary.endswith("Ti") else "[0.4, 0.6]")
    f.write_text(f'[sweep]\nbase = "{ROOT / "configs" / f"{base}.toml"}"\nmethod = "grid"\n'
                 f'[[sweep.vary]]\npath = "{vary}"\nvalues = {values}\n')
    from fopid.runtime.sim.batch import run_batch

    sw = Sweep(f)
    res = run_batch([sw.experiment(0), sw.experiment(1)])
    same = res.run_metrics(0)["joints"] == res.run_metrics(1)["joints"]
    if note is None:
        assert sw.without_effect == [] and not same  # noted exactly when the runs cannot differ
    else:
        assert len(sw.without_effect) == 1 and sw.without_effect[0].startswith(f"{vary}: has no effect")
        assert note in sw.without_effect[0] and same
