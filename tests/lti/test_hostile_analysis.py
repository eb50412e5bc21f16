"""Hostile analysis input (issue 31, items 4-5): bounded time, and errors that name the input.

Every case runs through the CLI's ``main`` in-process with NumPy/Python warnings turned into errors (a
warning would escape as an exception and fail the test). A refusal must exit 2 with one line that names
the input and its limit and carries no library text; references are computed here with numpy on the
transfer functions written out by hand, never read from the code under test.
"""
from __future__ import annotations

import json
import math
import time
import warnings

import numpy as np
import pytest

from fopid.runtime.cli import main

#: Library text that must never reach the user.
RAW = ("Traceback", "division by zero", "math domain", "f(a) and f(b)", "Numerical result", "RuntimeWarning",
       "cannot convert", "Residuals are not finite", "array must not contain", "min() arg", "Error:")
#: Wall-time bound of one hostile run [s] (each takes 0.1-3 s on one core).
WALL_S = 20.0


def run(argv, capsys):
    """(exit code, stdout, stderr, wall time [s]) of ``fopid ARGV`` with every warning an error."""
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rc = main(argv)
    wall = time.perf_counter() - t0
    cap = capsys.readouterr()
    for text in (cap.out, cap.err):
        assert not [r for r in RAW if r in text], text
    return rc, cap.out, cap.err, wall


def refused(argv, capsys, *names):
    """A run that must exit 2 with one line naming every string of ``names``."""
    rc, out, err, wall = run(argv, capsys)
    assert rc == 2, (out, err)
    assert err.startswith("fopid: error: ") and err.count("\n") == 1, err
    for n in names:
        assert n in err, (n, err)
    assert wall < WALL_S
    return err


# --- the delay: bounded time, and a grid that resolves it ---------------------------------------

def test_a_huge_delay_is_refused_quickly_naming_its_limit(capsys):
    # was: past 90 s; the analysis range of 1/(s+1) ends at 100 rad/s, so 1e6 s turns the phase by 1e8 rad
    err = refused(["lti", "--margins", "--", "exp(-1e6 s)/(s+1)"], capsys,
                  "'exp(-1e6 s)/(s+1)'", "delay", "1e+08 rad", "100000 rad", "1000 s")
    assert "up to 100 rad/s" in err


def test_tune_freq_refuses_a_huge_delay_quickly(capsys, tmp_path):
    # was: past 120 s
    refused(["tune", "freq", "--plant", "exp(-1e6 s)/(s+1)", "--wc", "1", "--pm", "60", "--out",
             str(tmp_path / "o"), "--quiet"], capsys, "exp(-1e6 s)/(s+1)", "delay", "--wc", "100000 rad")


def test_the_grid_finds_every_phase_crossover_of_a_delay(capsys):
    # exp(-10 s)/(s+1): phase -10 w - atan(w); crossovers where it is -(2k+1) pi. The log grid used to alias
    # the delay (108 of the 159 crossovers below 100 rad/s found).
    rc, out, _, wall = run(["lti", "--margins", "--json", "--", "exp(-10 s)/(s+1)"], capsys)
    assert rc == 0 and wall < WALL_S
    m = json.loads(out)["margins"]
    lo, hi = m["w_range"]
    assert hi == 100.0
    phase = lambda w: 10 * w + np.arctan(w)  # noqa: E731  (minus the phase)
    k = np.arange(0, 200)
    target = (2 * k + 1) * np.pi
    expected = target[(target > phase(lo)) & (target < phase(hi))]
    assert len(m["phase_crossovers"]) == expected.size == 159
    # the first crossover solved independently (bisection on 10 w + atan w = pi) and its gain margin
    a, b = 0.0, 1.0
    for _ in range(80):
        c = 0.5 * (a + b)
        a, b = (c, b) if phase(c) < np.pi else (a, c)
    w1 = 0.5 * (a + b)
    assert m["phase_crossover"] == pytest.approx(w1, rel=1e-9)
    assert m["gain_margin_db"] == pytest.approx(20 * np.log10(np.sqrt(1 + w1 ** 2)), rel=1e-9)


def test_a_long_delay_within_the_limit_ends_in_bounded_time(capsys):
    # 1000 s x 100 rad/s = 1e5 rad, the limit: 15 916 phase crossovers, all solved
    rc, out, _, wall = run(["lti", "--margins", "--", "exp(-1000 s)/(s+1)"], capsys)
    assert rc == 0 and wall < WALL_S
    assert "(15916 in all; --json lists them)" in out


