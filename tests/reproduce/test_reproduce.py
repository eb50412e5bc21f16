"""The reproduction reports: every verdict is computed from its measurement against a stated
criterion. Each criterion is fed a measurement on either side of its threshold; the whole
reports are produced once and their verdicts checked against their own measured numbers."""
from __future__ import annotations

import copy
import json

import pytest

from fopid.runtime.reproduce import lino as reproduce_lino, rojas as reproduce_rojas
from fopid.runtime.sim.config import load_experiment
from fopid.runtime.sim.verdicts import Criterion, judge

JOINT_OK = {"overshoot_pct": 1.0, "rise_time_s": 0.1, "settling_time_s": 0.3, "steady_state_error_rad": 1e-4,
            "specification": {"meets_specification": True}}


def rojas_measurements(**over) -> dict:
    metrics = {n: {"stopped": None, "joints": [dict(JOINT_OK) for _ in range(3)]} for n in reproduce_rojas.EXPERIMENTS}
    m = {"metrics": metrics, "closed_form_worst": 1e-4, "fo_sensitivity": [1.0, 1.0, 1.0],
         "share": {j: (0.1, 0.1, 10.0) for j in range(3)}, "paper_vs_feedback_dq": 0.0, "p12_excess": 0.0,
         "qd2_peak": 10.0, "c_agreement": {n: 0.0 for n in reproduce_rojas.EXPERIMENTS},
         "robustness": {"runs": 10, "m3_range": [0.2, 0.5], "pass_rate": 1.0, "stopped": 0,
                        "overshoot_min": [0.5] * 3, "overshoot_max": [1.5] * 3},
         "tuned": {n: {"steps_met": 6, "steps": 6, "step_sizes": ["0.1", "-0.1", "0.5", "-0.5", "1", "-1"],
                       "worst": {"overshoot_pct": 1.0}} for n in reproduce_rojas.TUNED_CONFIGS},
         "tuned_gains": {n: "Kp = 1, 2, 3" for n in reproduce_rojas.TUNED_CONFIGS}}
    m.update(over)
    return m


def verdicts(claims) -> list[bool]:
    return [c["verdict"].startswith("holds") for c in claims]


def test_criterion_on_both_sides_of_its_threshold():
    c = Criterion("x", "<=", 1e-3)
    assert c.holds(1e-3) and not c.holds(1.0001e-3) and not c.holds(None) and not c.holds(float("nan"))
    assert judge("a", "b", 2.0, Criterion("x", ">", 1.0))["verdict"] == "holds"
    assert judge("a", "b", 1.0, Criterion("x", ">", 1.0))["verdict"] == "does not hold"
    assert judge("a", "b", 1.0, Criterion("x", ">", 1.0))["criterion"] == "holds if x > 1"


def test_every_rojas_verdict_follows_its_measurement():
    good = reproduce_rojas.rojas_claims(rojas_measurements())
    assert all(verdicts(good)), [c["claim"] for c in good if not c["verdict"].startswith("holds")]
    assert all(c["criterion"].startswith("holds if") for c in good)
    # flip each measurement across its criterion: exactly that row changes
    bad_joint = dict(JOINT_OK, overshoot_pct=30.0, specification={"meets_specification": False})
    for i, name in enumerate(["rojas_fopd_ideal", "rojas_fopd", "rojas_fopid", "rojas_fopd_feedback",
                              "rojas_fopid_feedback"]):
        m = rojas_measurements()
        m["metrics"][name]["joints"][1] = bad_joint
        v = verdicts(reproduce_rojas.rojas_claims(m))
        assert not v[i] and sum(v) == len(v) - 1
        m = rojas_measurements()
        m["metrics"][name]["stopped"] = "joint 1 beyond its limit"
        assert not verdicts(reproduce_rojas.rojas_claims(m))[i]
    flips = [
        (5, lambda m: m["metrics"]["rojas_fopid"]["joints"][0].update(settling_time_s=0.5)),
        (5, lambda m: m["metrics"]["rojas_fopd"]["joints"][2].update(settling_time_s=None)),
        (6, lambda m: m.update(closed_form_worst=1.1e-3)),
        (7, lambda m: m.update(fo_sensitivity=[1.0, 1e-9, 1.0])),
        (8, lambda m: m.update(p12_excess=0.353)),
        (9, lambda m: m["robustness"].update(pass_rate=0.94)),
        (10, lambda m: m["c_agreement"].update(rojas_fopd=2e-9)),
        (11, lambda m: m["tuned"]["rojas_fopd_tuned"].update(steps_met=5)),
        (12, lambda m: m["tuned"]["rojas_fopid_tuned"].update(steps_met=0)),
    ]
    for row, flip in flips:
        m = rojas_measurements()
        flip(m)
        v = verdicts(reproduce_rojas.rojas_claims(m))
        assert not v[row] and sum(v) == len(v) - 1, (row, v)


