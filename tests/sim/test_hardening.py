"""Regression tests of the hardening issue: each failed before its fix.

References are independent: the DAC range and amplifier limits as configured, the exact
full-memory GL sum, (b/d)^nu of the published refined-Oustaloup gain, the linker's symbol
table, and several processes building one cache at once.
"""
from __future__ import annotations

import math
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from fopid.generated import _clib, fo
from fopid.generated import manipulator as plant
from fopid.runtime.fo import approx as fa
from fopid.runtime.sim.c_runtime import run_c
from fopid.runtime.sim.config import MAX_SAMPLES, ConfigError, parse_experiment
from fopid.runtime.sim.controllers import Controllers, JointController, OperatorSpec
from fopid.runtime.sim.loop import STOP_MESSAGES, run_python
from fopid.runtime.sim.metrics import run_metrics
from fopid.runtime.sim.trajectory import csv_columns, read_trajectory

ROOT = Path(__file__).resolve().parents[2]


def short(path: str, **over) -> dict:
    data = tomllib.loads((ROOT / "configs" / path).read_text())
    for section, vals in over.items():
        data.setdefault(section, {}).update(vals)
    return data


# 1. ideal I/O applies the command; the realistic rig clips it ---------------------------------

def test_ideal_io_applies_the_unsaturated_command_in_both_runtimes():
    ex = parse_experiment(short("rojas_fopd_ideal.toml", experiment={"duration": 0.3}))
    for run in (run_python(ex), run_c(ex)):
        np.testing.assert_array_equal(run.ua, run.u)  # no quantization, clipping, delay or limit
        assert np.abs(run.ua).max() > 2 * ex.io.dac_range_v   # the paper law asks for 20-35 V
        m = run_metrics(run)["joints"]
        assert all(j["peak_applied_v"] == j["peak_command_v"] > 10.0 for j in m)


def test_realistic_io_clips_at_the_dac_range_and_the_amplifier_limit():
    ex = parse_experiment(short("rojas_fopd.toml", controller={"saturation_v": False}, experiment={"duration": 0.3},
                                io={"amplifier_limit_v": 150.0}))
    run = run_python(ex)
    k_a = plant.DEFAULTS["K_A"]
    lim = min(ex.io.dac_range_v, 150.0 / k_a)
    assert np.abs(run.u).max() > 10.0
    assert np.abs(run.ua).max() == pytest.approx(lim, rel=1e-4)
    m = run_metrics(run)["joints"]
    assert max(j["peak_applied_v"] for j in m) <= lim * (1 + 1e-9) < max(j["peak_command_v"] for j in m)


# 2. full-memory GL: refused past its capacity, never silently short ----------------------------

def test_full_memory_gl_config_longer_than_the_history_is_refused():
    data = short("rojas_fopd_feedback.toml", controller={"operator": {"method": "gl"}})
    period = data["experiment"]["period"]
    data["experiment"]["duration"] = (fo.GL_CAPACITY - 1) * period  # exactly the capacity: accepted
    parse_experiment(data)
    data["experiment"]["duration"] = fo.GL_CAPACITY * period
    with pytest.raises(ConfigError, match=r"controller\.operator\.method: 'gl' \(full memory\) holds at most 16384"):
        parse_experiment(data)
    data["controller"]["operator"]["method"] = "gl-short"
    parse_experiment(data)


def test_the_generated_controller_fails_instead_of_turning_full_memory_into_short():
    jc = JointController("PDa", "feedback", 10.0, math.inf, 0.01, 0.5, 0.5, operator=OperatorSpec("gl"))
    c = Controllers([jc] * 3, 1e-3)
    u = np.zeros(3)
    r, y = np.full(3, 0.1), np.zeros(3)
    for k in range(fo.GL_CAPACITY):
        c.step(k * 1e-3, r, y, u)
    with pytest.raises(OverflowError, match="capacity"):
        c.step(fo.GL_CAPACITY * 1e-3, r, y, u)


# 5. values that were silently wrong ---------------------------------------------------------

def test_dac_saturated_beyond_the_dac_range_is_refused():
    f = {"kind": "dac_saturated", "joint": 1, "t_start": 0.0, "value": 1e6}
    with pytest.raises(ConfigError, match=r"faults\[0\]\.value: 1000000\.0 V is out of range; allowed: -10 \.\. 10 V"):
        parse_experiment({"faults": [f]})
    f["value"] = -10.0
    ex = parse_experiment({"faults": [f], "experiment": {"duration": 0.01}})
    assert np.all(run_python(ex).ua[:, 0] == -10.0)


@pytest.mark.parametrize("substeps", [2**32 + 1, 2**31, 0, -1, _clib.MAX_SUBSTEPS + 1])
def test_plant_step_substeps_out_of_range_raise_instead_of_wrapping(substeps):
    x, u, p = np.zeros(6), np.ones(3), plant.parameters()
    with pytest.raises(ValueError, match="substeps"):
        plant.plant_step(x, u, 1e-3, substeps)
    with pytest.raises(ValueError, match="substeps"):  # the binding itself, below the Python API
        plant._ext().plant_step(x, u, p, 1e-3, substeps, np.empty(6))


