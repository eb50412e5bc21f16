"""The batch kernel: a whole closed-loop experiment in one generated C call.

``run_kernel(ex)`` gives the same :class:`~fopid.runtime.experiment.Run` as
:func:`~fopid.runtime.experiment.run_python` (the same C for the plant, the controllers
and the servo I/O, called in the same order, and the same stop rules), but the loop runs
in C: one call per experiment, no per-period Python. Every setting is an input, so one
process runs thousands of variants with no compiling (``fopid sweep``).
"""
from __future__ import annotations

import numpy as np

from .config import Experiment
from .controllers import Controllers
from .experiment import STOP_MESSAGES, Run, make_io

#: Stop codes of the kernel's status (closed_loop.c.j2) -> STOP_MESSAGES keys.
STOP_CODES = {1: "controller_nonfinite", 2: "controller_capacity", 3: "controller_error", 4: "diverged",
              5: "joint_limit"}


def run_kernel(ex: Experiment) -> Run:
    """Run an experiment in one call of the model's generated closed-loop kernel."""
    m, nj, n, h = ex.model, ex.n_joints, ex.samples, ex.period
    ctrl = Controllers(list(ex.joints), h)
    io = make_io(ex)
    nx = m.N_STATES_INDUCTANCE if ex.inductance else m.N_STATES
    x0 = np.zeros(nx)
    x0[:nj], x0[nj:2 * nj] = ex.q0, ex.qd0
    r = np.array(ex.r, dtype=float)
    lo = np.array([a for a, _ in ex.joint_limits])
    hi = np.array([b for _, b in ex.joint_limits])
    traj = np.empty((n + 1) * 5 * nj)
    status = np.zeros(5)
    io_state = io.initial_state()
    fn = getattr(m._ext(), "closed_loop_inductance" if ex.inductance else "closed_loop")
    fn(m.parameters(**ex.params), ctrl.cfg, io.cfg, x0, r, lo, hi, int(io.cfg.size), float(h), int(ex.substeps),
       int(n), ctrl.state, io_state, traj, status)
    rows, code, joint, t_stop = int(status[0]), int(status[1]), int(status[2]), float(status[3])
    rec = traj[:rows * 5 * nj].reshape(rows, 5 * nj)
    cols = lambda i: rec[:, i * nj:(i + 1) * nj].copy()  # noqa: E731
    stopped = None
    if code == 5:
        stopped = STOP_MESSAGES["joint_limit"] % (joint + 1, lo[joint], hi[joint], t_stop, float(status[4]))
    elif code:
        stopped = STOP_MESSAGES[STOP_CODES[code]] % t_stop
    t = np.arange(rows) * h
    return Run(ex, t, np.tile(r, (rows, 1)), cols(0), cols(1), cols(2), cols(3), cols(4), stopped)
