"""Building and measuring an exported controller: on the host (ctypes, inside fopid's loop)
and on an emulated Cortex-M4F (arm-none-eabi-gcc, qemu-system-arm).

:class:`ExportedController` loads an export folder's C as a shared library (compiled once
into the cache, safely when many processes start at once) and steps it like
:class:`~fopid.runtime.sim.controllers.Controllers`, so :func:`~fopid.runtime.sim.loop.run_python`
can close the loop through the exported code: the float32 controller against the plant in
double.
"""
from __future__ import annotations

import ctypes
import hashlib
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np

from fopid.generated import _clib
from fopid.generated import controller as gc

from ..export.controller import WARN_FLAGS
from ..sim.outputs import json_text

__all__ = ["INSTRUCTIONS_PER_TICK", "FLOAT_TOLERANCE", "TARGET_MHZ", "ExportedController",
           "closed_loop_effect", "cross_tools", "target_report", "export_controller"]

#: Qemu's MPS2 SysTick runs at 25 MHz; with ``-icount shift=0`` one instruction takes 1 ns.
INSTRUCTIONS_PER_TICK = 40
#: The float export's replay tolerance, relative to max(1 V, |u|): fixed (docs/export.md). float32
#: rounding stays below it (worst measured: 7.4e-3, PI^lambda D^alpha with poles within 1e-4 of z = 1);
#: a wrong realization (a coefficient, a section, a sign) is off by 1e-1 or more. The double export's
#: is 1e-12 (the same arithmetic as fopid).
FLOAT_TOLERANCE = 1e-2
#: The clock the README converts instruction counts at (a typical Cortex-M4F drive, e.g. STM32F4).
TARGET_MHZ = 168.0


class ExportedController:
    """An export folder's controller, built for the host and stepped through ctypes."""

    def __init__(self, folder: Path, description: dict):
        self.folder, self.d = Path(folder), description
        p = description["prefix"]
        src = self.folder / f"{p}controller.c"
        key = hashlib.sha256(b"".join((self.folder / f"{p}{name}").read_bytes() for name in
                                      ("controller.c", "controller.h", "controller_config.h"))).hexdigest()[:16]
        lib = _clib.cache_dir() / "export" / key / f"lib{p}controller.so"
        lib.parent.mkdir(parents=True, exist_ok=True)
        _clib.compile_to(lib, [_clib.compiler(), *WARN_FLAGS, "-O2", "-fPIC", "-shared", "-I", str(self.folder),
                               str(src)], ["-lm"], f"exported controller {src.name}")
        self.lib = ctypes.CDLL(str(lib))
        self.real = ctypes.c_double if description["precision"] == "double" else ctypes.c_float
        self.np_real = np.float64 if description["precision"] == "double" else np.float32
        self.n = description["n"]
        self._step = getattr(self.lib, f"{p}step")
        self._step.restype = ctypes.c_int
        self._init = getattr(self.lib, f"{p}init")
        size = getattr(self.lib, f"{p}state_size")
        size.restype = ctypes.c_ulong
        self.state = ctypes.create_string_buffer(int(size()))
        self.params = None
        if description["runtime_params"]:
            psize = getattr(self.lib, f"{p}params_size")
            psize.restype = ctypes.c_ulong
            self.params = ctypes.create_string_buffer(int(psize()))
            getattr(self.lib, f"{p}default_params")(self.params)
        self.reset()
        arr = self.real * self.n
        self._r, self._y, self._u = arr(), arr(), arr()

    def reset(self) -> None:
        self._init(self.state)

    def step(self, t: float, r, y, u) -> bool:
        """One sample (the :class:`Controllers` interface): u [V] for r, y [rad], in the export's precision;
        True for a bad sample."""
        for j in range(self.n):
            self._r[j], self._y[j] = float(r[j]), float(y[j])
        args = (self.state, self.real(t), self._r, self._y, self._u)
        rc = self._step(self.params, *args) if self.params is not None else self._step(*args)
        if rc == gc.STATUS["ENONFINITE"]:
            raise FloatingPointError("exported controller: non-finite output")
        if rc not in (gc.STATUS["OK"], gc.STATUS["EBADSAMPLE"]):
            raise ValueError(f"exported controller: status {rc}")
        for j in range(self.n):
            u[j] = self._u[j]
        return rc == gc.STATUS["EBADSAMPLE"]  # a bad sample: u is the safe value, the state untouched

    def replay(self, ref: dict) -> np.ndarray:
        """Outputs for the recorded inputs (t, r, y rounded to the export's precision)."""
        self.reset()
        out = np.zeros_like(ref["u"])
        u = np.zeros(self.n)
        for k in range(ref["t"].size):
            self.step(float(self.np_real(ref["t"][k])), ref["r"][k].astype(self.np_real), ref["y"][k].astype(self.np_real), u)
            out[k] = u
        return out


