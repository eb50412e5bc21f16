"""fopid sweep when things go wrong mid-sweep: a real Dask cluster that loses a worker completes
the table, and Ctrl-C keeps the finished chunks for the same command to resume. References: the
drawn values recomputed from the seed, and every run present exactly once."""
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

sys.path.insert(0, str(Path(__file__).parent))
from sweep_files import base_config, sweep_file  # noqa: E402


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
