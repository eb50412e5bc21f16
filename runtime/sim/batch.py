"""Many closed-loop runs in one call of the batch kernel, with their figures of merit.

``run_batch(experiments)`` gives, for every experiment, what
``run_metrics(run_kernel(ex))`` gives (the same generated C for the loop and for the
figures, so the same numbers to the bit), without a trajectory and without Python
between runs: the generated ``closed_loop_batch`` runs a group of experiments and
measures each in one call that releases the GIL (a sweep's chunk, a search's
candidates). Experiments are grouped, in order, by what one call shares: the model, the
joint limits, the period, substeps and samples and the I/O layout; the controllers, the
parameters, the I/O settings that depend on them, the initial state and the reference
(of the same configuration length: a csv reference's rows) vary within a group.

Limits: at most :data:`MAX_BATCH_RUNS` runs and :func:`controllers_per_call` distinct
controllers per call (longer lists take several calls).
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from fopid.generated import metrics as gm
from fopid.generated._clib import MAX_BATCH_RUNS
from fopid.generated.loop import ROW_GROUPS, STATUS_SIZE

from ..sim.config import Experiment
from ..sim.controllers import configuration, gc, write_configuration
from ..sim.drive import initial_state, loop_vector, variant
from ..sim.kernel import stop_reason
from ..sim.loop import make_io
from ..sim.metrics import figures, measured
from ..sim.reference import reference_config


__all__ = ["BatchResult", "KEEP_BYTES", "controllers_per_call", "groups", "run_batch"]

@dataclass
class BatchResult:
    """The runs of :func:`run_batch`, in the order given: ``status`` (runs x STATUS_SIZE, as the kernel's),
    ``metrics`` (runs x joints x len(METRICS), NaN: no value) and ``stopped`` (None or the reason
    the run ended early, as :attr:`Run.stopped <fopid.runtime.sim.loop.Run>`)."""

    experiments: list
    status: np.ndarray
    metrics: np.ndarray
    stopped: list
    #: Seconds spent in the generated C calls (wall time of this thread, the GIL released): what the
    #: runs cost at the kernel's speed, to tell a caller's overhead from the machine's speed.
    kernel_s: float = 0.0

    def run_metrics(self, i: int) -> dict:
        """What :func:`~fopid.runtime.sim.metrics.run_metrics` gives for run ``i``."""
        return measured(self.experiments[i], int(self.status[i, 0]), self.stopped[i],
                        [figures(row) for row in self.metrics[i].tolist()], int(self.status[i, 5]))


#: Largest work arrays [bytes] that a thread keeps between calls (a sweep's or a search's next call
#: then faults in no new pages); longer runs' arrays are freed after their call.
KEEP_BYTES = 16 << 20


class _Buffers(threading.local):
    """The kernel's work arrays (controller states, one run's samples), one set per thread, kept for
    the next call of the same sizes when they are at most :data:`KEEP_BYTES`."""

    def __init__(self):
        self.ctrl_state = self.traj = None

    def get(self, nj: int, samples: int) -> tuple[np.ndarray, np.ndarray]:
        size = (samples + 1) * len(ROW_GROUPS) * nj
        if self.traj is not None and self.traj.size == size and self.ctrl_state.size == nj * gc.STATE_SIZE:
            return self.ctrl_state, self.traj
        ctrl_state, traj = np.zeros(nj * gc.STATE_SIZE), np.empty(size)
        if (ctrl_state.nbytes + traj.nbytes) <= KEEP_BYTES:
            self.ctrl_state, self.traj = ctrl_state, traj
        return ctrl_state, traj


_BUFFERS = _Buffers()


def _shared(ex: Experiment) -> tuple:
    """What the runs of one kernel call share."""
    return (ex.model, variant(ex), ex.period, ex.substeps, ex.samples, ex.joint_limits, len(ex.io.faults),
            ex.reference.rows(ex.n_joints))  # the reference configuration's length


def controllers_per_call(n_joints: int) -> int:
    """Distinct controllers one kernel call takes, at most: their configurations, 2 x GL_CAPACITY + a
    few doubles per joint each (786 KB for three joints), take at most :data:`KEEP_BYTES` together."""
    return max(1, KEEP_BYTES // (8 * n_joints * gc.CONFIG_SIZE))


def groups(experiments: Sequence[Experiment]) -> list[tuple[int, int]]:
    """(start, stop) of the consecutive runs that one kernel call takes (:func:`_shared` equal, at
    most :data:`MAX_BATCH_RUNS` runs and :func:`controllers_per_call` distinct controllers)."""
    out, start, seen = [], 0, set()
    for i, ex in enumerate(experiments):
        if i > start and (i - start == MAX_BATCH_RUNS or _shared(ex) != _shared(experiments[start])
                          or (ex.joints not in seen and len(seen) == controllers_per_call(ex.n_joints))):
            out.append((start, i))
            start, seen = i, set()
        seen.add(ex.joints)
    if experiments:
        out.append((start, len(experiments)))
    return out


def run_batch(experiments: Sequence[Experiment]) -> BatchResult:
    """Every experiment run whole by the batch kernel and measured (figures of merit per joint,
    :data:`~fopid.runtime.sim.metrics.METRICS`); see the module's docstring."""
    experiments = list(experiments)
    n = len(experiments)
    if n == 0:
        raise ValueError("run_batch: no experiments")
    nj = experiments[0].n_joints
    status = np.zeros((n, STATUS_SIZE))
    metrics = np.full((n, nj, len(gm.METRICS)), np.nan)
    stopped: list = [None] * n
    kernel_s = 0.0
    for a, b in groups(experiments):
        kernel_s += _call(experiments[a:b], status[a:b], metrics[a:b], _BUFFERS)
        for i in range(a, b):
            stopped[i] = stop_reason(experiments[i], status[i])
    return BatchResult(experiments, status, metrics, stopped, kernel_s)


