"""Outputs of an identification: strict JSON, PNG plots (matplotlib Agg), report.md, TOML files."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..fo.sampled import config_band_within
from ..sim.config import ExperimentSection
from ..sim.config_writer import write_config
from ..sim.outfolder import open_atomic, savefig, write_text
from ..sim.outputs import strict_json
from ..sim.tomlfile import load_toml
from .diagnose import p_text


__all__ = ["write_strict_json", "plot_fit", "plot_series", "fmt", "markdown_table", "model_source",
           "identified_model_file", "identified_config", "shipped_config_for", "servo_outputs",
           "servo_markdown", "residuals_markdown", "model_outputs", "RANK_RTOL_TEXT", "model_markdown", "excite_outputs"]

def write_strict_json(path: Path, obj) -> Path:
    """Strict JSON (a non-finite number is an error naming its key, never NaN/Infinity)."""
    write_text(path, strict_json(obj) + "\n")
    return path


# --- plots ------------------------------------------------------------------------------------

def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_fit(path: Path, t, y, yhat, n_fit: int, title: str, ylabel: str, labels=None,
             legend=("data", "model")) -> Path:
    """Data against model (fit and held-back parts marked) above the residuals, one column per channel."""
    plt = _plt()
    y, yhat = np.atleast_2d(np.asarray(y).T).T, np.atleast_2d(np.asarray(yhat).T).T
    if y.ndim == 1:
        y, yhat = y[:, None], yhat[:, None]
    n = y.shape[1]
    fig, axes = plt.subplots(2, n, sharex=True, figsize=(max(7, 4 * n), 5.5), squeeze=False)
    for j in range(n):
        a, b = axes[0, j], axes[1, j]
        a.plot(t, y[:, j], lw=0.9, label=legend[0])
        a.plot(t, yhat[:, j], "--", lw=0.9, label=legend[1])
        b.plot(t, y[:, j] - yhat[:, j], lw=0.6, color="C3")
        for ax in (a, b):
            if n_fit < len(t):
                ax.axvline(t[n_fit], color="k", lw=0.7, ls=":")
            ax.grid(True, alpha=0.3)
        a.set_title(labels[j] if labels else f"joint {j + 1}", fontsize=9)
        a.set_ylabel(ylabel)
        b.set_ylabel("residual")
        b.set_xlabel("time [s]")
        if j == 0:
            a.legend(loc="best", fontsize=8)
    fig.suptitle(title + ("  (dotted: start of the held-back part)" if n_fit < len(t) else ""), fontsize=10)
    fig.tight_layout()
    savefig(fig, path, dpi=110)
    plt.close(fig)
    return path


def plot_series(path: Path, t, series: dict, title: str, ylabel: str) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4))
    for name, v in series.items():
        ax.plot(t, v, lw=0.9, label=name)
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    savefig(fig, path, dpi=110)
    plt.close(fig)
    return path


def fmt(v, spec: str = ".6g") -> str:
    return "n/a" if v is None else format(v, spec)


def markdown_table(rows: list[list], head: list[str]) -> str:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


# --- the commands' outputs ------------------------------------------------------------------------

def _now_free_name(name: str, suffix: str = "_identified") -> str:
    return (name[:40 - len(suffix)] + suffix) if name else "identified"


def model_source(spec: str) -> Path | None:
    """The model file behind a model spec (a shipped name or a .toml), or None (a folder, a bare URDF)."""
    from importlib import resources

    from ..sim.models import SHIPPED

    if spec in SHIPPED:
        return Path(str(resources.files("fopid.models"))) / f"{spec}.toml"
    p = Path(spec)
    return p if p.is_file() and p.suffix.lower() == ".toml" else None


def identified_model_file(source: Path, out: Path, values: dict, note: str) -> Path:
    """A copy of the model file ``source`` in ``out`` with the identified ``values`` (and its URDF)."""
    import shutil

    doc = load_toml(source, "model", ValueError, kind="model")
    model = doc.setdefault("model", {})
    model["name"] = _now_free_name(str(model.get("name", "model")))
    model["description"] = (str(model.get("description", "")) + f" -- identified ({note})").strip(" -")
    if "urdf" in model:
        urdf = (source.parent / model["urdf"]).resolve()
        shutil.copyfile(urdf, out / urdf.name)
        model["urdf"] = urdf.name
    params = doc.setdefault("parameters", {})
    for k, v in values.items():
        entry = params.get(k)
        text = repr(float(v))
        if isinstance(entry, dict):
            params[k] = {**entry, "value": text}
        else:
            params[k] = {"value": text}
    path = out / "model.toml"
    write_config(path, doc, f"fopid identify: {source.name} with identified values ({note}).\n"
                            "Derive: fopid derive --model model.toml --out DIR; or name it in a config.")
    return path


def identified_config(out: Path, model_ref: str, base: Path | None, plant: dict, drop: tuple = (),
                      friction: dict | None = None) -> Path:
    """config.toml for ``fopid tune spec``: ``base`` (a config) or the defaults, on ``model_ref``; ``friction``:
    the identified [friction] keys (per-joint lists), merged over the base's."""
    doc = load_toml(base, "--config", ValueError) if base is not None else {}
    exp = doc.setdefault("experiment", {})
    exp["model"] = model_ref
    exp["name"] = str(exp.get("name", "identified"))[:52] + "_identified"
    pl = {k: v for k, v in doc.get("plant", {}).items() if k not in drop}
    pl.update({k: float(v) for k, v in plant.items()})
    doc["plant"] = pl
    if not pl:
        doc.pop("plant")
    config_band_within(doc, ExperimentSection().period)  # the band rule of every design path (fo/sampled.py)
    if friction:
        doc["friction"] = {**doc.get("friction", {}), **friction}
    path = out / "config.toml"
    write_config(path, doc, "fopid identify: the experiment on the identified model (fopid simulate / "
                            "fopid tune spec config.toml)")
    return path


