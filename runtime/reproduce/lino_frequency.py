"""Paper 002 side by side: Lino & Maione's PI^nu rule and a Monje-Vinagre design at the same w_c and phi_m.

The rule (eqs. 19-22, nu = 0.5, u_B = 0.07, eps = 0.01; :mod:`fopid.runtime.design.loop_shaping`) promises
phi_m = 0.5 (1 - nu) pi (eq. 20: 45 deg) and a flat phase around the crossover. Its exact loop crosses
over at w_c (Brent's method on the exact response). The Monje-Vinagre design
(:mod:`fopid.runtime.design.frequency`) asks, on the paper's servo K_E/(s (1 + T_E s)) (continuous, as
the paper designs), for a PI^lambda with that same w_c, eq. 20's phi_m and a flat phase at w_c. Measured
for both, alike: the exact phase margin and phase slope at w_c, the overshoot of the exact FO closed
loop for loop gains x0.5 ... x2 (:data:`fopid.runtime.design.isodamping.GAINS`), and the same on the
paper's rig (``configs/lino_servo_piv.toml``: 1 ms, 16-bit DAC, 1024-pulse encoder) with K_E scaled.
"""
from __future__ import annotations

import copy
import math

import numpy as np

from ..design import isodamping as iso
from ..design.frequency import DesignPlant, Gains, Spec, design_freq, evaluate
from ..design.loop_shaping import analyse_piv, design_piv
from ..lti.fotf import s as S
from ..sim.config import parse_experiment
from ..sim.shipped import shipped_config
from ..sim.tomlfile import load_toml
from ..sim.verdicts import Criterion, judge


__all__ = ["rule_and_monje", "frequency_claims"]

def _rig(data: dict, kp: float, ti: float, lam: float, base) -> dict:
    d = copy.deepcopy(data)
    d["controller"].update({"Kp": float(kp), "Ti": float(ti), "lam": float(lam)})
    ex = parse_experiment(d, "lino_frequency", base)
    return iso.rig_overshoots(ex)


def rule_and_monje(nu: float = 0.5, u_B: float = 0.07, eps: float = 0.01) -> dict:
    """The measurements of the side-by-side rows (plain floats and lists: JSON round-trips them)."""
    rule = design_piv(nu, u_B, eps)
    wc = analyse_piv(rule).crossover_rad_s
    pm = 90.0 * (1.0 - nu)  # eq. 20 [deg]
    G = rule.K_E / (S * (rule.T_E * S + 1))
    plant = DesignPlant(G, None, 0, "K_E/(s (1 + T_E s))")
    spec = Spec(wc, pm, flat=True)
    monje = design_freq(plant, "PIl", spec)
    rule_g = Gains("PIl", rule.K_P, rule.K_I, 0.0, nu, 1.0)
    ev_rule = evaluate(rule_g, plant, spec)
    t = iso.step_grid(wc, None)
    cfg = shipped_config("lino_servo_piv")
    data = load_toml(cfg, "config")
    out = {"nu": nu, "wc_rad_s": wc, "pm_design_deg": pm, "rig_parameter": "K_E", "gains": list(iso.GAINS)}
    for key, g, ev in (("rule", rule_g, ev_rule), ("monje", monje.gains, monje.evaluation)):
        c = {x["condition"]: x for x in ev["conditions"]}
        L = g.fotf() * G
        rig = _rig(data, g.kp, g.Ti, g.lam, cfg.parent)
        out[key] = {"Kp": g.kp, "Ti": g.Ti, "lam": g.lam, "pm_deg": c["phase_margin"]["achieved"],
                    "slope_deg_per_decade": ev["phase_slope"]["slope_deg_per_decade"],
                    "overshoot_exact_pct": iso.lti_overshoots(L, t),
                    "overshoot_rig_pct": [row[0] for row in rig["overshoot_pct"]]}
    return out


def frequency_claims(f: dict) -> list[dict]:
    """The report's rows from :func:`rule_and_monje`'s measurements (pure: each verdict follows its numbers)."""
    r, m = f["rule"], f["monje"]
    claims = [judge(f"fopid: a Monje-Vinagre PI^lambda at the rule's crossover w_c = {f['wc_rad_s']:.3f} rad/s meets "
                    f"eq. 20's phi_m = {f['pm_design_deg']:.0f} deg, which the rule misses",
                    f"exact PM at w_c: Monje {m['pm_deg']:.3f} deg (lambda = {m['lam']:.4f}, K_p = {m['Kp']:.4g}, "
                    f"T_i = {m['Ti']:.4g}), rule {r['pm_deg']:.2f} deg (nu = {f['nu']}, K_P = {r['Kp']:.4g}, "
                    f"T_C = {r['Ti']:.4g})",
                    abs(m["pm_deg"] - f["pm_design_deg"]) - abs(r["pm_deg"] - f["pm_design_deg"]),
                    Criterion("|PM_Monje - phi_m| - |PM_rule - phi_m|", "<", 0.0, "deg")),
              judge("fopid: the Monje design's phase is flat at w_c, the rule's is not (Sec. III's flatness)",
                    f"d arg L/d log10 w at w_c: Monje {m['slope_deg_per_decade']:.2e} deg/decade, rule "
                    f"{r['slope_deg_per_decade']:.2f} deg/decade", abs(m["slope_deg_per_decade"]),
                    Criterion("|slope of the Monje design|", "<=", 0.1, "deg/decade"))]
    for where, key in (("exact FO loop", "overshoot_exact_pct"), (f"rig, {f['rig_parameter']} scaled", "overshoot_rig_pct")):
        sm, sr = iso.spread(m[key]), iso.spread(r[key])
        gap = None if sm is None or sr is None else sm - sr
        fmt = lambda v: "n/a" if v is None else f"{v:.2f} pp"  # noqa: E731
        claims.append(judge(f"fopid: over loop gains x{f['gains'][0]:g} ... x{f['gains'][-1]:g} the Monje design's overshoot "
                            f"varies less than the rule's ({where})",
                            f"overshoot spread: Monje {fmt(sm)} ({', '.join('n/a' if v is None else f'{v:.1f}' for v in m[key])} %), "
                            f"rule {fmt(sr)} ({', '.join('n/a' if v is None else f'{v:.1f}' for v in r[key])} %)",
                            gap, Criterion("spread_Monje - spread_rule", "<", 0.0, "pp")))
    return claims
