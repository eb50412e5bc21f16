"""The batch kernel: a whole closed-loop experiment in one generated C call.

``run_kernel(ex)`` gives the same :class:`~fopid.runtime.sim.loop.Run` as
:func:`~fopid.runtime.sim.loop.run_python` (the same C for the plant, the controllers
and the servo I/O, called in the same order, and the same stop rules), but the loop runs
in C: one call per experiment, no per-period Python. Every setting is an input, so one
process runs thousands of variants with no compiling (``fopid sweep``).
"""
from __future__ import annotations

import numpy as np

from fopid.generated.loop import ROW_GROUPS, STATUS_SIZE, stop_message

from ..sim.config import Experiment
from ..sim.controllers import Controllers
from ..sim.drive import initial_state, loop_vector, variant
from ..sim.loop import Run, make_io
from ..sim.reference import reference_config
from ..sim.units import position_units

__all__ = ["KernelRun", "stop_reason", "run_kernel"]

class KernelRun:
    """The kernel's inputs for one experiment, built once (:meth:`call` may be timed alone).
    ``buffers``: a finished KernelRun whose output buffers this one reuses when their sizes agree (a
    sweep's or a search's next run: no new pages to fault in per run); its results are overwritten
    by this run's :meth:`call`."""

    def __init__(self, ex: Experiment, buffers: "KernelRun | None" = None):
        m, nj, n, h = ex.model, ex.n_joints, ex.samples, ex.period
        self.ex = ex
        self.ctrl = Controllers(list(ex.joints), h, state=None if buffers is None else buffers.ctrl.state)
        self.io = make_io(ex)
        _, suffix = variant(ex)
        self.x0 = initial_state(ex)
        self.ref = reference_config(ex.reference, ex.q0, ex.r)
        self.lo = np.array([a for a, _ in ex.joint_limits])
        self.hi = np.array([b for _, b in ex.joint_limits])
        size = (n + 1) * len(ROW_GROUPS) * nj
        if buffers is not None and buffers.traj.size == size:
            self.traj, self.status = buffers.traj, buffers.status
        else:
            self.traj, self.status = np.empty(size), np.zeros(STATUS_SIZE)
        self.params = loop_vector(ex)
        self.fn = getattr(m._ext(), "closed_loop" + suffix)

    def call(self) -> None:
        """One whole run in C (from the initial state: controller and I/O states reset)."""
        self.ctrl.reset()
        io_state = self.io.initial_state()
        self.fn(self.params, self.ctrl.cfg, self.io.cfg, self.x0, self.ref, self.lo, self.hi, int(self.io.cfg.size),
                int(self.ref.size), float(self.ex.period), int(self.ex.substeps), int(self.ex.samples), self.ctrl.state, io_state,
                self.traj, self.status)

    def result(self, copy: bool = True) -> Run:
        """The run of the last :meth:`call`; ``copy=False`` gives views of the kernel's buffer (for a
        KernelRun that is called once, as :func:`run_kernel` does)."""
        ex, nj, status = self.ex, self.ex.n_joints, self.status
        rows = int(status[0])
        rec = self.traj[:rows * len(ROW_GROUPS) * nj].reshape(rows, len(ROW_GROUPS) * nj)
        col = {g: rec[:, i * nj:(i + 1) * nj].copy() if copy else rec[:, i * nj:(i + 1) * nj]
               for i, g in enumerate(ROW_GROUPS)}
        stopped = stop_reason(ex, status)
        t = np.arange(rows) * ex.period
        bad = int(status[5])  # bad samples (the controller's rule: the run went on at 0 V)
        return Run(ex, t, col["r"], col["q"], col["qd"], col["y"], col["u"], col["ua"], stopped,
                   {"bad_samples": bad} if bad else {})


def stop_reason(ex: Experiment, status) -> str | None:
    """The reason a run ended early (None: it is complete), from the kernel's status of it (the
    stop codes are generated with the kernel)."""
    code, joint, t_stop = int(status[1]), int(status[2]), float(status[3])
    reason = ex.model.STOP_CODES[code]
    if reason == "complete":
        return None
    if reason == "joint_limit":
        lo, hi = ex.joint_limits[joint]
        return stop_message(reason, joint=joint + 1, lo=lo, hi=hi, t=t_stop, q=float(status[4]),
                            unit=position_units(ex.model)[joint])
    return stop_message(reason, t=t_stop)


def run_kernel(ex: Experiment) -> Run:
    """Run an experiment in one call of the model's generated closed-loop kernel.

    Parameters
    ----------
    ex : Experiment
        The validated config (:func:`~fopid.runtime.sim.config.load_experiment`).

    Returns
    -------
    Run
        The same samples as :func:`~fopid.runtime.sim.loop.run_python` gives (t [s], q, qd, u [V]).
    """
    k = KernelRun(ex)
    k.call()
    return k.result(copy=False)
