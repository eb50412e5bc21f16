"""`fopid export controller|plant`: self-contained C for a servo drive.

Every family, both precisions, two models: the folder compiles under the strict flags with
gcc and its harness passes (with clang too, skipped with the reason when clang is missing); the exported double step is checked against fopid's
generated controller on inputs the harness never saw (an independent sequence); float32
inside fopid's loop changes the step metrics within the documented bounds; bad requests
write nothing. On a Cortex-M4F (when the cross compiler and qemu are installed) the replay
passes on the emulated board.
"""
from __future__ import annotations

import json
import re
import shutil
import subprocess
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from fopid.runtime.cli import main
from fopid.runtime.sim.config import load_experiment
from fopid.runtime.sim.controllers import Controllers
from fopid.runtime.export.controller import ExportError, describe, render_sources
from fopid.runtime.export.build import (FLOAT_TOLERANCE, ExportedController, closed_loop_effect, cross_tools,
                                        export_controller)
from fopid.runtime.export.plant import export_plant

ROOT = Path(__file__).resolve().parents[2]
FAMILIES = ["P", "PD", "PID", "PDa", "PIl", "PIlDa"]
MODELS = {"rojas3dof": ROOT / "configs" / "rojas_fopd_feedback.toml", "planar2": ROOT / "configs" / "planar2_fopid.toml"}
TOOLS = cross_tools()
HAS_CM4 = all(TOOLS.values())
CM4_REASON = ("the Cortex-M4F tests need arm-none-eabi-gcc, arm-none-eabi-size and qemu-system-arm "
              "(apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm)")
if not HAS_CM4:
    print(f"\ntests/export/test_export.py: skipping the target tests: {CM4_REASON}")


def family_config(tmp: Path, model: str, family: str, **over) -> Path:
    data = tomllib.loads(MODELS[model].read_text())
    data["experiment"]["duration"] = 1.0
    c = data["controller"]
    c.update(family=family, mode="feedback")
    c.setdefault("Ti", 0.8)
    c.setdefault("lam", 0.5)
    c.setdefault("alpha", 0.5)
    c.setdefault("Td", 0.001)
    for k, v in over.items():
        c[k] = v
    path = tmp / f"{model}_{family}.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def writable_symbols(src: Path, tmp: Path) -> list[str]:
    """Symbols of the compiled source in writable data (.data, .bss, common): mutable global state."""
    obj = tmp / (src.stem + ".o")
    subprocess.run(["cc", "-std=c99", "-O2", "-I", str(src.parent), "-c", str(src), "-o", str(obj)], check=True)
    syms = subprocess.run(["nm", str(obj)], capture_output=True, text=True, check=True).stdout
    return [line for line in syms.splitlines() if re.match(r"^\S*\s+[DdBbC]\s", line)]