def shipped_config_for(model_name: str) -> Path | None:
    """The first shipped config (by name) whose experiment runs ``model_name``."""
    from ..sim.shipped import DEFAULT_MODEL
    from ..sim.shipped import shipped_configs

    for p in shipped_configs():
        try:
            if load_toml(p, "config", ValueError).get("experiment", {}).get("model", DEFAULT_MODEL) == model_name:
                return p
        except ValueError:
            continue
    return None


def servo_outputs(fit, data, joint: int, out: Path, design: dict | None = None) -> dict:
    """identified.json, fit.png (and delay.png), report.md; with the integer model also model.toml (paper 002's
    servo model file with K_E = K, T_E = T) and config.toml (:mod:`fopid.runtime.identify.servo_config`, with the
    controller ``design``: :func:`fopid.runtime.design.servo_design.servo_controller`'s result, or None)."""
    res = fit.as_json(data, joint)
    files = ["identified.json", "fit.png"]
    title = f"servo fit: {res['model']} ({Path(data.source).name}, joint {joint + 1})"
    plot_fit(out / "fit.png", fit.t, fit.y, fit.model_y, fit.n_fit, title, "position [rad]")
    if fit.delay_s is not None and fit.delay_grid:
        plot_series(out / "delay.png", np.array([g["samples"] for g in fit.delay_grid]),
                    {("RSS (friction model, best T and F_c)" if fit.friction is not None else "RSS (integer model, best T)"):
                     np.array([g["rss"] for g in fit.delay_grid])},
                    "delay grid: residual sum of squares per whole-sample delay", "RSS [rad^2]")
        files.append("delay.png")
    if not fit.fractional:
        src = model_source("lino_servo")
        p = fit.parameters
        identified_model_file(src, out, {"K_E": p["K"], "T_E": p["T"]}, f"fopid identify servo {Path(data.source).name}")
        from .servo_config import servo_config_doc

        doc, res["config"], header = servo_config_doc(fit, data, out, shipped_config_for("lino_servo"), design)
        write_config(out / "config.toml", doc, header)
        files += ["model.toml", "config.toml"]
        res["model_file"] = "model.toml"
        res["tune"] = {"piv": f"fopid tune piv --nu 0.5 --ke {p['K']:.6g} --te {p['T']:.6g}",
                       "spec": f"fopid tune spec {out / 'config.toml'} --out DIR"}
    res["files"] = files + ["report.md"]
    write_strict_json(out / "identified.json", res)
    write_text(out / "report.md", servo_markdown(res))
    return res


