"""What friction changes (issue 27 item 5): the friction configs' values against their documented
derivation, the friction rig's verdicts against their measurements, and the physics the verdicts rest
on — a P/PD loop stops within the friction band and stays still, a PI loop with static friction hunts
(cross-checked by an independent 1-DOF stick-slip simulator written here)."""
from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from fopid.runtime.reproduce import rojas as reproduce_rojas
from fopid.runtime.sim.config import load_experiment, parse_experiment
from fopid.runtime.sim.friction_rig import TRAPEZOID, friction_claims, trapezoid_variant
from fopid.runtime.sim.hunting import hunting_threshold_rad, limit_cycle, run_hunting
from fopid.runtime.sim.kernel import run_kernel
from fopid.runtime.sim.metrics import run_metrics
from fopid.runtime.sim.tomlfile import load_toml

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"
FRICTION = {"rojas_fopd_friction": "rojas_fopd", "rojas_pid_friction": "rojas_pid_tuned",
            "rojas_fopid_friction": "rojas_fopid_tuned"}


def table1() -> dict:
    raw = tomllib.loads((ROOT / "derive" / "sources" / "parameters.toml").read_text())["rojas_table1"]
    return {k: float(v["value"]) for k, v in raw.items() if isinstance(v, dict)}


# --- the shipped friction configs ---------------------------------------------------------------

def test_friction_configs_hold_the_documented_derivation():
    p = table1()
    I_0, I_g = 0.15, 0.10  # A: the motor's no-load current and the gearhead's loss as a current (docs/friction.md)
    T_c = p["K_m"] * (I_0 + I_g)  # N m at the motor shaft
    u_c = p["R_a"] * T_c / (p["K_A"] * p["K_m"])  # V of DAC input that balances T_c at rest
    assert u_c == pytest.approx(0.0732353, rel=1e-6)
    for name in FRICTION:
        ex = load_experiment(CONFIGS / f"{name}.toml")
        fr = ex.friction
        assert fr.coulomb_v == pytest.approx((u_c,) * 3, rel=1e-6)
        assert fr.static_v == pytest.approx((1.4 * u_c,) * 3, rel=1e-6)  # breakaway 1.4 x Coulomb
        assert 1.3 <= fr.static_v[0] / fr.coulomb_v[0] <= 1.5
        assert fr.stribeck_rad_s == (0.01,) * 3 and fr.viscous_v_s_per_rad == (0.0,) * 3
        assert 0.01 * p["n"] == pytest.approx(0.655)  # the Stribeck velocity at the motor shaft [rad/s]


@pytest.mark.parametrize("name", sorted(FRICTION))
def test_friction_configs_are_their_sources_plus_friction(name):
    a = load_toml(CONFIGS / f"{name}.toml", "config")
    b = load_toml(CONFIGS / f"{FRICTION[name]}.toml", "config")
    assert a.pop("friction") and "friction" not in b
    for k in ("name", "description", "duration"):
        a["experiment"].pop(k), b["experiment"].pop(k)
    assert a == b


def test_hunting_threshold_is_two_counts_at_the_joint():
    ex = load_experiment(CONFIGS / "rojas_pid_friction.toml")
    p = table1()
    want = 2 * 2 * math.pi / (4096 * p["n"])  # 4096 counts per motor revolution, gear n:1
    assert hunting_threshold_rad(ex) == pytest.approx([want] * 3, rel=1e-12)


# --- the verdicts follow their measurements -----------------------------------------------------

def figures(e_ss=1e-4, amp=0.0, hunting_joints=0, track=1e-3) -> dict:
    joints = [{"steady_state_error_rad": e_ss, "limit_cycle_amplitude_rad": amp, "limit_cycle_period_s": None,
               "hunting": False, "threshold_rad": 4.7e-5, "tracking_rms_rad": track, "tracking_max_rad": track}] * 3
    return {"friction_active": True, "stopped": None, "joints": joints, "worst_abs_e_ss_rad": e_ss,
            "worst_hunting_amplitude_rad": amp, "hunting_joints": hunting_joints, "worst_tracking_rms_rad": track}


