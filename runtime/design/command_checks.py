"""What a design's command does to the amplifier, for the exact-loop designs (``fopid tune freq``,
``fopid tune relay``): the noise sensitivity |C S|, the controller's gain at Nyquist and the rig run's
command noise and chatter, each a computed number against a stated criterion (issue 28.3).

With L = C P and S = 1/(1 + L), measurement noise n enters the command as u = -C S n, so the
**noise sensitivity peak** is max_w |C(jw) S(jw)| [V/rad] over the design's analysis range (up to just
below Nyquist, pi/h, for a sampled loop), C the designed law and P the design plant (with the sampled
loop's hold and delay). Measurement noise of amplitude a [rad] at the peak's frequency gives a command
of rms |C S|_peak a / sqrt 2 [V]; its criterion is the design path's command-noise limit
(:data:`fopid.runtime.design.DESIGN_COMMAND_LIMITS`, ``--spec-command-noise``).

The **gain at Nyquist** |C(e^{j pi})| [V/rad] is the implemented discrete law's (what ``fopid simulate``
runs) at w = pi/h: a measurement flickering by +-a from sample to sample (one encoder count, 2a = q)
makes the command step by 2 a |C(e^{j pi})| every sample, which is chatter when the steps exceed the
chatter threshold (1 % of the DAC range, :data:`fopid.generated.metrics.CHATTER_STEP_FRACTION`); its
criterion: 2 a |C(e^{j pi})| <= that threshold.

a is half an encoder count at the joint, q/2 = pi/(gear counts_per_rev), or sqrt 2 sigma for encoder
noise of std sigma [rad] when that is larger (ideal I/O: sigma only; neither: a = 0, both criteria hold).

The rig's own command noise and chatter (metrics.json's ``command_noise_v_rms``, ``chatter_pct``) are
judged against the same limits; a design whose rig run misses either is not a design (exit 3).
"""
from __future__ import annotations

import math

import numpy as np

from fopid.generated import metrics as gm

from . import DESIGN_COMMAND_LIMITS, DesignError
from ..sim.numtext import num
from ..sim.spec import CLAUSES, Specification
from ..sim.verdicts import Criterion, judge

__all__ = ["noise_amplitude", "noise_sensitivity", "nyquist_gain", "command_limits", "command_verdicts", "rig_failures"]


def noise_amplitude(ex, j: int) -> float:
    """a [rad] of joint j (module docstring): half an encoder count at the joint, or sqrt 2 sigma of
    the encoder noise when that is larger; 0 on ideal I/O without noise."""
    io = ex.io
    half_count = 0.0
    if not io.ideal and io.encoder_counts_per_rev:
        gear = ex.model.gear_ratio(ex.model.parameters(**ex.params))[j]
        half_count = math.pi / (abs(gear) * io.encoder_counts_per_rev)
    return max(half_count, math.sqrt(2.0) * float(io.noise_std_rad or 0.0))


def noise_sensitivity(C, plant, wc: float) -> dict:
    """max |C S| of a design [V/rad], S = 1/(1 + C P), over ``plant.analysis_range(wc)`` (a log grid of
    200 points per decade, then a bounded search around its largest point: fopid.runtime.lti.freq's
    sup_magnitude), with the frequency where it peaks and the range."""
    from ..lti.freq import sup_magnitude

    lo, hi = plant.analysis_range(wc)

    def cs(w):
        c = C.freqresp(np.asarray(w, dtype=float))
        return c / (1.0 + c * plant.response(w))

    peak, at = sup_magnitude(cs, lo, hi)
    return {"peak_v_per_rad": float(peak), "at_rad_s": float(at), "range_rad_s": [float(lo), float(hi)]}


def nyquist_gain(impl, period: float) -> float:
    """|C(e^{j pi})| of the implemented discrete law [V/rad] (fopid.runtime.lti.implemented_tf's
    controller_response at w = pi/h)."""
    return float(abs(impl.controller_response(np.array([math.pi / period]))[0]))


