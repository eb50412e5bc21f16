"""Frequency-domain FO design (runtime/design/frequency.py, freq_report.py, `fopid tune freq`).

References independent of the solver: the written gains of design.json evaluated with a complex
formula typed here (numpy's principal-branch powers of j w, the hold and delay written out), the
phase slope by central finite differences of that formula, the integer-order designs against
python-control's ``margin``, the implemented controller of tuned.toml through
``lti.implemented_tf`` (the runtime's own operator objects).
"""
from __future__ import annotations

import json
import math
import tomllib

import control
import numpy as np
import pytest

from fopid.runtime.cli import main
from fopid.runtime.design.frequency import DesignPlant, Infeasible, Spec, design_freq
from fopid.runtime.lti import fotf
from fopid.runtime.lti.freq import hold_log_derivative, hold_response, log_derivative
from fopid.runtime.sim.shipped import shipped_config

K_E, T_E = 0.9779, 0.0798  # paper 002, eq. 10
PLANT = "0.9779/(s*(0.0798*s+1))"  # explicit '*'


def C_formula(c: dict, w):
    """K_p (1 + 1/(T_i (j w)^lambda) + T_d (j w)^alpha), the config law, typed here."""
    jw = 1j * np.asarray(w, dtype=float)
    out = np.ones_like(jw)
    if c["Ti"] is not None:
        out = out + 1 / (c["Ti"] * jw ** (c["lam"] if c["lam"] is not None else 1.0))
    if c["Td"]:
        out = out + c["Td"] * jw ** (c["alpha"] if c["alpha"] is not None else 1.0)
    return c["Kp"] * out


def servo(w):
    jw = 1j * np.asarray(w, dtype=float)
    return K_E / (jw * (T_E * jw + 1))


def phase(v):
    return np.unwrap(np.angle(v))


def check_equalities(L, wc, pm, flat=True):
    v = L(np.array([wc]))[0]
    assert abs(20 * math.log10(abs(v))) < 1e-8
    assert abs((math.degrees(np.angle(v)) + 180 - pm + 180) % 360 - 180) < 1e-7
    if flat:
        d = wc * 1e-5
        ph = phase(L(np.array([wc - d, wc, wc + d])))
        slope = (ph[2] - ph[0]) / (2 * d)                # rad per rad/s, finite differences
        assert abs(slope * wc) < 1e-6


def run(argv, capsys):
    code = main(argv)
    return code, capsys.readouterr()


# --- the exact derivatives -------------------------------------------------------------------------

def test_log_derivative_against_finite_differences():
    G = fotf("(2s^0.7 + 1)/(0.8s^2.2 + 0.5s^0.9 + 1)", delay=0.05)
    w = np.array([0.1, 1.0, 7.0, 40.0])
    d = 1e-6 * w
    ref = (np.log(G.freqresp(w + d) / G.freqresp(w - d))) / (2 * d)   # principal log of a ratio near 1
    got = log_derivative(G, w)
    assert np.allclose(got, ref, rtol=1e-6, atol=1e-9)
    h = 1e-3
    hz = lambda x: (1 - np.exp(-1j * x * h)) / (1j * x * h)  # noqa: E731
    import mpmath

    with mpmath.workdps(40):
        hm = lambda x: (1 - mpmath.exp(-1j * x * h)) / (1j * x * h)  # noqa: E731
        for x in (1e-2, 3.0, 300.0, 3000.0):
            assert abs(hold_response(np.array([x]), h)[0] - complex(hm(x))) < 1e-12
            ref = complex(mpmath.diff(lambda y: mpmath.log(hm(y)), x))
            assert abs(hold_log_derivative(np.array([x]), h)[0] - ref) <= 1e-9 * abs(ref)


# --- an LTI plant ------------------------------------------------------------------------------------

