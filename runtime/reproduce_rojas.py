"""``fopid reproduce rojas``: the closed-loop experiments of Rojas-Moreno & Jara-Sandoval
[R], each claim of the paper beside what fopid measures, with a verdict.

Writes ``report.md``, ``summary.json`` and, per experiment, the run's folder
(trajectory.csv, metrics.json, figures like [R] Figs. 4, 5, 10-13).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from tqdm import tqdm

from fopid.generated import controller as gc
from fopid.generated import manipulator as plant

from .config import load_experiment
from .experiment import run_python
from .trajectory import write_trajectory
from .metrics import SPEC, run_metrics
from .plots import plot_run

CONFIG_DIR = Path(__file__).resolve().parents[1] / "configs"
EXPERIMENTS = ["rojas_fopd", "rojas_fopid", "rojas_fopd_ideal",
               "rojas_fopd_feedback", "rojas_fopid_feedback", "rojas_fopd_ideal_feedback"]


def _config(name: str) -> Path:
    local = Path("configs") / f"{name}.toml"
    return local if local.exists() else CONFIG_DIR / f"{name}.toml"


def _fmt(v, f=".3g"):
    return "n/a" if v is None else format(v, f)


def _joint_line(m) -> str:
    return (f"overshoot {_fmt(m['overshoot_pct'], '.1f')} %, settling {_fmt(m['settling_time_s'], '.3f')} s, "
            f"e_ss {m['steady_state_error_rad']:.1e} rad")


def _spec_claim(label, metrics) -> dict:
    joints = metrics["joints"]
    met = all(j["specification"]["meets_specification"] for j in joints) and metrics["stopped"] is None
    measured = "; ".join(f"joint {i + 1}: {_joint_line(j)}" for i, j in enumerate(joints))
    return {"claim": label, "measured": measured, "verdict": "holds" if met else "does not hold"}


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
    out.mkdir(parents=True, exist_ok=True)
    runs, metrics = {}, {}
    for name in tqdm(EXPERIMENTS, desc="rojas experiments"):
        ex = load_experiment(_config(name))
        run = run_python(ex)
        folder = out / name
        folder.mkdir(exist_ok=True)
        write_trajectory(run, folder / "trajectory.csv")
        m = run_metrics(run)
        (folder / "metrics.json").write_text(json.dumps(m, indent=2) + "\n")
        plot_run(run, folder)
        runs[name], metrics[name] = run, m

    # C runtime agreement on the shipped configs
    from .c_runtime import run_c

    agreement = {}
    for name in tqdm(EXPERIMENTS, desc="C runtime"):
        c = run_c(runs[name].experiment)
        agreement[name] = float(np.abs(c.q - runs[name].q).max()) if c.q.shape == runs[name].q.shape else math.inf

    claims = [
        _spec_claim("Simulation, FOPD (Sec. V, Fig. 4): settling < 1 s, overshoot < 2 %, null e_ss "
                    "— fopid: paper law, ideal I/O", metrics["rojas_fopd_ideal"]),
        _spec_claim("Experiment, FOPD (Sec. VIII, Fig. 10): the specification is met", metrics["rojas_fopd"]),
        _spec_claim("Experiment, FOPID (Sec. VIII, Figs. 11-13): the specification is met", metrics["rojas_fopid"]),
        _spec_claim("The same FOPD gains with a true fractional derivative of the error (fopid feedback mode)",
                    metrics["rojas_fopd_feedback"]),
        _spec_claim("The same FOPID gains with true fractional derivative and integral of the error",
                    metrics["rojas_fopid_feedback"]),
    ]
    ts = [j["settling_time_s"] for n in ("rojas_fopd", "rojas_fopid") for j in metrics[n]["joints"]]
    ok = all(t is not None and t < 0.5 for t in ts)
    claims.append({"claim": "Conclusions (Sec. IX): settling time less than 0.5 s",
                   "measured": "settling times " + ", ".join(_fmt(t, ".3f") for t in ts) + " s (FOPD, FOPID)",
                   "verdict": "holds" if ok else "does not hold"})
    # closed forms (Sec. IV) against the printed four-digit constants
    worst = 0.0
    for T in np.linspace(0.001, 1.0, 200):
        for r in (0.25, 0.5, 1.0):
            Rd, Ri = gc.paper_terms(T, r, 0.5, 0.5)
            Rd_p = 0.1880 * (3 * r - 2 * T) / math.sqrt(T) - 0.7522 * math.sqrt(T)
            Ri_p = 0.3761 * math.sqrt(T) * (3 * r - 2 * T)
            worst = max(worst, abs(Rd - Rd_p) / max(1.0, abs(Rd)), abs(Ri - Ri_p) / max(1.0, abs(Ri)))
    claims.append({"claim": "Sec. IV: R_d = 0.1880(3r - 2T)/sqrt(T) - 0.7522 sqrt(T), R_i = 0.3761 sqrt(T)(3r - 2T)",
                   "measured": f"they are the RL half-derivative / half-integral of r - tau with constants "
                               f"1/(3 sqrt(pi)), 4/(3 sqrt(pi)), 2/(3 sqrt(pi)) truncated to 4 digits; generated "
                               f"closed form vs printed: max relative difference {worst:.1e} over T in [1 ms, 1 s]",
                   "verdict": "holds (as feedforward terms of T and r; see errata)"})
    share = _paper_term_share(runs["rojas_fopid"])
    dq = max(float(np.abs(runs[a].q - runs[b].q).max())
             for a, b in (("rojas_fopd", "rojas_fopd_feedback"), ("rojas_fopid", "rojas_fopid_feedback")))
    claims.append({"claim": "Sec. II-C / IV: the fractional terms act on the error e(t) (FO feedback)",
                   "measured": "in the printed laws R_d, R_i depend on T and r only. FOPID run: max |K_d R_d| = "
                               + ", ".join(f"{share[j][0]:.3g}" for j in range(3)) + " V and max |K_i R_i| = "
                               + ", ".join(f"{share[j][1]:.3g}" for j in range(3)) + " V against peak |u| = "
                               + ", ".join(f"{share[j][2]:.3g}" for j in range(3)) + f" V; paper vs feedback mode "
                               f"trajectories differ by at most {dq:.2e} rad",
                   "verdict": "does not hold: the terms are feedforward in T and r; K_d R_d is small, "
                              "K_i R_i turns negative after T = 1.5 r and drags the FOPID joints off target"})
    coupling = plant.printed_p12_excess()
    qd2 = float(np.abs(runs["rojas_fopd"].qd[:, 1]).max())
    claims.append({"claim": "Eq. 48: the printed P(q, qd) (P12 with n^2 K_m K_b / R_a)",
                   "measured": f"derived from the Lagrangian the term is absent; it would add (K_b n/K_A) qd2 = "
                               f"{coupling:.3f} V per rad/s of arm speed to the base equation: up to "
                               f"{coupling * qd2:.2f} V at the FOPD run's peak arm speed {qd2:.2f} rad/s "
                               "(P21, P32 also differ; docs/errata.md)",
                   "verdict": "does not hold (misprints; fopid uses the derived model)"})
    worst_c = max(agreement.values())
    claims.append({"claim": "fopid: Python and C runtimes give the same trajectories (1e-9 rad)",
                   "measured": f"max |q_python - q_c| = {worst_c:.1e} rad over the {len(agreement)} shipped configs",
                   "verdict": "holds" if worst_c <= 1e-9 else "does not hold"})

    lines = ["# Reproduction: Rojas-Moreno & Jara-Sandoval, FOPD / FOPID control of a 3-DOF manipulator", "",
             "Generated by `fopid reproduce rojas`. Plant: the model of Section III derived from first principles "
             "(`docs/errata.md` lists where the printed eq. 48 differs), Table I parameters; servo I/O as in "
             "Section VI (16-bit DAC of +-10 V, quadrature encoders of 4096 counts per motor revolution, one-sample "
             "delay) unless the experiment says ideal. The paper prints no step references: r = 0.5 rad on each "
             f"joint from q = 0. Specification: overshoot < {SPEC['overshoot_pct']} %, settling (2 %) < "
             f"{SPEC['settling_time_s']} s, |e_ss| <= {SPEC['steady_state_error_rad']} rad.", "",
             "| claim of the paper | fopid measures | verdict |", "|---|---|---|"]
    cell = lambda x: x.replace("|", "\\|")  # noqa: E731
    lines += [f"| {cell(c['claim'])} | {cell(c['measured'])} | {cell(c['verdict'])} |" for c in claims]
    lines += ["", "## Runs", ""]
    for name in EXPERIMENTS:
        ex = runs[name].experiment
        lines += [f"### {name}", "", ex.description, "",
                  "| joint | overshoot [%] | rise [s] | settling [s] | e_ss [rad] | peak u [V] | IAE | ITAE | spec |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for j, m in enumerate(metrics[name]["joints"]):
            lines.append(f"| {j + 1} | {_fmt(m['overshoot_pct'], '.2f')} | {_fmt(m['rise_time_s'], '.3f')} | "
                         f"{_fmt(m['settling_time_s'], '.3f')} | {m['steady_state_error_rad']:.2e} | "
                         f"{m['peak_voltage_v']:.2f} | {m['iae']:.4f} | {m['itae']:.4f} | "
                         f"{'met' if m['specification']['meets_specification'] else 'not met'} |")
        if runs[name].stopped:
            lines.append(f"\nStopped early: {runs[name].stopped}")
        lines += ["", f"![{name}]({name}/positions_voltages.png)", ""]
    (out / "report.md").write_text("\n".join(lines) + "\n")
    (out / "summary.json").write_text(json.dumps({"claims": claims, "c_runtime_max_abs_dq_rad": agreement,
                                                  "metrics": metrics}, indent=2) + "\n")
    print(f"wrote {out / 'report.md'} and {out / 'summary.json'}")
    for c in claims:
        print(f"  [{c['verdict']}] {c['claim']}")
    return 0
