"""Design to a specification (runtime/sim/spec.py, runtime/design/search.py, `fopid tune spec`).

References: the spec checker against responses computed by hand; the tuner against the
closed-form best P gain of the linear servo of paper 002 (eq. 10) under an overshoot
clause, and against a brute-force grid of the same sampled loop; the shipped tuned
configs re-simulated on their design steps.
"""
from __future__ import annotations

import copy
import json
import math
import pickle
import tomllib
from pathlib import Path

import numpy as np
import pytest

from fopid.runtime.cli import main
from fopid.runtime.design import DESIGN_COMMAND_LIMITS
from fopid.runtime.sim.config import ConfigError, load_experiment, parse_experiment
from fopid.runtime.design.search import (DEFAULT_STEPS, STOPPED_VIOLATION, DesignError, SearchSpace, design_spec, make_problem,
                                  run_candidate, run_candidates)
from fopid.runtime.sim.loop import run_python
from fopid.runtime.sim.kernel import run_kernel
from fopid.runtime.sim.metrics import run_metrics, step_metrics
from fopid.runtime.sim.spec import Specification, check, violation

ROOT = Path(__file__).resolve().parents[2]
K_E, T_E = 0.9779, 0.0798  # paper 002, eq. 10 (derive/sources/parameters.toml)


# --- the spec checker ----------------------------------------------------------------------------

def second_order(z, wn, step, t):
    wd = wn * math.sqrt(1 - z**2)
    return step * (1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / math.sqrt(1 - z**2) * np.sin(wd * t)))


def test_clauses_margins_and_violations_of_a_hand_computed_response():
    t = np.arange(0, 4, 1e-4)
    z, wn = 0.6, 10.0
    q = second_order(z, wn, 0.5, t)
    u = 4.0 * np.minimum(t / 0.1, 1.0)  # a ramp to 4 V in 0.1 s: rate 40 V/s
    m = step_metrics(t, q, 0.5, 0.0, u)
    overshoot = 100 * math.exp(-z * math.pi / math.sqrt(1 - z**2))  # 9.48 %
    spec = Specification(overshoot_pct=10.0, settling_time_s=2.0, steady_state_error_rad=1e-3,
                         peak_voltage_v=3.0, peak_rate_v_per_s=50.0)
    c = check(spec, m)
    assert c["overshoot_pct"]["margin"] == pytest.approx(10.0 - overshoot, abs=1e-4)
    assert c["overshoot_pct"]["holds"]
    assert c["peak_voltage_v"]["value"] == pytest.approx(4.0) and not c["peak_voltage_v"]["holds"]
    assert c["peak_rate_v_per_s"]["value"] == pytest.approx(40.0, rel=1e-6) and c["peak_rate_v_per_s"]["holds"]
    assert not c["meets_specification"]
    g = violation(spec, m, missing=99.0)
    assert g["peak_voltage_v"] == pytest.approx((4.0 - 3.0) / 3.0)
    assert g["overshoot_pct"] == 0.0 and g["peak_rate_v_per_s"] == 0.0
    # the paper's 2 % overshoot clause is violated by the relative excess
    g2 = violation(Specification(), m, missing=99.0)
    assert g2["overshoot_pct"] == pytest.approx((overshoot - 2.0) / 2.0, rel=1e-5)


def test_a_missing_figure_fails_its_clause():
    m = {"overshoot_pct": 0.5, "settling_time_s": None, "steady_state_error_rad": 0.0}
    assert not check(Specification(), m)["settling_time_s"]["holds"]
    assert violation(Specification(), m, missing=7.0)["settling_time_s"] == 7.0


def test_spec_table_in_a_config_is_checked_and_used_by_the_metrics():
    ex = parse_experiment({"spec": {"overshoot_pct": 50.0}, "experiment": {"duration": 0.5}})
    assert ex.spec.overshoot_pct == 50.0 and ex.spec.settling_time_s == 1.0
    m = run_metrics(run_kernel(ex))
    assert m["specification"]["overshoot_pct"] == 50.0
    with pytest.raises(ConfigError, match=r"spec\.settling_time_s: .*allowed"):
        parse_experiment({"spec": {"settling_time_s": 0.0}})
    with pytest.raises(ConfigError, match=r"spec\.rise: unknown key"):
        parse_experiment({"spec": {"rise": 1.0}})


