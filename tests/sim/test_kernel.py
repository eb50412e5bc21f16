"""The batch kernel runs a whole experiment in one C call and agrees with both runtimes."""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from fopid.runtime.sim.c_runtime import run_c
from fopid.runtime.sim.config import load_experiment, parse_experiment
from fopid.runtime.sim.loop import run_python
from fopid.runtime.sim.kernel import run_kernel

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = sorted((ROOT / "configs").glob("*.toml"))


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.stem)
def test_kernel_agrees_with_both_runtimes_on_the_shipped_configs(path):
    ex = load_experiment(path)
    k, p = run_kernel(ex), run_python(ex)
    assert k.q.shape == p.q.shape and k.stopped == p.stopped
    for name in ("t", "q", "qd", "y", "u", "ua"):  # one C loop, the same C calls: the same bits
        np.testing.assert_array_equal(getattr(k, name), getattr(p, name), err_msg=name)
    if path.stem in ("rojas_fopd", "planar2_fopid"):
        c = run_c(ex)
        np.testing.assert_array_equal(k.q, c.q)


def test_kernel_stops_like_the_runtimes():
    data = tomllib.loads((ROOT / "configs" / "rojas_fopd.toml").read_text())
    data["io"]["joint_limits_rad"] = [[-0.2, 0.2], [-3.0, 3.0], [-3.0, 3.0]]
    ex = parse_experiment(data)
    k, p = run_kernel(ex), run_python(ex)
    assert k.stopped == p.stopped and k.stopped.startswith("joint 1 beyond its limit [-0.2, 0.2]")
    assert k.t.size == p.t.size < ex.samples + 1
    np.testing.assert_array_equal(k.q, p.q)


def test_runs_in_threads_equal_serial_runs_and_reuse_buffers_safely():
    """The kernel releases the GIL (a sweep's threads run it side by side): runs of different plants
    in two threads at once give the bits of the same runs one after another, and a KernelRun that
    takes a finished run's buffers gives that run's result again."""
    import threading

    from fopid.runtime.sim.kernel import KernelRun
    from fopid.runtime.sim.metrics import run_metrics

    data = tomllib.loads((ROOT / "configs" / "rojas_fopd.toml").read_text())
    exs = [parse_experiment({**data, "plant": {**data.get("plant", {}), "m3": m3}}) for m3 in (0.2, 0.3, 0.4, 0.5)]
    serial = [run_kernel(ex).q.copy() for ex in exs]
    out = [None] * len(exs)

    def work(i):
        k = None
        for j in range(i, len(exs), 2):
            k = KernelRun(exs[j], buffers=k)
            k.call()
            out[j] = (k.result(copy=True).q, run_metrics(k.result(copy=False)))

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    for j, ex in enumerate(exs):
        np.testing.assert_array_equal(out[j][0], serial[j])
        assert out[j][1] == run_metrics(run_kernel(ex))
    assert not np.array_equal(serial[0], serial[3])  # the plants differ: the comparison can fail


def test_a_kernel_call_lets_other_threads_run():
    """During one long run (30 s of samples) another Python thread keeps counting: the GIL is released."""
    import threading

    from fopid.runtime.sim.kernel import KernelRun

    data = tomllib.loads((ROOT / "configs" / "rojas_fopd.toml").read_text())
    data["experiment"]["duration"] = 30.0
    k = KernelRun(parse_experiment(data))
    count, stop = [0], threading.Event()

    def spin():
        while not stop.is_set():
            count[0] += 1

    th = threading.Thread(target=spin)
    th.start()
    try:
        k.call()
        before = count[0]
        k.call()  # ~50 ms of C: with the GIL held the spinner would not advance at all
        during = count[0] - before
    finally:
        stop.set()
        th.join()
    assert during > 1000, during