def residuals_markdown(res: dict, warnings: list[str]) -> str:
    """The residuals' whiteness and the fit's warnings, for report.md."""
    lb = res["ljung_box"]
    text = ["\n## Residuals\n\n", markdown_table(
        [[fmt(res["lag1_autocorrelation"], ".4f"), fmt(lb["q"], ".4g"), lb["lags"], p_text(lb["p_value"]).removeprefix("p = "),
          "yes" if res["white"] else "no", fmt(res["rms"], ".3g"),
          fmt(res.get("quantization_step"), ".3g")]],
        ["lag-1 autocorrelation", "Ljung-Box Q", "lags", "p-value", "white (p >= %g)" % res["white_p_threshold"],
         "rms", "quantization step"])]
    if warnings:
        text.append("\n## Warnings\n\n" + "".join(f"- {w}\n" for w in warnings))
    return "".join(text)


def std_text(r: dict, name: str) -> str:
    """A parameter's missing standard deviation in words (identified.json ``r``): why there is none."""
    if name == "static_v":
        on = r.get("friction", {}).get("static_search", {}).get("on_bound")
        if on == "lower":
            return "std not available (F_s on its lower bound F_c)"
        if on == "upper":
            return "std not available (F_s on its upper bound, the largest input)"
        return "std not available (the residuals hardly change with F_s)"
    return "std not available"


def servo_markdown(r: dict) -> str:
    rows = [[k, fmt(v), std_text(r, k) if r["std"][k] is None else format(r["std"][k], ".3g"), r["units"][k],
             fmt(100 * r["std"][k] / abs(v), ".3g") if v and r["std"][k] is not None else "-"]
            for k, v in r["parameters"].items()]
    if "delay" in r:
        d = r["delay"]
        rows.append(["delay", fmt(d["delay_s"]), fmt(d["std_s"], ".3g"), "s", f"({d['samples']:.3f} samples)"])
    rows.append(["theta0 (offset)", fmt(r["offset_rad"]["theta0"]), fmt(r["offset_rad"]["std"], ".3g"), "rad", ""])
    f = r["fits"]
    fits = [[part, fmt(v["fit_pct"], ".3f"), fmt(v["nrmse_pct"], ".3f"), fmt(v["rms"], ".3g"), v["samples"],
             f"{v['t_s'][0]:g} .. {v['t_s'][1]:g}"] for part, v in f.items()]
    text = [f"# Servo identification: {r['model']}\n\n",
            f"Reference: {r['reference']}. Data: `{r['data']['file']}`, joint {r['data']['joint']}, "
            f"{r['data']['samples']} samples at {r['data']['period_s']:g} s.\n\n",
            "Output-error fit through the exact response to the logged ZOH input (`fopid.runtime.identify.servo`); "
            "standard deviations from the Jacobian, s^2 (J^T J)^-1, white residuals assumed.\n\n",
            markdown_table(rows, ["parameter", "value", "std", "unit", "std [%]"]),
            f"\nCondition number of the (scaled) Jacobian: {r['condition_number']:.4g}; {r['evaluations']} evaluations "
            f"({r['status']}); residual std {r['residual_std_rad']:.3g} rad.\n",
            "\n## Fit\n\nfit % = 100 - NRMSE, NRMSE = 100 ||y - model|| / ||y - mean y|| (simulated from the start; "
            "the validation part was not fitted).\n\n", markdown_table(fits, ["part", "fit %", "NRMSE %", "rms [rad]", "samples", "t [s]"]),
            "\n![fit](fit.png)\n"]
    if "delay" in r:
        text.append("\n![delay](delay.png)\n")
    v = f.get("validation")
    if v and v["nrmse_pct"] is not None and v["nrmse_pct"] > 10 and v["rms"] < 3 * r["residual_std_rad"]:
        text.append(f"\nNote: the held-back part moves little (its rms error {v['rms']:.3g} rad is within 3x the fit's "
                    "residual std), so its NRMSE, relative to its own small variation, is large; judge it by the rms.\n")
    text.append(residuals_markdown(r["residuals"], r["warnings"]))
    if "tune" in r:
        c = r.get("config", {})
        text.append(f"\n## Next\n\n`model.toml` is paper 002's servo model with K_E = K, T_E = T. `config.toml` runs "
                    f"it in paper 002's experiment at the log's period, io.delay = {str(c.get('io_delay')).lower()}"
                    + (f" (the identified delay rounds to {c['delay_samples']} sample(s))" if c.get("delay_samples") is not None else "")
                    + ", ")
        ctl = c.get("controller")
        if ctl:
            text.append(f"with a PI^lambda designed for the identified plant ({c['design']['method']}, w_c = "
                        f"{ctl['wc_rad_s']:.4g} rad/s, phase margin {c['design']['phase_margin_deg']:g} deg"
                        + (", flat phase" if ctl["flat"] else "") + f"): Kp = {ctl['Kp']:.6g} V/rad, Ti = "
                        f"{ctl['Ti']:.6g} s^lambda, lambda = {ctl['lam']:.4g}; operator {ctl['operator']['method']} "
                        f"order {ctl['operator']['order']} on [{ctl['operator']['band'][0]:.4g}, "
                        f"{ctl['operator']['band'][1]:.4g}] rad/s.")
            ff = c.get("friction_compensation")
            if ff:
                text.append(f" The controller compensates the identified friction "
                            f"(`controller.friction_compensation`: F_c = {ff['coulomb_v']:.6g} V from [friction], "
                            f"u_ff = F_c tanh(v/v_eps) with the error term tau_e = {ff['error_time_s']:.4g} s = "
                            "1/(10 w_c), docs/controllers.md).")
        else:
            text.append(f"without a controller: {c.get('how_to_design', '')}.")
        for n in c.get("notes", []):
            text.append(f" Note: {n}.")
        text.append(f" Other designs: `{r['tune']['piv']}`; `{r['tune']['spec']}`.\n")
    return "".join(text)


