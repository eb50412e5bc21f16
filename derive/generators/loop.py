"""What ``generated/loop.py`` and ``generated/sim/sim_main.c`` contain: the tables of the closed
loop that its C and its Python share, each written here once and rendered into both.

- :data:`STOP_REASONS`: why a run ends, in code order (the code is the index): the batch
  kernel's status code (``FOPID_STOP_*`` in ``fopid_status.h``), the printf format of its
  message and the values the format takes. The Python loop, the batch kernel's reader and the
  standalone C program all word a stop the same way.
- :data:`ROW_GROUPS`: the layout of one row of the kernel's trajectory buffer.
- :data:`CSV_GROUPS`: the columns of ``trajectory.csv``, after ``t``, for any number of joints.
- the sample limit of one run is ``LIMITS["max_samples"]`` (:mod:`fopid.derive.codegen`),
  rendered into ``fopid_status.h`` and ``_clib.py``.

``sim/sim_main.c`` is the standalone C runtime (``fopid simulate --runtime c``): a thin
program around a model's batch kernel (``closed_loop.c.j2``). It runs the kernel's segment
function chunk by chunk and streams each chunk's rows as CSV, so memory does not grow with
the run. The experiment's constants come from ``sim_config.h``, which the runtime writes
(:mod:`fopid.runtime.sim.c_runtime`): data only, no loop.
"""
from __future__ import annotations

import casadi as ca

from .description import Module

__all__ = ["CSV_GROUPS", "CSV_NUMBER", "MODULE", "ROW_GROUPS", "SIM_CHUNK", "STATUS_FIELDS", "STOP_CODES",
           "STOP_REASONS", "STOP_VALUES_C", "c_string", "files"]

#: (name, printf format of the message, the values the format takes), index = stop code.
#: Values: t [s] (the sample's time), joint (1-based), lo and hi (its limits), q, and the joint's
#: position unit (rad, or m for a prismatic joint).
STOP_REASONS = (
    ("complete", "", ()),
    ("controller_nonfinite", "controller output non-finite at t = %.4f s", ("t",)),
    ("controller_capacity", "controller history full at t = %.4f s (full-memory GL)", ("t",)),
    ("controller_error", "controller rejected its input at t = %.4f s", ("t",)),
    ("diverged", "state non-finite after t = %.4f s (diverged)", ("t",)),
    ("joint_limit", "joint %d beyond its limit [%g, %g] %s at t = %.4f s (q = %.4g %s)",
     ("joint", "lo", "hi", "unit", "t", "q", "unit")),
)
STOP_CODES = tuple(name for name, _, _ in STOP_REASONS)
#: The kernel's status vector of one run, in order (FOPID_LOOP_STATUS_SIZE, loop.STATUS_SIZE): the next
#: sample (rows written), the stop code, the stop joint (0-based), the stop time [s] and its q, and the
#: bad samples of the segment (the controller's bad-sample rule: u safe, the run goes on).
STATUS_FIELDS = ("next_sample", "stop_code", "stop_joint", "stop_time_s", "stop_q", "bad_samples")
#: A stop's values in the kernel's status vector (status[2] = 0-based joint, [3] = t, [4] = q);
#: ``lim_lo``/``lim_hi`` are the program's limits.
STOP_VALUES_C = {"t": "status[3]", "joint": "(int)status[2] + 1", "lo": "lim_lo[(int)status[2]]",
                 "hi": "lim_hi[(int)status[2]]", "q": "status[4]", "unit": "SIM_UNITS[(int)status[2]]"}

#: One row of the kernel's trajectory buffer: (group, states it holds); each group has n_joints values
#: (r: the reference r(t) of the sample, fopid.generated.reference).
ROW_GROUPS = ("q", "qd", "y", "u", "ua", "r")
#: The columns of trajectory.csv after ``t``: (group, unit, meaning), n_joints columns each.
CSV_GROUPS = (
    ("r", "rad", "reference"),
    ("q", "rad", "joint position"),
    ("qd", "rad/s", "joint velocity"),
    ("u", "V", "controller output"),
    ("y", "rad", "measured position"),
    ("ua", "V", "applied plant input"),
)
#: printf format of every number in trajectory.csv: 17 significant digits read back exactly, and
#: both runtimes print the same bytes (C's printf and Python's % are both correctly rounded).
CSV_NUMBER = "%.17g"
#: Rows of the standalone program's buffer per kernel call: streaming, memory O(chunk).
SIM_CHUNK = 1024


def c_string(s: str) -> str:
    """A C string literal's contents for ``s``."""
    return s.replace("\\", "\\\\").replace('"', '\\"')


def files() -> dict[str, bytes]:
    for g, _, _ in CSV_GROUPS:
        if g not in ROW_GROUPS:
            raise RuntimeError(f"CSV group {g!r} is not a row group of the kernel")
    stops = [{"name": n, "code": i, "message": m, "c_message": c_string(m), "values": list(v),
              "c_values": [STOP_VALUES_C[x] for x in v]} for i, (n, m, v) in enumerate(STOP_REASONS)]
    ctx = dict(stops=stops, row_groups=ROW_GROUPS, status_size=len(STATUS_FIELDS), csv_groups=CSV_GROUPS, csv_number=CSV_NUMBER, chunk=SIM_CHUNK,
               casadi_version=ca.__version__)
    return {"loop.py": MODULE.render("loop/loop.py.j2", **ctx), "sim/sim_main.c": MODULE.render("loop/sim_main.c.j2", **ctx)}


#: The description of the module (:class:`~fopid.derive.generators.description.Module`).
MODULE = Module(name="loop",
                summary="The closed loop's shared tables (stop reasons, trajectory rows, CSV columns) and the standalone C program.",
                templates={"loop/loop.py.j2": "{module}.py", "loop/sim_main.c.j2": "sim/sim_main.c"},
                build=files,
                casadi=False)
