"""``fopid reproduce rojas``: the closed-loop experiments of Rojas-Moreno & Jara-Sandoval
[R], each claim of the paper beside what fopid measures, with a verdict.

Writes ``report.md``, ``summary.json`` and, per experiment, the run's folder
(trajectory.csv, metrics.json, figures like [R] Figs. 4, 5, 10-13).
"""
from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

from fopid.generated import controller as gc
from fopid.generated import manipulator as plant

from ..sim.numtext import num
from ..sim.outfolder import claim, write_text
from ..sim.config import load_experiment
from ..sim.shipped import shipped_config as _config, shipped_sweep
from ..sim.loop import run_python
from ..sim.trajectory import write_trajectory
from ..sim.controllers import Controllers
from ..sim.metrics import run_metrics
from ..sim.spec import PAPER_SPEC as SPEC
from ..sim.plots import plot_run
from ..sim.verdicts import Criterion, judge, table
from ..sim.friction_rig import (FEEDFORWARD, TRAPEZOID, feedforward_variant, friction_claims, friction_table,
                                measure_friction_rig)
from ..sim.outputs import write_json

__all__ = ["EXPERIMENTS", "FRICTION_CONFIGS", "FRICTION_PAIRS", "TUNED_CONFIGS", "friction_rig_claims", "rojas_claims",
           "reproduce"]

EXPERIMENTS = ["rojas_fopd", "rojas_fopid", "rojas_fopd_ideal",
               "rojas_fopd_feedback", "rojas_fopid_feedback", "rojas_fopd_ideal_feedback",
               "rojas_fopd_tuned", "rojas_fopid_tuned"]
#: The configs `fopid tune spec` designed (configs/*_tuned.toml), checked on every design step.
TUNED_CONFIGS = {"rojas_fopd_tuned": "FOPD", "rojas_fopid_tuned": "FOPID"}
#: The same controllers on a rig with typical friction (configs/*_friction.toml; docs/friction.md).
FRICTION_CONFIGS = {"rojas_fopd_friction": "FOPD (paper gains)", "rojas_pid_friction": "PID (tuned)",
                    "rojas_fopid_friction": "PIlDa (tuned)"}
#: The FO / IO pairs judged on the friction rig: both tuned alike by `fopid tune spec`.
FRICTION_PAIRS = (("rojas_fopid_friction", "rojas_pid_friction"),)


def _fmt(v, f=".3g"):
    return "n/a" if v is None else format(v, f)


def _joint_line(m) -> str:
    return (f"overshoot {_fmt(m['overshoot_pct'], '.1f')} %, settling {_fmt(m['settling_time_s'], '.3f')} s, "
            f"e_ss {m['steady_state_error_rad']:.1e} rad")


def _spec_claim(label, metrics) -> dict:
    """Holds iff every joint meets the whole specification in a run that did not stop."""
    joints = metrics["joints"]
    n_ok = 0 if metrics["stopped"] else sum(j["specification"]["meets_specification"] for j in joints)
    measured = "; ".join(f"joint {i + 1}: {_joint_line(j)}" for i, j in enumerate(joints))
    if metrics["stopped"]:
        measured += f"; stopped: {metrics['stopped']}"
    crit = Criterion(f"joints meeting overshoot < {SPEC['overshoot_pct']:g} %, settling < {SPEC['settling_time_s']:g} s "
                     f"and |e_ss| <= {SPEC['steady_state_error_rad']:g} rad", ">=", len(joints))
    return judge(label, measured, n_ok, crit)


def _closed_form_difference() -> float:
    """Largest relative difference of the generated Sec. IV closed forms from the printed ones."""
    worst = 0.0
    for T in np.linspace(0.001, 1.0, 200):
        for r in (0.25, 0.5, 1.0):
            Rd, Ri = gc.paper_terms(T, r, 0.5, 0.5)
            Rd_p = 0.1880 * (3 * r - 2 * T) / math.sqrt(T) - 0.7522 * math.sqrt(T)
            Ri_p = 0.3761 * math.sqrt(T) * (3 * r - 2 * T)
            worst = max(worst, abs(Rd - Rd_p) / max(1.0, abs(Rd)), abs(Ri - Ri_p) / max(1.0, abs(Ri)))
    return worst