def holds(claims) -> list[bool]:
    return [c["verdict"].startswith("holds") for c in claims]


def test_friction_verdicts_flip_where_the_numbers_cross():
    io = figures(e_ss=2e-4, amp=1e-4, hunting_joints=1, track=2e-3)
    assert holds(friction_claims("FO", figures(), "IO", io)) == [True, True, True, True]
    # each clause alone: just below / at / above the IO's number
    for key, kw, at_equal in (("worst_abs_e_ss_rad", "e_ss", False), ("worst_hunting_amplitude_rad", "amp", True),
                              ("worst_tracking_rms_rad", "track", False)):
        i = ("worst_abs_e_ss_rad", "worst_hunting_amplitude_rad", "worst_tracking_rms_rad").index(key)
        for factor, expect in ((0.999, True), (1.0, at_equal), (1.001, False)):
            fo = figures(**{kw: io[key] * factor})
            v = holds(friction_claims("FO", fo, "IO", io))
            assert v[i] is expect and v[3] is (expect and all(v[:3])), (key, factor, v)
            others = [v[k] for k in range(3) if k != i]
            assert all(others)
    # a run that stopped has no figures: no clause holds on them
    fo = figures()
    fo["worst_abs_e_ss_rad"] = None
    v = holds(friction_claims("FO", fo, "IO", io))
    assert v == [False, True, True, False]
    assert "e_ss" in friction_claims("FO", fo, "IO", io)[3]["verdict"]


def test_rojas_friction_rows_follow_their_measurements():
    ok = {"stopped": None, "joints": [{"overshoot_pct": 1.0, "settling_time_s": 0.3, "steady_state_error_rad": 1e-4,
                                       "specification": {"meets_specification": True}}] * 3}
    m = {"friction": {n: {**figures(), "metrics": copy.deepcopy(ok)} for n in reproduce_rojas.FRICTION_CONFIGS}}
    m["friction"]["rojas_pid_friction"].update(figures(e_ss=2e-4, amp=1e-4, hunting_joints=1, track=2e-3))
    assert all(holds(reproduce_rojas.friction_rig_claims(m)))
    m["friction"]["rojas_fopd_friction"]["hunting_joints"] = 1  # the FOPD (no integral) row flips alone
    v = holds(reproduce_rojas.friction_rig_claims(m))
    assert not v[3] and sum(v) == len(v) - 1
    # with the feedforward: a row per config (smaller |e_ss| with it than without) and the pair's four
    m["friction"]["rojas_fopd_friction"]["hunting_joints"] = 0
    m["friction_ff"] = {n: figures(e_ss=0.5e-4) for n in reproduce_rojas.FRICTION_CONFIGS}
    m["friction_ff"]["rojas_pid_friction"] = figures(e_ss=0.9e-4, amp=1e-4, hunting_joints=1, track=2e-3)
    v = holds(reproduce_rojas.friction_rig_claims(m))
    assert len(v) == 8 + 3 + 4 and all(v)
    m["friction_ff"]["rojas_fopd_friction"] = figures(e_ss=1e-4)  # no better than without: that row flips
    v = holds(reproduce_rojas.friction_rig_claims(m))
    assert not v[8] and sum(v) == len(v) - 1


# --- the physics -------------------------------------------------------------------------------

def test_a_pd_loop_stops_within_the_friction_band_and_stays_still():
    """A PD loop (the PID config's K_p, T_d; no integral) on the friction rig. At rest the D term is 0 and
    the joint is held iff |u - d_j(q)| <= F_s, u = K_p (r - y): so |K_p (r - q) - d_j(q)| <= F_s + K_p (one
    encoder count at the joint) + one DAC step (16 bits over +-10 V), and q then stays exactly still."""
    data = load_toml(CONFIGS / "rojas_pid_friction.toml", "config")
    data["controller"]["family"] = "PD"
    data["controller"].pop("Ti")
    data["experiment"]["duration"] = 4.0
    ex = parse_experiment(data, "pd_friction", CONFIGS)
    run = run_kernel(ex)
    assert run.stopped is None
    tail = run.t >= 3.0
    assert np.all(run.qd[tail] == 0.0) and np.all(run.q[tail] == run.q[-1])  # exactly at rest
    F_s = ex.friction.static_v[0]
    count = 2 * math.pi / (4096 * table1()["n"])
    lsb = 20.0 / 65535
    d = ex.model.gravity_vector(run.q[-1], ex.model.parameters(**ex.params))  # V: gravity at the input
    for j, c in enumerate(ex.joints):
        e = ex.r[j] - run.q[-1, j]
        assert abs(c.kp * e - d[j]) <= F_s + c.kp * count + lsb, j
    assert not any(h["hunting"] for h in run_hunting(run))
    # the band is a real bound here: joint 1 (no gravity) stops off target, by more than a count
    assert abs(ex.r[0] - run.q[-1, 0]) > count


