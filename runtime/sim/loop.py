"""The Python runtime: one closed-loop experiment, sample by sample, over the generated C.

One period (T, default 1 ms) of the loop, in this order (the C runtime does the same):
reference r(t) -> encoders y = measure(q) -> controller u = C(t, r, y) (one generated
call for the three joints) -> DAC / delay / amplifier / load -> plant step over T with
the input held (zero-order hold; one generated call with RK4 substeps). A run stops
early, keeping the samples so far, if the controller fails, the state becomes
non-finite or a joint leaves its limits; ``Run.stopped`` says why, in the same words
as the batch kernel and the C runtime (``fopid.generated.loop``: one table, rendered into their C too).
A bad sample (a measurement the controller's generated rule refuses: NaN, inf, or beyond
``fopid.generated.controller.INPUT_LIMIT``; e.g. the ``encoder_glitch`` fault) is no stop: the
controller leaves its state untouched and commands 0 V, and ``Run.extra["bad_samples"]`` counts
them (as the batch kernel's status does).

Configuration: :mod:`fopid.runtime.sim.config`; trajectory files: :mod:`fopid.runtime.sim.trajectory`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fopid.generated import reference as gref
from fopid.generated import servoio
from fopid.generated.loop import STOP_MESSAGES, stop_message

from ..sim.config import Experiment
from ..sim.controllers import Controllers
from ..sim.drive import encoder_offset, initial_state, plant_vector, variant
from ..sim.friction import friction_of
from ..sim.reference import reference_config
from ..sim.servo_io import ServoIO
from ..sim.units import position_units

__all__ = ["Run", "STOP_MESSAGES", "make_io", "run_python"]


@dataclass
class Run:
    """Samples of one run: t [s]; r (the reference of each sample), q [rad]; qd [rad/s]; y measured [rad]; u controller output [V];
    ua applied plant input [V]. ``stopped`` is None or the reason the run ended early."""

    experiment: Experiment
    t: np.ndarray
    r: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    y: np.ndarray
    u: np.ndarray
    ua: np.ndarray
    stopped: str | None = None
    extra: dict = field(default_factory=dict)


def make_io(ex: Experiment) -> ServoIO:
    """The servo I/O chain of an experiment: per joint its gear ratio (encoders on the motor
    shaft, or on the link: ``io.encoder_side``), amplifier gain and torque-to-input factor, from the model
    at the run's parameters; the encoders read the motor side of a two-inertia joint (runtime/sim/drive.py)."""
    m, p = ex.model, ex.model.parameters(**ex.params)
    return ServoIO(ex.io, m.gear_ratio(p), m.amplifier_gain(p), m.voltage_scale(p), channels=ex.n_joints,
                   encoder_offset=encoder_offset(ex))


def run_python(ex: Experiment, controller=None) -> Run:
    """Run an experiment in the Python runtime (one generated controller call and one
    generated plant-step call per period).

    Parameters
    ----------
    ex : Experiment
        The validated config (:func:`load_experiment`).
    controller : object, optional
        Another object with the :class:`~fopid.runtime.sim.controllers.Controllers` ``step(t, r, y, u)``
        in place of the config's (an exported controller, for its closed-loop check).

    Returns
    -------
    Run
        t [s], q [rad, m for a prismatic joint], qd, u [V], the commands before saturation, and
        ``stopped`` (None, or why the run ended early).
    """
    n, h, nj = ex.samples, ex.period, ex.n_joints
    plant = ex.model
    params = plant_vector(ex)
    ctrl = Controllers(list(ex.joints), h) if controller is None else controller
    io = make_io(ex)
    nx, suffix = variant(ex)
    x, x_next = initial_state(ex), np.zeros(nx)
    ref_cfg = reference_config(ex.reference, ex.q0, ex.r)
    r = np.empty(nj)
    rec = np.empty((n + 1, 6 * nj))  # q, qd, y, u, ua, r per sample
    t_arr = np.arange(n + 1) * h
    y, u, ua = np.zeros(nj), np.zeros(nj), np.zeros(nj)
    lo = np.array([lim[0] for lim in ex.joint_limits])
    hi = np.array([lim[1] for lim in ex.joint_limits])
    jout = np.zeros(1)
    # the generated plant step, called directly: its arguments are validated here, once. Without a drive
    # the step with friction (the frictionless one when fr is 0); the drive variant has no friction
    # (runtime/sim/drive.py refuses the combination)
    if ex.drive is None:
        rigid = getattr(plant._ext(), "plant_step_friction" + suffix)
        fr = friction_of(ex).vector()
        step = lambda x, u, p, h, s, xn: rigid(x, u, p, fr, h, s, xn)  # noqa: E731
    else:
        step = getattr(plant._ext(), "plant_step" + suffix)
    substeps = int(ex.substeps)
    stopped, last, bad = None, n, 0
    for k in range(n + 1):
        t = k * h
        gref.evaluate(ref_cfg, t, r)  # r(t): the same generated C as the batch kernel's
        io.measure(x, t, y)
        try:
            bad += bool(ctrl.step(t, r, y, u))
        except FloatingPointError:
            stopped, last = stop_message("controller_nonfinite", t=t), k - 1
            break
        except OverflowError:
            stopped, last = stop_message("controller_capacity", t=t), k - 1
            break
        except ValueError:
            stopped, last = stop_message("controller_error", t=t), k - 1
            break
        io.actuate(u, t, ua)
        row = rec[k]
        row[0:2 * nj] = x[:2 * nj]
        row[2 * nj:3 * nj] = y
        row[3 * nj:4 * nj] = u
        row[4 * nj:5 * nj] = ua
        row[5 * nj:6 * nj] = r
        if k == n:
            break
        try:
            step(x, ua, params, h, substeps, x_next)
        except (FloatingPointError, ValueError):  # non-finite state, or a non-finite input
            stopped, last = stop_message("diverged", t=t), k
            break
        x, x_next = x_next, x
        j = servoio.first_outside(lo, hi, x[:nj], jout)  # the same C rule as the C runtime's
        if j >= 0:
            stopped, last = stop_message("joint_limit", joint=j + 1, lo=lo[j], hi=hi[j], t=t + h, q=x[j], unit=position_units(plant)[j]), k
            break
    m = last + 1
    rec = rec[:m]
    cols = lambda i: rec[:, i * nj:(i + 1) * nj].copy()  # noqa: E731
    return Run(ex, t_arr[:m], cols(5), cols(0), cols(1), cols(2), cols(3), cols(4), stopped,
               {"bad_samples": bad} if bad else {})
