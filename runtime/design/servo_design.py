"""A controller for an identified servo (``fopid identify servo``'s config.toml): a PI^lambda designed for
the plant the log showed, never paper 002's gains relabelled.

:func:`fopid.runtime.design.frequency.design_freq` of a PI^lambda (the family of the shipped servo config)
on the identified plant as the sampled loop sees it, K e^{-s tau}/(s (T s + 1)) with the hold
(:class:`~fopid.runtime.design.frequency.DesignPlant`), to a :data:`PHASE_MARGIN_DEG` phase margin with the
flat phase (iso-damping) at w_c = :data:`CROSSOVER_T` / T -- where the servo's own lag is atan 0.25 = 14
deg, which a PI^lambda (phase in [-90, 0] deg) can still answer -- and, when that is infeasible, without
the flat phase, then at half and a quarter of that w_c (at most six designs: a bounded search). The
operator (method, order, band) is the tune freq path's own choice
(:func:`fopid.runtime.design.freq_report.choose_operator`).
"""
from __future__ import annotations

import math

from . import DesignError

__all__ = ["CROSSOVER_T", "PHASE_MARGIN_DEG", "FAMILY", "servo_controller"]

#: The design's crossover w_c T (T the identified time constant), its phase margin [deg], its family.
CROSSOVER_T = 0.25
PHASE_MARGIN_DEG = 60.0
FAMILY = "PIl"


def servo_controller(K: float, T: float, delay_s: float, period: float, saturation_v: float = 10.0) -> dict:
    """The PI^lambda of the module docstring for K e^{-s tau}/(s (T s + 1)) sampled at ``period``.

    Parameters
    ----------
    K : float
        The servo's gain [rad/(V s)].
    T : float
        Its time constant [s].
    delay_s : float
        Its input delay [s] (the whole I/O delay the log showed).
    period : float
        The sampling period [s].
    saturation_v : float
        The controller's output limit [V] (the config's).

    Returns
    -------
    dict
        ``controller``: the config's [controller] table (one joint), or None when no design was feasible;
        ``design``: the method, plant, margin, every attempt; with a controller also ``summary`` (gains,
        w_c, operator, margins).
    """
    from ..lti.fotf import exp_delay, fotf
    from .freq_report import choose_operator
    from .frequency import DesignPlant, Spec, design_freq

    G = fotf(f"{K!r}/(s*({T!r}*s + 1))")
    if delay_s > 0:
        G = G * exp_delay(delay_s)
    plant = DesignPlant(G, period, 0, "identified servo")
    out = {"design": {"method": "fopid.runtime.design.frequency.design_freq", "family": FAMILY,
                      "plant": f"{K:.6g} e^(-{delay_s:.6g} s)/(s ({T:.6g} s + 1)), sampled at {period:g} s (hold)",
                      "phase_margin_deg": PHASE_MARGIN_DEG, "attempts": []},
           "controller": None}
    for scale in (1.0, 0.5, 0.25):
        wc = min(CROSSOVER_T / T * scale, 0.2 * math.pi / period)   # well below Nyquist
        for flat in (True, False):
            try:
                d = design_freq(plant, FAMILY, Spec(wc, PHASE_MARGIN_DEG, flat))
            except DesignError as exc:
                out["design"]["attempts"].append({"wc_rad_s": wc, "flat": flat,
                                                  "result": str(exc).split(" (no gains")[0][:300]})
                continue
            out["design"]["attempts"].append({"wc_rad_s": wc, "flat": flat, "result": "feasible"})
            op = choose_operator([d], "maione", period)
            keys = d.gains.config_keys()
            out["controller"] = {"family": FAMILY, "mode": "feedback", **{k: [float(v)] for k, v in keys.items()},
                                 "saturation_v": float(saturation_v),
                                 "operator": {"method": op[0], "order": int(op[1]), "band": list(op[2])}}
            out["summary"] = {**d.gains.to_dict(), "operator": {"method": op[0], "order": int(op[1]), "band": list(op[2])},
                              "wc_rad_s": wc, "flat": flat, "margins": d.evaluation.get("margins"),
                              "meets": d.evaluation.get("meets")}
            return out
    return out