# --- tune freq on the help's example plant ---------------------------------------------------------

KE, TE = 0.9779, 0.0798


def plant(w):
    s = 1j * np.asarray(w, dtype=float)
    return KE / (s * (TE * s + 1))


def controller(c, w):
    s = 1j * np.asarray(w, dtype=float)
    out = c["Kp"] * np.ones_like(s)
    if c["Ti"] is not None:
        out = out + c["Kp"] / c["Ti"] * s ** -(c["lam"] if c["lam"] is not None else 1.0)
    if c["Td"]:
        out = out + c["Kp"] * c["Td"] * s ** (c["alpha"] if c["alpha"] is not None else 1.0)
    return out


def test_tune_freq_designs_the_help_example_at_wc_10(capsys, tmp_path):
    # was: SciPy's "f(a) and f(b) must have different signs" (a gain crossover exactly on a grid point)
    rc, _, _, wall = run(["tune", "freq", "--plant", "0.9779/(s*(0.0798*s+1))", "--wc", "10", "--pm", "60",
                          "--out", str(tmp_path / "o"), "--quiet",  # the design alone: the rig's command limits off
                          "--spec-chatter", "100", "--spec-command-noise", "1e4"], capsys)
    assert rc == 0 and wall < WALL_S
    c = json.loads((tmp_path / "o" / "design.json").read_text())["controller"]
    # independent: L(j w) = C(j w) P(j w) evaluated here, the crossover located by bisection on a fine grid
    L10 = complex(controller(c, 10.0) * plant(10.0))
    assert abs(20 * np.log10(abs(L10))) < 0.01
    assert 180 + np.degrees(np.angle(L10)) == pytest.approx(60.0, abs=0.1)
    w = np.logspace(-3, 5, 80001)
    mag = np.log(np.abs(controller(c, w) * plant(w)))
    cross = np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]
    assert cross.size == 1  # one gain crossover
    a, b = w[cross[0]], w[cross[0] + 1]
    for _ in range(60):
        m = math.sqrt(a * b)
        a, b = (m, b) if np.log(abs(controller(c, m) * plant(m))) > 0 else (a, m)
    assert math.sqrt(a * b) == pytest.approx(10.0, rel=1e-6)


def test_tune_freq_pi_at_wc_10_says_why_it_cannot(capsys, tmp_path):
    # a PI lags (phase in [-90, 0] deg); at 10 rad/s the plant is at -90 - atan(0.798) deg, so phi_m = 60 asks
    # the controller for -120 + 90 + atan(0.798) = +8.59 deg: infeasible, and the sentence says why
    rc, _, err, wall = run(["tune", "freq", "--plant", "0.9779/(s*(0.0798*s+1))", "--wc", "10", "--pm", "60",
                            "--family", "PI", "--out", str(tmp_path / "o"), "--quiet"], capsys)
    assert rc == 3 and wall < WALL_S
    need = -120.0 + 90.0 + math.degrees(math.atan(10 * TE))
    assert f"asks for {need:.2f} deg at w_c = 10 rad/s" in err
    assert "between -90 and 0 deg" in err and f"lower --pm below {60 - need:.4g} deg" in err


# --- raw library messages ------------------------------------------------------------------------

def test_a_subnormal_coefficient_is_refused_with_the_range(capsys):
    refused(["lti", "--", "1/(1e-320*s+1)"], capsys, "EXPR", "'1/(1e-320*s+1)'", "coefficient", "1e-150 <= |c| <= 1e+150")


def test_extreme_coefficients_are_refused_with_the_range(capsys):
    refused(["lti", "--margins", "--", "1e308/(1e-308*s+1)"], capsys, "'1e308/(1e-308*s+1)'", "1e+308",
            "1e-150 <= |c| <= 1e+150")


def test_an_order_below_the_resolution_is_refused(capsys):
    # was: silently 1/2 (the exponent rounded to 0)
    refused(["lti", "--", "1/(s^1e-300+1)"], capsys, "'1/(s^1e-300+1)'", "exponent 1e-300", "resolution", "1e-06")


