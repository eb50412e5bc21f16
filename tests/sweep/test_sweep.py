"""fopid sweep: the table, its reproducibility and bad input (a lost worker and Ctrl-C:
test_sweep_interrupts.py). References: run_python on the row's own config (an independent
runtime of the same experiment), and the drawn values recomputed from the seed."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from fopid.runtime.sim.config import load_experiment
from fopid.runtime.sim.loop import run_python
from fopid.runtime.sim.metrics import run_metrics
from fopid.runtime.sweep.runner import Sweep, SweepError, run_sweep, write_run_config

sys.path.insert(0, str(Path(__file__).parent))
from sweep_files import base_config, sweep_file  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


GRID = """method = "grid"
chunk = 3
[[sweep.vary]]
path = "controller.Kp[1]"
values = [30.0, 52.0, 80.0]
[[sweep.vary]]
path = "plant.m3"
values = [0.2, 0.4]
"""


@pytest.mark.slow
def test_grid_sweep_table_rows_are_reproducible_alone(tmp_path, dask_scheduler):
    base_config(tmp_path)
    sf = sweep_file(tmp_path, GRID)
    summary = run_sweep(sf, tmp_path / "out", scheduler=dask_scheduler, progress=False, trajectories=True)
    t = pq.read_table(tmp_path / "out" / "results.parquet").to_pylist()
    traj = pq.read_table(tmp_path / "out" / "trajectories" / "chunk-000001.parquet").to_pydict()
    assert sorted(set(traj["run"])) == [3, 4, 5] and len(traj["run"]) == 3 * 301
    assert [r["run"] for r in t] == list(range(6)) and summary["runs"] == 6
    assert [(r["controller.Kp[1]"], r["plant.m3"]) for r in t] == [(a, b) for a in (30.0, 52.0, 80.0) for b in (0.2, 0.4)]
    for name in ("summary.json", "sweep.toml", "histograms.png", "pass_rate_controller_Kp_1_.png"):
        assert (tmp_path / "out" / name).is_file()
    # row 3 alone: its config, run by the Python runtime, gives the row's metrics
    cfg = write_run_config(sf, 3, tmp_path / "row3")
    rerun = run_python(load_experiment(cfg))
    m = run_metrics(rerun)
    np.testing.assert_array_equal(np.array(traj["q2"])[np.array(traj["run"]) == 3], rerun.q[:, 1])
    for j, jm in enumerate(m["joints"]):
        for k in ("overshoot_pct", "settling_time_s", "steady_state_error_rad", "iae", "peak_applied_v"):
            assert t[3][f"joint{j + 1}.{k}"] == jm[k]
    assert t[3]["meets_specification"] == all(jm["specification"]["meets_specification"] for jm in m["joints"])
    # resume: remove one finished chunk; the next run computes only that one
    parts = sorted((tmp_path / "out" / "parts").glob("chunk-*.parquet"))
    assert len(parts) == 2
    kept_mtime = parts[1].stat().st_mtime_ns
    parts[0].unlink()
    run_sweep(sf, tmp_path / "out", scheduler=dask_scheduler, progress=False)
    assert parts[1].stat().st_mtime_ns == kept_mtime
    assert pq.read_table(tmp_path / "out" / "results.parquet").to_pylist() == t


@pytest.mark.slow
def test_same_seed_same_table_whatever_the_workers(tmp_path, dask_scheduler):
    base_config(tmp_path, duration=0.2)
    body = 'method = "lhs"\nsamples = 23\nseed = 7\nchunk = 4\n[[sweep.vary]]\npath = "plant.K_A"\nlow = 7.0\nhigh = 9.0\n' \
           '[[sweep.vary]]\npath = "controller.Kp"\nvalues = [[40.0, 52.0, 70.0], [50.0, 60.0, 80.0]]\n'
    sf = sweep_file(tmp_path, body)
    run_sweep(sf, tmp_path / "a", workers=1, progress=False)
    run_sweep(sf, tmp_path / "b", scheduler=dask_scheduler, progress=False)  # two threads
    a = pq.read_table(tmp_path / "a" / "results.parquet").to_pylist()
    b = pq.read_table(tmp_path / "b" / "results.parquet").to_pylist()
    assert a == b and len(a) == 23
    from scipy.stats import qmc

    u = qmc.LatinHypercube(d=2, seed=np.random.default_rng(7)).random(23)
    np.testing.assert_allclose([r["plant.K_A"] for r in a], 7.0 + 2.0 * u[:, 0], rtol=0, atol=0)
    # Latin hypercube: each of the 23 strata of K_A holds exactly one run
    strata = np.floor((np.array([r["plant.K_A"] for r in a]) - 7.0) / 2.0 * 23).astype(int)
    assert sorted(strata) == list(range(23))


def test_bad_sweeps_are_refused_before_anything_runs(tmp_path):
    base_config(tmp_path)
    cases = [
        ('[[sweep.vary]]\npath = "plant.m9"\nvalues = [1.0]\n', r"plant\.m9 = 1\.0\): plant\.m9: unknown key"),
        ('method = "random"\nsamples = 5\n[[sweep.vary]]\npath = "plant.m3"\nlow = -1.0\nhigh = 0.5\n',
         r"plant\.m3 = -1\.0\): plant\.m3: -1\.0 is out of range"),
        ("", r"sweep\.vary: empty"),
        ('[[sweep.vary]]\npath = "controller.Kp"\nvalues = [[1.0, 2.0]]\n', r"controller\.Kp: expected a list of 3"),
        ('method = "random"\n[[sweep.vary]]\npath = "plant.m3"\nlow = 0.2\nhigh = 0.4\n', r"sweep\.samples: required"),
        ('[[sweep.vary]]\npath = "plant.m3"\nlow = 0.2\nhigh = 0.4\n', r"method = 'grid' takes values"),
        ('[[sweep.vary]]\npath = "controller.Kp[7]"\nvalues = [1.0]\n',
         r"sweep\.vary\[0\]\.path: controller\.Kp\[7\]: index 7 is out of range; allowed: 0 \.\. 2 \(0-based"),
        ('seeed = 3\n[[sweep.vary]]\npath = "plant.m3"\nvalues = [0.3]\n',
         r"sweep\.seeed: unknown key; allowed: base, method, samples, seed, chunk, vary$"),
        ('[[sweep.vary]]\npath = "plant.m3"\nvalue = [0.3]\n',
         r"sweep\.vary\[0\]\.value: unknown key; allowed: path, low, high, values, normal$"),
    ]
    for body, message in cases:
        with pytest.raises(SweepError, match=message):
            Sweep(sweep_file(tmp_path, body))


@pytest.mark.slow
def test_a_diverging_or_invalid_run_is_a_row_and_another_sweep_is_refused(tmp_path, dask_scheduler):
    base_config(tmp_path, duration=0.3)
    body = 'method = "random"\nsamples = 6\nseed = 3\n[[sweep.vary]]\npath = "plant.m3"\nnormal = [0.05, 0.2]\n' \
           '[[sweep.vary]]\npath = "io.joint_limits_rad"\nvalues = [[[-0.3, 0.3], [-3.0, 3.0], [-3.0, 3.0]]]\n'
    sf = sweep_file(tmp_path, body)
    summary = run_sweep(sf, tmp_path / "o", scheduler=dask_scheduler, progress=False)
    rows = pq.read_table(tmp_path / "o" / "results.parquet").to_pylist()
    assert len(rows) == 6 and summary["stopped"] == 6
    for r in rows:
        if r["plant.m3"] <= 0:
            assert r["stopped"].startswith("invalid: plant.m3")
        else:
            assert r["stopped"].startswith("joint 1 beyond its limit")
    other = sweep_file(tmp_path, GRID, name="other.toml")
    with pytest.raises(SweepError, match="holds the parts of another sweep"):
        run_sweep(other, tmp_path / "o", workers=1, progress=False)
