"""Iso-damping, measured: the overshoot of a design under plant-gain changes, exact and on the rig.

The claim of a flat-phase design (Monje et al. 2008; Chen, Dou, Vinagre & Monje 2006) is that the
phase margin, and so the step overshoot, stays nearly constant when the plant gain changes. Here it is
measured, never assumed:

- **exact FO closed loop** (:func:`lti_overshoots`): the unit step of k L/(1 + k L) for each plant gain
  factor k in :data:`GAINS` (x0.5 ... x2), by fopid's convolution quadrature
  (:func:`fopid.runtime.lti.step`); a gain at which the loop is unstable (argument principle) has no
  overshoot (None);
- **the nonlinear realistic rig** (:func:`rig_overshoots`): the config's experiment (saturation, DAC,
  encoder, delay, gravity, coupling) with the amplifier gain K_A (the model's ``K_A``; for a model
  without one, the servo gain ``K_E``) scaled by each k, every run in one call of the batch kernel
  (:func:`fopid.runtime.sim.kernel.run_kernel`), the overshoot per joint from the run's metrics.

The verdict (:func:`verdict`): iso-damping **holds** for a design when its overshoot spread (max - min
over the gains) is at most :data:`SPREAD_PP` percentage points **and** smaller than that of the integer
PID designed to the same crossover and phase margin; otherwise it does not hold.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..sim.verdicts import Criterion, all_of

__all__ = ["GAINS", "SPREAD_PP", "GAIN_PARAMETERS", "step_grid", "lti_overshoots", "gain_parameter",
           "rig_overshoots", "spread", "verdict"]

#: Plant gain factors of the measurement (x0.5 ... x2, nine, log-spaced).
GAINS = tuple(float(k) for k in np.round(np.geomspace(0.5, 2.0, 9), 6))
#: The criterion's largest overshoot spread over GAINS [percentage points].
SPREAD_PP = 5.0
#: Parameters scaled on the rig, by preference: the amplifier gain, else the servo gain.
GAIN_PARAMETERS = ("K_A", "K_E")


def step_grid(wc: float, period: float | None, periods: float = 12.0, per_period: int = 400,
              delays=(), name: str = "delay") -> np.ndarray:
    """A uniform time grid from 0 for the exact steps: ``periods`` periods of w_c [s]; for a sampled loop a
    step of half the sampling period (the half-sample hold delay must be a whole number of steps); for a
    continuous plant with ``delays`` [s], the step shortened to a whole fraction of the shortest one (the
    exact step needs every delay to be a whole number of steps)."""
    from ..lti.timeresp import MAX_POINTS

    t_end = periods * 2 * math.pi / wc
    if period:
        h = period / 2
        n = int(min(math.ceil(t_end / h), 2 ** 19))
    else:
        n = periods * per_period
        h = t_end / n
        tau = min((float(d) for d in delays if d > 0), default=0.0)
        if tau:
            h = tau / math.ceil(tau / h - 1e-9)
            n = int(math.ceil(t_end / h - 1e-9))
            if n + 1 > MAX_POINTS:
                raise ValueError(f"{name}: {tau:g} s is too short for the step over {t_end:.4g} s ({periods:g} periods "
                                 f"of --wc {wc:g} rad/s): whole steps of it take {n + 1} samples; allowed: at most "
                                 f"{MAX_POINTS} (a delay >= {t_end / (MAX_POINTS - 1):.3g} s, or none)")
    return h * np.arange(int(n) + 1)


def lti_overshoots(L, t, gains=GAINS) -> list[float | None]:
    """Overshoot [%] of the unit step of k L/(1 + k L) for each k (None where that loop is unstable)."""
    from ..lti.fotf import feedback
    from ..lti.timeresp import step, step_info

    out = []
    for k in gains:
        T = feedback(k * L)
        try:
            stable = bool(T.is_stable(method="argument"))
        except ValueError:
            stable = False
        if not stable:
            out.append(None)
            continue
        y = step(T, t)
        out.append(step_info(t, y, 1.0).overshoot_pct)
    return out


def gain_parameter(model) -> str:
    """The model parameter that scales the plant gain on the rig (:data:`GAIN_PARAMETERS`)."""
    for name in GAIN_PARAMETERS:
        if name in model.PARAMETER_NAMES:
            return name
    raise ValueError(f"model {model.MODEL_NAME!r} has none of the gain parameters {', '.join(GAIN_PARAMETERS)}: "
                     "the rig's plant gain cannot be varied")


def rig_overshoots(ex, gains=GAINS) -> dict:
    """The config's experiment with the plant gain (:func:`gain_parameter`) scaled by each k, in the batch
    kernel. Returns {"parameter", "base", "gains", "overshoot_pct": [[per joint] per gain],
    "stopped": [reason or None per gain], "peak_command_v": [[per joint] per gain]}."""
    from ..sim.kernel import run_kernel
    from ..sim.metrics import run_metrics

    name = gain_parameter(ex.model)
    base = float(ex.params.get(name, ex.model.DEFAULTS[name]))
    over, stopped, peak = [], [], []
    for k in gains:
        params = {**ex.params, name: base * k}
        ex.model.parameters(**params)  # the model's own bounds
        run = run_kernel(replace(ex, params=params))
        met = run_metrics(run)
        stopped.append(run.stopped)
        over.append([None if run.stopped else m["overshoot_pct"] for m in met["joints"]])
        peak.append([m["peak_command_v"] for m in met["joints"]])
    return {"parameter": name, "base": base, "gains": list(gains), "overshoot_pct": over, "stopped": stopped,
            "peak_command_v": peak}


def spread(values) -> float | None:
    """max - min [percentage points]; None when a value is missing (an unstable or stopped run)."""
    if not values or any(v is None for v in values):
        return None
    return float(max(values) - min(values))


def verdict(label: str, fo_values, pid_values, where: str) -> dict:
    """The report row: iso-damping holds for ``label`` iff its overshoot spread <= SPREAD_PP and is smaller
    than the integer PID's (same w_c and phi_m); a missing spread (unstable or stopped) fails the clause."""
    s_fo, s_pid = spread(fo_values), spread(pid_values)
    fmt = lambda v: "n/a (unstable or stopped at some gain)" if v is None else f"{v:.2f} pp"  # noqa: E731
    gap = None if s_fo is None or s_pid is None else s_fo - s_pid
    row = all_of(f"iso-damping of the {label} ({where}, plant gain x{GAINS[0]:g} ... x{GAINS[-1]:g})",
                 f"overshoot spread {fmt(s_fo)} (integer PID at the same w_c and phi_m: {fmt(s_pid)}); overshoots "
                 + ", ".join("n/a" if v is None else f"{v:.1f}" for v in fo_values) + " %",
                 [("spread", s_fo, Criterion("overshoot spread", "<=", SPREAD_PP, "pp")),
                  ("smaller than the PID's", gap, Criterion("spread - PID spread", "<", 0.0, "pp"))])
    row["verdict"] = "iso-damping holds" if row["verdict"] == "holds" else row["verdict"].replace(
        "does not hold", "iso-damping does not hold")
    row["spread_pp"], row["pid_spread_pp"] = s_fo, s_pid
    return row
