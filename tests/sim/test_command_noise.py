"""The command's noise, total variation and chatter (issue 28.3): figures, clauses, design limits.

References are computed here by the definitions of docs/simulate.md ("Command noise and chatter"),
written out with numpy: the centred 11-sample moving average, the total variation per second, the
reversals with both steps above 1 % of the DAC range; the noise sensitivity C/(1 + P C) and the
discrete law at z = -1 from the controller's equation.
"""
from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from fopid.runtime.cli import main
from fopid.runtime.design import DESIGN_COMMAND_LIMITS
from fopid.runtime.design.command_checks import command_verdicts, noise_sensitivity, nyquist_gain, rig_failures
from fopid.runtime.design.frequency import DesignPlant, Gains
from fopid.runtime.lti.fotf import fotf
from fopid.runtime.sim.metrics import step_metrics
from fopid.runtime.sim.shipped import shipped_config
from fopid.runtime.sim.spec import Specification, check

H = 0.001          # s, the sample period of the known signals
HALF = 5           # the documented half window of the local mean (11 samples)
FULL_SCALE = 10.0  # V, the DAC range: chatter threshold 0.1 V


# --- the definitions, written out independently ----------------------------------------------------

def ref_noise(t, u, settling):
    """rms of u about its centred 11-sample mean, from the settling time on (last half: no settling)."""
    n = u.size
    start = n // 2 if settling is None else int(np.searchsorted(t, settling, side="left"))
    ks = np.arange(max(start, HALF), n - HALF)
    if ks.size == 0:
        return None
    mean = np.array([u[k - HALF:k + HALF + 1].mean() for k in ks])
    return float(np.sqrt(np.mean((u[ks] - mean) ** 2)))


def ref_tv(t, u):
    return float(np.sum(np.abs(np.diff(u))) / (t[-1] - t[0]))


def ref_chatter(u, full_scale=FULL_SCALE):
    d = np.diff(u)
    th = 0.01 * full_scale
    rev = (d[:-1] * d[1:] < 0) & (np.abs(d[:-1]) > th) & (np.abs(d[1:]) > th)
    return 100.0 * rev.sum() / (u.size - 2)


# --- known signals ----------------------------------------------------------------------------------

def test_sine_plus_alternation_gives_the_analytic_figures():
    """u = A sin(w t) + a (-1)^k on a settled response (settling time 0: the noise counts every whole
    window): the 11-sample mean passes the slow sine with gain G = sin(11 w h/2)/(11 sin(w h/2)) and
    leaves -a(-1)^k/11 of the alternation, so u - mean = A(1 - G) sin + a (12/11)(-1)^k; the steps are
    2a(-1)^k + O(A w h): |steps| sum to 2a per sample, every interior sample reverses with steps > 0.1 V."""
    n, A, a, f = 4001, 2.0, 0.3, 2.0
    k = np.arange(n)
    t = k * H
    w = 2 * math.pi * f
    u = A * np.sin(w * t) + a * (-1.0) ** k
    m = step_metrics(t, np.ones(n), 1.0, 0.0, u)
    assert m["settling_time_s"] == 0.0
    G = math.sin(11 * w * H / 2) / (11 * math.sin(w * H / 2))
    # rms of the two orthogonal parts (their cross term averages out over 8 whole periods)
    expect = math.sqrt((a * 12 / 11) ** 2 + (A * (1 - G)) ** 2 / 2)
    assert m["command_noise_v_rms"] == pytest.approx(expect, rel=1e-3)
    # total variation: the alternation's 2a per step, the sine's steps cancel pairwise to O(A w h) per period
    assert m["command_tv_v_per_s"] == pytest.approx(2 * a / H, rel=1e-2)
    assert m["chatter_pct"] == pytest.approx(100.0)
    # and exactly the definitions written out above
    assert m["command_noise_v_rms"] == pytest.approx(ref_noise(t, u, 0.0), rel=1e-12)
    assert m["command_tv_v_per_s"] == pytest.approx(ref_tv(t, u), rel=1e-12)


def test_reversals_below_the_threshold_are_not_chatter():
    """Steps of 2a = 0.08 V < 1 % of 10 V reverse every sample but are not chatter; with a DAC range of
    5 V (threshold 0.05 V) they are."""
    n = 1001
    t = np.arange(n) * H
    u = 0.04 * (-1.0) ** np.arange(n)
    assert step_metrics(t, np.ones(n), 1.0, 0.0, u)["chatter_pct"] == 0.0
    assert step_metrics(t, np.ones(n), 1.0, 0.0, u, full_scale_v=5.0)["chatter_pct"] == pytest.approx(100.0)


