"""The standalone C runtime is a thin program around the batch kernel: one C loop, streamed.

The program (generated/sim/sim_main.c) runs the model's closed_loop_segment chunk by chunk and
writes each chunk as CSV; the runtime renders only its constants (sim_config.h). Across chunk
boundaries, and when a run stops in a later chunk, it gives the Python runtime's bits.
"""
from __future__ import annotations

import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from fopid.generated import _clib
from fopid.runtime.sim.c_runtime import PROGRAM, run_c
from fopid.runtime.sim.config import load_experiment, parse_experiment
from fopid.runtime.sim.kernel import run_kernel
from fopid.runtime.sim.loop import run_python

ROOT = Path(__file__).resolve().parents[2]
CHUNK = int(re.search(r"#define SIM_CHUNK (\d+)", PROGRAM.read_text()).group(1))


def same_bits(a, b) -> None:
    assert a.stopped == b.stopped
    for k in ("t", "r", "q", "qd", "y", "u", "ua"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)


@pytest.mark.parametrize("name", ["rojas_fopid_feedback", "planar2_fopid"])
def test_c_program_gives_the_python_runtimes_bits_across_chunks(name):
    ex = load_experiment(ROOT / "configs" / f"{name}.toml")
    assert ex.samples + 1 > 2 * CHUNK  # several chunks, the last one partial
    c, p = run_c(ex), run_python(ex)
    same_bits(c, p)
    same_bits(run_kernel(ex), p)


def test_a_stop_in_a_later_chunk_keeps_every_row_and_the_same_words():
    data = tomllib.loads((ROOT / "configs" / "rojas_fopd.toml").read_text())
    data["experiment"]["duration"] = 2.0
    data["io"]["joint_limits_rad"] = [[-3.0, 1.0], [-3.0, 3.0], [-3.0, 3.0]]
    data["faults"] = [{"kind": "dac_saturated", "joint": 1, "t_start": 1.2, "value": 10.0}]
    ex = parse_experiment(data)
    c, p = run_c(ex), run_python(ex)
    assert p.stopped and p.stopped.startswith("joint 1 beyond its limit [-3, 1] rad")
    assert CHUNK < p.t.size < ex.samples + 1
    same_bits(c, p)


def test_the_program_has_no_loop_of_its_own_and_the_runtime_renders_data_only():
    prog = PROGRAM.read_text()
    assert "SIM_SEGMENT(" in prog  # the model's batch-kernel segment
    for call in ("plant_step", "controller_step", "servoio_measure", "servoio_actuate", "first_outside"):
        assert call not in prog, call
    template = (ROOT / "runtime" / "sim" / "sim_config.h.j2").read_text()
    assert not re.search(r"\bfor\s*\(|\bwhile\s*\(|\)\s*\n\{", template)
    assert not list((ROOT / "runtime" / "sim").glob("sim_main*"))
    # the executable keeps O(chunk) rows, not the run: its buffers do not depend on the duration
    assert re.search(r"static double traj\[SIM_CHUNK \* SIM_ROW\];", prog)
    assert _clib.MAX_SAMPLES > CHUNK


@pytest.mark.parametrize("stop", [False, True])
def test_both_runtimes_write_the_same_trajectory_bytes(stop, tmp_path):
    from fopid.runtime.sim.trajectory import write_trajectory

    data = tomllib.loads((ROOT / "configs" / "rojas_fopd.toml").read_text())
    data["experiment"]["duration"] = 1.5
    if stop:  # a run cut short by a joint limit in its second chunk
        data["io"]["joint_limits_rad"] = [[-3.0, 0.45], [-3.0, 3.0], [-3.0, 3.0]]
    ex = parse_experiment(data)
    c = run_c(ex, tmp_path / "c.csv")
    p = run_python(ex)
    assert bool(c.stopped) == stop
    write_trajectory(p, tmp_path / "py.csv")
    assert (tmp_path / "c.csv").read_bytes() == (tmp_path / "py.csv").read_bytes()
