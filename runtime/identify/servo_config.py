"""config.toml of ``fopid identify servo``: the identified servo in a runnable experiment, with its delay and
a controller designed for it (never paper 002's gains relabelled), or no controller and how to design one.

- The experiment: the shipped servo config's reference, duration and I/O (``lino_servo_piv``: its DAC,
  encoder, saturation), on ``model.toml`` (paper 002's servo model with K_E = K, T_E = T), at the log's
  period; its controller section is dropped.
- ``io.delay``: the I/O chain delays the command by one whole sample or none; it is set when the identified
  delay rounds to at least one sample (a longer one is noted: the config keeps one sample, the design all).
- ``[friction]``: the identified Coulomb (and static) friction, per-joint lists (:mod:`.friction_table`); with
  a designed controller, ``[controller.friction_compensation]`` compensates it (its coulomb_v from [friction],
  the error term tau_e = 1/(:data:`FF_ERROR_TIME_WC` w_c)).
- The controller: given by the caller (``fopid identify servo`` designs it with
  :func:`fopid.runtime.design.servo_design.servo_controller`: identification does not import the design
  layer), or none, and then the header and report.md say how to design one.
"""
from __future__ import annotations

from pathlib import Path

from ..sim.tomlfile import load_toml

__all__ = ["servo_config_doc"]

#: With identified friction the controller's friction feedforward (controller.friction_compensation) takes the
#: error term with tau_e = 1/(FF_ERROR_TIME_WC w_c): a step's reference velocity is zero after its first sample
#: (the feedforward would be idle), and a tenth of the loop's time scale pushes through the breakaway while
#: the error is large and fades as the loop closes it.
FF_ERROR_TIME_WC = 10.0
#: The model of model.toml (paper 002's servo, K_E = K, T_E = T).
SERVO_MODEL = "lino_servo"


def servo_config_doc(fit, data, out: Path, base: Path | None, design: dict | None) -> tuple[dict, dict, str]:
    """(document, what identified.json says of it, header) of config.toml (module docstring); ``design``:
    :func:`~fopid.runtime.design.servo_design.servo_controller`'s result, or None."""
    p = fit.parameters
    h = data.period
    doc = load_toml(base, "--config", ValueError) if base is not None else {}
    saturation = doc.pop("controller", {}).get("saturation_v")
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
        if samples >= 1:
            io["ideal"] = False
        if samples > 1:
            info["notes"].append(f"the identified delay is {tau / h:.3g} samples; the config's I/O delays by one "
                                 "sample only (io.delay), the controller's design took the whole delay")
    info["io_delay"] = bool(io.get("delay", False)) and not io.get("ideal", False)
    info["delay_samples"] = samples if fit.delay_s is not None else None
    if fit.friction is not None:  # [friction] of the one joint (docs/friction.md): what the fit found
        from ..sim.models import load_model
        from .friction_table import identified_friction

        found = {"coulomb_v": {0: float(p["coulomb_v"])}}
        if "static_v" in p:
            found["static_v"] = {0: float(p["static_v"])}
        fr, notes = identified_friction(load_model(SERVO_MODEL), doc.get("friction", {}), found)
        doc["friction"] = {**doc.get("friction", {}), **fr}
        info["notes"] += notes
        info["friction"] = fr
    header = ("fopid identify servo: the identified servo (model.toml) in paper 002's experiment, at the log's "
              "period, with the identified delay (io.delay)")
    ctl = None if design is None else design.get("controller")
    if design is not None:
        info["design"] = design["design"]
    if ctl is None:
        info["controller"] = None
        info["how_to_design"] = (("no PI^lambda met the design (see config.design.attempts); design" if design
                                  else "design") + " a controller for the identified plant: fopid tune spec "
                                 f"{out / 'config.toml'} --out DIR, or fopid tune freq {out / 'config.toml'} "
                                 "--family PIlDa --wc W --pm 60 --out DIR")
        header += ". No [controller]: " + info["how_to_design"]
    else:
        s = design["summary"]
        doc["controller"] = {**ctl, **({"saturation_v": float(saturation)} if saturation is not None else {})}
        if fit.friction is not None:
            # compensate the identified friction (docs/controllers.md: coulomb_v from [friction]); a step's r' is
            # zero after its first sample, so ``true`` alone would be idle: the error term, tau_e = 1/(10 w_c)
            tau_e = float(f"{1.0 / (FF_ERROR_TIME_WC * s['wc_rad_s']):.4g}")
            doc["controller"]["friction_compensation"] = {"error_time_s": tau_e}
            info["friction_compensation"] = {"coulomb_v": float(p["coulomb_v"]), "error_time_s": tau_e}
        exp["description"] = (f"identified servo K = {p['K']:.6g} rad/(V s), T = {p['T']:.6g} s, delay {tau:.6g} s; "
                              f"PI^lambda by design_freq at w_c = {s['wc_rad_s']:.4g} rad/s, phase margin "
                              f"{design['design']['phase_margin_deg']:g} deg" + (", flat phase" if s["flat"] else ""))
        info["controller"] = s
        header += (f"; a PI^lambda designed for the identified plant (design_freq, w_c = {s['wc_rad_s']:.4g} rad/s, "
                   f"{design['design']['phase_margin_deg']:g} deg)")
    return doc, info, header
