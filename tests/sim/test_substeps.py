"""The default number of RK4 substeps is chosen from a measurement: on every shipped config the
trajectory with the default differs from one with 64 substeps (a reference 4 orders finer in
error) by far less than one encoder count."""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from fopid.runtime.sim.config import DEFAULT_SUBSTEPS, parse_experiment
from fopid.runtime.sim.kernel import run_kernel

ROOT = Path(__file__).resolve().parents[2]
# A config with stick-slip friction (configs/*_friction.toml) is left out: where a joint sticks and
# breaks away is decided against the encoder's counts, so runs of any two substep counts part by a count
# or so (measured: 1 count even between 32 and 128 substeps); its figures are checked across substeps in
# tests/reproduce/test_friction_verdicts.py.
CONFIGS = [p for p in sorted((ROOT / "configs").glob("*.toml")) if "friction" not in tomllib.loads(p.read_text())]


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.stem)
def test_default_substeps_are_far_below_the_encoder_resolution(path):
    data = tomllib.loads(path.read_text())

    def run(substeps):
        d = {**data, "experiment": {**data["experiment"], "substeps": substeps}}
        return run_kernel(parse_experiment(d, base=path.parent))

    ref, got = run(64), run(DEFAULT_SUBSTEPS)
    ex = ref.experiment
    resolution = float(np.min(2 * math.pi / (ex.model.gear_ratio(ex.model.parameters(**ex.params))
                                             * ex.io.encoder_counts_per_rev)))
    assert ref.q.shape == got.q.shape
    assert np.abs(got.q - ref.q).max() <= 1e-3 * resolution
    one = run(1)   # and one substep is not always enough: the choice is not the smallest possible
    assert np.abs(one.q - ref.q).max() > np.abs(got.q - ref.q).max()
