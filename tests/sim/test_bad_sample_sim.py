"""The simulated runtimes apply the controller's bad-sample rule (issue 31, item 2).

An ``encoder_glitch`` fault makes joint 2's encoder read NaN for five samples. Both runtimes (the
Python loop and the batch kernel) go on through it: those samples command 0 V on every joint (the
default safe value), the controller's state is left as it was (fed the recorded good measurements
alone, a fresh controller reproduces every other sample's command), the run completes, and both
count the five bad samples in their metrics; they agree bit for bit, and with the standalone C
program (the kernel's segments).
"""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from fopid.runtime.sim.batch import run_batch
from fopid.runtime.sim.c_runtime import run_c
from fopid.runtime.sim.config import ConfigError, parse_experiment
from fopid.runtime.sim.controllers import Controllers
from fopid.runtime.sim.kernel import run_kernel
from fopid.runtime.sim.loop import run_python
from fopid.runtime.sim.metrics import run_metrics

ROOT = Path(__file__).resolve().parents[2]


def glitch_experiment(**fault):
    data = tomllib.loads((ROOT / "configs" / "rojas_fopd_feedback.toml").read_text())
    data["experiment"]["duration"] = 0.3
    # samples k = 100 .. 104 (t = k ms; the window's edges between samples)
    data["faults"] = [{"kind": "encoder_glitch", "joint": 2, "t_start": 0.0995, "t_end": 0.1045, **fault}]
    return parse_experiment(data)


def test_both_runtimes_go_on_through_a_glitch_at_the_safe_value_with_the_state_untouched():
    ex = glitch_experiment()
    p, k = run_python(ex), run_kernel(ex)
    assert p.stopped is None and k.stopped is None and p.t.size == ex.samples + 1
    for name in ("t", "q", "qd", "y", "u", "ua"):
        np.testing.assert_array_equal(getattr(k, name), getattr(p, name), err_msg=name)
    bad = np.flatnonzero(np.isnan(p.y).any(axis=1))
    assert bad.tolist() == [100, 101, 102, 103, 104] and np.isnan(p.y[bad, 1]).all()
    assert not np.isnan(p.y[:, [0, 2]]).any()
    assert (p.u[bad] == 0.0).all()  # every joint, not only the glitching one
    assert (np.abs(p.u[99]) > 0.1).all()  # the sample before commanded something
    # the state is untouched: the good measurements alone, fed in order, give every good command
    ctrl = Controllers(list(ex.joints), ex.period)
    u = np.zeros(3)
    r = np.array(ex.r)
    for i in np.setdiff1d(np.arange(p.t.size), bad):
        assert not ctrl.step(p.t[i], r, p.y[i], u)
        np.testing.assert_array_equal(u, p.u[i], err_msg=f"sample {i}")
    c = run_c(ex)  # the standalone C program: the kernel's segments, its count printed
    np.testing.assert_array_equal(c.u, p.u)
    np.testing.assert_array_equal(c.q, p.q)
    for run in (p, k, c):
        assert run.extra["bad_samples"] == 5 and run_metrics(run)["bad_samples"] == 5
    b = run_batch([ex, glitch_experiment(t_start=1.0, t_end=1.1)])  # the second: the window after the run's end
    assert b.run_metrics(0)["bad_samples"] == 5 and "bad_samples" not in b.run_metrics(1)
    assert b.stopped == [None, None]


def test_a_run_without_bad_samples_keeps_its_metrics_keys():
    ex = glitch_experiment(t_start=1.0, t_end=1.1)  # after the run: never active
    assert "bad_samples" not in run_metrics(run_python(ex)) and run_kernel(ex).extra == {}


def test_the_glitch_takes_no_value():
    with pytest.raises(ConfigError, match=r"faults\[0\]\.value: not used by kind = 'encoder_glitch'"):
        glitch_experiment(value=1.0)


@pytest.mark.parametrize("rule", ["zero", "hold"])
@pytest.mark.parametrize("mode", ["feedback", "paper"])
def test_fopids_controller_leaves_its_state_and_commands_the_safe_value(rule, mode):
    """fopid's generated step_n (what both runtimes call), both safe values: a bad sample changes no
    entry of the state array and sets every joint's u; the paper law, which reads t, also refuses a
    t earlier than the last good sample's."""
    from fopid.generated import controller as gc

    data = tomllib.loads((ROOT / "configs" / "rojas_fopd_feedback.toml").read_text())
    data["controller"]["mode"] = mode
    ex = parse_experiment(data)
    ctrl = Controllers(list(ex.joints), ex.period)
    cfg = ctrl.cfg.copy()
    for j in range(3):
        cfg[j * gc.CONFIG_SIZE + gc.CONFIG["on_bad_sample"]] = gc.BAD_SAMPLE_RULES.index(rule)
    state = ctrl.state
    r, u = np.array(ex.r), np.zeros(3)
    for k in range(30):
        assert not gc.step_n(cfg, state, k * 1e-3, r, r * (1 - np.exp(-k / 10.0)), u)
    last = u.copy()
    assert (np.abs(last) > 0.1).all()
    bads = [(0.03, [0.1, np.nan, 0.2]), (0.03, [0.1, 0.2, 2e6]), (np.nan, [0.1, 0.2, 0.3]), (np.inf, [0.1] * 3)]
    if mode == "paper":
        bads.append((0.028, [0.1, 0.2, 0.3]))  # t went back: the closed forms would be evaluated in the past
    for t, y in bads:
        before = state.copy()
        u[:] = 7.0
        assert gc.step_n(cfg, state, t, r, np.array(y), u), (t, y)
        np.testing.assert_array_equal(state, before)
        np.testing.assert_array_equal(u, last if rule == "hold" else np.zeros(3))
    assert not gc.step_n(cfg, state, 0.03, r, np.array([0.1, 0.2, 0.3]), u)  # a good one goes on
