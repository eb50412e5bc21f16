"""``fopid reproduce lino``: Lino & Maione's PI^nu tuning, Figs. 1-6, claims and verdicts,
the gain-robustness sweep, and the design applied to the joints of the manipulator of
Rojas-Moreno & Jara-Sandoval."""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

__all__ = ["NUS", "GAINS", "lino_claims", "reproduce"]

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

from ..sim.outfolder import claim, savefig, write_text
from ..sim.config import parse_experiment  # noqa: E402
from ..sim.shipped import shipped_config  # noqa: E402
from ..sim.loop import run_python  # noqa: E402
from ..sim.trajectory import write_trajectory  # noqa: E402
from ..sim.verdicts import Criterion, all_of, judge, table  # noqa: E402
from ..sim.linearize import joint_servos  # noqa: E402
from ..sim.metrics import run_metrics  # noqa: E402
from ..sim.plots import plot_run  # noqa: E402
from ..reproduce.lino_servo import run_servo  # noqa: E402
from ..design.loop_shaping import analyse_piv, design_piv, piv_bode  # noqa: E402
from ..reproduce.lino_time_domain import compare_rule_and_time_domain  # noqa: E402
from ..reproduce.lino_frequency import frequency_claims, rule_and_monje  # noqa: E402
from fopid.generated import tuning as tg  # noqa: E402
from ..sim.outputs import write_json

NUS = (0.2, 0.3, 0.4, 0.5, 0.6)
GAINS = (0.5, 0.71, 1.0, 1.41, 2.0)


def _save(fig, path):
    fig.tight_layout()
    savefig(fig, path, dpi=110)
    plt.close(fig)
    return path


def _steps(v: list) -> list[float]:
    """Successive differences of a sequence (None entries make every difference NaN)."""
    if any(x is None for x in v):
        return [math.nan]
    return [b - a for a, b in zip(v, v[1:])]