# --- the tuner against a known optimum -----------------------------------------------------------

def servo_config(**controller) -> dict:
    return {"experiment": {"model": "lino_servo", "duration": 2.0, "period": 1e-3},
            "reference": {"q0": 0.0, "r": 1.0},
            "controller": {"family": "P", "mode": "feedback", "Kp": 1.0, "saturation_v": 10.0, **controller},
            "io": {"ideal": True, "joint_limits_rad": [[-100.0, 100.0]]},
            "spec": {"overshoot_pct": 2.0, "settling_time_s": 1.5, "steady_state_error_rad": 1e-2}}


def test_best_p_gain_of_the_linear_servo_is_the_closed_form_and_the_grid_optimum():
    """P on K_E/(s(1 + T_E s)): zeta = 1/(2 sqrt(Kp K_E T_E)); ITAE falls as zeta falls towards
    0.7, so the optimum under overshoot < 2 % is the gain at which the overshoot is 2 %:
    zeta* = -ln(0.02)/sqrt(pi^2 + ln(0.02)^2), Kp* = 1/(4 zeta*^2 K_E T_E)."""
    zeta = -math.log(0.02) / math.sqrt(math.pi**2 + math.log(0.02) ** 2)
    kp_closed = 1 / (4 * zeta**2 * K_E * T_E)
    data = servo_config()
    problem = make_problem(data, ROOT / "configs", steps=(1.0,))
    space = SearchSpace("P", 1, bounds={"Kp": (1.0, 20.0)})
    d = design_spec(problem, space, data["controller"], budget=120, seed=3, progress=False)
    kp = space.describe(d.best_z)["Kp[0]"]
    assert d.feasible
    # a brute-force grid of the same sampled loop
    grid = np.linspace(4.5, 6.0, 61)
    best = None
    for g in grid:
        r = run_candidate(problem, space.controller([math.log10(g)], data["controller"]))
        if r["feasible"] and (best is None or r["objective"] < best[1]):
            best = (g, r["objective"])
    step_grid = grid[1] - grid[0]
    assert abs(kp - best[0]) <= 2 * step_grid
    assert d.best["objective"] <= best[1] * 1.01
    # the sampled loop differs from the continuous one by the 1 ms sampling: within 3 %
    assert kp == pytest.approx(kp_closed, rel=0.03)


def test_same_seed_same_design_and_workers_do_not_change_it():
    data = servo_config()
    problem = make_problem(data, ROOT / "configs", steps=(1.0, -0.5))
    space = SearchSpace("PD", 1)
    a = design_spec(problem, space, data["controller"], budget=40, seed=5, progress=False)
    b = design_spec(problem, space, data["controller"], budget=40, seed=5, progress=False)
    assert np.array_equal(a.best_z, b.best_z) and a.best == b.best
    c = design_spec(problem, space, data["controller"], budget=40, seed=6, progress=False)
    assert not np.array_equal(a.best_z, c.best_z)


def test_a_candidate_that_stops_is_infeasible_not_a_crash():
    data = servo_config()
    data["io"]["joint_limits_rad"] = [[-0.5, 1.01]]  # any overshoot above 1 % hits the limit
    problem = make_problem(data, ROOT / "configs", steps=(1.0,))
    r = run_candidate(problem, {**data["controller"], "Kp": [200.0]})
    assert r["stopped"] == 1 and not r["feasible"]
    assert all(v == STOPPED_VIOLATION for v in r["violation"].values())


