"""What ``generated/metrics*`` contains: the step-response figures of merit of a run, as one C
implementation that both runtimes and every sweep call (:mod:`fopid.runtime.sim.metrics` checks
them against the specification).

Per joint, from the samples t_k [s] of a step from q0 to r (step s = r - q0, size |s|, or 1 for
no step; e = r - q; h = t_1 - t_0). A joint has **no step** when |s| <= STEP_TOL (1e-9 rad, or m for a
prismatic joint: far below any encoder count, far above the rounding of a trajectory that returns to
its start, e.g. 0.3 sin(pi t) at t = 4 s is 3.7e-17 rad):

- overshoot [%]: max(0, max_k sign(s) (q_k - r)) / |s| 100;
- rise time [s]: t of the first sample with sign(s) (q - q0)/|s| >= 0.9 minus that of >= 0.1;
- settling time [s]: t of the first sample after which |e| <= 2 % |s| for good (0 if always);
- steady-state error [rad]: the mean of e over the last 5 % of the samples (at least one);
- IAE = sum |e_k| h [rad s], ITAE = sum |e_k| t_k h [rad s^2] (rectangle rule);
- peaks: max |u| (command), max |ua| (applied), max |u_k - u_(k-1)|/h [V/s]; energy sum u_k^2 h [V^2 s].

For a trajectory reference (fopid.derive.generators.reference) the step figures keep their meaning
relative to the final value r = r_final; separately (:data:`TRACKING_METRICS`, their own function),
with e_k = r_k - q_k the error to the reference of each sample (rad, or m for a prismatic joint):

- tracking RMS [rad]: sqrt(sum e_k^2 / N) over the N samples; tracking max [rad]: max |e_k|.

Command figures (a separate pass, :data:`COMMAND_METRICS`, after the step figures: it reads the settling
time), per joint, from the commands u_k [V] and the DAC's full scale F [V] (``io.dac_range_v``):

- command noise [V rms]: sqrt(mean_k (u_k - ubar_k)^2), ubar_k the centred moving average of the
  2 NOISE_HALF_WINDOW + 1 samples u_(k-W) .. u_(k+W) (W = NOISE_HALF_WINDOW), over the samples k from
  the settling time on (the last half of the run, k >= rows/2, when the joint has no step or never
  settles) that have a whole window (W <= k <= rows-1-W); no value when none has. What encoder
  quantization and noise put on the amplifier once the response is still;
- command total variation [V/s]: sum_k |u_k - u_(k-1)| / (t_(rows-1) - t_0) over the whole run (0 for
  fewer than two samples);
- chatter [%]: the share of the samples k = 1 .. rows-2 at which the command reverses direction,
  (u_k - u_(k-1)) (u_(k+1) - u_k) < 0, with both steps larger than CHATTER_STEP_FRACTION F in size
  (1 % of the DAC range: 0.1 V on +-10 V), over the whole run (0 for fewer than three samples).

Overshoot, rise and settling time have no value for a joint without a step (|s| <= STEP_TOL), rise time
none when 10 % or 90 % is never reached, settling time none when the last sample is outside the
band; a run without samples has no figures. "No value" is NaN in C and None in Python. A NaN
sample makes every maximum and sum it enters NaN (as numpy's max and sum would).
"""
from __future__ import annotations

from ..codegen import MODULE_TEMPLATES, LIMITS, Binding, scalar
from .description import Module

__all__ = ["CHATTER_STEP_FRACTION", "COMMAND_METRICS", "HEADER_DOC", "METRICS", "MODULE", "NOISE_HALF_WINDOW", "RISE",
           "SETTLING_BAND", "STEP_METRICS", "STEP_TOL", "TAIL_FRACTION", "TRACKING_METRICS", "files"]

#: The step figures per joint (fopid_metrics_step_metrics), in the order of the C output.
STEP_METRICS = ("overshoot_pct", "rise_time_s", "settling_time_s", "steady_state_error_rad", "peak_command_v",
                "peak_applied_v", "peak_voltage_v", "peak_rate_v_per_s", "iae", "itae", "control_energy_v2s")