def test_chatter_counts_the_share_of_reversing_samples():
    """Reversals on 29 of 998 interior samples (k = 100 .. 128); the noise window starts at the settling time."""
    n = 1000
    t = np.arange(n) * H
    u = np.zeros(n)
    u[100:130:2] = 1.0   # 15 spikes of 1 V: each is two reversals (up-down at the spike, down-up after it)
    q = np.where(t < 0.2, 0.0, 1.0)  # the step settles at t = 0.2 s
    m = step_metrics(t, q, 1.0, 0.0, u)
    assert m["chatter_pct"] == pytest.approx(ref_chatter(u)) and ref_chatter(u) == pytest.approx(100 * 29 / 998)
    assert m["settling_time_s"] == pytest.approx(0.2)
    assert m["command_noise_v_rms"] == 0.0  # the spikes are all before settling
    m2 = step_metrics(t, np.ones(n), 1.0, 0.0, u)  # settled from the start: the spikes count
    assert m2["command_noise_v_rms"] == pytest.approx(ref_noise(t, u, 0.0), rel=1e-12) and m2["command_noise_v_rms"] > 0


def test_no_settling_uses_the_last_half_and_short_runs_have_no_noise():
    n = 200
    t = np.arange(n) * H
    # 3 V alternation before k = 90, 0.5 V after: every window from the last half's start (k = 100) on is 0.5 V's
    u = np.where(np.arange(n) >= 90, 0.5 * (-1.0) ** np.arange(n), 3.0 * (-1.0) ** np.arange(n))
    q = np.zeros(n)  # never moves toward r = 1: never settles
    m = step_metrics(t, q, 1.0, 0.0, u)
    assert m["settling_time_s"] is None
    assert m["command_noise_v_rms"] == pytest.approx(0.5 * 12 / 11, rel=1e-9)
    assert m["command_noise_v_rms"] == pytest.approx(ref_noise(t, u, None), rel=1e-12)
    short = step_metrics(t[:8], np.ones(8), 1.0, 0.0, u[:8])  # no whole 11-sample window
    assert short["command_noise_v_rms"] is None and short["chatter_pct"] == pytest.approx(ref_chatter(u[:8]))


# --- from a run's files -----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def tuned_runs(tmp_path_factory):
    """`fopid simulate` of every shipped tuned config: (metrics.json, trajectory.csv columns)."""
    out = {}
    for name in ("rojas_pd_tuned", "rojas_fopd_tuned", "rojas_pid_tuned", "rojas_fopid_tuned"):
        d = tmp_path_factory.mktemp(name)
        assert main(["simulate", str(shipped_config(name)), "--out", str(d)]) == 0
        with open(d / "trajectory.csv") as fh:
            rows = list(csv.reader(fh))
        cols = {k: np.array([float(r[i]) for r in rows[1:]]) for i, k in enumerate(rows[0])}
        out[name] = (json.loads((d / "metrics.json").read_text()), cols)
    return out


def test_figures_recomputed_from_trajectory_csv(tuned_runs):
    for name, (m, cols) in tuned_runs.items():
        t = cols["t"]
        for j, jm in enumerate(m["joints"]):
            u = cols[f"u{j + 1}"]
            assert jm["command_noise_v_rms"] == pytest.approx(ref_noise(t, u, jm["settling_time_s"]), rel=1e-9, abs=1e-12), name
            assert jm["command_tv_v_per_s"] == pytest.approx(ref_tv(t, u), rel=1e-9), name
            assert jm["chatter_pct"] == pytest.approx(ref_chatter(u), abs=1e-9), name


def test_retuned_shipped_configs_meet_their_command_clauses(tuned_runs):
    """Every shipped tuned config holds the design paths' command limits in its [spec], and `fopid
    simulate` measures it meeting them with paper 000's clauses (chatter recomputed from the csv)."""
    for name, (m, cols) in tuned_runs.items():
        spec = m["specification"]
        assert spec["chatter_pct"] <= DESIGN_COMMAND_LIMITS["chatter_pct"], name
        assert spec["command_noise_v_rms"] <= DESIGN_COMMAND_LIMITS["command_noise_v_rms"], name
        assert spec["overshoot_pct"] == 2.0 and spec["settling_time_s"] == 1.0, name
        for j, jm in enumerate(m["joints"]):
            assert jm["specification"]["meets_specification"], (name, j)
            assert ref_chatter(cols[f"u{j + 1}"]) <= spec["chatter_pct"], (name, j)


# --- clauses ------------------------------------------------------------------------------------------

