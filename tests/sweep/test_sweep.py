"""fopid sweep: the table, its reproducibility, resuming, bad input, and a real Dask cluster
that loses a worker mid-sweep. References: run_python on the row's own config (an independent
runtime of the same experiment), and the drawn values recomputed from the seed."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from fopid.runtime.sim.config import load_experiment
from fopid.runtime.sim.loop import run_python
from fopid.runtime.sim.metrics import run_metrics
from fopid.runtime.sweep.runner import Sweep, SweepError, run_sweep, write_run_config

ROOT = Path(__file__).resolve().parents[2]


def base_config(tmp_path, duration=0.3, name="base.toml", extra=""):
    text = (ROOT / "configs" / "rojas_fopd_feedback.toml").read_text().replace("duration = 3.0", f"duration = {duration}")
    (tmp_path / name).write_text(text + extra)
    return tmp_path / name


def sweep_file(tmp_path, body, base="base.toml", name="s.toml"):
    (tmp_path / name).write_text(f'[sweep]\nbase = "{base}"\n' + body)
    return tmp_path / name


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
def test_grid_sweep_table_rows_are_reproducible_alone(tmp_path):
    base_config(tmp_path)
    sf = sweep_file(tmp_path, GRID)
    summary = run_sweep(sf, tmp_path / "out", workers=2, progress=False, trajectories=True)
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
    run_sweep(sf, tmp_path / "out", workers=1, progress=False)
    assert parts[1].stat().st_mtime_ns == kept_mtime
    assert pq.read_table(tmp_path / "out" / "results.parquet").to_pylist() == t


@pytest.mark.slow
def test_same_seed_same_table_whatever_the_workers(tmp_path):
    base_config(tmp_path, duration=0.2)
    body = 'method = "lhs"\nsamples = 23\nseed = 7\nchunk = 4\n[[sweep.vary]]\npath = "plant.K_A"\nlow = 7.0\nhigh = 9.0\n' \
           '[[sweep.vary]]\npath = "controller.Kp"\nvalues = [[40.0, 52.0, 70.0], [50.0, 60.0, 80.0]]\n'
    sf = sweep_file(tmp_path, body)
    run_sweep(sf, tmp_path / "a", workers=1, progress=False)
    run_sweep(sf, tmp_path / "b", workers=2, progress=False)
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
        ('[[sweep.vary]]\npath = "controller.Kp[7]"\nvalues = [1.0]\n', r"index 7 is out of range"),
    ]
    for body, message in cases:
        with pytest.raises(SweepError, match=message):
            Sweep(sweep_file(tmp_path, body))


@pytest.mark.slow
def test_a_diverging_or_invalid_run_is_a_row_and_another_sweep_is_refused(tmp_path):
    base_config(tmp_path, duration=0.3)
    body = 'method = "random"\nsamples = 6\nseed = 3\n[[sweep.vary]]\npath = "plant.m3"\nnormal = [0.05, 0.2]\n' \
           '[[sweep.vary]]\npath = "io.joint_limits_rad"\nvalues = [[[-0.3, 0.3], [-3.0, 3.0], [-3.0, 3.0]]]\n'
    sf = sweep_file(tmp_path, body)
    summary = run_sweep(sf, tmp_path / "o", workers=1, progress=False)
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


@pytest.mark.slow
def test_a_real_dask_cluster_that_loses_a_worker_completes_the_table(tmp_path):
    base_config(tmp_path, duration=1.0)
    n = 600  # 60 chunks: the worker dies after 2 of them, with most of the table still to compute
    body = f'method = "random"\nsamples = {n}\nseed = 11\nchunk = 10\n[[sweep.vary]]\npath = "plant.m3"\nlow = 0.2\nhigh = 0.4\n'
    sf = sweep_file(tmp_path, body)
    bindir = Path(sys.executable).parent
    sched_file = tmp_path / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    procs = [subprocess.Popen([str(bindir / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(sched_file)], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(200):
            if sched_file.exists() and sched_file.stat().st_size > 0:
                break
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        workers = [subprocess.Popen([str(bindir / "dask"), "worker", address, "--nthreads", "1", "--nworkers", "1",
                                     "--no-dashboard", "--host", "127.0.0.1"], env=env, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL, start_new_session=True) for _ in range(2)]
        procs += workers
        sweep = subprocess.Popen([sys.executable, "-m", "fopid.runtime.cli", "sweep", str(sf), "--out",
                                  str(tmp_path / "o"), "--scheduler", address], env=env, stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True)
        parts = tmp_path / "o" / "parts"
        deadline = time.time() + 300
        while time.time() < deadline and len(list(parts.glob("chunk-*.parquet"))) < 2:
            time.sleep(0.02)
        os.killpg(workers[0].pid, signal.SIGKILL)  # a worker dies mid-sweep
        assert len(list(parts.glob("chunk-*.parquet"))) < n // 10 and sweep.poll() is None
        out, err = sweep.communicate(timeout=600)
        assert sweep.returncode == 0, err
        rows = pq.read_table(tmp_path / "o" / "results.parquet").to_pylist()
        assert [r["run"] for r in rows] == list(range(n))  # none lost, none twice
        ref = np.random.default_rng(11).random((n, 1))[:, 0] * 0.2 + 0.2
        np.testing.assert_allclose([r["plant.m3"] for r in rows], ref, rtol=0, atol=0)
    finally:
        for p in procs:
            try:
                os.killpg(p.pid, signal.SIGKILL) if p.pid else None
            except (ProcessLookupError, PermissionError):
                p.kill()
        for p in procs:
            p.wait(timeout=30)


@pytest.mark.slow
@pytest.mark.parametrize("workers", [2, 5])  # threads of this process; two worker processes of 3 threads
def test_ctrl_c_keeps_the_finished_chunks_and_the_same_command_resumes(tmp_path, workers):
    base_config(tmp_path, duration=0.5)
    n = 400
    sf = sweep_file(tmp_path, f'method = "random"\nsamples = {n}\nseed = 5\nchunk = 10\n[[sweep.vary]]\n'
                              'path = "plant.m3"\nlow = 0.2\nhigh = 0.4\n')
    cmd = [sys.executable, "-m", "fopid.runtime.cli", "sweep", str(sf), "--out", str(tmp_path / "o"), "--workers",
           str(workers)]
    # a job started in the background by a non-interactive shell (as CI may be) inherits SIGINT ignored;
    # a terminal's Ctrl-C assumes the default disposition, so give the child that
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    parts = tmp_path / "o" / "parts"
    deadline = time.time() + 300
    while time.time() < deadline and len(list(parts.glob("chunk-*.parquet"))) < 3:
        time.sleep(0.02)
    os.killpg(p.pid, signal.SIGINT)  # Ctrl-C reaches the whole process group, as at a terminal
    out, err = p.communicate(timeout=120)
    kept = sorted(parts.glob("chunk-*.parquet"))
    assert p.returncode == 130 and "run the same command again to resume" in err, err
    # only this process answers Ctrl-C: no worker tracebacks or cancellation warnings before the message
    assert "Traceback" not in err and "KeyboardInterrupt" not in err and "CancelledError" not in err, err
    assert 3 <= len(kept) < n // 10 and not (tmp_path / "o" / "results.parquet").exists()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    rows = pq.read_table(tmp_path / "o" / "results.parquet").to_pylist()
    assert [x["run"] for x in rows] == list(range(n))
