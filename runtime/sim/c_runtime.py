"""The standalone C runtime: fopid's generated program (``generated/sim/sim_main.c``, a thin
``main`` around the model's batch kernel) built with the experiment's constants.

This is the form a user carries to an embedded target: every setting is a constant of
``sim_config.h``, which this module renders from ``sim_config.h.j2`` (data only, no loop); the
loop is the model's generated ``closed_loop_segment``, the same C that sweeps call, and the only
dependencies are the generated modules and libm. The program streams the trajectory as CSV
chunk by chunk, so its memory does not grow with the run.
"""
from __future__ import annotations

import contextlib
import hashlib
import math
import os
import re
import subprocess
import tempfile
import time
from pathlib import Path

import jinja2
import numpy as np

from fopid.generated import _clib

from ..sim.controllers import Controllers
from ..sim.drive import initial_state, loop_vector, variant
from ..sim.config import Experiment
from ..sim.loop import Run, make_io
from ..sim.reference import reference_config
from ..sim.trajectory import read_trajectory
from ..sim.units import position_units

__all__ = ["TEMPLATES", "PROGRAM", "render", "build", "run_c"]

TEMPLATES = Path(__file__).parent
#: The generated program (derive/templates/sim_main.c.j2).
PROGRAM = _clib.HERE / "sim" / "sim_main.c"


def _c(v: float) -> str:
    """A double as C source that parses to the same value."""
    v = float(v)
    if math.isnan(v):
        return "NAN"
    if math.isinf(v):
        return "INFINITY" if v > 0 else "-INFINITY"
    return repr(v)


def render(ex: Experiment) -> str:
    """``sim_config.h`` of the experiment: the constants the generated program runs with."""
    ctrl = Controllers(list(ex.joints), ex.period)
    io = make_io(ex)
    nz = np.flatnonzero(ctrl.cfg)
    cfg = ctrl.cfg[: nz[-1] + 1] if nz.size else ctrl.cfg[:1]
    vals = [_c(v) for v in cfg]
    chunks = [", ".join(vals[i:i + 8]) for i in range(0, len(vals), 8)]
    ref = [_c(v) for v in reference_config(ex.reference, ex.q0, ex.r)]  # bounded: a csv table has <= MAX_ROWS rows
    ref_chunks = [", ".join(ref[i:i + 8]) for i in range(0, len(ref), 8)]
    plant, nj = ex.model, ex.n_joints
    nx, suffix = variant(ex)
    x0 = initial_state(ex)
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATES)), undefined=jinja2.StrictUndefined,
                             trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True)
    return env.get_template("sim_config.h.j2").render(
        name=ex.name, plant_module=plant.MODEL_NAME, nj=nj, nx=nx, samples=ex.samples, period=_c(ex.period),
        substeps=ex.substeps, params=[_c(v) for v in loop_vector(ex)], cfg_chunks=chunks,
        ref_chunks=ref_chunks, ref_len=len(ref), x0=[_c(v) for v in x0], lim_lo=[_c(a) for a, _ in ex.joint_limits],
        lim_hi=[_c(b) for _, b in ex.joint_limits], io_cfg=[_c(v) for v in io.cfg], seed=int(io.s.seed), units=position_units(plant),
        segment=f"fopid_{plant.MODEL_NAME}_closed_loop_segment" + suffix,
    )


def build(ex: Experiment, out_dir: Path | None = None) -> Path:
    """Compile the generated program with the experiment's ``sim_config.h`` (cached by a hash of
    everything it is built from).

    Safe when many processes build at once: the header and the executable are written to
    unique temporary files and renamed into place under a lock (``_clib.compile_to``)."""
    config = render(ex)
    folder_m = ex.model.HERE
    srcs = _clib.sources(ex.model.MODEL_NAME, folder_m)  # with the controller and servoio C it calls
    key = hashlib.sha256(config.encode() + PROGRAM.read_bytes())
    for p in srcs + sorted(_clib.HERE.glob("*.h")) + sorted(Path(folder_m).glob("*.h")):
        key.update(p.read_bytes())
    key.update(" ".join([_clib.compiler(), *_clib.CFLAGS]).encode())
    folder = Path(out_dir) if out_dir else _clib.cache_dir() / "sim"
    exe = folder / f"sim-{ex.name}-{key.hexdigest()[:12]}"
    include = _write_config(exe, config)
    flags = [f for f in _clib.CFLAGS if f != "-fPIC"]
    if exe.exists():
        return exe
    # the model's C is the same for every experiment: compiled once to objects, linked to each program
    objs = [_clib.object_file(s, flags, [Path(folder_m), _clib.HERE]) for s in srcs]
    return _clib.compile_to(exe, [_clib.compiler(), *flags, "-I", str(include), "-I", str(folder_m), "-I",
                                  str(_clib.HERE), str(PROGRAM), *map(str, objs)], ["-lm"], "the C runtime")


def _write_config(exe: Path, config: str) -> Path:
    """The folder of the executable's ``sim_config.h`` (written once, atomically, under the build lock)."""
    include = exe.with_name(exe.name + ".include")
    header = include / "sim_config.h"
    include.mkdir(parents=True, exist_ok=True)
    with _clib.build_lock(header):
        if not header.exists():
            fd, tmp = tempfile.mkstemp(prefix="sim_config.", suffix=".h", dir=include)
            with os.fdopen(fd, "w") as fh:
                fh.write(config)
            os.replace(tmp, header)
    return include


def run_c(ex: Experiment, csv_path: Path | None = None) -> Run:
    """Build (once) and run the C program; read its trajectory back."""
    from .outfolder import atomic_path

    exe = build(ex)
    with tempfile.TemporaryDirectory() as tmp, \
            (atomic_path(csv_path) if csv_path else contextlib.nullcontext(Path(tmp) / "trajectory.csv")) as path:
        # the program writes a temporary name, renamed into place after it (never through a link at csv_path)
        t0 = time.perf_counter()
        proc = subprocess.run([str(exe), str(path)], capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if proc.returncode not in (0, 3):
            raise RuntimeError(f"C runtime failed ({proc.returncode}): {proc.stderr}")
        run = read_trajectory(path, ex, proc.stderr.strip() or None)
    bad = re.search(r"^bad_samples (\d+)$", proc.stdout, re.M)  # the kernel's count, printed when not 0
    if bad:
        run.extra["bad_samples"] = int(bad.group(1))
    run.extra["wall_s"] = wall
    run.extra["executable"] = str(exe)
    return run
