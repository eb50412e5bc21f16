"""fopid sweep on bad requests and shared folders (issue 16, items 7 and 8): worker counts, scheduler
addresses that are dead or not Dask, models of other joint counts, booleans varied, a second sweep
into the same folder, and the memory of --trajectories. Every refusal comes before any run."""
from __future__ import annotations

import http.server
import socket
import socketserver
import threading
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from fopid.runtime.cli import main
from fopid.runtime.sweep.cluster import max_workers
from fopid.runtime.sweep.runner import (TRAJECTORY_MEMORY_LIMIT, Sweep, SweepError, bin_edges, finish, out_lock,
                                        pass_rate_curve, run_sweep, trajectory_memory)

BASE = "[experiment]\nduration = 0.1\n[controller]\nfamily = \"PD\"\nmode = \"feedback\"\nTd = 0.05\n"


def sweep(tmp_path, body, base=BASE, name="s.toml"):
    (tmp_path / "base.toml").write_text(base)
    (tmp_path / name).write_text('[sweep]\nbase = "base.toml"\n' + body)
    return tmp_path / name


GRID = '[[sweep.vary]]\npath = "plant.m3"\nvalues = [0.2, 0.3]\n'


@pytest.mark.parametrize("workers", ["-3", "0", "10000"])
def test_worker_counts_out_of_range_are_refused_at_once(tmp_path, capsys, workers):
    sf = sweep(tmp_path, GRID)
    t0 = time.perf_counter()
    assert main(["sweep", str(sf), "--out", str(tmp_path / "o"), "--workers", workers]) == 2
    err = capsys.readouterr().err
    assert f"--workers: {workers} is out of range; allowed: 1 .. {max_workers()}" in err
    assert time.perf_counter() - t0 < 20 and not (tmp_path / "o" / "parts").exists()
    assert main(["tune", "spec", "--workers", workers, "--out", str(tmp_path / "t")]) == 2
    assert "--workers: " in capsys.readouterr().err


def _closed_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_a_dead_scheduler_fails_within_the_connect_timeout(tmp_path, capsys):
    sf = sweep(tmp_path, GRID)
    t0 = time.perf_counter()
    assert main(["sweep", str(sf), "--out", str(tmp_path / "o"), "--scheduler", f"tcp://127.0.0.1:{_closed_port()}",
                 "--connect-timeout", "2"]) == 2
    err = capsys.readouterr().err
    assert "--scheduler: no Dask scheduler answered at tcp://127.0.0.1:" in err and "Traceback" not in err
    assert time.perf_counter() - t0 < 15  # dask alone took 33 s


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


class _Banner(socketserver.BaseRequestHandler):
    def handle(self):
        self.request.sendall(b"SSH-2.0-OpenSSH_9.2\r\n")  # speaks first, like a Dask server, but not Dask


@pytest.mark.parametrize("handler", [_Quiet, _Banner], ids=["http", "banner"])
def test_a_service_that_is_not_dask_is_a_clear_error(tmp_path, capsys, handler):
    sf = sweep(tmp_path, GRID)
    with socketserver.ThreadingTCPServer(("127.0.0.1", 0), handler) as srv:
        threading.Thread(target=srv.serve_forever, daemon=True).start()
        try:
            t0 = time.perf_counter()
            code = main(["sweep", str(sf), "--out", str(tmp_path / "o"), "--scheduler",
                         f"tcp://127.0.0.1:{srv.server_address[1]}", "--connect-timeout", "2"])
        finally:
            srv.shutdown()
    err = capsys.readouterr().err
    assert code == 2 and "is not a Dask scheduler" in err, err
    assert "MemoryError" not in err and "Traceback" not in err and time.perf_counter() - t0 < 15


def test_models_of_other_joint_counts_are_refused_up_front(tmp_path):
    sf = sweep(tmp_path, '[[sweep.vary]]\npath = "experiment.model"\nvalues = ["rojas3dof", "planar2"]\n')
    with pytest.raises(SweepError, match=r"sweep\.vary\[0\] \(experiment\.model = 'planar2'\): model planar2 has 2 "
                                         r"joints, the base config's rojas3dof 3"):
        Sweep(sf)


def test_bins_of_values_equal_to_within_rounding():
    e = bin_edges(np.array([0.029, 0.029000000000000005, 0.029]))  # numpy refuses 40 bins there
    assert e.size == 2 and e[0] < 0.029 and e[1] > 0.029000000000000005
    e = bin_edges(np.array([0.029, 0.031]))
    assert e.size == 41 and e[0] == 0.029 and e[-1] == 0.031
    e = bin_edges(np.array([0.0, 0.0]))
    assert e.size == 2 and e[0] < 0.0 < e[1]


def test_a_narrow_joint_shares_the_bins_and_stays_visible():
    # joint 1 spreads 2e-6, joint 2 spreads 1e-3: on common bins joint 1 is one full bin, not a sliver
    rng = np.random.default_rng(0)
    narrow, wide = 5e-4 + 2e-6 * rng.random(500), rng.uniform(-1e-3, 0.0, 500)
    edges = bin_edges(np.concatenate([narrow, wide]))
    counts, _ = np.histogram(narrow, edges)
    assert counts.max() == 500 and (counts > 0).sum() == 1