@pytest.mark.slow
def test_a_candidate_after_others_is_judged_as_one_validated_whole():
    """The first candidate's config is validated whole and kept; later candidates replace only its
    controller. The reference is a fresh problem per candidate (every config validated whole), on a
    FO plant config whose variants change the plant (and, in one, the operator: validated whole)."""
    data = tomllib.loads((ROOT / "configs" / "rojas_fopd.toml").read_text())
    variants = [{}, {"plant.m3": 0.4}, {"controller.operator.order": 3}]
    steps = ((0.2, 0.5), (0.2, -0.5), (0.2, 0.5))  # per joint: two design cases
    cands = [{**data["controller"], "mode": "feedback", "Kp": [kp, 150.0, 60.0], "alpha": [a, 0.6, 0.5]}
             for kp, a in ((8.0, 0.7), (20.0, 0.4), (5.0, 0.9))]
    cands.append({**cands[0], "Kp": [-1.0, 1.0, 1.0]})  # refused by the schema: infeasible, in both paths
    kept = make_problem(data, ROOT / "configs", steps=steps, variants=variants)
    unchanged = copy.deepcopy((data, cands))
    for c in cands:
        fresh = make_problem(data, ROOT / "configs", steps=steps, variants=variants)
        a, b = run_candidate(kept, c, detail=True), run_candidate(fresh, c, detail=True)
        assert a.pop("kernel_s") >= 0 and b.pop("kernel_s") >= 0 and a == b
    # the candidates together (one batch of runs of different controllers) as each alone
    together = run_candidates(fresh, cands, detail=True)
    for c, t in zip(cands, together):
        alone = run_candidate(make_problem(data, ROOT / "configs", steps=steps, variants=variants), c, detail=True)
        assert t.pop("kernel_s") >= 0 and alone.pop("kernel_s") >= 0 and t == alone
    # the operator variant was set in its runs' configs, not in the candidates' tables (which every
    # variant reads) nor in the config's (whose operator table they share here)
    assert (data, cands) == unchanged
    assert len(kept._validated) == len(variants) and not any(pickle.loads(pickle.dumps(kept))._validated.values())


@pytest.mark.parametrize("family,budget", [("P", 5), ("P", 11), ("P", 37), ("PDa", 45), ("PDa", 100), ("PIlDa", 100)])
def test_a_search_evaluates_at_most_its_budget(family, budget):
    # whole generations of scipy's population, max(5, popsize x variables), the start point in the first:
    # never past --budget ("candidates to evaluate, at most"), and the start point's own result kept
    data = servo_config()
    problem = make_problem(data, ROOT / "configs", steps=(1.0,))
    space = SearchSpace(family, 1)
    d = design_spec(problem, space, data["controller"], budget=budget, seed=1, progress=False)
    members = max(5, math.ceil(min(60, max(10, 5 * len(space.variables))) / len(space.variables))
                  * len(space.variables))
    assert d.evaluations <= budget
    if budget > 2 * members:  # room for generations after the first: the budget is used, not wasted
        assert d.evaluations > budget - members
    alone = run_candidate(problem, space.controller(space.start(data["controller"]), data["controller"]))
    assert alone.pop("kernel_s") >= 0 and d.start == alone  # the start point's result, as run alone


@pytest.mark.parametrize("family,lowest", [("P", 5), ("PDa", 5)])
def test_a_budget_below_one_generation_is_refused_with_the_lowest_allowed(family, lowest):
    data = servo_config()
    problem = make_problem(data, ROOT / "configs", steps=(1.0,))
    space = SearchSpace(family, 1)
    for budget in (lowest - 1, 0, -5):
        with pytest.raises(DesignError, match=rf"^--budget: {budget} .*allowed: {lowest} \.\. 100000 candidates"):
            design_spec(problem, space, data["controller"], budget=budget, progress=False)
    with pytest.raises(DesignError, match=rf"^--budget: 100001 is out of range; allowed: {lowest} \.\. 100000"):
        design_spec(problem, space, data["controller"], budget=100_001, progress=False)
    assert design_spec(problem, space, data["controller"], budget=lowest, progress=False).evaluations <= lowest


def test_bad_design_requests_name_the_option():
    with pytest.raises(DesignError, match="--family"):
        SearchSpace("PDD", 3)
    with pytest.raises(DesignError, match="--bound Kp: low < high"):
        SearchSpace("PD", 3, {"Kp": (5.0, 1.0)})
    with pytest.raises(DesignError, match="--bound alpha: .*allowed range"):
        SearchSpace("PDa", 3, {"alpha": (0.5, 1.5)})
    with pytest.raises(DesignError, match="--tune-operator"):
        SearchSpace("PD", 3, tune_operator=True)
    with pytest.raises(DesignError, match="--steps"):
        make_problem(servo_config(), ROOT / "configs", steps=(0.0,))
    with pytest.raises(DesignError, match=r"--steps: the step \+4 rad"):
        make_problem(servo_config(), ROOT / "configs", steps=(4.0,))
    with pytest.raises(DesignError, match="--objective"):
        make_problem(servo_config(), ROOT / "configs", objective="speed")