def harness(folder: Path, cc: str) -> str:
    proc = subprocess.run(["make", "-s", "-C", str(folder), "test", f"CC={cc}"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "PASS" in proc.stdout and "warning" not in proc.stderr
    subprocess.run(["make", "-s", "-C", str(folder), "clean"], capture_output=True)
    return proc.stdout


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("model", sorted(MODELS))
@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.slow
def test_every_family_exports_compiles_strictly_and_replays(tmp_path, family, model, precision):
    cfg = family_config(tmp_path, model, family)
    out = tmp_path / "export"
    r = export_controller(cfg, out, precision=precision, prefix="drv_", target=False)
    files = {p.name for p in out.iterdir()}
    assert {"drv_controller.h", "drv_controller.c", "test_drv_controller.c", "drv_reference.h", "Makefile",
            "README.md", "export.json", "cm4"} <= files
    src = "".join((out / f"drv_controller{x}").read_text() for x in (".c", ".h", "_config.h"))
    assert "malloc" not in src and "#include <stdlib.h>" not in src
    assert not writable_symbols(out / "drv_controller.c", tmp_path)  # no mutable globals
    if precision == "float":
        # no double in the float hot path: no double literal, no double type
        code = "\n".join(ln for ln in src.splitlines() if not ln.lstrip().startswith(("/*", "*")))
        assert "double" not in code
    out_text = harness(out, "gcc")  # clang: test_the_strict_flags_hold_with_clang (skipped with its reason)
    assert f"drv_controller {precision}" in out_text
    m = r["measured"]
    if precision == "double":
        assert m["replay_rel"] <= 1e-12
    else:
        # float32 rounds; the harness holds it to the fixed bound (a third of a 16-bit DAC step), not to
        # one set from this measurement
        assert 0 < m["replay_rel"] <= m["tolerance"] == FLOAT_TOLERANCE


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.slow
def test_the_strict_flags_hold_with_clang(tmp_path, precision):
    if not shutil.which("clang"):
        pytest.skip("clang is not installed (apt-get install clang; .ci/run installs it): the exported C was "
                    "built with gcc only")
    cfg = family_config(tmp_path, "planar2", "PIlDa")
    export_controller(cfg, tmp_path / "export", precision=precision, prefix="drv_", target=False)
    assert f"drv_controller {precision}" in harness(tmp_path / "export", "clang")


def test_a_float_export_past_the_fixed_tolerance_is_refused(tmp_path, monkeypatch):
    """The float bound is a constant of the export, not a multiple of the measured error: an error above it
    is refused, naming the option and both numbers, and nothing is written."""
    import fopid.runtime.export.build as build

    monkeypatch.setattr(build, "FLOAT_TOLERANCE", 1e-12)  # below any float32 rounding
    cfg = family_config(tmp_path, "rojas3dof", "PD")
    with pytest.raises(ExportError, match=r"--precision: float32 changes the command by \d\.\d+e-\d+ relative \(at "
                                          r"most 1e-12 allowed\); export in double"):
        export_controller(cfg, tmp_path / "export", precision="float", target=False)
    assert not (tmp_path / "export").exists()


@pytest.mark.parametrize("method", ["maione", "gl-short"])
@pytest.mark.parametrize("family", FAMILIES)
def test_exported_double_step_equals_fopid_controller_on_unseen_inputs(tmp_path, family, method):
    """A random measurement sequence (not the recorded one): the exported double controller and fopid's
    generated controller give the same bits (one law, control_law.j2, rendered for both), saturation and
    anti-windup included, for both realizations of the operator (sections, short-memory GL)."""
    op = {"method": "gl-short", "memory": 300} if method == "gl-short" else {"method": "maione", "order": 5}
    cfg = family_config(tmp_path, "rojas3dof", family, Kp=[80.0, 60.0, 90.0], operator=op)
    ex = load_experiment(cfg)
    d = describe(ex, "double", "t_", family == "PID", cfg)
    for name, text in render_sources(d).items():
        (tmp_path / name).write_text(text)
    exported = ExportedController(tmp_path, d)
    ref = Controllers(list(ex.joints), ex.period)
    rng = np.random.default_rng(7)
    r = np.array([0.5, -0.3, 0.8])
    y = np.zeros(3)
    u_a, u_b = np.zeros(3), np.zeros(3)
    saturated = 0
    for k in range(800):
        y = y + 0.01 * (r - y) + rng.normal(0, 2e-3, 3)
        exported.step(k * ex.period, r, y, u_a)
        ref.step(k * ex.period, r, y, u_b)
        np.testing.assert_array_equal(u_a, u_b)  # difference 0 (the criterion at export is 1e-12 relative)
        saturated += int(np.any(np.abs(u_b) >= 10.0))
    assert saturated > 0  # the sequence exercised the saturation branch


# documented in docs/export.md: |change| of (overshoot [%], settling [s], e_ss [rad]) with float32 in the
# loop; the last two configs' I^lambda / D^alpha bands reach 0.01 / 0.1 rad/s, poles within 1e-4 of z = 1
FLOAT_BOUNDS = {"rojas_fopd_feedback": (0.05, 0.005, 1e-5), "rojas_fopid_feedback": (0.05, 0.005, 1e-5),
                "arm6_pid": (0.05, 0.005, 1e-5), "planar2_fopid": (0.01, 0.005, 5e-4),
                "lino_servo_piv": (0.1, 0.05, 1e-2)}


@pytest.mark.parametrize("name", sorted(FLOAT_BOUNDS))
def test_float32_in_the_loop_changes_the_step_metrics_within_the_documented_bounds(tmp_path, name):
    cfg = ROOT / "configs" / f"{name}.toml"
    ex = load_experiment(cfg)
    d = describe(ex, "float", "f_", False, cfg)
    for fname, text in render_sources(d).items():
        (tmp_path / fname).write_text(text)
    eff = closed_loop_effect(ex, tmp_path, d)
    assert eff["stopped"] is None
    changed = False
    for j in eff["joints"]:
        for k, bound in zip(("overshoot_pct", "settling_time_s", "steady_state_error_rad"), FLOAT_BOUNDS[name]):
            assert abs(j[k]["change"]) <= bound, (name, k, j[k])
        changed |= j["itae"]["change"] != 0.0
    assert changed  # float32 did run: the trajectories differ


def test_a_float_realization_with_poles_rounded_onto_the_unit_circle_is_refused(tmp_path):
    cfg = family_config(tmp_path, "rojas3dof", "PIlDa", operator={"method": "maione", "order": 5,
                                                                 "band": [1e-5, 1000.0]})
    with pytest.raises(ExportError, match=r"pole of radius .* float32 .*unit circle"):
        export_controller(cfg, tmp_path / "out", precision="float", target=False)
    assert not (tmp_path / "out").exists()
    # the same realization in double exports
    r = export_controller(cfg, tmp_path / "out_double", precision="double", target=False)
    assert r["max_pole_radius"]["i"] < 1.0


def test_bad_requests_are_refused_and_write_nothing(tmp_path, capsys):
    good = family_config(tmp_path, "rojas3dof", "PDa")
    no_ctrl = tmp_path / "no_controller.toml"
    no_ctrl.write_text('[experiment]\nduration = 1.0\n')
    full = tmp_path / "full"
    full.mkdir()
    (full / "keep.txt").write_text("mine")
    paper = ROOT / "configs" / "rojas_fopd.toml"
    gl = family_config(tmp_path, "rojas3dof", "PDa", operator={"method": "gl"})
    cases = [
        (["export", "controller", str(no_ctrl), "--out", str(tmp_path / "a")], "no [controller] table"),
        (["export", "controller", str(good), "--out", str(tmp_path / "b"), "--precision", "half"], "--precision"),
        (["export", "controller", str(good), "--out", str(tmp_path / "c"), "--prefix", "9drive"], "--prefix"),
        (["export", "controller", str(good), "--out", str(tmp_path / "d"), "--prefix", "a-b"], "--prefix"),
        (["export", "controller", str(good), "--out", str(full)], "not empty; give --force"),
        (["export", "controller", str(paper), "--out", str(tmp_path / "e")], "controller.mode"),
        (["export", "controller", str(gl), "--out", str(tmp_path / "f")], "controller.operator.method"),
        (["export", "plant", str(good), "--out", str(full)], "not empty"),
    ]
    for argv, message in cases:
        assert main(argv) == 2, argv
        assert message in capsys.readouterr().err
    for name in "abcdef":
        assert not (tmp_path / name).exists()
    assert sorted(p.name for p in full.iterdir()) == ["keep.txt"] and (full / "keep.txt").read_text() == "mine"


def test_force_replaces_an_export_and_runtime_params_take_a_struct(tmp_path):
    cfg = family_config(tmp_path, "planar2", "PIlDa")
    out = tmp_path / "out"
    export_controller(cfg, out, target=False)
    r = export_controller(cfg, out, precision="float", prefix="arm_", runtime_params=True, force=True, target=False)
    assert not (out / "fopid_controller.c").exists() and (out / "arm_controller.c").exists()
    h = (out / "arm_controller.h").read_text()
    assert "int arm_step(const arm_params *p, arm_state *s" in h
    assert harness(out, "gcc")
    desc = json.loads((out / "export.json").read_text())
    assert desc["runtime_params"] and desc["precision"] == "float" and desc["measured"]["replay_rel"] == r["measured"]["replay_rel"]


@pytest.mark.parametrize("bake", [False, True])
@pytest.mark.slow
def test_plant_export_replays_fopid_plant_steps(tmp_path, bake):
    r = export_plant(ROOT / "configs" / "rojas_fopd.toml", tmp_path / "plant", prefix="hil_", bake_params=bake)
    assert "PASS" in r["test"]
    c = (tmp_path / "plant" / "hil_plant.c").read_text()
    assert ("HIL_PLANT_PARAMS" in c) != bake  # baked: no parameter vector at all
    sig = (tmp_path / "plant" / "hil_plant_casadi.h").read_text()
    assert sig.count("hil_plant_cs_forward_dynamics") >= 1



def test_a_plant_export_whose_harness_fails_writes_no_folder(tmp_path, monkeypatch):
    # issue 31: the harness ran in --out after it was written, so a failing test left a folder marked
    # complete; now it runs in a private folder and --out is written only when it passed
    import fopid.runtime.export.plant as plant

    monkeypatch.setattr(plant, "_harness", lambda prefix, ref, tol: {
        "Makefile": "test:\n\t@echo the replay differs; false\nclean:\n\t@true\n"})
    with pytest.raises(ExportError, match="(?s)harness failed.*the replay differs"):
        export_plant(ROOT / "configs" / "rojas_fopd.toml", tmp_path / "plant")
    assert not (tmp_path / "plant").exists()

# --- on an emulated Cortex-M4F ------------------------------------------------------------------

@pytest.mark.skipif(not HAS_CM4, reason=CM4_REASON)
@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("family", ["PID", "PIlDa"])
@pytest.mark.slow
def test_cortex_m4_build_sizes_and_qemu_replay(tmp_path, family, precision):
    cfg = family_config(tmp_path, "rojas3dof", family)
    r = export_controller(cfg, tmp_path / "out", precision=precision, prefix="m4_", target=True)
    t = r["measured"]["target"]
    assert t["available"] and t["text"] > 0 and t["stack_bytes"] is not None and t["stack_bytes"] < 1024
    q = t["qemu"]
    assert q["available"] and q["passed"], q
    # the board runs the same IEEE arithmetic as the host (no contraction): the same error
    assert q["max_rel_error"] <= r["measured"]["tolerance"]
    assert 10 < q["instructions_per_step"] < 100_000
    readme = (tmp_path / "out" / "README.md").read_text()
    assert "instructions per controller step" in readme and f".text {t['text']} B" in readme
