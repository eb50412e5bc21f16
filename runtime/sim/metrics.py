"""Step-response figures of merit per joint, checked against the run's specification.

The specification (:mod:`fopid.runtime.sim.spec`) defaults to paper 000's, Sections V and
VIII: overshoot < 2 %, settling time < 1 s, null steady-state error, "null" taken as
|e_ss| <= 1e-3 rad (0.06 deg, a few encoder counts at the joint), e_ss the mean error
over the last 5 % of the run.
"""
from __future__ import annotations

import numpy as np

from fopid.generated import metrics as gm

from ..sim.friction import friction_of
from ..sim.hunting import hunting_threshold_rad, run_hunting
from ..sim.servo_io import IOSettings
from ..sim.spec import Specification, check, has_step

__all__ = ["HUNTING_KEYS", "METRICS", "COMMAND_METRICS", "SETTLING_BAND", "TRACKING_METRICS", "DEFAULT_FULL_SCALE_V",
           "step_metrics", "joint_step_metrics", "figures",
           "specification", "run_metrics", "measured"]

#: The figures of :func:`step_metrics`, per joint (the columns of a sweep's table); their definitions
#: and the settling band (2 % of the step) are the generated C's (:mod:`fopid.derive.generators.metrics`).
METRICS = gm.METRICS
SETTLING_BAND = gm.SETTLING_BAND
#: The per-joint keys :func:`run_metrics` adds for a run with friction (runtime/sim/hunting.py).
HUNTING_KEYS = ("limit_cycle_amplitude_rad", "limit_cycle_period_s", "hunting")
#: The tracking figures (RMS and max of r - q over the run, r the reference of each sample), after the step's.
TRACKING_METRICS = gm.TRACKING_METRICS
#: The command's noise [V rms], total variation [V/s] and chatter [%], the last of METRICS (definitions:
#: :mod:`fopid.derive.generators.metrics`; the chatter threshold is 1 % of the DAC's range).
COMMAND_METRICS = gm.COMMAND_METRICS
#: The DAC range [V] the chatter threshold is a fraction of when none is given (io.dac_range_v's default).
DEFAULT_FULL_SCALE_V = IOSettings.dac_range_v


def step_metrics(t, q, r: float, q0: float, u, ua=None, full_scale_v: float = DEFAULT_FULL_SCALE_V) -> dict:
    """Figures of merit of one joint's step from q0 to r [rad], sampled at t [s]:

    overshoot [%], 10-90 % rise time [s], 2 % settling time [s] (the first sample after
    which |r - q| stays within 2 % of the step), steady-state error [rad] (mean error
    over the last 5 % of the samples), IAE [rad s] and ITAE [rad s^2] (rectangle rule),
    and the peak voltages: ``peak_command_v`` (the controller's output u),
    ``peak_applied_v`` (what reached the plant, ua; equal to the command when ua is not
    given) and ``peak_voltage_v`` (= ``peak_command_v``, kept for scripts that read it),
    the peak rate of the command max |u[k] - u[k-1]| / T [V/s] and the control energy
    sum u^2 T [V^2 s]; the command's noise about its centred 11-sample mean after settling
    ``command_noise_v_rms`` [V], its total variation per second ``command_tv_v_per_s`` [V/s] and
    ``chatter_pct``, the share of samples at which it reverses with both steps above 1 % of
    ``full_scale_v`` (the DAC's range [V]).
    A run without samples (stopped at its first sample) has no figures (None)."""
    q, u = np.asarray(q, dtype=float), np.asarray(u, dtype=float)
    ua = u if ua is None else np.asarray(ua, dtype=float)
    return joint_step_metrics(t, q[:, None], [r], [q0], u[:, None], ua[:, None], full_scale_v)[0]