@pytest.mark.slow
def test_infeasible_spec_ends_with_a_report_and_exit_code_3(tmp_path, capsys):
    cfg = tmp_path / "servo.toml"
    import tomli_w

    cfg.write_text(tomli_w.dumps(servo_config()))
    code = main(["tune", "spec", str(cfg), "--out", str(tmp_path / "out"), "--spec-settling", "0.001",
                 "--steps", "1.0", "--budget", "20", "--workers", "1", "--quiet"])
    assert code == 3
    cap = capsys.readouterr()
    err = cap.err
    assert "no feasible gains found" in err and "settling_time_s" in err
    report = (tmp_path / "out" / "report.md").read_text()
    assert "No feasible gains found" in report and "does not hold" in report
    # every row of every table has its header's columns (a clause's own |e_ss| escaped, not a column)
    import re

    columns = None
    for line in report.splitlines():
        if not line.startswith("|"):
            columns = None
            continue
        n = len(re.findall(r"(?<!\\)\|", line))
        columns = n if columns is None else columns
        assert n == columns, line
    assert "\\|steady-state error\\|" in report
    # the start point violates the 1 ms settling clause too, and the report says so by its start objective
    assert "infeasible: it violates settling_time_s" in report
    result = json.loads((tmp_path / "out" / "tuning.json").read_text())
    assert result["meets_specification"] is False and result["worst_margin"]["settling_time_s"] < 0
    assert (tmp_path / "out" / "tuned.toml").exists() and (tmp_path / "out" / "convergence.png").exists()
    assert "candidates" in cap.out and "mode:" not in cap.out  # feedback in, feedback out: nothing to say


def test_a_search_in_another_mode_than_the_configs_says_so(tmp_path, capsys):
    import tomli_w

    cfg = tmp_path / "servo.toml"
    cfg.write_text(tomli_w.dumps(servo_config(family="PIl", Ti=1.0, lam=0.5, mode="paper")))
    main(["tune", "spec", str(cfg), "--out", str(tmp_path / "out"), "--steps", "1.0", "--budget", "20",
          "--workers", "1", "--quiet"])
    out = capsys.readouterr().out
    assert "mode: feedback (the config's law is paper; --mode paper tunes that one)" in out
    result = json.loads((tmp_path / "out" / "tuning.json").read_text())
    assert (result["mode"], result["config_mode"]) == ("feedback", "paper")
    assert "Mode: feedback (the config's: paper" in (tmp_path / "out" / "report.md").read_text()