def command_limits(spec: Specification | None = None, noise: float | None = None, chatter: float | None = None) -> dict:
    """The command limits of a design, as ``tune spec`` sets them: :data:`DESIGN_COMMAND_LIMITS`, the
    config's ``[spec]`` (``spec``) on top, the flags given on top of that; a flag out of range is a
    DesignError naming it."""
    out = dict(DESIGN_COMMAND_LIMITS)
    for key in out:
        if spec is not None and getattr(spec, key) is not None:
            out[key] = float(getattr(spec, key))
    for key, v in (("command_noise_v_rms", noise), ("chatter_pct", chatter)):
        if v is None:
            continue
        c = CLAUSES[key]
        if not 0 < v <= c.upper:  # the config schema's range, named as the flag
            raise DesignError(f"{c.flag}: {v:g} is out of range; allowed: 0 < value <= {c.upper:g} {c.unit}")
        out[key] = float(v)
    return out


def command_verdicts(j: int, label: str, cs: dict | None, nyq: float | None, a: float, full_scale_v: float,
                     rig: dict | None, limits: dict) -> list[dict]:
    """The verdict rows of joint j (0-based) of a design ``label``: the rig's chatter and command noise
    (``rig``: its metrics.json joint, None: no rig run), one noise amplitude ``a`` [rad] through the
    noise sensitivity peak ``cs`` (:func:`noise_sensitivity`) and a flicker through the gain at Nyquist
    ``nyq`` [V/rad] (None: no sampled law)."""
    k = j + 1
    nl, cl = limits["command_noise_v_rms"], limits["chatter_pct"]
    step_v = gm.CHATTER_STEP_FRACTION * full_scale_v
    rows = []
    if rig is not None:
        for key, lim, what in (("chatter_pct", cl, "chatters on at most {:g} % of the samples"),
                               ("command_noise_v_rms", nl, "noise after settling is at most {:g} V rms")):
            c = CLAUSES[key]
            v = rig.get(key)
            row = judge(f"joint {k}: the {label}'s command on the rig {what.format(lim)} ({key})",
                        f"{c.text} {num(v, '.3g', c.unit)}" + (f" (threshold {step_v:g} V)" if key == "chatter_pct" else ""),
                        v, Criterion(key, c.op, lim, c.unit))
            rows.append({**row, "clause": key, "joint": k})
    if cs is not None:
        v = cs["peak_v_per_rad"] * a / math.sqrt(2.0)
        rows.append(judge(f"joint {k}: measurement noise of amplitude {a:.3g} rad through the {label}'s noise "
                          f"sensitivity peak stays within the command-noise limit",
                          f"max |C S| = {cs['peak_v_per_rad']:.4g} V/rad at {cs['at_rad_s']:.4g} rad/s; "
                          f"|C S|_peak a/sqrt 2 = {v:.3g} V rms", v,
                          Criterion("|C S|_peak a/sqrt 2", "<=", nl, "V")))
    if nyq is not None:
        v = 2.0 * a * nyq
        rows.append(judge(f"joint {k}: a one-sample flicker of +-{a:.3g} rad through the {label}'s implemented law at "
                          "Nyquist is not chatter", f"|C(e^(j pi))| = {nyq:.4g} V/rad; command step 2 a |C| = {v:.3g} V",
                          v, Criterion("2 a |C(e^(j pi))|", "<=", step_v, "V")))
    return rows


def rig_failures(verdicts: list[dict]) -> list[str]:
    """The rig clauses (chatter_pct, command_noise_v_rms) that do not hold among a design's verdict rows,
    as 'joint K: clause value > limit unit' (what makes ``tune freq`` and ``tune relay`` exit 3)."""
    return [f"joint {v['joint']}: {v['clause']} {num(v['value'], '.3g')} > {v['criterion'].rsplit(' ', 2)[1]} "
            f"{CLAUSES[v['clause']].unit}" for v in verdicts if v.get("clause") and v["verdict"] != "holds"]