def test_a_failing_command_clause_says_so_with_its_number():
    n = 1001
    t = np.arange(n) * H
    u = 0.3 * (-1.0) ** np.arange(n)
    m = step_metrics(t, np.ones(n), 1.0, 0.0, u)
    c = check(Specification(chatter_pct=5.0, command_noise_v_rms=0.1, command_tv_v_per_s=100.0), m)
    assert c["chatter_pct"] == {"value": 100.0, "limit": 5.0, "margin": -95.0, "holds": False}
    assert c["command_noise_v_rms"]["value"] == pytest.approx(0.3 * 12 / 11) and not c["command_noise_v_rms"]["holds"]
    assert c["command_tv_v_per_s"]["value"] == pytest.approx(600.0) and not c["command_tv_v_per_s"]["holds"]
    assert c["meets_specification"] is False
    rows = command_verdicts(0, "test design", None, None, 0.0, FULL_SCALE, m, {"chatter_pct": 5.0,
                                                                               "command_noise_v_rms": 0.1})
    assert [r["verdict"] for r in rows] == ["does not hold", "does not hold"] and rows[0]["value"] == 100.0
    assert rig_failures(rows) == ["joint 1: chatter_pct 100 > 5 %", "joint 1: command_noise_v_rms 0.327 > 0.1 V"]


def test_spec_table_sets_the_clauses_in_simulate(tmp_path, capsys):
    """A config's [spec] sets the clauses: total variation at most 1e-3 V/s fails on every joint, with the
    value recomputed from trajectory.csv and the negative margin; simulate says which clause."""
    cfg = tmp_path / "c.toml"
    text = shipped_config("rojas_fopid_tuned").read_text()
    cfg.write_text(text.split("[spec]")[0] + "[spec]\ncommand_tv_v_per_s = 0.001\nchatter_pct = 100.0\n")
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "o")]) == 0
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert m["specification"] == {"overshoot_pct": 2.0, "settling_time_s": 1.0, "steady_state_error_rad": 1e-3,
                                  "command_tv_v_per_s": 0.001, "chatter_pct": 100.0}
    with open(tmp_path / "o" / "trajectory.csv") as fh:
        rows = list(csv.reader(fh))
    t = np.array([float(r[0]) for r in rows[1:]])
    for j, jm in enumerate(m["joints"]):
        tv = jm["specification"]["command_tv_v_per_s"]
        ref = ref_tv(t, np.array([float(r[rows[0].index(f"u{j + 1}")]) for r in rows[1:]]))
        assert tv["holds"] is False and tv["value"] == pytest.approx(ref, rel=1e-9)
        assert tv["margin"] == pytest.approx(0.001 - ref, rel=1e-9)
        assert jm["specification"]["chatter_pct"]["holds"] is True
    out = capsys.readouterr().out
    assert out.count("spec NOT met (command_tv_v_per_s)") == 3, out