def _fractional_sensitivity(ex, delta: float = 1e-3) -> list[float]:
    """Per joint, the largest |d(u - K_p e)/dy| [V/rad] of the configured controller: how much its
    fractional terms respond to the measurement, by a finite difference of one generated step at
    20 instants in [0, 1] s (y = r - 0.01 rad, unsaturated). Zero when they depend on (T, r) only."""
    out = [0.0] * len(ex.joints)
    r = np.array(ex.r, dtype=float)
    for t in np.linspace(0.0, 1.0, 20):
        u0, u1 = np.zeros(3), np.zeros(3)
        y = r - 0.01
        for u, yy in ((u0, y), (u1, y + delta)):
            c = Controllers([replace(j, u_min=-math.inf, u_max=math.inf) for j in ex.joints], ex.period)
            c.step(float(t), r, yy, u)
        for j, jc in enumerate(ex.joints):
            out[j] = max(out[j], abs((u1[j] - u0[j]) / delta + jc.kp))
    return out


def _robustness() -> dict:
    """A small payload sweep (sweeps/rojas_robustness.toml) run in this process by the batch kernel."""
    from ..sweep.runner import Sweep, run_chunk

    path = shipped_sweep("rojas_robustness")
    sw = Sweep(path)
    rows = run_chunk(str(path.resolve()), list(range(sw.n_runs)))
    n = sw.base_ex.n_joints
    os_ = {j: [r[f"joint{j + 1}.overshoot_pct"] for r in rows] for j in range(n)}
    m3 = [r["plant.m3"] for r in rows]
    return {"runs": len(rows), "m3_range": [min(m3), max(m3)],
            "pass_rate": sum(r["meets_specification"] for r in rows) / len(rows),
            "stopped": sum(bool(r["stopped"]) for r in rows),
            "overshoot_min": [min(os_[j]) for j in range(n)], "overshoot_max": [max(os_[j]) for j in range(n)]}


def rojas_claims(m: dict) -> list[dict]:
    """The report's rows from the measurements ``m`` (see :func:`reproduce`); pure, so that each
    criterion can be tested with a measurement on either side of it."""
    metrics = m["metrics"]
    claims = [
        _spec_claim("Simulation, FOPD (Sec. V, Fig. 4): settling < 1 s, overshoot < 2 %, null e_ss "
                    "— fopid: paper law, ideal I/O (no quantization, delay, clipping or saturation)",
                    metrics["rojas_fopd_ideal"]),
        _spec_claim("Experiment, FOPD (Sec. VIII, Fig. 10): the specification is met", metrics["rojas_fopd"]),
        _spec_claim("Experiment, FOPID (Sec. VIII, Figs. 11-13): the specification is met", metrics["rojas_fopid"]),
        _spec_claim("The same FOPD gains with a true fractional derivative of the error (fopid feedback mode)",
                    metrics["rojas_fopd_feedback"]),
        _spec_claim("The same FOPID gains with true fractional derivative and integral of the error",
                    metrics["rojas_fopid_feedback"]),
    ]
    ts = [j["settling_time_s"] for n in ("rojas_fopd", "rojas_fopid") for j in metrics[n]["joints"]]
    worst_ts = math.inf if any(t is None for t in ts) else max(ts)
    claims.append(judge("Conclusions (Sec. IX): settling time less than 0.5 s",
                        "settling times " + ", ".join(num(t, ".3f", "s", "never settles") for t in ts) + " (FOPD, FOPID)",
                        worst_ts, Criterion("largest settling time", "<", 0.5, "s")))
    claims.append(judge("Sec. IV: R_d = 0.1880(3r - 2T)/sqrt(T) - 0.7522 sqrt(T), R_i = 0.3761 sqrt(T)(3r - 2T)",
                        "they are the RL half-derivative / half-integral of r - tau with constants 1/(3 sqrt(pi)), "
                        "4/(3 sqrt(pi)), 2/(3 sqrt(pi)) truncated to 4 digits; generated closed form vs printed: max "
                        f"relative difference {m['closed_form_worst']:.1e} over T in [1 ms, 1 s]",
                        m["closed_form_worst"], Criterion("max relative difference", "<=", 1e-3),
                        note="as terms of T and r; see errata"))
    share, sens = m["share"], m["fo_sensitivity"]
    claims.append(judge("Sec. II-C / IV: the fractional terms act on the error e(t) (FO feedback)",
                        "response of the FOPID law's fractional terms to the measurement, max |d(u - K_p e)/dy| = "
                        + ", ".join(f"{v:.2g}" for v in sens) + " V/rad per joint; FOPID run: max |K_d R_d| = "
                        + ", ".join(f"{share[j][0]:.3g}" for j in range(3)) + " V, max |K_i R_i| = "
                        + ", ".join(f"{share[j][1]:.3g}" for j in range(3)) + " V against peak |u| = "
                        + ", ".join(f"{share[j][2]:.3g}" for j in range(3)) + " V; paper vs feedback mode "
                        f"trajectories differ by up to {m['paper_vs_feedback_dq']:.2e} rad",
                        min(sens), Criterion("smallest response of the fractional terms to y", ">", 1e-6, "V/rad")))
    lsb = 20.0 / 65535
    extra_v = abs(m["p12_excess"]) * m["qd2_peak"]
    claims.append(judge("Eq. 48: the printed P(q, qd) (P12 with n^2 K_m K_b / R_a)",
                        f"derived from the Lagrangian the term is absent; it would add (K_b n/K_A) qd2 = "
                        f"{m['p12_excess']:.3f} V per rad/s of arm speed to the base equation: up to {extra_v:.2f} V "
                        f"at the FOPD run's peak arm speed {m['qd2_peak']:.2f} rad/s (P21, P32 also differ; "
                        "docs/errata.md)", extra_v,
                        Criterion("voltage the printed term adds at the peak arm speed", "<=", lsb,
                                  "V (one LSB of the 16-bit +-10 V DAC)")))
    rb = m["robustness"]
    claims.append(judge("fopid: the Section VIII FOPD gains meet the specification across the forearm payload",
                        f"{rb['runs']} runs, m3 in [{rb['m3_range'][0]:.3f}, {rb['m3_range'][1]:.3f}] kg "
                        f"(sweeps/rojas_robustness.toml): pass rate {100 * rb['pass_rate']:.1f} %, {rb['stopped']} "
                        "stopped; overshoot spread per joint " + ", ".join(
                            f"{a:.1f}-{b:.1f} %" for a, b in zip(rb["overshoot_min"], rb["overshoot_max"])),
                        rb["pass_rate"], Criterion("pass rate", ">=", 0.95)))
    worst_c = max(m["c_agreement"].values())
    claims.append(judge("fopid: Python and C runtimes give the same trajectories",
                        f"max |q_python - q_c| = {worst_c:.1e} rad over the {len(m['c_agreement'])} shipped configs",
                        worst_c, Criterion("max |q_python - q_c|", "<=", 1e-9, "rad")))
    for name, label in TUNED_CONFIGS.items():
        t = m["tuned"][name]
        gains = m["tuned_gains"][name]
        claims.append(judge(f"fopid tune spec: {label} gains that meet the paper's specification on all three joints "
                            f"for every design step (configs/{name}.toml; paper's gains: rows 2-5)",
                            f"{gains}; design steps meeting the spec on every joint: {t['steps_met']} of "
                            f"{t['steps']} ({', '.join(t['step_sizes'])} rad); worst overshoot "
                            f"{_fmt(t['worst'].get('overshoot_pct'), '.2f')} %, settling "
                            f"{_fmt(t['worst'].get('settling_time_s'), '.3f')} s, |e_ss| "
                            f"{_fmt(t['worst'].get('steady_state_error_rad'), '.1e')} rad",
                            t["steps_met"], Criterion("design steps meeting the specification", ">=", t["steps"])))
    return claims