def model_outputs(res, spec: str, out: Path, config_path: Path | None = None) -> dict:
    """identified.json, model.toml (when the model has a model file), config.toml, report.md, PNGs."""
    from .model_friction import FRICTION_KINDS, split_names

    m = res.model
    lf, oe = res.linear, res.output_error
    model_names, fric = split_names(res.names, m.n_joints)
    unit_in = getattr(m, "input_unit", "V")
    units = {k: m.UNITS[k] for k in model_names}
    units |= {f[0]: FRICTION_KINDS[f[1]].replace("V", unit_in, 1) for f in fric}
    out_json = {
        "kind": "model",
        "model": m.MODEL_NAME,
        "model_spec": spec,
        "reference": "Rojas-Moreno & Jara-Sandoval [R] eq. 48 for the chain (fopid.derive.symbolic.chain), regressor "
                     "u = Y(q, qd, qdd) phi (fopid.derive.symbolic.regressor)",
        "parameters": res.parameters(),
        "std": res.std(),
        "units": units,
        "model_values": {k: float(m.DEFAULTS.get(k, 0.0)) for k in res.names},
        "condition_number": (lf.condition_number if lf else oe.condition_number),
        "fits": {},
        "data": res.data.describe(),
        "notes": res.notes,
    }
    files = ["identified.json"]
    if lf is not None:
        out_json["least_squares"] = {
            "names": lf.names, "theta": lf.theta.tolist(), "std": lf.std.tolist(), "std_white": lf.std_white.tolist(),
            "residual_lag1_autocorrelation": lf.rho,
            "combinations": {"monomials": lf.labels, "values": lf.phi.tolist(), "std": lf.phi_std.tolist()},
            "condition_number": lf.condition_number, "rank": lf.rank, "rank_rtol": RANK_RTOL_TEXT,
            "singular_values_normalized": lf.singular_values, "base_combinations": lf.base,
            "joint_residual_std": lf.joint_sigma.tolist(), "evaluations": lf.evaluations,
            "filter": res.signals.filter, "residuals": lf.residuals,
        }
        if lf.excluded_rows is not None:
            out_json["least_squares"]["friction_rows_excluded"] = lf.excluded_rows
        out_json["fits"]["least_squares"] = lf.fits
        sig = res.signals
        plot_fit(out / "voltage.png", sig.t, sig.u, lf.u_hat, int(np.sum(sig.fit)), f"{m.MODEL_NAME}: filtered input "
                 "against the regressor's prediction Y phi", f"u [{m.input_unit}]", labels=list(m.joint_names))
        files.append("voltage.png")
    if oe is not None:
        out_json["output_error"] = {"names": oe.names, "theta": oe.theta.tolist(), "std": oe.std.tolist(),
                                    "std_white": oe.std_white.tolist(), "residual_lag1_autocorrelation": oe.rho,
                                    "condition_number": oe.condition_number, "evaluations": oe.evaluations,
                                    "status": oe.status, "config": str(config_path)}
        out_json["fits"]["output_error"] = oe.fits
        n = oe.q_sim.shape[0]
        plot_fit(out / "positions.png", res.data.t[:n], res.data.y[:n], oe.q_sim, oe.n_fit,
                 f"{m.MODEL_NAME}: logged positions against the closed loop simulated at the identified values",
                 "position [rad]", labels=list(m.joint_names))
        files.append("positions.png")
    out_json["residuals"] = (oe or lf).residuals
    out_json["warnings"] = res.warnings
    src = model_source(spec)
    mparams = {k: v for k, v in res.parameters().items() if k in model_names}
    if src is not None:
        identified_model_file(src, out, mparams, f"fopid identify model {Path(res.data.source).name}")
        files.append("model.toml")
        model_ref, plant, drop = "model.toml", {}, tuple(model_names)
    else:
        model_ref = str(Path(spec).resolve()) if Path(spec).exists() else spec
        plant, drop = mparams, ()
        out_json["notes"].append("no model file behind this model (a derived folder or a URDF): config.toml holds "
                                 "the identified values in [plant]")
    base = config_path if config_path is not None else shipped_config_for(m.MODEL_NAME)
    friction = None
    if fric:  # the identified joints' values; the others keep the base config's or the model file's
        from .friction_table import identified_friction

        found: dict = {}
        for name, kind, j in fric:
            found.setdefault(kind, {})[j] = float(res.values[name])
        base_fr = load_toml(base, "--config", ValueError).get("friction", {}) if base is not None else {}
        friction, fr_notes = identified_friction(m, base_fr, found)
        out_json["friction"] = friction
        out_json["notes"] += fr_notes
    identified_config(out, model_ref, base, plant, drop, friction)
    files += ["config.toml", "report.md"]
    out_json["files"] = files
    write_strict_json(out / "identified.json", out_json)
    write_text(out / "report.md", model_markdown(out_json))
    return out_json