@pytest.mark.parametrize("family", ["PIl", "PIlDa"])
def test_plant_design_meets_every_condition_evaluated_without_the_solver(family, tmp_path, capsys):
    code, _ = run(["tune", "freq", "--plant", PLANT, "--family", family, "--wc", "4.11", "--pm", "45", "--flat",
                   "--T-db", "-10", "--wt", "60", "--S-db", "-20", "--ws", "0.2", "--out", str(tmp_path), "--quiet",
                   # the design conditions alone: the rig's command limits off (their own test: test_design_path.py)
                   "--spec-chatter", "100", "--spec-command-noise", "1e4"],
                  capsys)
    assert code == 0
    text = (tmp_path / "design.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    dj = json.loads(text)
    c = dj["controller"]
    assert c["family"] == family and c["Kp"] > 0 and c["Ti"] > 0 and 0 < c["lam"] < 1
    L = lambda w: C_formula(c, w) * servo(w)  # noqa: E731
    check_equalities(L, 4.11, 45.0)
    w_hi = np.logspace(math.log10(60), 5, 4000)
    T = np.abs(L(w_hi) / (1 + L(w_hi)))
    assert 20 * math.log10(T.max()) <= -10 + 1e-6
    w_lo = np.logspace(-5, math.log10(0.2), 4000)
    assert 20 * math.log10(np.abs(1 / (1 + L(w_lo))).max()) <= -20 + 1e-6
    assert all(x["verdict"] == "holds" for x in dj["conditions"])
    for f in ("bode.png", "nyquist.png", "step.png", "isodamping.png", "report.md"):
        assert (tmp_path / f).stat().st_size > 1000
    # the report's spread is that of the stored overshoots (the verdict's rule itself, on cases where a
    # near-miss rule answers otherwise: tests/design/test_isodamping.py)
    iso = dj["isodamping"]["overshoot_pct"]
    assert dj["verdicts"][0]["spread_pp"] == pytest.approx(max(iso["design"]) - min(iso["design"]))
    assert dj["verdicts"][0]["pid_spread_pp"] == pytest.approx(max(iso["PID"]) - min(iso["PID"]))


def test_integer_designs_against_python_control_margin():
    plant = DesignPlant(fotf(PLANT))
    for fam, wc, pm in (("PI", 3.0, 50.0), ("PID", 8.0, 60.0)):
        d = design_freq(plant, fam, Spec(wc, pm, flat=False))
        g = d.gains
        num = [g.kd, g.kp, g.ki] if fam == "PID" else [g.kp, g.ki]
        C = control.tf(num, [1, 0])
        Lc = C * control.tf([K_E], [T_E, 1, 0])
        gm, pm_c, wg, wp = control.margin(Lc)
        assert pm_c == pytest.approx(pm, abs=1e-5)
        assert wp == pytest.approx(wc, rel=1e-6)
        assert d.evaluation["margins"]["phase_margin_deg"] == pytest.approx(pm_c, abs=1e-6)


def test_an_integer_pid_cannot_also_be_flat_here_and_the_fractional_one_is():
    plant = DesignPlant(fotf(PLANT))
    with pytest.raises(Infeasible) as e:
        design_freq(plant, "PID", Spec(4.11, 45.0, flat=True))
    assert "flat_phase" in e.value.conflict
    d = design_freq(plant, "PIl", Spec(4.11, 45.0, flat=True))
    L = lambda w: C_formula(d.gains.to_dict(), w) * servo(w)  # noqa: E731
    check_equalities(L, 4.11, 45.0)


@pytest.mark.parametrize("argv, names", [
    (["--family", "PI", "--flat"], ["flat phase"]),
    (["--family", "PIl", "--flat", "--T-db", "-20", "--wt", "2"], ["|T(j w)|"]),
    (["--family", "PD"], ["phase margin", "gains within"]),
])
def test_infeasible_specifications_exit_3_naming_the_conditions(argv, names, tmp_path, capsys):
    code, cap = run(["tune", "freq", "--plant", PLANT, "--wc", "4.11", "--pm", "45", "--out", str(tmp_path), "--quiet",
                     *argv], capsys)
    assert code == 3
    for n in names:
        assert n in cap.err
    dj = json.loads((tmp_path / "design.json").read_text())
    assert dj["feasible"] is False and dj["conflict"]


@pytest.mark.parametrize("argv, words", [
    (["--plant", PLANT, "--wc", "4", "--pm", "200"], ["--pm", "allowed"]),
    (["--plant", PLANT, "--wc", "-1", "--pm", "45"], ["--wc", "allowed"]),
    (["--plant", PLANT, "--wc", "4", "--pm", "45", "--T-db", "-10"], ["--wt"]),
    (["--plant", PLANT, "--wc", "4,5", "--pm", "45"], ["--wc", "one value"]),
    (["--plant", "1/(s+", "--wc", "4", "--pm", "45"], ["--plant"]),
    (["--plant", PLANT, "--pm", "45"], ["--wc", "required"]),
    (["--plant", PLANT, "--wc", "4", "--pm", "45", "--wt", "1e9", "--T-db", "-3"], ["--wt"]),
    (["--wc", "4", "--pm", "45"], ["CONFIG or --plant"]),
])
def test_bad_flags_name_the_flag(argv, words, tmp_path, capsys):
    code, cap = run(["tune", "freq", *argv, "--out", str(tmp_path), "--quiet"], capsys)
    assert code == 2
    for w in words:
        assert w in cap.err


# --- a config ---------------------------------------------------------------------------------------

def test_config_design_with_the_sampled_loop_and_its_implementation(tmp_path, capsys):
    cfg = shipped_config("lino_servo_piv")
    code, cap = run(["tune", "freq", str(cfg), "--family", "PIl", "--wc", "4.11", "--pm", "45", "--flat",
                     "--out", str(tmp_path), "--quiet"], capsys)
    assert code == 0, cap.err
    dj = json.loads((tmp_path / "design.json").read_text())
    jj = dj["joints"][0]
    h = dj["period_s"]
    d = dj["delay_samples"]
    hold = lambda w: (1 - np.exp(-1j * w * h)) / (1j * w * h) * np.exp(-1j * w * h * d)  # noqa: E731
    L = lambda w: C_formula(jj["controller"], w) * servo(w) * hold(w)  # noqa: E731
    check_equalities(L, 4.11, 45.0)
    # tuned.toml runs, with the written gains, and its implemented controller matches the design
    from fopid.runtime.lti import implemented_tf
    from fopid.runtime.sim.config import load_experiment

    ex = load_experiment(tmp_path / "tuned.toml")
    jc = ex.joints[0]
    assert (jc.family, jc.mode) == ("PIl", "feedback")
    assert jc.kp == pytest.approx(jj["controller"]["Kp"]) and jc.lam == pytest.approx(jj["controller"]["lam"])
    impl = implemented_tf(ex, 0)
    w = np.logspace(math.log10(4.11 / 100), math.log10(411), 300)
    err = np.degrees(np.angle(impl.continuous.freqresp(w) / C_formula(jj["controller"], w)))
    assert np.max(np.abs(err)) <= 0.5
    assert jj["implemented_sampled_loop"]["stable"] is True
    assert abs(jj["implemented_sampled_loop"]["margins"]["phase_margin_deg"] - 45.0) < 1.0
    raw = tomllib.loads((tmp_path / "tuned.toml").read_text())
    assert raw["controller"]["operator"]["order"] == dj["operator"]["order"]
    assert (tmp_path / "step_joint1.png").exists() and (tmp_path / "isodamping_joint1.png").exists()
    rig = jj["isodamping"]["rig"]
    assert len(rig) == 9 and all(v is not None for v in rig)
