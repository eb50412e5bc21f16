"""Implemented laws within the sampled world (issue 28 item 1): every design path writes an operator
band whose upper edge is at most pi/(3 T); the order is the smallest whose discretized controller
matches the design within the stated tolerance (order - 1 does not), both recomputed here in numpy from
the sections the C controller runs (not with fopid's lti); the issue's reproduction no longer bangs
the amplifier; simulate and analyze warn for a band at or past Nyquist.

The references here are the rule as docs/frequency_design.md states it (k = 3, [w_c/100, min(100 w_c,
w_h/10)], 0.5 deg and 0.25 dB, roots at or below 2/T) and the frequency response of second-order
sections written out below."""
from __future__ import annotations

import csv
import json
import math
import tomllib

import numpy as np
import pytest
import tomli_w

from fopid.runtime.cli import main
from fopid.runtime.fo.approx import approximate
from fopid.runtime.sim.shipped import shipped_config

K = 3.0                     # the documented margin: w_h <= pi/(K T)
PHASE_TOL, MAG_TOL = 0.5, 0.25


def sections_response(sos, w, T):
    """prod (b0 + b1 z^-1 + b2 z^-2)/(a0 + a1 z^-1 + a2 z^-2), z = e^{j w T}, by numpy polynomials."""
    z = np.exp(1j * np.asarray(w) * T)
    h = np.ones(z.shape, dtype=complex)
    for b0, b1, b2, a0, a1, a2 in np.asarray(sos).reshape(-1, 6):
        h *= np.polyval([b0, b1, b2], z) / np.polyval([a0, a1, a2], z)  # multiplied by z^2 / z^2
    return h


def law(kp, terms, w, T=None, method=None, order=None, band=None):
    """K_p + sum g (j w)^nu (T None) or the discretized law with fopid's sections."""
    out = np.full(np.shape(w), complex(kp))
    for g, nu in terms:
        if T is None:
            out += g * (1j * w) ** nu
        else:
            out += g * sections_response(approximate(method, nu, order, band).discretize(T).sos, w, T)
    return out


def errors(kp, terms, w, T, method, order, band):
    r = law(kp, terms, w, T, method, order, band) / law(kp, terms, w)
    return np.max(np.abs(np.degrees(np.angle(r)))), np.max(np.abs(20 * np.log10(np.abs(r))))


def servo(period, band, duration=2.0, **controller):
    """Paper 002's servo under PI^lambda with the given operator band, at ``period``."""
    c = {"family": "PIl", "mode": "feedback", "Kp": 0.67335, "Ti": 0.084548, "lam": 0.5, "saturation_v": 10.0,
         "operator": {"method": "maione", "order": 5, "band": band}, **controller}
    return {"experiment": {"model": "lino_servo", "duration": duration, "period": period},
            "reference": {"q0": 0.0, "r": 1.0}, "controller": c,
            "io": {"ideal": True, "joint_limits_rad": [[-100.0, 100.0]]},
            "spec": {"overshoot_pct": 20.0, "settling_time_s": 1.9, "steady_state_error_rad": 0.05}}


def write(tmp_path, data, name="cfg.toml"):
    p = tmp_path / name
    p.write_text(tomli_w.dumps(data))
    return p


def band_of(path):
    return tomllib.loads(path.read_text())["controller"]["operator"]["band"]


# --- the reproduction (tune freq on rojas_fopd, PI^lambda D^alpha, w_c = 20 rad/s) --------------

