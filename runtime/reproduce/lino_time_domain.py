"""Paper 002's PI^nu: the loop-shaping rule against a time-domain design on the same rig.

Lino & Maione's rule (eqs. 9-22) aims at Bode's ideal loop (w_c/s)^(1+nu) around the
crossover: phase margin M_phi = 0.5 (1 - nu) pi (eq. 20) and the step response of the
ideal closed loop 1/(1 + (s/w_c)^(1+nu)), whose overshoot depends on nu only. Both are
the design's promise. This module measures, on the realistic servo loop of
``configs/lino_servo_piv.toml``:

- the rule's gains: the exact phase margin (runtime/design/loop_shaping.py) and the step overshoot;
- gains found by ``fopid tune spec`` (family PI^lambda, lambda = nu fixed, K_P and T_C
  free) with the ideal loop's overshoot as the spec and ITAE as the objective, twice:
  within the rig's +-10 V, and with the rule's own peak voltage as a limit (the same
  actuator effort: without it ITAE buys speed with voltage); the same two numbers.

The ideal loop's overshoot is computed by numerical inverse Laplace transform (Talbot's
method, mpmath), independently of any simulation.
"""
from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np

from ..sim.config import ConfigError, parse_experiment
from ..sim.tomlfile import load_toml
from ..design.search import SearchSpace, design_spec, make_problem
from ..sim.loop import run_python
from ..sim.metrics import run_metrics
from ..sim.spec import Specification
from ..design.loop_shaping import PIvDesign, analyse_piv


__all__ = ["ideal_loop_overshoot", "phase_margin_deg", "compare_rule_and_time_domain"]

def ideal_loop_overshoot(nu: float, t_max: float = 15.0, n: int = 100) -> float:
    """Overshoot [%] of the unit step response of 1/(1 + s^(1+nu)) (w_c = 1 rad/s; the overshoot does
    not depend on w_c), by Talbot inversion of 1/(s (1 + s^(1+nu))): the highest of ``n`` grid points
    on (0, t_max] s, then the peak between its neighbours by bounded Brent (to 1e-7 s: the peak is
    flat, so its value is exact to far below 1e-9)."""
    import mpmath as mp
    from scipy.optimize import minimize_scalar

    def y(t):  # at double precision whatever the caller's mpmath precision (its cost grows with it)
        with mp.workdps(15):
            return float(mp.invertlaplace(lambda s: 1 / (s * (1 + s ** (1 + nu))), t, method="talbot"))

    ts = np.linspace(t_max / n, t_max, n)
    vals = [y(t) for t in ts]
    i = int(np.argmax(vals))
    lo, hi = ts[max(i - 1, 0)], ts[min(i + 1, n - 1)]
    best = minimize_scalar(lambda t: -y(t), bounds=(lo, hi), method="bounded", options={"xatol": 1e-7})
    return 100.0 * (max(-best.fun, vals[i]) - 1.0)


def phase_margin_deg(kp: float, tc: float, nu: float, K_E: float, T_E: float) -> float:
    """Exact phase margin [deg] of K_P (1 + 1/(T_C s^nu)) K_E/(s (1 + T_E s)) (eqs. 9-10)."""
    d = PIvDesign(nu, math.nan, math.nan, K_E, T_E, math.nan, tc, kp / tc, kp)
    return analyse_piv(d).pm_exact_deg


def compare_rule_and_time_domain(config: Path, budget: int = 150, seed: int = 1) -> dict:
    """The rule's gains (the config) and time-domain-tuned gains, measured alike."""
    data = load_toml(Path(config), "config", ConfigError)
    ex = parse_experiment(data, "rule", Path(config).parent)
    jc = ex.joints[0]
    nu = jc.lam
    # the plant's own eq. 10 constants, as the model runs them (config overrides included)
    pv = dict(zip(ex.model.PARAMETER_NAMES, ex.model.parameters(**ex.params)))
    K_E, T_E = float(pv["K_E"]), float(pv["T_E"])
    pm_design = 90.0 * (1.0 - nu)  # eq. 20, in degrees
    os_target = ideal_loop_overshoot(nu)
    step = ex.r[0] - ex.q0[0]

    rule = run_metrics(run_python(ex))["joints"][0]
    designs = {}
    for key, peak in (("time_domain", None), ("time_domain_same_effort", rule["peak_command_v"])):
        spec = Specification(overshoot_pct=os_target, settling_time_s=ex.duration, steady_state_error_rad=1e-3,
                             peak_voltage_v=peak)
        problem = make_problem(data, Path(config).parent, steps=(step,), spec=spec)
        space = SearchSpace("PIl", 1, bounds={"Kp": (0.05, 20.0), "Ti": (0.005, 10.0)}, fixed=("lam",))
        d = design_spec(problem, space, data["controller"], budget=budget, seed=seed, progress=False)
        tuned_c = space.controller(d.best_z, data["controller"])
        tuned_data = copy.deepcopy(data)
        tuned_data["controller"] = tuned_c
        td = run_metrics(run_python(parse_experiment(tuned_data, key, Path(config).parent)))["joints"][0]
        kp_t, tc_t = tuned_c["Kp"][0], tuned_c["Ti"][0]
        designs[key] = {"Kp": kp_t, "T_C": tc_t, "pm_exact_deg": phase_margin_deg(kp_t, tc_t, nu, K_E, T_E),
                        "overshoot_pct": td["overshoot_pct"], "settling_time_s": td["settling_time_s"],
                        "itae": td["itae"], "peak_command_v": td["peak_command_v"], "candidates": d.evaluations,
                        "feasible": d.feasible, "peak_limit_v": peak}
    return {
        "nu": nu, "pm_design_deg": pm_design, "overshoot_target_pct": os_target,
        "rule": {"Kp": jc.kp, "T_C": jc.ti, "pm_exact_deg": phase_margin_deg(jc.kp, jc.ti, nu, K_E, T_E),
                 "overshoot_pct": rule["overshoot_pct"], "settling_time_s": rule["settling_time_s"],
                 "itae": rule["itae"], "peak_command_v": rule["peak_command_v"]},
        **designs,
    }