def stick_slip_pi(K, T, Kp, Ti, F_c, F_s, r, h, n, sub=20):
    """An independent servo T q'' + q' = K (u - f) under a sampled PI u = K_p (e + sum(e) h / T_i), held for
    a period; f: Coulomb F_c against the motion, and at rest the joint stays exactly still while |u| <= F_s
    (explicit stick logic; a velocity that would change sign stops at 0). Semi-implicit Euler, sub steps a
    period."""
    dt = h / sub
    q = w = s = 0.0
    out = np.empty(n)
    for k in range(n):
        e = r - q
        s += h * e
        u = Kp * (e + s / Ti)
        out[k] = q
        for _ in range(sub):
            if w == 0.0 and abs(u) <= F_s:
                continue
            f = F_c * math.copysign(1.0, w if w != 0.0 else u)
            wn = w + dt * (K * (u - f) - w) / T
            if w != 0.0 and wn * w < 0.0:
                wn = 0.0
            q += dt * wn
            w = wn
    return out


def pi_stiction(static_v, coulomb_v=0.5, duration=30.0) -> dict:
    return {"experiment": {"model": "lino_servo", "name": "pi_stiction", "duration": duration, "period": 0.001,
                           "substeps": 2},
            "reference": {"q0": 0.0, "r": 0.1},
            "controller": {"family": "PID", "mode": "feedback", "Kp": 5.0, "Ti": 0.15, "Td": 0.0, "saturation_v": 10.0},
            "io": {"ideal": True, "joint_limits_rad": [[-100.0, 100.0]]},
            "friction": {"coulomb_v": coulomb_v, "static_v": static_v, "stribeck_rad_s": 0.01}}


def test_a_pi_loop_with_static_friction_hunts():
    """Paper 002's servo (K = 0.9779 rad/(V s), T = 0.0798 s) under a PI (K_p = 5 V/rad, T_i = 0.15 s > T: the
    frictionless loop is stable, Routh: T_i > T) with F_c = 0.5 V, F_s = 1.0 V. Stuck, the integral winds
    until |u| > F_s; at breakaway the force drops by F_s - F_c = 0.5 V, the equivalent of 0.1 rad of
    proportional error, and the joint slips past the target, sticks, and the integral winds back: a
    sustained limit cycle of a few hundredths of a radian and a period of seconds (the integral needs
    about 2 F_s / (K_p e / T_i) to reverse the command). The independent stick-slip simulator gives the
    same cycle within 15 %."""
    ex = parse_experiment(pi_stiction(1.0), "pi", CONFIGS)
    run = run_kernel(ex)
    assert run.stopped is None
    thr = hunting_threshold_rad(ex)[0]  # 2 counts of a 4096-count encoder on the shaft: 3.07e-3 rad
    assert thr == pytest.approx(2 * 2 * math.pi / 4096)
    lc = run_hunting(run)[0]
    assert lc["hunting"] and lc["limit_cycle_amplitude_rad"] > 5 * thr
    assert 0.5 < lc["limit_cycle_period_s"] < 10.0
    ref = limit_cycle(run.t, 0.1 - stick_slip_pi(0.9779, 0.0798, 5.0, 0.15, 0.5, 1.0, 0.1, 0.001, run.t.size), thr)
    assert ref["hunting"]
    assert lc["limit_cycle_amplitude_rad"] == pytest.approx(ref["limit_cycle_amplitude_rad"], rel=0.15)
    assert lc["limit_cycle_period_s"] == pytest.approx(ref["limit_cycle_period_s"], rel=0.15)
    m = run_metrics(run)["joints"][0]  # metrics.json carries the same figures
    assert m["hunting"] is True and m["limit_cycle_period_s"] == lc["limit_cycle_period_s"]


