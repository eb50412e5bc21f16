"""config.toml of ``fopid identify servo``: the identified servo in a runnable experiment, with its delay and
a controller designed for it (never paper 002's gains relabelled), or no controller and how to design one.

- The experiment: the shipped servo config's reference, duration and I/O (``lino_servo_piv``: its DAC,
  encoder, saturation), on ``model.toml`` (paper 002's servo model with K_E = K, T_E = T), at the log's
  period; its controller section is dropped.
- ``io.delay``: the I/O chain delays the command by one whole sample or none; it is set when the identified
  delay rounds to at least one sample (a longer one is noted: the config keeps one sample, the design all).
- ``[friction]``: the identified Coulomb (and static) friction, when the config schema has the table.
- The controller: :func:`fopid.runtime.design.frequency.design_freq` of a PI^lambda (the family of the
  shipped servo config) on the identified plant as the sampled loop sees it, K e^{-s tau}/(s (T s + 1))
  with the hold (:class:`~fopid.runtime.design.frequency.DesignPlant`), to a 60 deg phase margin with the
  flat phase (iso-damping) at w_c = :data:`CROSSOVER_T` / T (where the servo's own lag is atan 0.25 = 14
  deg: a PI^lambda, whose phase lies in [-90, 0] deg, can still give the margin); when that is
  infeasible without the flat phase, then at half and a quarter of that w_c. The operator (method, order,
  band) is the tune freq path's own choice (:func:`fopid.runtime.design.freq_report.choose_operator`).
  With no feasible design the config has no [controller] and report.md says how to design one.
"""
from __future__ import annotations

import math
from pathlib import Path

from ..design import DesignError
from ..sim.config_writer import write_config
from ..sim.tomlfile import load_toml

__all__ = ["CROSSOVER_T", "PHASE_MARGIN_DEG", "FAMILY", "design_servo_controller", "write_servo_config"]

#: The design's crossover w_c T (with T the identified time constant), its phase margin [deg], its family.
CROSSOVER_T = 0.25
PHASE_MARGIN_DEG = 60.0
FAMILY = "PIl"


def design_servo_controller(K: float, T: float, delay_s: float, period: float):
    """(FreqDesign or None, attempts): the PI^lambda of the module docstring for K e^{-s tau}/(s (T s + 1))."""
    from ..design.frequency import DesignPlant, Spec, design_freq
    from ..lti.fotf import exp_delay, fotf

    G = fotf(f"{K!r}/(s*({T!r}*s + 1))")
    if delay_s > 0:
        G = G * exp_delay(delay_s)
    plant = DesignPlant(G, period, 0, "identified servo")
    attempts = []
    for scale in (1.0, 0.5, 0.25):
        wc = CROSSOVER_T / T * scale
        wc = min(wc, 0.2 * math.pi / period)   # well below Nyquist
        for flat in (True, False):
            try:
                spec = Spec(wc, PHASE_MARGIN_DEG, flat)
                d = design_freq(plant, FAMILY, spec)
            except DesignError as exc:
                attempts.append({"wc_rad_s": wc, "flat": flat, "result": str(exc).split(" (no gains")[0][:300]})
                continue
            attempts.append({"wc_rad_s": wc, "flat": flat, "result": "feasible"})
            return d, attempts
    return None, attempts


def write_servo_config(fit, data, out: Path, base: Path | None) -> dict:
    """config.toml in ``out`` on model.toml (module docstring); returns what identified.json says of it."""
    from ..design.freq_report import choose_operator, tuned_data

    p = fit.parameters
    h = data.period
    doc = load_toml(base, "--config", ValueError) if base is not None else {}
    saturation = float(doc.pop("controller", {}).get("saturation_v", 10.0))
    exp = doc.setdefault("experiment", {})
    exp["model"] = "model.toml"
    exp["name"] = "servo_identified"
    exp["period"] = float(h)
    io = doc.setdefault("io", {})
    info: dict = {"file": "config.toml", "notes": []}
    tau = fit.delay_s or 0.0
    samples = int(round(tau / h))
    if fit.delay_s is None:
        info["notes"].append("no delay was fitted (identify servo without --delay): io.delay stays as the shipped "
                             f"config has it ({str(bool(io.get('delay', False))).lower()})")
    else:
        io["delay"] = samples >= 1
        if samples >= 1 and io.get("ideal", False):
            io["ideal"] = False
        if samples > 1:
            info["notes"].append(f"the identified delay is {tau / h:.3g} samples; the config's I/O delays by one "
                                 "sample only (io.delay), the controller's design took the whole delay")
    info["io_delay"] = bool(io.get("delay", False)) and not io.get("ideal", False)
    info["delay_samples"] = samples if fit.delay_s is not None else None
    if fit.friction is not None:
        fr = {"coulomb_v": float(p["coulomb_v"])}
        if "static_v" in p:
            fr["static_v"] = float(p["static_v"])
        if _schema_has_friction():
            doc["friction"] = fr
        else:
            info["notes"].append("the identified friction is not written into config.toml: this fopid's config has "
                                 f"no [friction] table (values: {fr})")
        info["friction"] = fr
    d, attempts = design_servo_controller(p["K"], p["T"], tau, h)
    info["design"] = {"method": "fopid.runtime.design.frequency.design_freq", "family": FAMILY,
                      "plant": f"{p['K']:.6g} e^(-{tau:.6g} s)/(s ({p['T']:.6g} s + 1)), sampled at {h:g} s (hold)",
                      "phase_margin_deg": PHASE_MARGIN_DEG, "attempts": attempts}
    header = ("fopid identify servo: the identified servo (model.toml) in paper 002's experiment, at the log's "
              "period, with the identified delay (io.delay)")
    if d is None:
        info["controller"] = None
        info["how_to_design"] = ("no PI^lambda met the design (see design.attempts); design one for the identified "
                                 f"plant: fopid tune spec {out / 'config.toml'} --out DIR, or fopid tune freq "
                                 f"{out / 'config.toml'} --family PIlDa --wc W --pm 60 --out DIR")
        header += ". No [controller]: " + info["how_to_design"]
    else:
        method = "maione"
        op = choose_operator([d], method, h)
        doc = tuned_data(doc, [d.gains], op, "servo_identified",
                         f"identified servo K = {p['K']:.6g} rad/(V s), T = {p['T']:.6g} s, delay {tau:.6g} s; "
                         f"PI^lambda by design_freq at w_c = {d.spec.wc:.4g} rad/s, phase margin {PHASE_MARGIN_DEG:g} deg"
                         + (", flat phase" if d.spec.flat else ""))
        c = doc["controller"]
        c["saturation_v"] = saturation
        info["controller"] = {**d.gains.to_dict(), "operator": {"method": op[0], "order": op[1], "band": op[2]},
                              "wc_rad_s": d.spec.wc, "flat": d.spec.flat,
                              "margins": d.evaluation.get("margins"), "meets": d.evaluation.get("meets")}
        header += (f"; a PI^lambda designed for the identified plant (design_freq, w_c = {d.spec.wc:.4g} rad/s, "
                   f"{PHASE_MARGIN_DEG:g} deg)")
    write_config(out / "config.toml", doc, header)
    return info


def _schema_has_friction() -> bool:
    from ..sim.config import schema_for
    from ..sim.models import load_model

    return "friction" in schema_for(load_model("lino_servo")).model_fields