@pytest.fixture(scope="module")
def repro(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    code = main(["tune", "freq", str(shipped_config("rojas_fopd")), "--family", "PIlDa", "--wc", "20", "--pm", "60",
                 "--flat", "--out", str(out / "freq"), "--quiet"])
    assert code == 0
    return out


def test_tune_freq_band_ends_below_nyquist_and_the_order_is_the_smallest(repro):
    dj = json.loads((repro / "freq" / "design.json").read_text())
    T = dj["period_s"]
    op = dj["operator"]
    m, N, band = op["method"], op["order"], op["band_rad_s"]
    assert band == band_of(repro / "freq" / "tuned.toml")
    assert band[1] <= math.pi / (K * T) * (1 + 1e-12)          # was 20000 rad/s, past Nyquist 3142
    assert op["within_tolerance"] is True
    worst, worst_prev = [0.0, 0.0], [0.0, 0.0]
    prev_admissible = True
    for jj in dj["joints"]:
        c = jj["controller"]
        kp, ki, kd = c["Kp"], c["Kp"] / c["Ti"], c["Kp"] * c["Td"]
        terms = ((ki, -c["lam"]), (kd, c["alpha"]))
        wc = 20.0
        w = np.logspace(math.log10(wc / 100), math.log10(min(100 * wc, band[1] / 10)), 400)
        ph, mg = errors(kp, terms, w, T, m, N, band)
        worst = [max(worst[0], ph), max(worst[1], mg)]
        # the report's figures are these (the same range and grid)
        im = jj["implementation"]
        assert im["discrete_range_rad_s"] == pytest.approx([w[0], w[-1]], rel=1e-12)
        assert im["discrete_max_phase_error_deg"] == pytest.approx(ph, rel=1e-6, abs=1e-9)
        assert im["discrete_max_mag_error_db"] == pytest.approx(mg, rel=1e-6, abs=1e-9)
        # order N - 1: out of tolerance, or a pole/zero past 2/T (a mode alternating every sample)
        for nu in (-c["lam"], c["alpha"]):
            zpk = approximate(m, nu, N - 1, band).zpk
            prev_admissible &= max(np.abs(zpk[0]).max(), np.abs(zpk[1]).max()) <= 2 / T
        php, mgp = errors(kp, terms, w, T, m, N - 1, band)
        worst_prev = [max(worst_prev[0], php), max(worst_prev[1], mgp)]
    assert worst[0] <= PHASE_TOL and worst[1] <= MAG_TOL
    assert op["max_phase_error_deg"] == pytest.approx(worst[0], rel=1e-6)
    assert not prev_admissible or worst_prev[0] > PHASE_TOL or worst_prev[1] > MAG_TOL
    # every root of the chosen operators at or below 2/T: each discrete pole at z >= 0
    for jj in dj["joints"]:
        for nu in (-jj["controller"]["lam"], jj["controller"]["alpha"]):
            assert np.min(approximate(m, nu, N, band).discretize(T).poles.real) >= 0
    report = (repro / "freq" / "report.md").read_text()
    assert f"order {N}" in report and f"{op['max_phase_error_deg']:.3f} deg" in report and "pi/(3 T)" in report


def _reversals_at_saturation(u, limit, first):
    """Samples k < first at which the command jumps from one saturation limit to the other."""
    sat = np.abs(u[:first]) >= 0.999 * limit
    return int(np.sum(sat[1:] & sat[:-1] & (np.sign(u[1:first]) != np.sign(u[:first - 1]))))


def test_the_reproduction_no_longer_chatters(repro, capsys):
    code = main(["simulate", str(repro / "freq" / "tuned.toml"), "--out", str(repro / "sim")])
    assert code in (0, 3)
    err = capsys.readouterr().err
    assert "controller.operator.band" not in err
    with open(repro / "sim" / "trajectory.csv") as f:
        rows = list(csv.DictReader(f))
    for j in (1, 2, 3):
        u = np.array([float(r[f"u{j}"]) for r in rows])
        assert _reversals_at_saturation(u, 10.0, 20) == 0
    # the same counter sees the chatter of the band: the operator of order 18 on [0.02, 20000] rad/s
    data = tomllib.loads((repro / "freq" / "tuned.toml").read_text())
    data["controller"]["operator"].update({"order": 18, "band": [0.02, 20000.0]})
    data["experiment"]["duration"] = 0.05
    data["experiment"]["model"] = "rojas3dof"
    bad = write(repro, data, "bad.toml")
    main(["simulate", str(bad), "--out", str(repro / "sim_bad")])
    assert "controller.operator.band: upper edge 20000 rad/s" in capsys.readouterr().err
    with open(repro / "sim_bad" / "trajectory.csv") as f:
        u = np.array([float(r["u1"]) for r in csv.DictReader(f)])
    assert _reversals_at_saturation(u, 10.0, 20) >= 5


def test_analyze_reports_the_gain_at_nyquist_from_the_sections(repro, capsys):
    code = main(["analyze", str(repro / "freq" / "tuned.toml"), "--out", str(repro / "an"), "--no-run", "--no-plots"])
    assert code == 0
    cap = capsys.readouterr()
    assert "controller.operator.band" not in cap.err and "gain at Nyquist" in cap.out
    res = json.loads((repro / "an" / "analysis.json").read_text())
    data = tomllib.loads((repro / "freq" / "tuned.toml").read_text())
    c, op = data["controller"], data["controller"]["operator"]
    T = res["period_s"]
    ny = math.pi / T
    from fopid.runtime.sim.controllers import OperatorSpec, operator_coefficients  # the C controller's coefficients

    spec = OperatorSpec(op["method"], op["order"], tuple(op["band"]))
    for j, jr in enumerate(res["joints"]):
        kp, ti, td, lam, alpha = (c[k][j] for k in ("Kp", "Ti", "Td", "lam", "alpha"))
        hf = jr["high_frequency_gain"]
        assert hf["nyquist_rad_s"] == pytest.approx(ny)
        for key in ("at_nyquist", "at_high_frequency"):
            w = hf[key]["w_rad_s"]
            impl = kp + sum(g * sections_response(operator_coefficients(spec, nu, T)[3], np.array([w]), T)[0]
                            for g, nu in ((kp / ti, -lam), (kp * td, alpha)))
            design = kp + (kp / ti) * (1j * w) ** -lam + kp * td * (1j * w) ** alpha
            assert hf[key]["implemented_gain_db"] == pytest.approx(20 * math.log10(abs(impl)), abs=1e-9)
            assert hf[key]["design_gain_db"] == pytest.approx(20 * math.log10(abs(design)), abs=1e-9)
        assert hf["at_high_frequency"]["w_rad_s"] == pytest.approx(min(100 * jr["loops"]["exact"]["margins"]["gain_crossover"], ny), rel=1e-6)


# --- the other paths, on paper 002's servo sampled at 10 ms (Nyquist 314 rad/s, pi/(3 T) = 104.7 rad/s) -----

T10 = 0.01
CEIL = math.pi / (K * T10)


def test_tune_freq_on_a_slow_period(tmp_path, capsys):
    cfg = write(tmp_path, servo(T10, [0.01, 1000.0]))
    code = main(["tune", "freq", str(cfg), "--family", "PIl", "--wc", "2", "--pm", "45", "--flat", "--out",
                 str(tmp_path / "out"), "--quiet"])
    assert code == 0, capsys.readouterr().err
    assert band_of(tmp_path / "out" / "tuned.toml")[1] <= CEIL * (1 + 1e-12)


def test_tune_relay_on_a_slow_period(tmp_path, capsys):
    cfg = write(tmp_path, servo(T10, [0.01, 1000.0], duration=4.0))
    code = main(["tune", "relay", str(cfg), "--out", str(tmp_path / "out"), "--amplitude", "5", "--quiet"])
    assert code == 0, capsys.readouterr().err
    assert band_of(tmp_path / "out" / "tuned.toml")[1] <= CEIL * (1 + 1e-12)
    op = json.loads((tmp_path / "out" / "design.json").read_text())["operator"]
    assert op["band_rad_s"][1] <= CEIL * (1 + 1e-12) and op["band_rad_s"] == band_of(tmp_path / "out" / "tuned.toml")
    assert f"order {op['order']}" in (tmp_path / "out" / "report.md").read_text()


@pytest.mark.parametrize("extra", [[], ["--tune-operator"]])
def test_tune_spec_on_a_slow_period(tmp_path, capsys, extra):
    cfg = write(tmp_path, servo(T10, [0.01, 1000.0]))
    code = main(["tune", "spec", str(cfg), "--out", str(tmp_path / "out"), "--steps", "1.0", "--budget", "10",
                 "--workers", "1", "--quiet", *extra])
    assert code in (0, 3), capsys.readouterr().err
    band = band_of(tmp_path / "out" / "tuned.toml")
    assert band[1] <= CEIL * (1 + 1e-12)
    res = json.loads((tmp_path / "out" / "tuning.json").read_text())
    if not extra:
        assert band == pytest.approx([0.01, CEIL])   # the config's band, its upper edge lowered to the ceiling
        assert res["operator_band_lowered_from_rad_s"] == [0.01, 1000.0]
        assert "[0.01, 1000] rad/s reached past" in (tmp_path / "out" / "report.md").read_text()
    acc = res["operator_accuracy"]
    assert acc["within_band_rule"] is True and acc["band_ceiling_rad_s"] == pytest.approx(CEIL)
    # its figures, recomputed from the sections over the stated range
    c = tomllib.loads((tmp_path / "out" / "tuned.toml").read_text())["controller"]
    op, nu = c["operator"], -c["lam"][0]
    assert acc["operators"][0]["nu"] == pytest.approx(nu)
    w = np.logspace(*np.log10(acc["range_rad_s"]), 400)
    sos = approximate(op["method"], nu, op["order"], op["band"]).discretize(T10).sos
    r = sections_response(sos, w, T10) / (1j * w) ** nu
    assert acc["operators"][0]["max_phase_error_deg"] == pytest.approx(np.max(np.abs(np.degrees(np.angle(r)))), rel=1e-6)
    assert "FO operator" in (tmp_path / "out" / "report.md").read_text()


def test_tune_spec_refuses_a_bound_past_the_ceiling(tmp_path, capsys):
    cfg = write(tmp_path, servo(T10, [0.01, 100.0]))
    code = main(["tune", "spec", str(cfg), "--out", str(tmp_path / "out"), "--tune-operator", "--bound",
                 "band_high=50,500", "--quiet"])
    assert code == 2
    err = capsys.readouterr().err
    assert "--bound band_high" in err and "104.72" in err


@pytest.mark.slow
def test_tune_compare_on_a_slow_period(tmp_path, capsys):
    cfg = write(tmp_path, servo(T10, [0.01, 1000.0]))
    main(["tune", "compare", str(cfg), "--families", "PIl,PID", "--out", str(tmp_path / "out"), "--budget", "10",
          "--workers", "1", "--quiet"])
    tuned = list((tmp_path / "out").rglob("tuned.toml"))
    assert tuned
    for p in tuned:
        assert band_of(p)[1] <= CEIL * (1 + 1e-12)


def test_identified_config_obeys_the_band_rule(tmp_path):
    from fopid.runtime.identify.report import identified_config

    base = write(tmp_path, servo(T10, [0.01, 1000.0]), "base.toml")
    path = identified_config(tmp_path, "model.toml", base, {})
    assert band_of(path)[1] <= CEIL * (1 + 1e-12)
    base = write(tmp_path, servo(1e-3, [0.01, 100.0]), "base1.toml")
    assert band_of(identified_config(tmp_path, "model.toml", base, {})) == [0.01, 100.0]  # within: as given


# --- the warnings -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("band, warned", [([0.01, 300.0], False), ([0.01, 320.0], True), ([0.01, 5000.0], True)])
def test_simulate_and_analyze_warn_for_a_band_past_nyquist(tmp_path, capsys, band, warned):
    cfg = write(tmp_path, servo(T10, band, duration=0.5))
    main(["simulate", str(cfg), "--out", str(tmp_path / "sim")])
    err = capsys.readouterr().err
    assert ("controller.operator.band" in err and "314.159 rad/s" in err) is warned
    main(["analyze", str(cfg), "--out", str(tmp_path / "an"), "--no-run", "--no-plots"])
    err = capsys.readouterr().err
    assert ("controller.operator.band" in err and "314.159 rad/s" in err) is warned
    res = json.loads((tmp_path / "an" / "analysis.json").read_text())
    assert any("controller.operator.band" in w for w in res["joints"][0]["warnings"]) is warned
    # mode paper does not use the band: no warning
    cfg = write(tmp_path, servo(T10, band, duration=0.5, mode="paper"), "paper.toml")
    main(["simulate", str(cfg), "--out", str(tmp_path / "sim_paper")])
    assert "controller.operator.band" not in capsys.readouterr().err


# --- the rule's pieces ------------------------------------------------------------------------------------

def test_band_rule_pieces():
    from fopid.runtime.fo.sampled import admissible, band_ceiling, band_warning, clip_band

    assert band_ceiling(1e-3) == pytest.approx(1047.1975511965977)
    assert clip_band([0.1, 1000.0], 1e-3) == (0.1, 1000.0)                 # the shipped band: as given
    assert clip_band([0.1, 5000.0], 1e-3) == (0.1, pytest.approx(math.pi / 3e-3))
    assert clip_band([2000.0, 5000.0], 1e-3)[0] < clip_band([2000.0, 5000.0], 1e-3)[1]
    assert band_warning([0.1, 3141.0], 1e-3) is None
    msg = band_warning([0.1, 3142.0], 1e-3)
    assert msg.startswith("controller.operator.band: upper edge 3142 rad/s") and "3141.59 rad/s" in msg
    # admissible <=> every discretized pole and zero at z >= 0 (Tustin's c, with and without prewarping)
    T = 1e-3
    seen = set()
    for order in (4, 8, 12, 16):
        for prewarp in (None, 500.0):
            band = [0.02, 1000.0]
            nu = 0.7
            d = approximate("maione", nu, order, band).discretize(T, prewarp)
            nonneg = bool(np.all(d.poles.real >= 0) and np.all(d.zeros.real >= 0))
            assert admissible("maione", order, band, T, [nu], prewarp) is nonneg, (order, prewarp)
            seen.add(nonneg)
    assert seen == {True, False}
    assert not admissible("maione", 4, [0.02, 1100.0], T, [0.7])          # past pi/(3T): refused whatever the roots