#: The tracking figures per joint (fopid_metrics_tracking_metrics), after the step figures.
TRACKING_METRICS = ("tracking_rms_rad", "tracking_max_rad")
#: The command's noise, total variation and chatter (fopid_metrics_command_metrics), after the tracking figures.
COMMAND_METRICS = ("command_noise_v_rms", "command_tv_v_per_s", "chatter_pct")
#: Every figure per joint, in the order of the C output (the columns of a sweep's table).
METRICS = STEP_METRICS + TRACKING_METRICS + COMMAND_METRICS
#: The command noise's local mean is centred over 2 NOISE_HALF_WINDOW + 1 samples (11: 11 ms at 1 kHz,
#: long beside a count's flicker, short beside the settled response's own motion).
NOISE_HALF_WINDOW = 5
#: A reversal is chatter when both its steps exceed this fraction of the DAC's full scale (io.dac_range_v).
CHATTER_STEP_FRACTION = 0.01
#: A step |r - q0| at most this [rad, or m] is no step: overshoot, rise and settling time have no value
#: (a trajectory back at its start ends a rounding error away from it, not a step of 1e-17 rad).
STEP_TOL = 1e-9
#: Settling band: a fraction of the step size (2 %).
SETTLING_BAND = 0.02
#: The steady-state error is the mean error over this fraction of the last samples.
TAIL_FRACTION = 0.05
#: The rise time runs from the first sample at RISE[0] of the step to the first at RISE[1].
RISE = (0.1, 0.9)

HEADER_DOC = """Step-response figures of merit of a sampled run, per joint (one pass over the samples).
The samples are rows of a caller-owned array; nothing is allocated or kept."""


def files() -> dict[str, bytes]:
    ctx = dict(metrics=METRICS, step_metrics=STEP_METRICS, tracking_metrics=TRACKING_METRICS, band=SETTLING_BAND,
               step_tol=STEP_TOL,
               tail=TAIL_FRACTION, rise=RISE, max_joints=LIMITS["max_joints"], max_samples=LIMITS["max_samples"],
               command_metrics=COMMAND_METRICS, half_window=NOISE_HALF_WINDOW, chatter_fraction=CHATTER_STEP_FRACTION)
    bindings = [
        Binding("step_metrics",
                [{"name": "t", "size": "rows", "trusted": True}, {"name": "rec", "size": "rows * (Py_ssize_t)width",
                                                                 "trusted": True},
                 {"name": "r", "size": "nj", "trusted": True}, {"name": "q0", "size": "nj", "trusted": True}],
                [{"name": "out", "size": "nj * FOPID_METRICS_COUNT"}],
                [scalar("rows", "long long", 0, "FOPID_METRICS_MAX_ROWS"), scalar("nj", "int", 1, "FOPID_METRICS_MAX_JOINTS"),
                 scalar("width", "int", 1, "INT_MAX"), scalar("q_col", "int", 0, "INT_MAX"),
                 scalar("u_col", "int", 0, "INT_MAX"), scalar("ua_col", "int", 0, "INT_MAX")],
                "Figures of merit per joint of the rows (t, rec) of a run: rec is rows x width, q, u, ua of joint j in "
                "columns q_col + j, u_col + j, ua_col + j."),
        Binding("tracking_metrics",
                [{"name": "rec", "size": "rows * (Py_ssize_t)width", "trusted": True}],
                [{"name": "out", "size": "nj * FOPID_METRICS_COUNT"}],
                [scalar("rows", "long long", 0, "FOPID_METRICS_MAX_ROWS"), scalar("nj", "int", 1, "FOPID_METRICS_MAX_JOINTS"),
                 scalar("width", "int", 1, "INT_MAX"), scalar("q_col", "int", 0, "INT_MAX"),
                 scalar("r_col", "int", 0, "INT_MAX")],
                "Tracking figures per joint (r - q per sample) of the rows rec (rows x width; q and r of joint j in "
                "columns q_col + j, r_col + j) into their places of out; the other figures untouched."),
        Binding("command_metrics",
                [{"name": "t", "size": "rows", "trusted": True}, {"name": "rec", "size": "rows * (Py_ssize_t)width",
                                                                 "trusted": True}],
                [{"name": "out", "size": "nj * FOPID_METRICS_COUNT"}],
                [scalar("rows", "long long", 0, "FOPID_METRICS_MAX_ROWS"), scalar("nj", "int", 1, "FOPID_METRICS_MAX_JOINTS"),
                 scalar("width", "int", 1, "INT_MAX"), scalar("u_col", "int", 0, "INT_MAX"),
                 scalar("full_scale_v", "double")],
                "The command's noise, total variation and chatter per joint into out (after step_metrics, whose "
                "settling time it reads): u of joint j in column u_col + j of rec, the DAC's full scale full_scale_v."),
    ]
    return MODULE.sources("metrics", [], HEADER_DOC, extra_c=MODULE.render("metrics/metrics.c.j2", **ctx).decode(),
                          extra_h=MODULE.render("metrics/metrics.h.j2", **ctx).decode(), extra_bindings=bindings, **ctx)


#: The description of the module (:class:`~fopid.derive.generators.description.Module`).
MODULE = Module(name="metrics",
                summary='The step-response figures of merit of a run, one C implementation for both runtimes and every sweep.',
                templates={**MODULE_TEMPLATES, "metrics/metrics.c.j2": "{module}_api.c", "metrics/metrics.h.j2": "{module}_api.h", "metrics/metrics.py.j2": "{module}.py"},
                build=files,
                casadi=False)