def lino_claims(m: dict) -> list[dict]:
    """The report's rows from the measurements ``m`` (see :func:`reproduce`); pure, so that each
    criterion can be tested with a measurement on either side of it."""
    nus, u_B, eps, order = m["nus"], m["u_B"], m["eps"], m["order"]
    claims = []
    worst = max(abs(m["pm_exact_deg"][nu] - m["formula_pm_deg"][nu]) for nu in nus)
    claims.append(judge("Eq. 20: the phase margin is M_phi = 0.5 (1 - nu) pi",
                        "; ".join(f"nu = {nu}: formula {m['formula_pm_deg'][nu]:.1f} deg, exact loop "
                                  f"{m['pm_exact_deg'][nu]:.2f} deg" for nu in nus),
                        worst, Criterion("max |PM_exact - PM_formula|", "<=", 2.0, "deg")))
    target = u_B / tg.UC_RATIO
    rel = max(abs(m["u_c"][nu] - target) / target for nu in nus)
    claims.append(judge(f"Sec. III: the crossover u_C is close to the bandwidth, u_C = u_B/1.7 = {target:.4f}",
                        "; ".join(f"nu = {nu}: u_c = {m['u_c'][nu]:.3f}, closed-loop -3 dB at u = {m['u_bw'][nu]:.3f}"
                                  for nu in nus) + f"; eq. 22 sets |G(j u_B)| = 1/sqrt(eps) = {1 / math.sqrt(eps):.0f}, "
                        "so the crossover lies above u_B",
                        rel, Criterion("max |u_c - u_B/1.7| / (u_B/1.7)", "<=", 0.25)))
    spread = max(m["pm_spread_deg"].values())
    claims.append(judge("Sec. III-IV: flat phase around crossover, M_phi nearly unchanged under gain variations",
                        "phase-margin spread over loop gain 0.5x-2x: " + ", ".join(
                            f"nu = {nu}: {m['pm_spread_deg'][nu]:.1f} deg" for nu in nus) + "; overshoot spread: "
                        + ", ".join(f"{m['os_spread_pct'][nu]:.1f} %" for nu in nus),
                        spread, Criterion("largest phase-margin spread", "<=", 5.0, "deg")))
    ov, rt, st = m["overshoot_pct"], m["rise_time_s"], m["settling_time_s"]
    claims.append(all_of("Sec. IV: increasing nu gives higher overshoot, lower rise time, longer settling time",
                         "overshoot " + ", ".join(_fmt(v, ".1f") for v in ov) + " %; rise " + ", ".join(
                             _fmt(v, ".3f") for v in rt) + " s; settling " + ", ".join(_fmt(v, ".2f") for v in st)
                         + f" s (nu = {', '.join(map(str, nus))})",
                         [("overshoot rises", min(_steps(ov)), Criterion("smallest step of overshoot", ">", 0, "%")),
                          ("rise time falls", max(_steps(rt)), Criterion("largest step of rise time", "<", 0, "s")),
                          ("settling grows", min(_steps(st)), Criterion("smallest step of settling time", ">", 0,
                                                                         "s"))]))
    a_vals = m["a_tilde"]
    claims.append(judge("Sec. III: a~ > 1 can always be fixed",
                        f"a~(nu) of eq. 21 for u_B = {u_B}: " + ", ".join(f"{nu}: {v:.3f}" for nu, v in a_vals.items()),
                        min(a_vals.values()), Criterion("smallest a~", ">", 1.0)))
    dpm = max(abs(m["pm_approx_deg"][nu] - m["pm_exact_deg"][nu]) for nu in nus)
    dctl = max(abs(m["pm_control_deg"][nu] - m["pm_approx_deg"][nu]) for nu in nus)
    claims.append(judge(f"Sec. IV: the N = {order} approximation represents the loop for analysis",
                        f"phase margin of the approximated loop within {dpm:.2f} deg of the exact one; python-control's "
                        f"margin agrees with fopid's root-finding to {dctl:.1e} deg",
                        dpm, Criterion("max |PM_approx - PM_exact|", "<=", 1.0, "deg")))
    td = m["time_domain"]
    rule = td["rule"]
    gap = lambda d: abs(d["pm_exact_deg"] - td["pm_design_deg"])  # noqa: E731
    for key, label in (("time_domain", "within the rig's +-10 V"),
                       ("time_domain_same_effort", f"at the rule's peak voltage {rule['peak_command_v']:.3g} V")):
        tdd = td[key]
        gains = (f"rule K_P = {rule['Kp']:.4g}, T_C = {rule['T_C']:.4g}; time domain K_P = {tdd['Kp']:.4g}, "
                 f"T_C = {tdd['T_C']:.4g} (nu = {td['nu']})")
        claims.append(judge(f"fopid: a time-domain PI^nu design (fopid tune spec, {label}) comes closer to the "
                            f"design phase margin {td['pm_design_deg']:.1f} deg (eq. 20) than the rule",
                            f"exact PM: rule {rule['pm_exact_deg']:.2f} deg, time domain {tdd['pm_exact_deg']:.2f} "
                            f"deg; overshoot: rule {_fmt(rule['overshoot_pct'], '.1f')} %, time domain "
                            f"{_fmt(tdd['overshoot_pct'], '.1f')} %; " + gains, gap(tdd) - gap(rule),
                            Criterion("|PM_time - PM_design| - |PM_rule - PM_design|", "<", 0.0, "deg"),
                            note="" if tdd["feasible"] else
                            f"the search's best point, which violates its spec: peak {tdd['peak_command_v']:.3g} V"))
        claims.append(judge(f"fopid: the time-domain design ({label}) keeps the ideal loop's overshoot "
                            f"{td['overshoot_target_pct']:.1f} % (1/(1 + s^(1+nu)), Talbot inversion)",
                            f"overshoot {_fmt(tdd['overshoot_pct'], '.1f')} %, settling "
                            f"{_fmt(tdd['settling_time_s'], '.2f')} s, peak command {tdd['peak_command_v']:.3g} V, "
                            f"ITAE {tdd['itae']:.4g} ({tdd['candidates']} candidates)", tdd["overshoot_pct"],
                            Criterion("overshoot", "<=", td["overshoot_target_pct"], "%")))
    claims.append(judge("Sec. III: the rule's loop behaves like the ideal loop (its overshoot)",
                        f"overshoot {_fmt(rule['overshoot_pct'], '.1f')} %, settling "
                        f"{_fmt(rule['settling_time_s'], '.2f')} s, peak command {rule['peak_command_v']:.3g} V, "
                        f"ITAE {rule['itae']:.4g}", rule["overshoot_pct"],
                        Criterion("overshoot", "<=", td["overshoot_target_pct"], "%")))
    if "frequency" in m:  # the rule against a Monje-Vinagre design at the same w_c and phi_m (lino_frequency.py)
        claims += frequency_claims(m["frequency"])
    return claims


def _fmt(v, f) -> str:
    return "n/a" if v is None else format(v, f)