def friction_rig_claims(m: dict) -> list[dict]:
    """The friction section's rows from ``m["friction"]`` (per friction config its
    :func:`~fopid.runtime.sim.friction_rig.measure_friction_rig` figures and ``metrics``): the
    specification on the friction rig, hunting without integral action, and each FO / IO pair's verdicts."""
    fr = m["friction"]
    claims = [_spec_claim(f"On the friction rig: {label} meets the specification (configs/{name}.toml)",
                          fr[name]["metrics"]) for name, label in FRICTION_CONFIGS.items()]
    f = fr["rojas_fopd_friction"]
    claims.append(judge("Without integral action (FOPD) a joint stuck by friction stays still: it does not hunt",
                        f"joints hunting (> {f['joints'][0]['threshold_rad']:.3g} rad over the last half of the run): "
                        f"{f['hunting_joints']}", f["hunting_joints"], Criterion("joints hunting", "<=", 0)))
    for fo, io in FRICTION_PAIRS:
        claims += friction_claims(FRICTION_CONFIGS[fo], fr[fo], FRICTION_CONFIGS[io], fr[io])
    ff = m.get("friction_ff", {})
    for name, label in FRICTION_CONFIGS.items():
        if name in ff:
            a, b = ff[name]["worst_abs_e_ss_rad"], fr[name]["worst_abs_e_ss_rad"]
            claims.append(judge(f"The friction feedforward (controller.friction_compensation) reduces {label}'s "
                                "steady-state error on the friction rig",
                                f"worst |e_ss| with it {_fmt(a)} rad, without {_fmt(b)} rad",
                                None if a is None or b is None else a - b,
                                Criterion("worst |e_ss| with - without", "<", 0.0, "rad")))
    for fo, io in FRICTION_PAIRS:
        if fo in ff and io in ff:
            claims += friction_claims(FRICTION_CONFIGS[fo] + " + FF", ff[fo], FRICTION_CONFIGS[io] + " + FF", ff[io])
    return claims