def closed_loop_effect(ex, folder: Path, description: dict, reference_run=None) -> dict:
    """The config run in fopid's loop with the exported controller, against the run with fopid's
    (``reference_run``, run here when not given; the plant in double both times): every step metric of
    every joint and its change."""
    from ..sim.loop import run_python
    from ..sim.metrics import METRICS, run_metrics

    ref = run_metrics(reference_run if reference_run is not None else run_python(ex))
    exp_run = run_python(ex, controller=ExportedController(folder, description))
    got = run_metrics(exp_run)
    joints = []
    for a, b in zip(ref["joints"], got["joints"]):
        joints.append({k: {"fopid": a[k], "export": b[k],
                           "change": None if a[k] is None or b[k] is None else b[k] - a[k]} for k in METRICS})
    return {"stopped": got["stopped"], "joints": joints}


def cross_tools() -> dict[str, str | None]:
    return {"cc": shutil.which("arm-none-eabi-gcc"), "size": shutil.which("arm-none-eabi-size"),
            "qemu": shutil.which("qemu-system-arm")}


def target_report(folder: Path, prefix: str, run_qemu: bool = True, timeout_s: float = 600.0) -> dict:
    """``make cm4`` (and ``make qemu``) in an export folder: section sizes and worst stack use of the
    controller object, the replay's verdict on the emulated board and its instructions per step."""
    tools = cross_tools()
    if not tools["cc"] or not tools["size"]:
        return {"available": False, "reason": "arm-none-eabi-gcc not installed (apt-get install gcc-arm-none-eabi "
                "libnewlib-arm-none-eabi)"}
    proc = subprocess.run(["make", "-s", "-C", str(folder), "cm4"], capture_output=True, text=True, timeout=timeout_s)
    if proc.returncode:
        raise RuntimeError(f"make cm4 failed in {folder}:\n{proc.stdout}\n{proc.stderr}")
    m = re.search(r"^\s*(\d+)\s+(\d+)\s+(\d+)\s+\d+\s+[0-9a-f]+\s+\S*controller\.o", proc.stdout, re.M)
    stack = [int(x) for x in re.findall(r"\t(\d+)\t(?:static|dynamic)", proc.stdout)]
    out = {"available": True, "flags": "-mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb -Os",
           "text": int(m.group(1)), "data": int(m.group(2)), "bss": int(m.group(3)),
           "stack_bytes": max(stack) if stack else None,
           "stack_per_function": dict(re.findall(r":\d+:\d+:(\w+)\t(\d+)", proc.stdout))}
    if not run_qemu:
        return out
    if not tools["qemu"]:
        out["qemu"] = {"available": False, "reason": "qemu-system-arm not installed (apt-get install qemu-system-arm)"}
        return out
    q = subprocess.run(["make", "-s", "-C", str(folder), "qemu"], capture_output=True, text=True, timeout=timeout_s)
    text = q.stdout
    mm = re.search(r"(\d+) samples, max \|u - u_fopid\| = (\S+) V, relative (\S+) \(bound (\S+)\), systick (\d+)", text)
    if mm is None:
        raise RuntimeError(f"make qemu in {folder} printed no result:\n{text}\n{q.stderr}")
    steps, ticks = int(mm.group(1)), int(mm.group(5))
    per_step = ticks * INSTRUCTIONS_PER_TICK / steps
    out["qemu"] = {"available": True, "passed": q.returncode == 0 and "PASS" in text, "samples": steps,
                   "max_abs_error_v": float(mm.group(2)), "max_rel_error": float(mm.group(3)),
                   "instructions_per_step": per_step, "us_per_step_at_168mhz": per_step / TARGET_MHZ,
                   "output": text.strip()}
    return out


def _fopid_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("fopid")
    except PackageNotFoundError:
        return "unknown"