def test_a_tiny_order_gets_its_margins(capsys):
    # was: "(34, 'Numerical result out of range')" from a corner frequency 10^(thousands)
    rc, out, _, _ = run(["lti", "--margins", "--json", "--", "1/(s^0.0001+1)"], capsys)
    assert rc == 0
    r = json.loads(out)
    # L(j w) = 1/((j w)^1e-4 + 1) is 1/2 to 0.3 % over the range (no crossing); its limits are L -> 1 as
    # w -> 0 ((j w)^1e-4 -> 0) and L -> 0 as w -> inf, so sup |T| = 1/2 (at w = 0) and sup |S| = 1 (at inf)
    w = np.logspace(np.log10(r["margins"]["w_range"][0]), np.log10(r["margins"]["w_range"][1]), 2001)
    L = 1 / ((1j * w) ** 1e-4 + 1)
    assert np.all(np.abs(np.abs(L) - 0.5) < 3e-3)
    assert r["margins"]["gain_margin_db"] is None and r["margins"]["phase_margin_deg"] is None
    assert r["peaks"]["mt"] == pytest.approx(0.5, rel=1e-12) and r["peaks"]["mt_frequency"] == 0.0
    assert r["peaks"]["ms"] == pytest.approx(1.0, rel=1e-12) and r["peaks"]["ms_frequency"] is None  # inf: null


def test_a_tiny_order_that_stability_cannot_decide_is_named(capsys):
    refused(["lti", "--stability", "--", "1/(s^0.0001+1)"], capsys, "'1/(s^0.0001+1)'", "argument principle",
            "1e100 rad/s")


def test_tune_freq_on_a_tiny_order_says_why(capsys, tmp_path):
    rc, _, err, wall = run(["tune", "freq", "--plant", "1/(s^0.0001+1)", "--wc", "100", "--pm", "60", "--out",
                            str(tmp_path / "o"), "--quiet"], capsys)
    # the plant has ~0 deg phase: phi_m = 60 asks for -120 deg, beyond a PI^lambda D^alpha's -88.2 deg
    assert rc == 3 and wall < WALL_S and "Why:" in err and "between -88.2 and 88.2 deg" in err


def test_sensitivity_peak_of_a_loop_with_l0_minus_one_is_infinite(capsys):
    # was: "float division by zero"; L = 1/(s - 1) has L(0) = -1: 1 + L -> 0 as w -> 0, Ms = inf (null)
    rc, out, _, _ = run(["lti", "--margins", "--json", "--", "1/(s-1)"], capsys)
    assert rc == 0
    pk = json.loads(out)["peaks"]
    assert pk["ms"] is None and pk["ms_frequency"] == 0.0
    w = np.array([1e-3, 1e-6])
    assert np.all(np.abs(1 / (1 + 1 / (1j * w - 1))) > 1e2)  # |S| grows without bound towards w = 0


@pytest.mark.parametrize("option", ["--bode", "--margins"])
def test_the_zero_system_is_refused_for_frequency_analyses(option, capsys):
    # was: "min() arg is an empty sequence" (--bode), "math domain error" (--margins)
    refused(["lti", option, "--", "0"], capsys, "EXPR", "'0'", "G = 0", "--margins and --bode")


def test_wide_coefficient_spread_has_no_numpy_warning(capsys):
    # Matignon's roots of 1e-150 w^100 + 1: the Newton polish overflowed with a RuntimeWarning
    rc, out, _, _ = run(["lti", "--stability", "--", "1/(1e-150 s^100+1)"], capsys)
    assert rc == 0 and "stable" in out


def test_identify_servo_refuses_values_near_1e300(capsys, tmp_path):
    # was: SciPy's "Residuals are not finite in the initial point."
    h, n = 0.001, 400
    t = np.arange(n) * h
    u = np.sign(np.sin(2 * np.pi * 2 * t))
    y = np.cumsum(np.cumsum(u)) * h * h * 1e300
    path = tmp_path / "log.csv"
    path.write_text("t,u1,y1\n" + "".join(f"{a!r},{b!r},{c!r}\n" for a, b, c in zip(t.tolist(), u.tolist(), y.tolist())))
    refused(["identify", "servo", str(path), "--out", str(tmp_path / "o")], capsys, "column y1", "row 400",
            "|y| <= 1e+09 rad")