def _friction_rig(out: Path) -> dict:
    """Each friction config measured (runtime/sim/friction_rig.py) and its own run's folder written;
    and each with the friction feedforward (:func:`~fopid.runtime.sim.friction_rig.feedforward_variant`)."""
    from ..sim.kernel import run_kernel
    from ..sim.tomlfile import load_toml

    res, ff = {}, {}
    for name in tqdm(FRICTION_CONFIGS, desc="friction rig"):
        path = _config(name)
        run = run_kernel(load_experiment(path))  # bit for bit run_python's (tests/sim/test_friction.py)
        folder = out / name
        write_trajectory(run, folder / "trajectory.csv")
        metrics = run_metrics(run)
        write_json(folder / "metrics.json", metrics)
        plot_run(run, folder)
        data = load_toml(path, "config")
        res[name] = {**measure_friction_rig(data, path.parent, name), "metrics": metrics}
        ff[name] = measure_friction_rig(feedforward_variant(data), path.parent, name + "_ff")
    return res, ff


def _tuned_check(name: str) -> dict:
    """A shipped tuned config on every default design step (batch kernel, bit-identical to run_python)."""
    from ..sim.tomlfile import load_toml

    from ..design.search import DEFAULT_STEPS, make_problem, run_candidate, step_text

    path = _config(name)
    data = load_toml(path, "config")
    problem = make_problem(data, path.parent, steps=DEFAULT_STEPS)  # and the config's own step
    r = run_candidate(problem, data["controller"], detail=True)
    met = sum(run["stopped"] is None and all(j["specification"]["meets_specification"] for j in run["joints"])
              for run in r["runs"])
    return {"steps_met": int(met), "steps": len(problem.steps), "step_sizes": [step_text(c) for c in problem.steps],
            "worst": r["worst"]}


def _gains_text(ex) -> str:
    keys = {"PDa": ("kp", "td", "alpha"), "PIlDa": ("kp", "ti", "td", "alpha", "lam")}[ex.joints[0].family]
    return "; ".join(f"{k} = " + ", ".join(f"{getattr(j, k):.4g}" for j in ex.joints) for k in keys)


def _paper_term_share(run) -> dict:
    """Largest |K_d R_d| and |K_i R_i| of a paper-mode run [V], against the largest |u|."""
    ex = run.experiment
    h = ex.period
    out = {}
    for j, c in enumerate(ex.joints):
        d_max = i_max = 0.0
        for t in run.t:
            Rd, Ri = gc.paper_terms(max(t, h), ex.r[j], c.alpha, c.lam)
            d_max = max(d_max, abs(c.kd * Rd))
            i_max = max(i_max, abs(c.ki * Ri))
        out[j] = (d_max, i_max, float(np.abs(run.u[:, j]).max()))
    return out