def test_without_friction_the_same_pi_loop_settles_and_metrics_json_is_unchanged():
    data = pi_stiction(0.0, coulomb_v=0.0)
    ex = parse_experiment(data, "pi", CONFIGS)
    run = run_kernel(ex)
    assert not run_hunting(run)[0]["hunting"] and abs(0.1 - run.q[-1, 0]) < 1e-6
    assert "hunting" not in run_metrics(run)["joints"][0]  # a frictionless metrics.json has no hunting keys


def test_the_trapezoid_variant_keeps_the_step_and_its_profile_is_the_stated_one():
    data = load_toml(CONFIGS / "rojas_pid_friction.toml", "config")
    var = trapezoid_variant(data)
    assert data["reference"].get("kind", "step") == "step"  # the original is not changed
    ex = parse_experiment(var, "trap", CONFIGS)
    assert ex.reference.kind == "trapezoid" and ex.r == (0.5,) * 3 and ex.q0 == (0.0,) * 3
    run = run_kernel(ex)
    # rest to rest over 0.5 rad at v_max 1 rad/s, a_max 5 rad/s^2: 0.2 s up, 0.3 s cruise, 0.2 s down
    v, a = TRAPEZOID["v_max"], TRAPEZOID["a_max"]
    t_a, t_end = v / a, 0.5 / v + v / a
    for t, want in ((0.1, 0.5 * a * 0.1**2), (0.45, 0.5 * a * t_a**2 + v * (0.45 - t_a)), (t_end + 0.1, 0.5)):
        k = int(round(t / ex.period))
        assert run.r[k, 0] == pytest.approx(want, abs=1e-9)


@pytest.mark.parametrize("name", sorted(FRICTION))
def test_friction_figures_do_not_depend_on_the_substeps(name):
    """The figures the verdicts use, at the config's 2 substeps and at 64: e_ss within half an encoder count,
    the same hunting verdicts (the trajectories themselves part by a count or so: sticking is decided
    against the encoder's counts, tests/sim/test_substeps.py)."""
    data = load_toml(CONFIGS / f"{name}.toml", "config")
    count = 2 * math.pi / (4096 * table1()["n"])
    runs = []
    for substeps in (data["experiment"]["substeps"], 64):
        d = copy.deepcopy(data)
        d["experiment"]["substeps"] = substeps
        runs.append(run_metrics(run_kernel(parse_experiment(d, name, CONFIGS)))["joints"])
    for a, b in zip(*runs):
        assert abs(a["steady_state_error_rad"] - b["steady_state_error_rad"]) <= 0.5 * count
        assert a["hunting"] == b["hunting"]


@pytest.mark.slow
def test_reproduce_friction_section_writes_its_runs_and_its_verdicts_follow_them(tmp_path):
    import json

    res, ff = reproduce_rojas._friction_rig(tmp_path)
    for name in reproduce_rojas.FRICTION_CONFIGS:
        m = json.loads((tmp_path / name / "metrics.json").read_text())
        assert all(k in j for j in m["joints"] for k in ("limit_cycle_amplitude_rad", "limit_cycle_period_s", "hunting"))
        # the report's figures are the run's: e_ss of metrics.json, the worst joint's
        assert res[name]["worst_abs_e_ss_rad"] == max(abs(j["steady_state_error_rad"]) for j in m["joints"])
    claims = reproduce_rojas.friction_rig_claims({"friction": res, "friction_ff": ff})
    pair = next(c for c in claims if c["claim"].startswith("PIlDa (tuned) has a smaller steady-state error"))
    a, b = res["rojas_fopid_friction"]["worst_abs_e_ss_rad"], res["rojas_pid_friction"]["worst_abs_e_ss_rad"]
    assert pair["verdict"].startswith("holds") is (a < b)