@pytest.mark.parametrize("cmd", [["tune", "spec"], ["tune", "freq", "--wc", "20", "--pm", "60"], ["tune", "relay"]])
@pytest.mark.parametrize("flag, value", [("--spec-chatter", "101"), ("--spec-command-noise", "0")])
def test_command_limit_flag_out_of_range_names_the_flag(tmp_path, capsys, cmd, flag, value):
    code = main([*cmd, str(shipped_config("rojas_fopd")), flag, value, "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err.strip()
    upper = "100 %" if flag == "--spec-chatter" else "10000 V"
    assert code == 2 and err == f"fopid: error: {flag}: {float(value):g} is out of range; allowed: 0 < value <= {upper}"
    assert not (tmp_path / "o").exists()  # refused before anything is written


# --- exact-loop figures -------------------------------------------------------------------------------

def test_noise_sensitivity_peak_against_numpy():
    """max |C/(1 + P C)| of a PI^lambda D^alpha on paper 002's servo, with the sampled loop's hold and
    one-sample delay, against the formula evaluated here on a fine grid up to Nyquist."""
    h = 0.001
    plant = DesignPlant(fotf("0.9779/(s*(0.0798*s+1))"), h, 1)
    g = Gains("PIlDa", 12.0, 6.0, 0.9, 0.6, 0.7)
    got = noise_sensitivity(g.fotf(), plant, 20.0)
    w = np.logspace(math.log10(got["range_rad_s"][0]), math.log10(got["range_rad_s"][1]), 200_000)
    s = 1j * w
    C = 12.0 + 6.0 * s ** -0.6 + 0.9 * s ** 0.7
    P = 0.9779 / (s * (0.0798 * s + 1)) * (1 - np.exp(-s * h)) / (s * h) * np.exp(-s * h)
    ref = np.abs(C / (1 + P * C))
    assert got["peak_v_per_rad"] == pytest.approx(ref.max(), rel=1e-4)
    assert got["range_rad_s"][1] == pytest.approx(math.pi / h, rel=1e-6)


def test_nyquist_gain_of_the_discrete_pid():
    """fopid's integer PID: k_p + k_i h/(1 - z^-1) + k_d (1 - z^-1)/h; at z = -1: k_p + k_i h/2 + 2 k_d/h."""
    from fopid.runtime.lti.loops import implemented_tf
    from fopid.runtime.sim.config import load_experiment

    ex = load_experiment(shipped_config("rojas_pid_tuned"))
    for j, c in enumerate(ex.joints):
        kp, ki, kd = c.kp, c.kp / c.ti, c.kp * c.td
        assert nyquist_gain(implemented_tf(ex, j), ex.period) == pytest.approx(kp + ki * ex.period / 2 + 2 * kd / ex.period,
                                                                              rel=1e-9)


@pytest.mark.slow
def test_issue_28s_flat_design_no_longer_chatters_and_meets_the_command_limits(tmp_path, capsys):
    """Issue 28's case: the flat PI^lambda D^alpha at w_c = 20 rad/s used to switch +-10 V every sample
    after each step (a Maione band to 20000 rad/s at a 1 ms period). With the band rule
    (fopid/runtime/fo/sampled.py) its rig run stays within the design paths' command limits: exit 0, each
    joint's chatter at most 1 % and its noise at most 0.1 V rms, the limits stated in the report."""
    code = main(["tune", "freq", str(shipped_config("rojas_fopd")), "--family", "PIlDa", "--wc", "20", "--pm", "60",
                 "--flat", "--quiet", "--out", str(tmp_path / "f")])
    capsys.readouterr()
    d = json.loads((tmp_path / "f" / "design.json").read_text())
    assert code == 0 and d["command_failures"] == []
    assert d["command_limits"]["chatter_pct"] == DESIGN_COMMAND_LIMITS["chatter_pct"]
    for jj in d["joints"]:
        rig = jj["step"]["rig"]
        assert rig["chatter_pct"] <= 1.0 and rig["command_noise_v_rms"] <= 0.1
    assert "chatter <= 1 %" in (tmp_path / "f" / "report.md").read_text()


def test_freq_design_on_paper_002s_servo_exits_3_naming_both_command_clauses(tmp_path, capsys):
    """PI^lambda D^alpha at w_c = 10 rad/s on paper 002's servo (an ungeared 500-count encoder) reverses its
    command on ~47 % of the samples: exit 3, one stderr line per missed clause, the limits in design.json."""
    code = main(["tune", "freq", str(shipped_config("lino_servo_piv")), "--wc", "10", "--pm", "60", "--quiet",
                 "--out", str(tmp_path / "f")])
    err = capsys.readouterr().err
    d = json.loads((tmp_path / "f" / "design.json").read_text())
    rig = d["joints"][0]["step"]["rig"]
    assert code == 3 and rig["chatter_pct"] > 1.0 and rig["command_noise_v_rms"] > 0.1
    assert f"joint 1: chatter_pct {rig['chatter_pct']:.3g} > 1 % on the rig run" in err and "--spec-chatter" in err
    assert f"joint 1: command_noise_v_rms {rig['command_noise_v_rms']:.3g} > 0.1 V" in err
    rows = {r["clause"]: r for r in d["verdicts"] if r.get("clause")}
    assert rows["chatter_pct"]["verdict"] == "does not hold" and rows["chatter_pct"]["value"] == rig["chatter_pct"]
    # |C S| and Nyquist rows: computed numbers against the stated criteria, from design.json's own figures
    c = d["joints"][0]["command"]
    a = c["noise_amplitude_rad"]
    nyq = next(r for r in d["verdicts"] if "at Nyquist" in r["claim"])
    assert nyq["value"] == pytest.approx(2 * a * c["nyquist_gain_v_per_rad"])
    assert nyq["verdict"] == ("holds" if nyq["value"] <= 0.1 else "does not hold")
    assert (tmp_path / "f" / "tuned.toml").exists()  # written, and its [spec] carries the limits
    from fopid.runtime.sim.config import load_experiment

    assert load_experiment(tmp_path / "f" / "tuned.toml").spec.chatter_pct == 1.0


def test_tune_spec_states_and_writes_its_command_limits(tmp_path):
    """The report states the limits with their numbers and whence; tuned.toml's [spec] carries them."""
    from fopid.runtime.design.report import command_limits_text
    from fopid.runtime.sim.config import load_experiment

    assert "chatter (command reversals with steps > 1 % of the DAC range) <= 1 % (the design paths' default)" in \
        command_limits_text(Specification(**DESIGN_COMMAND_LIMITS))
    out = tmp_path / "o"
    main(["tune", "spec", str(shipped_config("lino_servo_piv")), "--budget", "10", "--workers", "1", "--quiet",
          "--out", str(out), "--spec-chatter", "3"])
    report = (out / "report.md").read_text()
    assert "chatter (command reversals with steps > 1 % of the DAC range) <= 3 % (set by the config or --spec-chatter; " \
           "default 1)" in report and "command noise (rms about its 11-sample mean after settling) <= 0.1 V (the design " \
           "paths' default)" in report
    spec = load_experiment(out / "tuned.toml").spec
    assert spec.chatter_pct == 3.0 and spec.command_noise_v_rms == 0.1