def test_plant_step_refuses_a_float_substep_count_and_accepts_numpy_integers():
    x, u, p = np.zeros(6), np.ones(3), plant.parameters()
    with pytest.raises(TypeError, match="substeps: expected an integer"):
        plant._ext().plant_step(x, u, p, 1e-3, 10.0, np.empty(6))
    a = plant.plant_step(x, u, 1e-3, np.int64(10))
    np.testing.assert_array_equal(a, plant.plant_step(x, u, 1e-3, 10))


def test_large_finite_inputs_raise_instead_of_returning_nan():
    q = np.zeros(3)
    with pytest.raises(FloatingPointError, match="forward_dynamics"):
        plant.forward_dynamics(q, np.full(3, 1e200), np.ones(3))
    with pytest.raises(FloatingPointError, match="inverse_dynamics"):
        plant.inverse_dynamics(q, np.full(3, 1e200), np.zeros(3))
    assert np.isfinite(plant.forward_dynamics(q, np.full(3, 10.0), np.ones(3))).all()


# 6. the refined Oustaloup gain ----------------------------------------------------------------

@pytest.mark.parametrize("nu", [0.2, 0.5, 0.8, -0.5])
def test_refined_oustaloup_published_gain_differs_by_b_over_d_to_the_nu(nu):
    band = (1e-2, 1e2)
    ours = fa.oustaloup_refined(nu, 4, band)
    pub = fa.oustaloup_refined(nu, 4, band, gain="published")
    w = np.logspace(-3, 3, 13)
    ratio = ours.response(w) / pub.response(w)
    np.testing.assert_allclose(ratio, (10 / 9) ** nu, rtol=1e-10)  # same shape, constant (b/d)^nu
    if nu == 0.5:
        assert 20 * math.log10(abs(ratio[0])) == pytest.approx(0.4576, abs=1e-4)


def test_refined_oustaloup_band_centre_gain_is_the_accurate_one_in_band():
    for nu in (0.2, 0.5, 0.8):
        ours = fa.oustaloup_refined(nu, 4, (1e-2, 1e2)).errors((0.1, 10))["max_mag_error_db"]
        pub = fa.oustaloup_refined(nu, 4, (1e-2, 1e2), gain="published").errors((0.1, 10))["max_mag_error_db"]
        assert ours < 0.02 < 0.15 < pub
    with pytest.raises(ValueError, match="gain: 'x' is not one of band-centre, published"):
        fa.oustaloup_refined(0.5, gain="x")


# 8. bounded work ------------------------------------------------------------------------------

@pytest.mark.parametrize("over, key", [
    ({"experiment": {"duration": 2e3}}, rf"experiment\.duration: .* allowed: at most {MAX_SAMPLES} samples"),
    ({"experiment": {"period": 1e-12}}, r"experiment\.period: 1e-12 is out of range"),
    ({"experiment": {"duration": 900.0, "substeps": 1000}}, r"experiment\.substeps: .* RK4 substeps per run"),
])
def test_run_size_is_bounded(over, key):
    with pytest.raises(ConfigError, match=key):
        parse_experiment(over)


@pytest.mark.parametrize("call", [lambda: fa.oustaloup(0.5, 10**5), lambda: fa.maione(0.5, 10**5),
                                  lambda: fa.approximate("oustaloup-refined", 0.5, 21)])
def test_approximation_order_is_bounded(call):
    with pytest.raises(ValueError, match=f"order: .* allowed: integer 1 <= N <= {fa.MAX_ORDER}"):
        call()


# 9. both runtimes stop the same way and keep what they computed ------------------------------

def test_both_runtimes_stop_alike_at_the_first_period():
    ex = parse_experiment({"reference": {"q0": [0.0, 0.0, 0.0], "qd0": [50.0, 0.0, 0.0]},
                           "io": {"joint_limits_rad": [[-0.01, 0.01], [-3, 3], [-3, 3]]},
                           "experiment": {"duration": 0.5}})
    a, b = run_python(ex), run_c(ex)
    assert a.t.size == b.t.size == 1
    assert a.stopped == b.stopped and a.stopped.startswith("joint 1 beyond its limit")
    np.testing.assert_array_equal(a.q, b.q)


def test_a_trajectory_with_no_rows_reads_back_empty(tmp_path):
    p = tmp_path / "trajectory.csv"
    p.write_text(",".join(csv_columns(3)) + "\n")
    ex = parse_experiment({})
    run = read_trajectory(p, ex, STOP_MESSAGES["controller_nonfinite"] % 0.0)
    assert run.t.shape == (0,) and run.q.shape == (0, 3)
    assert run_metrics(run)["samples"] == 0
    p.write_text("x,y\n1,2\n")
    with pytest.raises(ValueError, match="not a fopid trajectory"):
        read_trajectory(p, ex)