def reproduce(out: Path) -> int:
    out = claim(out)
    runs, metrics = {}, {}
    for name in tqdm(EXPERIMENTS, desc="rojas experiments"):
        ex = load_experiment(_config(name))
        run = run_python(ex)
        folder = out / name
        write_trajectory(run, folder / "trajectory.csv")
        m = run_metrics(run)
        write_json(folder / "metrics.json", m)
        plot_run(run, folder)
        runs[name], metrics[name] = run, m

    # C runtime agreement on the shipped configs
    from ..sim.c_runtime import run_c

    agreement = {}
    for name in tqdm(EXPERIMENTS, desc="C runtime"):
        c = run_c(runs[name].experiment)
        agreement[name] = float(np.abs(c.q - runs[name].q).max()) if c.q.shape == runs[name].q.shape else math.inf

    share = _paper_term_share(runs["rojas_fopid"])
    m = {
        "metrics": metrics,
        "closed_form_worst": _closed_form_difference(),
        "fo_sensitivity": _fractional_sensitivity(runs["rojas_fopid"].experiment),
        "share": share,
        "paper_vs_feedback_dq": max(float(np.abs(runs[a].q - runs[b].q).max()) for a, b in
                                    (("rojas_fopd", "rojas_fopd_feedback"), ("rojas_fopid", "rojas_fopid_feedback"))),
        "p12_excess": plant.printed_p12_excess(),
        "qd2_peak": float(np.abs(runs["rojas_fopd"].qd[:, 1]).max()),
        "c_agreement": agreement,
        "robustness": _robustness(),
        "tuned": {name: _tuned_check(name) for name in TUNED_CONFIGS},
        "tuned_gains": {name: _gains_text(runs[name].experiment) for name in TUNED_CONFIGS},
    }
    claims = rojas_claims(m)
    fr, fr_ff = _friction_rig(out)
    fclaims = friction_rig_claims({"friction": fr, "friction_ff": fr_ff})

    lines = ["# Reproduction: Rojas-Moreno & Jara-Sandoval, FOPD / FOPID control of a 3-DOF manipulator", "",
             "Generated by `fopid reproduce rojas`. Plant: the model of Section III derived from first principles "
             "(`docs/errata.md` lists where the printed eq. 48 differs), Table I parameters; servo I/O as in "
             "Section VI (16-bit DAC of +-10 V, quadrature encoders of 4096 counts per motor revolution, one-sample "
             "delay) unless the experiment says ideal. The paper prints no step references: r = 0.5 rad on each "
             f"joint from q = 0. Specification: overshoot < {SPEC['overshoot_pct']} %, settling (2 %) < "
             f"{SPEC['settling_time_s']} s, |e_ss| <= {SPEC['steady_state_error_rad']} rad.", "",
             ]
    lines += table(claims)
    lines += ["", "## Runs", ""]
    for name in EXPERIMENTS:
        ex = runs[name].experiment
        lines += [f"### {name}", "", ex.description, "",
                  "| joint | overshoot [%] | rise [s] | settling [s] | e_ss [rad] | peak command / applied [V] | IAE | ITAE | spec |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for j, m in enumerate(metrics[name]["joints"]):
            lines.append(f"| {j + 1} | {_fmt(m['overshoot_pct'], '.2f')} | {_fmt(m['rise_time_s'], '.3f')} | "
                         f"{_fmt(m['settling_time_s'], '.3f')} | {_fmt(m['steady_state_error_rad'], '.2e')} | "
                         f"{_fmt(m['peak_command_v'], '.2f')} / {_fmt(m['peak_applied_v'], '.2f')} | "
                         f"{_fmt(m['iae'], '.4f')} | {_fmt(m['itae'], '.4f')} | "
                         f"{'met' if m['specification']['meets_specification'] else 'not met'} |")
        if runs[name].stopped:
            lines.append(f"\nStopped early: {runs[name].stopped}")
        lines += ["", f"![{name}]({name}/positions_voltages.png)", ""]
    lines += _friction_section(fr, fr_ff, fclaims)
    write_text(out / "report.md", "\n".join(lines) + "\n")
    write_json(out / "summary.json", {"claims": claims, "c_runtime_max_abs_dq_rad": agreement, "metrics": metrics,
                                      "friction": {"claims": fclaims, "configs": fr,
                                                   "configs_with_feedforward": fr_ff}})
    print(f"wrote {out / 'report.md'} and {out / 'summary.json'}")
    for c in claims + fclaims:
        print(f"  [{c['verdict']}] {c['claim']}")
    return 0


def _friction_section(fr: dict, ff: dict, fclaims: list[dict]) -> list[str]:
    lines = ["## On a rig with friction", "",
             "The shipped controllers on the same rig with Coulomb and static friction of a size typical for the paper's "
             "motor and gear class (" + ", ".join(f"`configs/{n}.toml`" for n in FRICTION_CONFIGS) + "; the values and "
             "where they come from: docs/friction.md, \"The friction configs\"; typical values, not measurements of "
             "the paper's rig). Runs of 20 s; e_ss is the mean error over the last 5 %, hunting is measured over the "
             "last half (a sustained cycle above 2 encoder counts at the joint), tracking on the same step as a "
             f"trapezoid (v_max {TRAPEZOID['v_max']:g} rad/s, a_max {TRAPEZOID['a_max']:g} rad/s^2).", ""]
    lines += table(fclaims)
    lines += ["", *friction_table({**{FRICTION_CONFIGS[n]: fr[n] for n in FRICTION_CONFIGS},
                                   **{FRICTION_CONFIGS[n] + " + FF": ff[n] for n in FRICTION_CONFIGS}}), "",
              "+ FF: with `controller.friction_compensation` at the rig's own coulomb_v, velocity_rad_s = "
              f"{FEEDFORWARD['velocity_rad_s']:g}, error_time_s = {FEEDFORWARD['error_time_s']:g} (docs/controllers.md).", ""]
    lines += [f"![{n}]({n}/positions_voltages.png)" for n in FRICTION_CONFIGS]
    return lines + [""]