def _call(exs: list, status: np.ndarray, metrics: np.ndarray, buffers: _Buffers) -> float:
    """One kernel call for a group; returns the seconds the C call took."""
    ex = exs[0]
    m, nj, runs = ex.model, ex.n_joints, len(exs)
    nx, suffix = variant(ex)
    p = np.empty((runs, len(loop_vector(ex))))  # the model's parameters, then the friction or the drive's
    x0 = np.zeros((runs, nx))
    refs = []
    ios, seen = [], {}  # runs that share parameters and I/O settings (a candidate's steps) share their I/O
    for i, e in enumerate(exs):
        key = (id(e.params), e.io, e.drive, e.friction)  # exs holds every params mapping for the whole call: ids stay unique
        if key not in seen:
            seen[key] = (make_io(e), loop_vector(e))
        io, p[i] = seen[key]
        ios.append(io)
        x0[i] = initial_state(e)
        refs.append(reference_config(e.reference, e.q0, e.r))
    io_cfg = np.concatenate([io.cfg for io in ios])
    io_state0 = np.concatenate([io.initial_state() for io in ios])
    ref_cfg = np.concatenate(refs)
    lo = np.array([a for a, _ in ex.joint_limits])
    hi = np.array([b for _, b in ex.joint_limits])
    t = np.arange(ex.samples + 1) * ex.period
    number: dict = {}  # the runs' distinct controllers, numbered in order of first use
    ctrl_of_run = np.array([float(number.setdefault(e.joints, len(number))) for e in exs])
    if len(number) == 1:
        cfg = configuration(tuple(ex.joints), float(ex.period))
    else:
        size = nj * gc.CONFIG_SIZE
        cfg = np.zeros(len(number) * size)
        for joints, k in number.items():
            write_configuration(joints, float(ex.period), cfg[k * size:(k + 1) * size])
    ctrl_state, traj = buffers.get(nj, ex.samples)
    fn = getattr(m._ext(), "closed_loop_batch" + suffix)
    out_status = np.empty(runs * STATUS_SIZE)
    out_metrics = np.empty(runs * nj * len(gm.METRICS))
    t0 = time.perf_counter()
    fn(p.reshape(-1), cfg, ctrl_of_run, io_cfg, io_state0, x0.reshape(-1), ref_cfg, lo, hi, t, runs, len(number),
       int(ios[0].cfg.size), int(refs[0].size), float(ex.period), int(ex.substeps), int(ex.samples), ctrl_state,
       np.empty(io_state0.size // runs), traj, out_status, out_metrics)
    took = time.perf_counter() - t0
    status[:] = out_status.reshape(runs, STATUS_SIZE)
    metrics[:] = out_metrics.reshape(runs, nj, len(gm.METRICS))
    return took