def joint_step_metrics(t, q, r, q0, u, ua, full_scale_v: float = DEFAULT_FULL_SCALE_V, r_samples=None) -> list[dict]:
    """:func:`step_metrics` of every joint at once: q, u, ua of shape (samples, joints), r (the final
    values) and q0 one value per joint, ``full_scale_v`` the DAC's range [V]; the generated C's passes
    over the samples (sweeps measure every run in the batch kernel alike). The tracking figures are
    against ``r_samples`` (samples x joints: the reference of each sample), the constant r when not given."""
    t = np.ascontiguousarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    rows, nj = q.shape
    if t.shape != (rows,):
        raise ValueError(f"step metrics: {t.size} times for {rows} samples")
    rec = np.empty((rows, 4 * nj))
    rec[:, :nj], rec[:, nj:2 * nj], rec[:, 2 * nj:3 * nj] = q, u, ua  # one row per sample, as the kernel writes them
    rec[:, 3 * nj:] = np.asarray(r, dtype=float) if r_samples is None else r_samples
    out = np.empty((nj, len(METRICS)))
    gm.step_metrics(t, rec, np.asarray(r, dtype=float), np.asarray(q0, dtype=float), 0, nj, 2 * nj, out)
    gm.tracking_metrics(rec, 0, 3 * nj, out)
    gm.command_metrics(t, rec, nj, full_scale_v, out)  # reads the settling time step_metrics wrote
    return [figures(row) for row in out.tolist()]


def figures(row) -> dict:
    """One joint's figures from the generated C's output row (:data:`METRICS` order; NaN: no value,
    None here)."""
    return {k: None if v != v else v for k, v in zip(METRICS, row)}


def specification(m: dict, spec: Specification | None = None, step: bool = True) -> dict:
    """Each clause of ``spec`` (paper 000's by default) on one joint's metrics, with margins; ``step``: the
    joint has a step (without one the step clauses are not applicable: :func:`fopid.runtime.sim.spec.check`)."""
    return check(spec or Specification(), m, step)


def run_metrics(run) -> dict:
    """A run's metrics.json: per joint the step figures of the generated C (overshoot [%], rise,
    peak and settling times [s], steady-state error, IAE, ITAE, energy; relative to the reference's
    final value r), the tracking figures (RMS and max of r(t) - q over the run [rad, m for a prismatic
    joint]) and their verdicts against the experiment's specification.

    Parameters
    ----------
    run : Run
        A closed-loop run (:func:`~fopid.runtime.sim.loop.run_python` or
        :func:`~fopid.runtime.sim.kernel.run_kernel`).

    Returns
    -------
    dict
        ``experiment``, ``samples``, ``stopped``, ``specification`` and ``joints`` (see :func:`measured`).
        With friction in the plant (``[friction]``) each joint also has the hunting figures of
        :func:`~fopid.runtime.sim.hunting.run_hunting`: ``limit_cycle_amplitude_rad``,
        ``limit_cycle_period_s`` and ``hunting`` (None without an encoder resolution to judge it by);
        a frictionless run's metrics.json is unchanged.
    """
    ex = run.experiment
    joints = joint_step_metrics(run.t, run.q, ex.r, ex.q0, run.u, run.ua, ex.io.dac_range_v, r_samples=run.r)
    if friction_of(ex).active and run.t.size:
        _add_hunting(run, joints)
    return measured(run.experiment, int(run.t.size), run.stopped, joints, run.extra.get("bad_samples", 0))


def _add_hunting(run, joints: list[dict]) -> None:
    ex = run.experiment
    try:
        thr = hunting_threshold_rad(ex)
    except ValueError:  # no encoder counts: the figures without a verdict
        thr = None
    for m, lc in zip(joints, run_hunting(run, thr if thr is not None else [1.0] * len(joints))):
        m.update({k: lc[k] for k in HUNTING_KEYS})
        if thr is None:
            m["hunting"] = None


def measured(ex, samples: int, stopped: str | None, joints: list[dict], bad_samples: int = 0) -> dict:
    """A run's metrics.json: its joints' figures, each checked against the experiment's specification
    (paper 000's by default), and ``bad_samples`` when the controller met any (samples its bad-sample
    rule refused, commanding 0 V; the key is absent for a run without one). A joint whose reference ends
    at its start (no step, :func:`fopid.runtime.sim.spec.has_step`) has its step clauses not applicable."""
    spec = getattr(ex, "spec", None) or Specification()
    steps = has_step(ex.r, ex.q0) if joints else []
    for m, st in zip(joints, steps):
        m["specification"] = specification(m, spec, bool(st))
    out = {"experiment": ex.name, "samples": samples, "stopped": stopped, "specification": spec.as_dict(),
           "joints": joints}
    if bad_samples:
        out["bad_samples"] = int(bad_samples)
    return out