def test_bad_cli_requests_exit_2(tmp_path, capsys):
    assert main(["tune", "spec", str(ROOT / "configs/rojas_fopd.toml"), "--out", str(tmp_path / "o"),
                 "--bound", "Kp=3", "--workers", "1"]) == 2
    assert "--bound" in capsys.readouterr().err
    assert main(["tune", "spec", str(ROOT / "configs/rojas_fopd.toml"), "--out", str(tmp_path / "o"),
                 "--spec-overshoot", "-1", "--workers", "1"]) == 2
    assert "overshoot" in capsys.readouterr().err
    assert main(["tune", "spec", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "does not exist" in capsys.readouterr().err


# --- the shipped tuned configs ---------------------------------------------------------------------

@pytest.mark.parametrize("name", ["rojas_fopd_tuned", "rojas_fopid_tuned", "rojas_pd_tuned", "rojas_pid_tuned"])
def test_shipped_tuned_configs_meet_their_spec_on_every_design_step(name):
    path = ROOT / "configs" / f"{name}.toml"
    data = tomllib.loads(path.read_text())
    ex = load_experiment(path)
    # paper 000's, with the command limits every design path holds (issue 28.3)
    assert ex.spec == Specification(**DESIGN_COMMAND_LIMITS)
    # the config as shipped, in what `fopid simulate` runs
    m = run_metrics(run_python(ex))
    assert m["stopped"] is None and all(j["specification"]["meets_specification"] for j in m["joints"])
    problem = make_problem(data, path.parent, steps=DEFAULT_STEPS)
    r = run_candidate(problem, data["controller"], detail=True)
    assert r["stopped"] == 0 and r["feasible"], r["worst"]


@pytest.mark.slow
def test_robustness_set_is_used_in_the_search_and_its_pass_rate_is_measured(tmp_path):
    """A sweep over the servo's gain K_E: the tuned gain must meet the overshoot clause on every variant
    used in the search; the pass rate over all variants is counted run by run."""
    import tomli_w

    from fopid.runtime.design.report import tune_spec

    cfg = tmp_path / "servo.toml"
    cfg.write_text(tomli_w.dumps(servo_config()))
    sweep = tmp_path / "ke.toml"
    sweep.write_text(f'[sweep]\nbase = "{cfg.name}"\nmethod = "grid"\n[[sweep.vary]]\npath = "plant.K_E"\n'
                     f'values = [{K_E * 1.3}, {K_E}, {K_E * 0.7}, {K_E * 2.5}]\n')
    code, res = tune_spec(cfg, tmp_path / "out", family="P", steps=(1.0,), robust=sweep, robust_samples=3,
                          budget=60, workers=1, progress=False, bounds={"Kp": (1.0, 20.0)})
    assert code == 0 and res["search"]["robust_variants_in_search"] == 3
    rb = res["robustness"]
    assert rb["variants"] == 4
    # the largest K_E (2.5x) was not in the search: with the gain tuned to the 1.3x edge it overshoots
    kp = res["gains"]["Kp"][0]
    data = servo_config(Kp=kp)
    expected, overshoot = 0, []
    for ke in (K_E * 1.3, K_E, K_E * 0.7, K_E * 2.5):
        data["plant"] = {"K_E": ke}
        r = run_candidate(make_problem(data, ROOT / "configs", steps=(1.0,)), data["controller"])
        expected += r["feasible"]
        overshoot.append(r["worst"]["overshoot_pct"])
    assert rb["passed"] == expected and expected == 3
    report = (tmp_path / "out" / "report.md").read_text()
    assert "3 of 4 variants" in report
    # the worst overshoot over the variants, and its verdict against the 2 % clause, in the report's table
    row = next(line for line in report.split("## Robustness")[1].splitlines() if line.startswith("| overshoot"))
    assert float(row.split("|")[2].split()[0]) == pytest.approx(max(overshoot), rel=5e-3)  # 3 digits
    assert max(overshoot) > 2.0 and row.rstrip().endswith("| does not hold |")


def test_tune_operator_varies_order_and_band_within_their_bounds(tmp_path):
    data = servo_config(family="PIl", Ti=1.0, lam=0.5, operator={"method": "maione", "order": 5, "band": [0.01, 100.0]})
    problem = make_problem(data, ROOT / "configs", steps=(1.0,))
    space = SearchSpace("PIl", 1, bounds={"order": (2, 6), "band_high": (100.0, 500.0)}, tune_operator=True)
    assert [v.name for v in space.variables][-3:] == ["order", "band_low", "band_high"]
    d = design_spec(problem, space, data["controller"], budget=40, seed=2, progress=False)
    c = space.controller(d.best_z, data["controller"])
    op = c["operator"]
    assert isinstance(op["order"], int) and 2 <= op["order"] <= 6
    assert 1e-3 <= op["band"][0] <= 1.0 and 100.0 <= op["band"][1] <= 500.0
    # the tuned controller is a valid config that runs
    cfg = dict(data, controller=c)
    run = run_metrics(run_kernel(parse_experiment(cfg, "tuned", ROOT / "configs")))
    assert run["stopped"] is None
    with pytest.raises(DesignError, match="--bound band_low/band_high"):
        SearchSpace("PIl", 1, bounds={"band_low": (0.1, 200.0)}, tune_operator=True)