@pytest.mark.parametrize("a", [0.02, 0.01, 0.005, 0.002])
def test_a_bandwidth_below_the_analysis_range_is_found_not_clamped(a):
    # the trial: feedback(1/(s^a+1)).bandwidth() returned 0.01 rad/s, the bottom of the analysis range;
    # T = 1/(s^a + 2), so the -3 dB point solves |(jw)^a + 2| = 2 * 10^(3/20), by brentq on log10 w
    from scipy.optimize import brentq

    from fopid.runtime.lti.fotf import feedback, fotf
    from fopid.runtime.lti.freq import frequency_range

    T = feedback(fotf(f"1/(s^{a}+1)"))
    ref = 10 ** brentq(lambda lw: abs((1j * 10 ** lw) ** a + 2) - 2 * 10 ** (3 / 20), -300, 2, xtol=1e-14)
    assert ref < frequency_range(T)[0]
    assert T.bandwidth() == pytest.approx(ref, rel=1e-9)


def test_a_bandwidth_below_the_floor_is_reported_as_below_it(capsys):
    from fopid.runtime.lti.fotf import feedback, fotf
    from fopid.runtime.lti.freq import BANDWIDTH_FLOOR

    assert feedback(fotf("1/(s^0.0001+1)")).bandwidth() == 0.0  # 10^(-10^4)-ish: below any float
    assert main(["lti", "--margins", "--", "1/(s^0.0001+1)"]) == 0
    out = capsys.readouterr().out
    assert f"closed-loop bandwidth below {BANDWIDTH_FLOOR:g} rad/s" in out and "bandwidth 0.01" not in out


@pytest.mark.parametrize("expr, y_end", [("1/(s^2-1)", math.cosh(5.0) - 1.0), ("1/(s^2+1)", 1.0 - math.cos(5.0))])
def test_the_step_of_an_unstable_system_claims_no_final_value(tmp_path, capsys, expr, y_end):
    # the trial: 1/(s^2-1) printed "peak 0 at 0 s, final value -1, overshoot 0 %" (its DC gain) with no word
    # of instability; y(5) = cosh 5 - 1 (and 1 - cos 5 for the undamped pair) are the exact step responses
    out = tmp_path / "o"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main(["lti", "--step", "5", "--out", str(out), "--", expr]) == 0
    text = capsys.readouterr().out
    assert "G is not stable, so the step has no final value" in text and "overshoot 0 %" not in text
    step = json.loads((out / "lti.json").read_text())["step"]
    assert step["stable"] is False and "final_value" not in step
    assert step["y_end"] == pytest.approx(y_end, rel=1e-6)
    # the files listed are the ones this run wrote (the trial: the folder's contents, notes.txt included)
    assert text.strip().splitlines()[-1] == f"-> {out}: lti.json, step.csv, step.png"


def test_a_high_order_step_at_a_fine_h_does_not_overflow(capsys):
    # the trial: --h 0.0007 on 1/(s^100+1) printed "(34, 'Numerical result out of range')": h^-100 overflowed
    # in the refinement's finer steps; the common factor h^100 of num and den now cancels before it can.
    # The exact step starts as t^100/100! (8.5e-89 at 5 s): the computed one is that within 1e-6
    assert main(["lti", "--step", "5", "--h", "0.0007", "--", "1/(s^100+1)"]) == 0
    text = capsys.readouterr().out
    assert "Numerical result" not in text and "G is not stable" in text
    assert float(text.split("max |y| ")[1].split()[0]) < 1e-6


def test_margins_of_a_loop_that_closes_unstable_carry_a_warning(capsys):
    # the trial: exp(-0.5 s) 10/(s+1) printed GM 4 dB, PM 171 deg, delay margin 0.3 s and looked safe.
    # Independently: at its first phase crossover (0.5 w + atan w = pi) |L| = 10/sqrt(1+w^2) > 1,
    # so the Nyquist plot encircles -1 and the closed loop is unstable
    from scipy.optimize import brentq

    w180 = brentq(lambda w: 0.5 * w + math.atan(w) - math.pi, 0.1, 10)
    assert 10 / math.sqrt(1 + w180 ** 2) > 1
    assert main(["lti", "--margins", "--", "exp(-0.5 s)*10/(s+1)"]) == 0
    out = capsys.readouterr().out
    assert "WARNING: the closed loop G/(1+G) is NOT stable" in out and f"{w180:.4g}" in out
    assert main(["lti", "--margins", "--", "10/(s+1)"]) == 0  # a stable loop: no warning
    assert "WARNING" not in capsys.readouterr().out