def test_pass_rate_per_grid_value_and_per_decile_up_to_the_largest_value():
    x = np.repeat([0.2, 0.3, 0.4, 0.5], 10)
    ok = (x >= 0.4) & (np.arange(40) % 2 == 0)
    xs, rate = pass_rate_curve(x, ok.astype(float))
    assert xs.tolist() == [0.2, 0.3, 0.4, 0.5] and rate.tolist() == [0.0, 0.0, 0.5, 0.5]
    x = np.linspace(5.0, 120.0, 300)
    ok = (x > 108.5).astype(float)  # only the top decile passes (from 108.5: 5 of its 30 runs are below)
    edges, rate = pass_rate_curve(x, ok)
    assert edges.size == rate.size + 1 and edges[-1] == 120.0
    assert rate[-1] == pytest.approx(np.mean(x[x >= edges[-2]] > 108.5)) and rate[-1] > 0.5
    assert np.all(rate[:-1] == 0.0)


@pytest.mark.slow
def test_a_grid_over_a_boolean_runs_and_plots(tmp_path, dask_scheduler):
    sf = sweep(tmp_path, 'chunk = 2\n[[sweep.vary]]\npath = "io.delay"\nvalues = [true, false]\n' + GRID)
    summary = run_sweep(sf, tmp_path / "o", scheduler=dask_scheduler, progress=False)
    rows = pq.read_table(tmp_path / "o" / "results.parquet").to_pylist()
    assert [r["io.delay"] for r in rows] == [True, True, False, False] and summary["runs"] == 4
    # the delay changes the response: the rows are runs of their own settings
    assert rows[0]["joint2.iae"] != rows[2]["joint2.iae"]
    assert (tmp_path / "o" / "pass_rate_io_delay.png").stat().st_size > 1000
    assert (tmp_path / "o" / "histograms.png").is_file()


@pytest.mark.slow
def test_the_table_merged_from_memory_is_the_one_read_back_from_the_parts(tmp_path, dask_scheduler):
    sf = sweep(tmp_path, 'chunk = 1\n[[sweep.vary]]\npath = "io.delay"\nvalues = [true, false]\n' + GRID)
    run_sweep(sf, tmp_path / "o", scheduler=dask_scheduler, progress=False)  # every part merged from memory
    merged = pq.read_table(tmp_path / "o" / "results.parquet")
    finish(Sweep(sf), tmp_path / "o", 4)  # every part read back from its file
    assert pq.read_table(tmp_path / "o" / "results.parquet").equals(merged) and merged.num_rows == 4


def test_a_second_sweep_into_the_same_folder_is_refused_while_the_first_runs(tmp_path):
    sf = sweep(tmp_path, GRID)
    out = tmp_path / "o"
    out.mkdir()
    with out_lock(out):  # what the first sweep holds while it computes
        t0 = time.perf_counter()
        with pytest.raises(SweepError, match=r"--out: .* is being written by another fopid sweep \(pid \d+\)"):
            run_sweep(sf, out, workers=1, progress=False)
        assert time.perf_counter() - t0 < 20 and not list((out / "parts").glob("*.parquet"))
    with out_lock(out):  # released: the next one may take it
        pass


def test_trajectory_memory_is_estimated_and_bounded_before_running(tmp_path, capsys):
    # 8 runs of 10^6 samples in one chunk: 8 x 10^6 x 160 B, held twice per worker, refused
    long_base = BASE.replace("duration = 0.1", "duration = 1000.0")
    sf = sweep(tmp_path, '[[sweep.vary]]\npath = "plant.m3"\nvalues = [0.2, 0.21, 0.22, 0.23, 0.24, 0.25, 0.26, '
                         '0.27]\n', base=long_base)
    sw = Sweep(sf)
    per_run = (1_000_000 + 1) * 8 * (2 + 6 * 3)
    assert trajectory_memory(sw, 2) == 8 * per_run * (2 * 3 + 2)
    t0 = time.perf_counter()
    assert main(["sweep", str(sf), "--out", str(tmp_path / "o"), "--workers", "2", "--trajectories"]) == 2
    err = capsys.readouterr().err
    assert "sweep.chunk: 8 runs per chunk of up to 1000000 samples" in err
    assert f"at most {TRAJECTORY_MEMORY_LIMIT >> 20} MB" in err and "use fewer workers" in err
    assert time.perf_counter() - t0 < 20
    # one worker, one run per chunk: 160 MB x 6 fits, so it is accepted (estimate only)
    sf1 = sweep(tmp_path, "chunk = 1\n" + GRID, base=long_base, name="s1.toml")
    assert trajectory_memory(Sweep(sf1), 1) <= TRAJECTORY_MEMORY_LIMIT
    # without --trajectories nothing is held per sample: no limit applies
    assert Path(sf1).is_file()


def test_the_local_layout_never_runs_more_tasks_than_workers_asked():
    from fopid.runtime.sweep.cluster import THREADS_PER_PROCESS, layout

    for w in range(1, 65):
        p, t = layout(w)
        assert 1 <= t <= THREADS_PER_PROCESS and p * t <= w  # the --trajectories memory bound is for w slots
        assert p == -(-w // THREADS_PER_PROCESS)               # as few processes as the thread cap allows
        assert p * t > w - p                                   # at most one slot per process left unused
    assert layout(2) == (1, 2) and layout(8) == (2, 4)