RANK_RTOL_TEXT = "singular values of the column-normalized regressor below 1e-6 of the largest count as zero"


def model_markdown(r: dict) -> str:
    rows = []
    for k, v in r["parameters"].items():
        s, mv = r["std"].get(k), r["model_values"][k]
        s = 0.0 if s is None else s
        rows.append([k, fmt(v), fmt(s, ".3g"), r["units"][k], fmt(100 * s / abs(v), ".3g") if v else "n/a",
                     fmt(mv), fmt(100 * (v - mv) / mv, "+.3g") if mv else "n/a"])
    text = [f"# Identification of {r['model']}\n\n{r['reference']}. Data: `{r['data']['file']}` "
            f"({r['data']['samples']} samples at {r['data']['period_s']:g} s).\n\n",
            markdown_table(rows, ["parameter", "identified", "std", "unit", "std [%]", "model value", "change [%]"])]
    ls = r.get("least_squares")
    if ls:
        f = ls["filter"]
        text.append(f"\n## Least squares on the regressor\n\nFilter: {f['method']}, order {f['order']}, cutoff "
                    f"{f['cutoff_hz']:g} Hz, {f['edge_samples_dropped']} samples dropped at each end, decimation "
                    f"{f['decimation']} ({f['rows']} rows). Condition number {ls['condition_number']:.4g}, rank "
                    f"{ls['rank']} ({ls['rank_rtol']}).\n\nCombinations fitted (monomials in the requested "
                    "parameters; the others held):\n\n")
        text.append(markdown_table([[lab, fmt(v), fmt(s, ".3g")] for lab, v, s in zip(ls["combinations"]["monomials"],
                                                                          ls["combinations"]["values"],
                                                                          ls["combinations"]["std"])],
                          ["combination", "value", "std"]))
        if ls["base_combinations"] and len(ls["base_combinations"]) < len(ls["combinations"]["monomials"]):
            text.append("\nThe data determine only: " + "; ".join(ls["base_combinations"]) + "\n")
        for part, v in r["fits"]["least_squares"].items():
            text.append(f"\nInput prediction, {part} part: fit % per joint " + ", ".join(
                fmt(x["fit_pct"], ".3f") for x in v["voltage"]) + "\n")
        text.append("\n![voltage](voltage.png)\n")
    oe = r.get("output_error")
    if oe:
        text.append(f"\n## Output error through the closed loop\n\nConfig `{oe['config']}`; {oe['evaluations']} "
                    f"evaluations ({oe['status']}); condition number {oe['condition_number']:.4g}.\n")
        for part, v in r["fits"]["output_error"].items():
            text.append(f"\nPositions, {part} part: fit % per joint " + ", ".join(
                fmt(x["fit_pct"], ".3f") for x in v["position"]) + " (rms " + ", ".join(
                fmt(x["rms"], ".3g") for x in v["position"]) + " rad)\n")
        text.append("\nA held-back part that moves little (a settled step) has a large NRMSE relative to its own "
                    "small variation: judge it by the rms. The simulated loop has no encoder or DAC quantization "
                    "(a smooth cost), so expect a bias of the order of the quantization's effect beyond the "
                    "standard deviations.\n\n![positions](positions.png)\n")
    for n in r["notes"]:
        text.append(f"\nNote: {n}\n")
    if r.get("residuals"):
        text.append(residuals_markdown(r["residuals"], r["warnings"]))
    text.append("\nStandard deviations: s^2 (J^T W J)^-1 at the solution, inflated by sqrt((1 + rho)/(1 - rho)) for the "
                "residuals' lag-1 autocorrelation rho (`std_white` in identified.json is the formula's alone); model "
                "error is not in them.\n")
    text.append("\n`model.toml` / `config.toml`: the model with the identified values, ready for "
                "`fopid tune spec config.toml --out DIR`.\n" if "model.toml" in r["files"] else
                "\n`config.toml`: the identified values in [plant], ready for `fopid tune spec config.toml --out DIR`.\n")
    return "".join(text)