def lino_measurements(**over) -> dict:
    nus = (0.2, 0.4)
    m = {"nus": nus, "u_B": 0.07, "eps": 0.01, "order": 5,
         "formula_pm_deg": {nu: 90 * (1 - nu) for nu in nus}, "pm_exact_deg": {nu: 90 * (1 - nu) + 1 for nu in nus},
         "pm_approx_deg": {nu: 90 * (1 - nu) + 1.5 for nu in nus}, "pm_control_deg": {nu: 90 * (1 - nu) + 1.5 for nu in nus},
         "u_c": {nu: 0.07 / 1.7 for nu in nus}, "u_bw": {nu: 0.07 for nu in nus},
         "pm_spread_deg": {nu: 2.0 for nu in nus}, "os_spread_pct": {nu: 3.0 for nu in nus},
         "overshoot_pct": [10.0, 20.0], "rise_time_s": [0.3, 0.2], "settling_time_s": [1.0, 2.0],
         "a_tilde": {0.2: 3.0, 0.9: 1.5},
         "time_domain": {"nu": 0.5, "pm_design_deg": 45.0, "overshoot_target_pct": 30.0,
                         "rule": {"Kp": 0.67, "T_C": 0.085, "pm_exact_deg": 44.0, "overshoot_pct": 29.0,
                                  "settling_time_s": 2.6, "itae": 0.4, "peak_command_v": 1.0},
                         "time_domain": {"Kp": 0.7, "T_C": 0.1, "pm_exact_deg": 44.5, "overshoot_pct": 25.0,
                                         "settling_time_s": 2.0, "itae": 0.3, "peak_command_v": 0.9,
                                         "candidates": 150, "feasible": True},
                         "time_domain_same_effort": {"Kp": 0.7, "T_C": 0.1, "pm_exact_deg": 44.5,
                                                     "overshoot_pct": 25.0, "settling_time_s": 2.0, "itae": 0.3,
                                                     "peak_command_v": 0.9, "candidates": 150, "feasible": True}}}
    m.update(over)
    return m


def test_every_lino_verdict_follows_its_measurement():
    good = reproduce_lino.lino_claims(lino_measurements())
    assert all(verdicts(good)), [c["verdict"] for c in good]
    flips = [
        (0, {"pm_exact_deg": {0.2: 72.0 + 2.01, 0.4: 55.0}}),
        (1, {"u_c": {0.2: 0.07 / 1.7 * 1.26, 0.4: 0.07 / 1.7}}),
        (2, {"pm_spread_deg": {0.2: 5.01, 0.4: 1.0}}),
        (3, {"overshoot_pct": [20.0, 20.0]}),
        (3, {"rise_time_s": [0.2, 0.21]}),
        (3, {"settling_time_s": [1.0, None]}),
        (4, {"a_tilde": {0.2: 3.0, 0.9: 0.99}}),
        (5, {"pm_approx_deg": {0.2: 72.0 + 1 + 1.01, 0.4: 55.0}}),
    ]
    td = lino_measurements()["time_domain"]
    worse_pm = copy.deepcopy(td)
    worse_pm["time_domain"]["pm_exact_deg"] = 46.0  # 1 deg off, as far as the rule
    flips.append((6, {"time_domain": worse_pm}))
    high_os = copy.deepcopy(td)
    high_os["time_domain"]["overshoot_pct"] = 30.01
    flips.append((7, {"time_domain": high_os}))
    worse_pm2 = copy.deepcopy(td)
    worse_pm2["time_domain_same_effort"]["pm_exact_deg"] = 46.0
    flips.append((8, {"time_domain": worse_pm2}))
    high_os2 = copy.deepcopy(td)
    high_os2["time_domain_same_effort"]["overshoot_pct"] = 30.01
    flips.append((9, {"time_domain": high_os2}))
    rule_os = copy.deepcopy(td)
    rule_os["rule"]["overshoot_pct"] = 44.3
    flips.append((10, {"time_domain": rule_os}))
    for row, over in flips:
        v = verdicts(reproduce_lino.lino_claims(lino_measurements(**over)))
        assert not v[row] and sum(v) == len(v) - 1, (row, over, v)