def reproduce(out: Path, u_B: float = 0.07, eps: float = 0.01, order: int = 5) -> int:
    out = claim(out)
    designs = {nu: design_piv(nu, u_B, eps) for nu in NUS}
    analyses = {nu: analyse_piv(designs[nu], order) for nu in NUS}
    w = np.logspace(-2, 3, 600)

    # Fig. 1-2: open- and closed-loop Bode plots against u = w T_E
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(8, 7))
    fig2, b1 = plt.subplots(figsize=(8, 4.5))
    for nu in NUS:
        b = piv_bode(designs[nu], w, order)
        line, = a1.semilogx(b["u"], b["G_db"], label=f"nu = {nu}")
        a1.semilogx(b["u"], b["Ga_db"], "--", color=line.get_color(), lw=0.8)
        a2.semilogx(b["u"], b["G_deg"], color=line.get_color())
        a2.semilogx(b["u"], b["Ga_deg"], "--", color=line.get_color(), lw=0.8)
        b1.semilogx(b["u"], b["F_db"], color=line.get_color(), label=f"nu = {nu}")
        b1.semilogx(b["u"], b["Fa_db"], "--", color=line.get_color(), lw=0.8)
    a1.axhline(0, color="k", lw=0.5)
    a1.axvline(u_B, color="gray", ls=":", label="u_B")
    a1.axvline(u_B / 1.7, color="gray", ls="-.", label="u_C = u_B/1.7")
    a2.axhline(-180, color="k", lw=0.5)
    a1.set_ylabel("|G(ju)| [dB]")
    a2.set_ylabel("phase [deg]")
    a2.set_xlabel("u = w T_E")
    a1.legend(fontsize=8)
    for ax in (a1, a2):
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle(f"Open loop, u_B = {u_B}, eps = {eps} (solid exact, dashed Maione N = {order})")
    figs = [_save(fig, out / "fig1_open_loop_bode.png")]
    b1.axhline(-3, color="k", lw=0.5)
    b1.set_xlabel("u = w T_E")
    b1.set_ylabel("|F(ju)| [dB]")
    b1.grid(True, which="both", alpha=0.3)
    b1.legend(fontsize=8)
    b1.set_ylim(-40, 10)
    fig2.suptitle("Closed loop (solid exact, dashed approximation)")
    figs.append(_save(fig2, out / "fig2_closed_loop_bode.png"))

    # Fig. 3-6: step responses in the servo loop and their figures of merit against nu
    runs = {nu: run_servo(designs[nu], order=order) for nu in tqdm(NUS, desc="step responses")}
    metrics = {nu: run_metrics(runs[nu])["joints"][0] for nu in NUS}
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for nu in NUS:
        ax.plot(runs[nu].t, runs[nu].q[:, 0], label=f"nu = {nu}")
    ax.axhline(1.0, color="k", lw=0.5)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position [rad]")
    ax.set_xlim(0, 6)
    ax.grid(True, alpha=0.3)
    ax.legend()
    ax.set_title("Step responses: PI^nu (Maione N = 5, Tustin 1 ms), 1024-pulse encoder, 16-bit DAC")
    figs.append(_save(fig, out / "fig3_step_responses.png"))
    for i, (key, label) in enumerate((("overshoot_pct", "overshoot [%]"), ("rise_time_s", "rise time 10-90 % [s]"),
                                      ("settling_time_s", "settling time 2 % [s]")), start=4):
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot(NUS, [metrics[nu][key] for nu in NUS], "o-")
        ax.set_xlabel("nu")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        figs.append(_save(fig, out / f"fig{i}_{key}.png"))

    # robustness: phase margin and overshoot against the loop gain
    robust = {}
    for nu in tqdm(NUS, desc="gain sweep"):
        robust[nu] = [{"gain": k, "pm_exact_deg": analyse_piv(designs[nu], order, gain=k).pm_exact_deg,
                       "overshoot_pct": run_metrics(run_servo(designs[nu], order=order, gain=k, duration=8.0))["joints"][0]["overshoot_pct"]}
                      for k in GAINS]
    fig, (r1, r2) = plt.subplots(1, 2, figsize=(10, 4))
    for nu in NUS:
        r1.semilogx(GAINS, [x["pm_exact_deg"] for x in robust[nu]], "o-", label=f"nu = {nu}")
        r2.semilogx(GAINS, [x["overshoot_pct"] for x in robust[nu]], "o-", label=f"nu = {nu}")
    r1.set_xlabel("loop gain factor")
    r1.set_ylabel("phase margin [deg]")
    r2.set_xlabel("loop gain factor")
    r2.set_ylabel("overshoot [%]")
    for ax in (r1, r2):
        ax.grid(True, which="both", alpha=0.3)
    r1.legend(fontsize=8)
    figs.append(_save(fig, out / "robustness_gain.png"))

    # both papers: the manipulator's joints as DC servos, PI^nu on each, nonlinear 3-DOF run
    nu_m = 0.5
    servos = joint_servos((0.0, 0.5, 0.5))
    jd = [design_piv(nu_m, u_B, eps, s.K_E, s.T_E) for s in servos]
    ja = [analyse_piv(d, order) for d in jd]
    ex = parse_experiment({
        "experiment": {"name": "lino_piv_on_rojas", "description": "PI^0.5 tuned per joint by [L] on the "
                       "linearized joints of [R]", "duration": 4.0},
        "reference": {"r": [0.5, 0.5, 0.5], "q0": [0.0, 0.0, 0.0]},
        "controller": {"family": "PIl", "mode": "feedback", "Kp": [d.K_P for d in jd], "Ti": [d.T_C for d in jd],
                       "lam": nu_m, "saturation_v": 10.0,
                       "operator": {"method": "maione", "order": order, "band": [0.01, 100.0]}},
        "io": {"ideal": False, "delay": True},
    })
    mrun = run_python(ex)
    mdir = out / "manipulator"
    write_trajectory(mrun, mdir / "trajectory.csv")
    mm = run_metrics(mrun)
    write_json(mdir / "metrics.json", mm)
    plot_run(mrun, mdir)

    # claims: measurements first, then the verdicts from them (lino_claims)
    measured = {
        "nus": NUS, "u_B": u_B, "eps": eps, "order": order,
        "formula_pm_deg": {nu: designs[nu].formula_pm_deg for nu in NUS},
        "pm_exact_deg": {nu: analyses[nu].pm_exact_deg for nu in NUS},
        "pm_approx_deg": {nu: analyses[nu].pm_approx_deg for nu in NUS},
        "pm_control_deg": {nu: analyses[nu].pm_control_deg for nu in NUS},
        "u_c": {nu: analyses[nu].crossover_rad_s * designs[nu].T_E for nu in NUS},
        "u_bw": {nu: analyses[nu].bandwidth_rad_s * designs[nu].T_E for nu in NUS},
        "pm_spread_deg": {nu: max(x["pm_exact_deg"] for x in robust[nu]) - min(x["pm_exact_deg"] for x in robust[nu])
                          for nu in NUS},
        "os_spread_pct": {nu: max(x["overshoot_pct"] for x in robust[nu]) - min(x["overshoot_pct"] for x in robust[nu])
                          for nu in NUS},
        "overshoot_pct": [metrics[nu]["overshoot_pct"] for nu in NUS],
        "rise_time_s": [metrics[nu]["rise_time_s"] for nu in NUS],
        "settling_time_s": [metrics[nu]["settling_time_s"] for nu in NUS],
        "a_tilde": {nu: tg.a_tilde(nu, u_B) for nu in (0.05, 0.1, 0.2, 0.4, 0.6, 0.7, 0.8, 0.9)},
        "time_domain": compare_rule_and_time_domain(shipped_config("lino_servo_piv")),
        "frequency": rule_and_monje(0.5, u_B, eps),
    }
    claims = lino_claims(measured)
    both = {"pose_rad": [0.0, 0.5, 0.5], "nu": nu_m,
            "joints": [{"K_E": s.K_E, "T_E": s.T_E, "gravity_stiffness": s.gravity_stiffness, "K_P": d.K_P,
                        "K_I": d.K_I, "T_C": d.T_C, "pm_exact_deg": a.pm_exact_deg, "crossover_rad_s": a.crossover_rad_s}
                       for s, d, a in zip(servos, jd, ja)], "metrics": mm}

    lines = ["# Reproduction: Lino & Maione, PI^nu loop shaping for DC servos", "",
             f"Generated by `fopid reproduce lino`. Servo K_E = {designs[0.2].K_E}, T_E = {designs[0.2].T_E} s; "
             f"u_B = {u_B}, eps = {eps}; Maione approximation N = {order} centred at 1 rad/s as printed; "
             "servo loop at 1 ms with a 16-bit DAC (+-10 V) and a 1024-pulse encoder; unit step.", "",
             "| nu | a~ | T_C [s^nu] | K_I | K_P | formula PM [deg] | crossover [rad/s] | PM exact [deg] | "
             "PM approx [deg] | bandwidth [rad/s] | overshoot [%] | rise [s] | settling [s] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for nu in NUS:
        d, a, m = designs[nu], analyses[nu], metrics[nu]
        lines.append(f"| {nu} | {d.a:.4f} | {d.T_C:.4f} | {d.K_I:.4f} | {d.K_P:.4f} | {d.formula_pm_deg:.1f} | "
                     f"{a.crossover_rad_s:.3f} | {a.pm_exact_deg:.2f} | {a.pm_approx_deg:.2f} | "
                     f"{a.bandwidth_rad_s:.3f} | {m['overshoot_pct']:.1f} | {m['rise_time_s']:.3f} | "
                     f"{m['settling_time_s']:.2f} |")
    lines += [""] + table(claims)
    fq = measured["frequency"]
    lines += ["", "## The rule and a Monje-Vinagre design at the same w_c and phi_m", "",
              f"w_c = {fq['wc_rad_s']:.4f} rad/s (the rule's exact crossover), phi_m = {fq['pm_design_deg']:.0f} deg (eq. 20), "
              "flat phase at w_c (`fopid tune freq`, docs/frequency_design.md); overshoot of the unit step for loop gains "
              + ", ".join(f"{k:g}" for k in fq["gains"]) + " (exact FO loop; rig with K_E scaled):", "",
              "| design | K_P | T_C | nu / lambda | PM at w_c [deg] | slope [deg/decade] | overshoot exact [%] | overshoot rig [%] |",
              "|---|---|---|---|---|---|---|---|"]
    for key, label in (("rule", "rule (eqs. 19-22)"), ("monje", "Monje-Vinagre PI^lambda")):
        d_ = fq[key]
        lines.append(f"| {label} | {d_['Kp']:.4g} | {d_['Ti']:.4g} | {d_['lam']:.4f} | {d_['pm_deg']:.2f} | "
                     f"{d_['slope_deg_per_decade']:.3g} | " + ", ".join(f"{v:.1f}" for v in d_["overshoot_exact_pct"]) + " | "
                     + ", ".join(f"{v:.1f}" for v in d_["overshoot_rig_pct"]) + " |")
    lines += ["", "## Both papers together", "",
              "Joints of the manipulator linearized at q = (0, 0.5, 0.5) rad (gravity stiffness neglected), "
              f"PI^{nu_m} designed per joint, run on the nonlinear 3-DOF model with realistic I/O:", "",
              "| joint | K_E [rad/(V s)] | T_E [s] | neglected gravity stiffness [V/rad] | K_P | K_I | T_C | "
              "PM exact [deg] | overshoot [%] | settling [s] |", "|---|---|---|---|---|---|---|---|---|---|"]
    for j, (s, d, a) in enumerate(zip(servos, jd, ja)):
        m = mm["joints"][j]
        lines.append(f"| {j + 1} | {s.K_E:.4f} | {s.T_E:.4f} | {s.gravity_stiffness:.3f} | {d.K_P:.3f} | "
                     f"{d.K_I:.3f} | {d.T_C:.4f} | {a.pm_exact_deg:.2f} | {m['overshoot_pct']:.1f} | "
                     f"{'n/a' if m['settling_time_s'] is None else format(m['settling_time_s'], '.3f')} |")
    lines += ["", "Why the margin differs from eq. 20: see `docs/tuning.md`.", ""]
    lines += [f"![{p.stem}]({p.name})" for p in figs] + ["", "![manipulator](manipulator/positions_voltages.png)", ""]
    write_text(out / "report.md", "\n".join(lines) + "\n")
    summary = {"measurements": {k: ({str(a): b for a, b in v.items()} if isinstance(v, dict) else v)
                                for k, v in measured.items()},
               "designs": {str(nu): {**designs[nu].__dict__, **analyses[nu].__dict__, **metrics[nu]} for nu in NUS},
               "robustness": {str(nu): robust[nu] for nu in NUS}, "claims": claims, "manipulator": both}
    write_json(out / "summary.json", summary)
    print(f"wrote {out / 'report.md'}, {out / 'summary.json'} and {len(figs)} figures")
    for c in claims:
        print(f"  [{c['verdict']}] {c['claim']}")
    return 0
