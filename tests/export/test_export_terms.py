"""`fopid export controller` with the derivative filter, setpoint weights and the friction feedforward
(docs/controllers.md): the exported double step equals fopid's generated controller bit for bit on
inputs the harness never saw (a moving reference, so the feedforward's r' acts), and an export with
every term on compiles under the strict flags in both precisions and replays its recorded run."""
from __future__ import annotations

import numpy as np
import pytest

from fopid.runtime.export.build import ExportedController, export_controller
from fopid.runtime.export.controller import describe, render_sources, switches
from fopid.runtime.sim.config import load_experiment
from fopid.runtime.sim.controllers import HAS_D, Controllers

from test_export import family_config, harness

TERMS = dict(derivative_filter_n=[6.0, 10.0, 4.0], setpoint_weight_p=[0.7, 1.0, 0.4], setpoint_weight_d=[0.0, 0.5, 1.0],
             friction_compensation={"coulomb_v": [0.3, 0.0, 0.2], "velocity_rad_s": 0.05, "error_time_s": 0.02})


@pytest.mark.parametrize("family, method", [("PD", None), ("PID", None), ("PDa", "gl-short"), ("PDa", "maione"),
                                            ("PIlDa", "oustaloup"), ("PIl", "gl-short")])
def test_exported_double_step_with_every_term_equals_fopid_controller(tmp_path, family, method):
    op = {"method": method, "memory": 300} if method == "gl-short" else {"method": method or "maione", "order": 5}
    terms = TERMS if family in HAS_D else {k: v for k, v in TERMS.items() if k not in ("derivative_filter_n", "setpoint_weight_d")}
    cfg = family_config(tmp_path, "rojas3dof", family, Kp=[80.0, 60.0, 90.0], Td=[0.05, 0.02, 0.01], operator=op, **terms)
    ex = load_experiment(cfg)
    d = describe(ex, "double", "t_", family == "PID", cfg)
    sw = {k for k, on in switches(d).items() if on}
    assert {"SETPOINT_WEIGHTS", "FRICTION_FF"} <= sw and (("D_FILTER" in sw) == (family in ("PD", "PID")))
    for name, text in render_sources(d).items():
        (tmp_path / name).write_text(text)
    exported = ExportedController(tmp_path, d)
    ref = Controllers(list(ex.joints), ex.period)
    rng = np.random.default_rng(11)
    y = np.zeros(3)
    u_a, u_b = np.zeros(3), np.zeros(3)
    for k in range(800):
        t = k * ex.period
        r = np.array([0.5, -0.3, 0.8]) * min(1.0, t / 0.3) + (0.1 if k >= 500 else 0.0)  # ramps, then a step
        y = y + 0.01 * (r - y) + rng.normal(0, 2e-3, 3)
        exported.step(t, r, y, u_a)
        ref.step(t, r, y, u_b)
        np.testing.assert_array_equal(u_a, u_b)


@pytest.mark.parametrize("precision", ["double", "float"])
def test_an_export_with_every_term_compiles_strictly_and_replays(tmp_path, precision):
    cfg = family_config(tmp_path, "rojas3dof", "PID", **TERMS)
    out = tmp_path / "export"
    r = export_controller(cfg, out, precision=precision, prefix="drv_", target=False)
    h = (out / "drv_controller.h").read_text()
    assert "ff_fc[3]" in h and "d_p[3]" in h and "real b[3]" in h
    assert f"drv_controller {precision}" in harness(out, "gcc")
    assert r["measured"]["replay_rel"] <= (1e-12 if precision == "double" else r["measured"]["tolerance"])