def export_controller(config: Path, out: Path, precision: str = "double", prefix: str = "fopid_",
                      runtime_params: bool = False, force: bool = False, target: bool = True,
                      on_bad_sample: str = "zero") -> dict:
    """The whole ``fopid export controller`` job (docs/export.md).

    Every request is checked before anything is written; the folder is written at once (built in a
    temporary folder beside it).

    Parameters
    ----------
    config : str or Path
        The config whose controllers are exported.
    out : str or Path
        The output folder (C sources, header, test harness, README.md, reference data).
    precision : {"double", "float"}
        The arithmetic of the exported step.
    prefix : str
        The prefix of every C name.
    runtime_params : bool
        Gains and operator coefficients in a struct set at run time, instead of compile-time constants.
    force : bool
        Replace a folder fopid wrote before.
    target : bool
        Compile and run the test harness against the reference data.
    on_bad_sample : {"zero", "hold"}
        What a bad sample commands: 0 V, or the last good command.

    Returns
    -------
    dict
        The description of what was written, with the harness's measured agreement.

    Raises
    ------
    ExportError
        A ValueError of one line naming the refused option.
    """
    import tempfile

    from ..export.controller import (ExportError, check_out, check_request, describe, load, record_reference,
                                     render_reference, render_sources, template_context, template_env, write_folder)
    from ..sim.tomlfile import load_toml

    config, out = Path(config), Path(out)
    check_request(precision, prefix, on_bad_sample)
    check_out(out, force)
    ex = load(config)
    if "controller" not in load_toml(config, "config", ExportError):
        raise ExportError(f"config: {config} has no [controller] table; nothing to export")
    d = describe(ex, precision, prefix, runtime_params, config, on_bad_sample)
    sources = render_sources(d)
    ref = record_reference(ex)
    # built and tested in a private folder: --out is written only at the end (write_folder)
    with tempfile.TemporaryDirectory(prefix="fopid-export-") as tmp:
        tmp = Path(tmp)
        for name, text in sources.items():
            (tmp / name).write_text(text)
        host = ExportedController(tmp, d)
        got = host.replay(ref)
        err = np.abs(got - ref["u"])
        rel = err / np.maximum(1.0, np.abs(ref["u"]))
        replay_abs, replay_rel = float(err.max(initial=0.0)), float(rel.max(initial=0.0))
        if precision == "double":
            tolerance, text = 1e-12, "1e-12 relative (double: the same arithmetic as fopid's controller)"
            if replay_rel > tolerance:
                raise ExportError(f"the exported double controller differs from fopid's by {replay_rel:.3e} "
                                  "relative (allowed 1e-12); please report this")
        else:
            # fixed, not from the measurement (a bound set from the measured error could not fail)
            tolerance = FLOAT_TOLERANCE
            text = (f"{tolerance:.0e} relative to max(1 V, |u|), fixed: above float32 rounding, below a wrong "
                    "realization (docs/export.md)")
            if replay_rel > tolerance:
                raise ExportError(f"--precision: float32 changes the command by {replay_rel:.3e} relative (at most "
                                  f"{tolerance:.0e} allowed); export in double, or raise controller.operator.band[0] "
                                  "(a low band edge puts poles next to z = 1)")
        files = dict(sources)
        files.update(render_reference(d, ref, tolerance, text))
        for name, body in files.items():
            (tmp / name).parent.mkdir(parents=True, exist_ok=True)
            (tmp / name).write_text(body)
        effect = closed_loop_effect(ex, tmp, d, ref["run"])
        proc = subprocess.run(["make", "-s", "-C", str(tmp), "test"], capture_output=True, text=True)
        if proc.returncode:
            raise ExportError(f"the exported harness failed on the host:\n{proc.stdout}\n{proc.stderr}")
        tgt = target_report(tmp, prefix) if target else {"available": False, "reason": "not requested (--no-target)"}
        subprocess.run(["make", "-s", "-C", str(tmp), "clean"], capture_output=True)
        measured = {"replay_abs": replay_abs, "replay_rel": replay_rel, "tolerance": tolerance,
                    "tolerance_text": text, "ref_samples": int(ref["t"].size), "closed_loop": effect,
                    "target": tgt, "host_test": proc.stdout.strip(), "state_bytes": int(ctypes.sizeof(host.state)),
                    "duration": ex.duration, "target_mhz": TARGET_MHZ}
        ctx = {**template_context(d), **measured, "values": d["values"], "version": _fopid_version()}
        files["README.md"] = template_env().get_template("README.md.j2").render(ctx)
        files["export.json"] = json_text({**d, "measured": measured}) + "\n"
    write_folder(files, out, force)
    return {**d, "measured": measured}
