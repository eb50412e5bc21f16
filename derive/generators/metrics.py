"""What ``generated/metrics*`` contains: the step-response figures of merit of a run, as one C
implementation that both runtimes and every sweep call (:mod:`fopid.runtime.sim.metrics` checks
them against the specification).

Per joint, from the samples t_k [s] of a step from q0 to r (step s = r - q0, size |s|, or 1 for
s = 0; e = r - q; h = t_1 - t_0):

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

Overshoot, rise and settling time have no value for a joint without a step (s = 0), rise time
none when 10 % or 90 % is never reached, settling time none when the last sample is outside the
band; a run without samples has no figures. "No value" is NaN in C and None in Python. A NaN
sample makes every maximum and sum it enters NaN (as numpy's max and sum would).
"""
from __future__ import annotations

from ..codegen import MODULE_TEMPLATES, LIMITS, Binding, scalar
from .description import Module

__all__ = ["HEADER_DOC", "METRICS", "MODULE", "RISE", "SETTLING_BAND", "STEP_METRICS", "TAIL_FRACTION",
           "TRACKING_METRICS", "files"]

#: The step figures per joint (fopid_metrics_step_metrics), in the order of the C output.
STEP_METRICS = ("overshoot_pct", "rise_time_s", "settling_time_s", "steady_state_error_rad", "peak_command_v",
                "peak_applied_v", "peak_voltage_v", "peak_rate_v_per_s", "iae", "itae", "control_energy_v2s")
#: The tracking figures per joint (fopid_metrics_tracking_metrics), after the step figures.
TRACKING_METRICS = ("tracking_rms_rad", "tracking_max_rad")
#: Every figure per joint, in the order of the C output (the columns of a sweep's table).
METRICS = STEP_METRICS + TRACKING_METRICS
#: Settling band: a fraction of the step size (2 %).
SETTLING_BAND = 0.02
#: The steady-state error is the mean error over this fraction of the last samples.
TAIL_FRACTION = 0.05
#: The rise time runs from the first sample at RISE[0] of the step to the first at RISE[1].
RISE = (0.1, 0.9)

HEADER_DOC = """Step-response figures of merit of a sampled run, per joint (one pass over the samples).
The samples are rows of a caller-owned array; nothing is allocated or kept."""


def files() -> dict[str, bytes]:
    ctx = dict(metrics=METRICS, step_metrics=STEP_METRICS, tracking_metrics=TRACKING_METRICS, band=SETTLING_BAND, tail=TAIL_FRACTION, rise=RISE, max_joints=LIMITS["max_joints"],
               max_samples=LIMITS["max_samples"])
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
    ]
    return MODULE.sources("metrics", [], HEADER_DOC, extra_c=MODULE.render("metrics/metrics.c.j2", **ctx).decode(),
                          extra_h=MODULE.render("metrics/metrics.h.j2", **ctx).decode(), extra_bindings=bindings, **ctx)


#: The description of the module (:class:`~fopid.derive.generators.description.Module`).
MODULE = Module(name="metrics",
                summary='The step-response figures of merit of a run, one C implementation for both runtimes and every sweep.',
                templates={**MODULE_TEMPLATES, "metrics/metrics.c.j2": "{module}_api.c", "metrics/metrics.h.j2": "{module}_api.h", "metrics/metrics.py.j2": "{module}.py"},
                build=files,
                casadi=False)
