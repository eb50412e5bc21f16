"""A step-response specification: clauses on the figures of merit, checked with margins.

The default is paper 000's (Rojas-Moreno & Jara-Sandoval, Sections V and VIII):
overshoot < 2 %, 2 % settling time < 1 s and a null steady-state error, taken as
|e_ss| <= 1e-3 rad. A config's ``[spec]`` table (or ``fopid tune spec`` flags) sets
others, including a limit on the peak command voltage and on its rate of change, and on what
the command does to the amplifier: its noise about its local mean after settling
(``command_noise_v_rms``), its total variation per second (``command_tv_v_per_s``) and its
chatter, the share of samples at which it reverses with steps above 1 % of the DAC range
(``chatter_pct``; definitions in :mod:`fopid.derive.generators.metrics`). Those three are off in a
plain ``fopid simulate`` unless the config's ``[spec]`` sets them; the design paths add default
limits of their own (:data:`fopid.runtime.design.DESIGN_COMMAND_LIMITS`).

A clause is a :class:`~fopid.runtime.sim.verdicts.Criterion` on one figure of
:func:`~fopid.runtime.sim.metrics.step_metrics`; its *margin* is ``limit - value`` in the
figure's unit (positive: met with room to spare) and its *violation* the relative
excess ``max(0, value - limit) / limit`` (the tuner's constraint, dimensionless, so
no clause needs a weight).

**No step, not applicable.** A joint whose reference ends where it starts (|r_final - q0| <=
:data:`fopid.generated.metrics.STEP_TOL`, 1e-9 rad: a joint held at its pose, a trajectory back at its
start) has no overshoot or settling time (the generated metrics give none), so the step clauses
(:data:`STEP_CLAUSES`) are *not applicable* to it: neither met nor failed (``holds: null``,
``applicable: false`` in metrics.json), and they leave ``meets_specification`` to the other clauses
(steady-state error, tracking, command), which still apply.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import NamedTuple

from fopid.generated import metrics as gm

from ..sim.verdicts import Criterion

__all__ = ["PAPER_SPEC", "Clause", "CLAUSES", "STEP_CLAUSES", "Specification", "clause_value", "check", "has_step",
           "meets_each", "violation"]

#: Paper 000's specification (Sections V and VIII).
PAPER_SPEC = {"overshoot_pct": 2.0, "settling_time_s": 1.0, "steady_state_error_rad": 1e-3}

class Clause(NamedTuple):
    """One clause of a specification: the figure of step_metrics it bounds, the comparison, the
    unit, what it says, the ``fopid tune spec`` flag that sets it, and the largest limit a config
    may give (the schema's range is (0, upper])."""

    figure: str
    op: str
    unit: str
    text: str
    flag: str
    upper: float


#: The clauses by config key (``[spec]``), the one place that lists them: the config schema, the
#: dataclass below and the command-line flags are built from this table.
CLAUSES = {
    "overshoot_pct": Clause("overshoot_pct", "<", "%", "overshoot", "--spec-overshoot", 1e4),
    "settling_time_s": Clause("settling_time_s", "<", "s", "2 % settling time", "--spec-settling", 1e6),
    "steady_state_error_rad": Clause("steady_state_error_rad", "<=", "rad", "|steady-state error|", "--spec-ess", 1e3),
    "peak_voltage_v": Clause("peak_command_v", "<=", "V", "peak command voltage", "--spec-peak-voltage", 1e4),
    "peak_rate_v_per_s": Clause("peak_rate_v_per_s", "<=", "V/s", "peak rate of the command", "--spec-peak-rate", 1e9),
    # r(t) - q over the run, for a trajectory reference (a step's too); rad, or m for a prismatic joint
    "tracking_rms_rad": Clause("tracking_rms_rad", "<=", "rad", "RMS tracking error", "--spec-tracking-rms", 1e3),
    "tracking_max_rad": Clause("tracking_max_rad", "<=", "rad", "peak tracking error", "--spec-tracking-max", 1e3),
    # what the command does to the amplifier (issue 28.3): noise after settling, total variation, chatter
    "command_noise_v_rms": Clause("command_noise_v_rms", "<=", "V", "command noise (rms about its 11-sample mean "
                                  "after settling)", "--spec-command-noise", 1e4),
    "command_tv_v_per_s": Clause("command_tv_v_per_s", "<=", "V/s", "command total variation per second",
                                 "--spec-command-tv", 1e9),
    "chatter_pct": Clause("chatter_pct", "<=", "%", "chatter (command reversals with steps > 1 % of the DAC range)",
                          "--spec-chatter", 100.0),
}


#: The clauses on figures only a step has: not applicable to a joint without one (module docstring).
STEP_CLAUSES = ("overshoot_pct", "settling_time_s")


def has_step(r, q0):
    """Whether a joint steps, |r - q0| > :data:`fopid.generated.metrics.STEP_TOL` [rad or m] (the generated
    metrics' rule); r the reference's final value. Scalars or numpy arrays (elementwise)."""
    import numpy as np

    return np.abs(np.asarray(r, dtype=float) - np.asarray(q0, dtype=float)) > gm.STEP_TOL


@dataclass(frozen=True)
class Specification:
    """Limits of one joint's step response; ``None``: the clause is not part of the spec.
    Units: overshoot %, settling s, steady-state error rad, peak voltage V, rate V/s, tracking errors rad,
    command noise V rms, total variation V/s, chatter % of the samples."""

    overshoot_pct: float | None = PAPER_SPEC["overshoot_pct"]
    settling_time_s: float | None = PAPER_SPEC["settling_time_s"]
    steady_state_error_rad: float | None = PAPER_SPEC["steady_state_error_rad"]
    peak_voltage_v: float | None = None
    peak_rate_v_per_s: float | None = None
    tracking_rms_rad: float | None = None
    tracking_max_rad: float | None = None
    command_noise_v_rms: float | None = None
    command_tv_v_per_s: float | None = None
    chatter_pct: float | None = None

    def __post_init__(self):
        if [f.name for f in fields(self)] != list(CLAUSES):
            raise TypeError("Specification's fields must be the keys of CLAUSES, in order")
        for f in fields(self):
            v = getattr(self, f.name)
            if v is not None and not v > 0:
                raise ValueError(f"spec.{f.name}: {v!r} is out of range; allowed: > 0 {CLAUSES[f.name].unit}")

    def clauses(self) -> dict[str, Criterion]:
        """The active clauses, each as the criterion that decides it."""
        # getattr, not asdict: asdict deep-copies, and sweeps check every joint of every run
        return {k: Criterion(c.text, c.op, v, c.unit) for k, c in CLAUSES.items() if (v := getattr(self, k)) is not None}

    def text(self) -> str:
        return ", ".join(c.text() for c in self.clauses().values())

    def as_dict(self) -> dict:
        return {k: v for k in CLAUSES if (v := getattr(self, k)) is not None}


def clause_value(clause: str, m: dict):
    """The figure a clause bounds, from one joint's metrics (|e_ss| for the steady-state clause)."""
    v = m.get(CLAUSES[clause].figure)
    if v is not None and clause == "steady_state_error_rad":
        v = abs(v)
    return v


def check(spec: Specification, m: dict, step: bool = True) -> dict:
    """Each active clause on one joint's metrics: ``{clause: {value, limit, margin, holds}}`` plus
    ``meets_specification``. A figure that is missing (a run that stopped, a response that never
    settled) does not meet its clause. ``step``: whether the joint has a step (:func:`has_step`); without
    one the step clauses are not applicable (``holds`` None, ``applicable`` False) and do not count."""
    out = {}
    for k, crit in spec.clauses().items():
        v = clause_value(k, m)
        if not step and k in STEP_CLAUSES:
            out[k] = {"value": v, "limit": crit.threshold, "margin": None, "holds": None, "applicable": False}
            continue
        out[k] = {"value": v, "limit": crit.threshold, "margin": None if v is None else crit.threshold - v,
                  "holds": crit.holds(v)}
    out["meets_specification"] = all(c["holds"] for c in out.values() if c.get("applicable", True))
    return out


def meets_each(spec: Specification, figures, step=None) -> "np.ndarray":
    """``check(spec, m, step)["meets_specification"]`` of many joints' metrics at once: ``figures`` maps
    each figure of step_metrics to an array (NaN: missing); ``step`` a bool array of the same shape (None:
    every joint steps); the result has the arrays' shape."""
    import numpy as np

    ok = np.ones(np.shape(next(iter(figures.values()))), dtype=bool)  # no clause: met (as all([]))
    for k, crit in spec.clauses().items():
        holds = crit.holds_each(clause_value(k, figures))
        if step is not None and k in STEP_CLAUSES:
            holds = holds | ~np.asarray(step, dtype=bool)  # not applicable without a step
        ok &= holds
    return ok


def violation(spec: Specification, m: dict, missing: float) -> dict[str, float]:
    """Relative excess of each active clause (0 when met), ``missing`` for a missing figure."""
    out = {}
    for k, crit in spec.clauses().items():
        v = clause_value(k, m)
        out[k] = missing if v is None else max(0.0, (v - crit.threshold) / crit.threshold)
    return out