def excite_outputs(design, model, spec: str, out: Path, cfg_doc: dict, run=None, trajectory=None) -> dict:
    """excitation.toml, excitation.json, excitation.csv, data.csv (the run), excitation.png; ``trajectory``: the
    Fourier excitation with its velocity sweeps (default the Fourier alone)."""
    import csv

    f = design.fourier
    traj = f if trajectory is None else trajectory
    n = model.n_joints
    write_config(out / "excitation.toml", cfg_doc, "fopid excite: the excitation experiment. Run it on the simulated "
                                                  "rig: fopid excite --run excitation.toml --out DIR")
    ex_period = cfg_doc["experiment"]["period"]
    t = np.arange(int(round(cfg_doc["experiment"]["duration"] / ex_period)) + 1) * ex_period
    q, qd, qdd = traj.evaluate(t)
    from .model import load_regressor

    reg = load_regressor(model)
    p = model.parameters()
    uff = reg.regressor_rows(q, qd, qdd, p) @ reg.monomials(p)   # the model's inverse dynamics, u = Y phi
    with open_atomic(out / "excitation.csv", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t"] + [f"{g}{j}" for g in ("r", "qd_ref", "qdd_ref", "u_ff") for j in range(1, n + 1)])
        for row in np.column_stack([t, q, qd, qdd, uff]):
            w.writerow([repr(float(v)) for v in row])
    files = ["excitation.toml", "excitation.csv"]
    res = {"model": model.MODEL_NAME, "model_spec": spec, "params": design.names, "columns": design.columns,
           "structurally_dependent": design.dependent, "condition_number": design.condition_number,
           "start_condition_number": design.start_condition_number, "iterations": design.iterations,
           "optimizer": design.message, "limits": design.limits, "peaks": design.peaks,
           "fourier": {"f0_hz": f.f0, "harmonics": int(f.a.shape[1]), "a": f.a.tolist(), "b": f.b.tolist(),
                       "q_start": f.q_start.tolist()}}
    if trajectory is not None and trajectory is not f:
        sw = trajectory.sweep
        res["velocity_sweep"] = {"velocities_rad_s": sw.velocities, "duration_s": sw.duration,
                                 "starts_s": [trajectory.fourier_s + leg[0] for leg in sw.legs]}
    plot_series(out / "excitation.png", t, {f"q{j + 1} ref": q[:, j] for j in range(n)},
                f"{model.MODEL_NAME}: excitation (cond {design.condition_number:.3g})", "position [rad]")
    files.append("excitation.png")
    if run is not None:
        from .data import write_csv

        write_csv(out / "data.csv", run.t, run.u, run.y)
        res["run"] = {"samples": int(run.t.size), "stopped": run.stopped,
                      "max_tracking_error_rad": np.abs(run.q - run.r).max(axis=0).tolist(),
                      "peak_input_v": np.abs(run.u).max(axis=0).tolist()}
        plot_fit(out / "run.png", run.t, run.r, run.q, run.t.size, f"{model.MODEL_NAME}: excitation on the simulated "
                 "rig (below: reference - motion)", "position [rad]", labels=list(model.joint_names),
                 legend=("reference", "motion"))
        files += ["data.csv", "run.png"]
    res["files"] = files + ["excitation.json"]
    write_strict_json(out / "excitation.json", res)
    return res