# 11. builds are safe under concurrency --------------------------------------------------------

@pytest.mark.slow
def test_concurrent_c_runtime_builds_on_an_empty_cache(tmp_path):
    cfg = tmp_path / "c.toml"
    # the smallest shipped model (lino_servo): what is tested is four builds racing, not the compiler's speed
    text = (ROOT / "configs" / "lino_servo_piv.toml").read_text()
    assert "duration = 8.0" in text
    cfg.write_text(text.replace("duration = 8.0", "duration = 0.2"))
    env = {**os.environ, "FOPID_CACHE_DIR": str(tmp_path / "cache")}
    procs = [subprocess.Popen([sys.executable, "-m", "fopid.runtime.cli", "simulate", str(cfg), "--runtime", "c",
                               "--out", str(tmp_path / f"o{i}")], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for i in range(4)]
    outs = [p.communicate(timeout=600) for p in procs]
    for p, (_, err) in zip(procs, outs):
        assert p.returncode == 0, err
    ref = (tmp_path / "o0" / "trajectory.csv").read_bytes()
    assert all((tmp_path / f"o{i}" / "trajectory.csv").read_bytes() == ref for i in range(1, 4))
    left = [p.name for p in (tmp_path / "cache").rglob("*") if p.name.endswith(".tmp")]
    assert left == []


# 12. every generated symbol carries its module's name; all modules and models link together ---

@pytest.mark.slow
def test_all_generated_modules_link_into_one_program(tmp_path):
    main = tmp_path / "main.c"
    models = ("manipulator", "rojas3dof", "planar2", "arm6", "lino_servo")
    main.write_text(
        "".join(f'#include "{m}_api.h"\n' for m in models + ("servo", "controller", "servoio", "reference", "metrics"))
        + "int main(void) {\n  double q[6] = {0}, qd[6] = {0}, u[6] = {1, 1, 1, 1, 1, 1}, p[64] = {0}, out[6];\n"
        "  double x[2] = {0}, us[1] = {1}, ps[2] = {1, 1}, xd[2];\n"
        + "".join(f"  (void)fopid_{m}_forward_dynamics(q, qd, u, p, out);\n" for m in models)
        + "  (void)fopid_servo_state_derivative(x, us, ps, xd);\n  return 0;\n}\n")
    mods = models + ("servo", "controller", "servoio", "reference", "metrics")
    srcs = sorted({str(p) for m in mods for p in _clib.sources(m)})
    exe = tmp_path / "linked"
    objs = []  # each source compiled once: the objects are linked together and their symbols read
    for src in [str(main), *srcs]:
        o = tmp_path / (Path(src).stem + ".o")
        r = subprocess.run([_clib.compiler(), "-std=c99", "-Wall", "-Wextra", "-Werror", "-c", "-I", str(_clib.HERE), src,
                            "-o", str(o)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        if src != str(main):
            objs.append((next(m for m in sorted(mods + ("fo",), key=len, reverse=True)
                              if Path(src).name.startswith(m + "_")), o))
    r = subprocess.run([_clib.compiler(), str(tmp_path / "main.o"), *[str(o) for _, o in objs], "-o", str(exe), "-lm"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr  # no symbol defined twice, none missing
    for module, o in objs:
        nm = subprocess.run(["nm", "-g", "--defined-only", str(o)], capture_output=True, text=True, check=True)
        names = [line.split()[-1] for line in nm.stdout.splitlines() if line.strip()]
        assert names and all(n.startswith(f"fopid_{module}_") for n in names), (module, names[:5])


# The documented ranges (docs/configs.md): K_p in [0, 1e4] V/rad, T_d in [0, 100] s, the orders
# strictly between 0 and 1 ([R]: 0 < alpha, lambda < 1), T_i in (0, 1e6] s (T_i = inf: no integral).
@pytest.mark.parametrize("key, field, value, allowed", [
    ("Kp", "kp", 1.5e4, "0 <= value <= 10000 V/rad"), ("Td", "td", 101.0, "0 <= value <= 100 s"),
    ("alpha", "alpha", 1.0, "0 < value < 1"), ("lam", "lam", 0.0, "0 < value < 1"),
    ("Ti", "ti", 2e6, "0 < value <= 1e+06 s")])
def test_config_and_python_api_refuse_the_same_gain_with_the_same_range(key, field, value, allowed):
    with pytest.raises(ConfigError) as a:
        parse_experiment({"controller": {key: value}})
    with pytest.raises(ValueError) as b:
        JointController(**{field: value})
    assert str(b.value) == f"controller.{key}: {value!r} is out of range; allowed: {allowed}"
    assert str(a.value) == str(b.value)  # a scalar for every joint is named as written: the same words