def test_the_fractional_sensitivity_tells_feedback_from_the_printed_law():
    """The measurement behind the 'FO terms act on e(t)' row, on the shipped configs."""
    paper = reproduce_rojas._fractional_sensitivity(load_experiment(reproduce_rojas._config("rojas_fopid")))
    feedback = reproduce_rojas._fractional_sensitivity(load_experiment(reproduce_rojas._config("rojas_fopid_feedback")))
    assert max(paper) < 1e-9          # R_d, R_i of Sec. IV depend on (T, r) only
    assert min(feedback) > 1e-3       # a true D^alpha / I^lambda of the error responds to y


@pytest.mark.slow
@pytest.mark.parametrize("paper", ["rojas", "lino"])
def test_reproduce_writes_a_report_whose_verdicts_match_its_numbers(paper, tmp_path):
    mod = reproduce_rojas if paper == "rojas" else reproduce_lino
    assert mod.reproduce(tmp_path) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    report = (tmp_path / "report.md").read_text()
    claims = summary["claims"]
    assert len(claims) >= 6
    for c in claims:
        assert c["criterion"] in report.replace("\\|", "|") and c["verdict"] in report
    # recomputing the verdicts from the stored measurements gives the stored verdicts
    if paper == "rojas":
        assert summary["claims"][-1]["verdict"] == "holds"   # Python and C agree on the shipped configs
    else:
        m = copy.deepcopy(summary["measurements"])
        for k in ("formula_pm_deg", "pm_exact_deg", "pm_approx_deg", "pm_control_deg", "u_c", "u_bw",
                  "pm_spread_deg", "os_spread_pct", "a_tilde"):
            m[k] = {float(a): b for a, b in m[k].items()}
        m["nus"] = [float(x) for x in m["nus"]]
        assert [c["verdict"] for c in reproduce_lino.lino_claims(m)] == [c["verdict"] for c in claims]


@pytest.mark.parametrize("nu", [0.3, 0.8])
def test_ideal_loop_overshoot_against_the_mittag_leffler_step_response(nu):
    # the unit step response of 1/(1 + s^a) is 1 - E_a(-t^a) (Mittag-Leffler); its series at 20 digits,
    # maximised on a fine grid and refined by golden section: a second method, no Laplace inversion
    import mpmath as mp

    from fopid.runtime.reproduce.lino_time_domain import ideal_loop_overshoot

    a = 1 + nu
    with mp.workdps(20):  # the series cancels about 4 digits for t <= 7.5 s
        def y(t):
            z, total, k = -mp.mpf(t) ** a, mp.mpf(0), 0
            while True:  # terms grow, then fall below 1e-18
                term = z ** k / mp.gamma(a * k + 1)
                total += term
                if k > abs(z) and abs(term) < mp.mpf(10) ** -18:
                    return 1 - total
                k += 1

        ts = [0.25 * k for k in range(1, 31)]  # the first peak, the highest, is before 7.5 s
        i = max(range(len(ts)), key=lambda k: y(ts[k]))
        lo, hi = mp.mpf(ts[i - 1]), mp.mpf(ts[i + 1])
        g = (mp.sqrt(5) - 1) / 2
        for _ in range(30):  # 0.5 s * 0.618^30: 3e-7 s (the peak is flat: 1e-13 in its value)
            c, d = hi - g * (hi - lo), lo + g * (hi - lo)
            lo, hi = (lo, d) if y(c) > y(d) else (c, hi)
        peak = float(y((lo + hi) / 2))
    assert ideal_loop_overshoot(nu) == pytest.approx(100 * (peak - 1), abs=1e-6)
