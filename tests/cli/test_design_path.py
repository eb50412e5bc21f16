"""The design path a user walks (issue 28, item 4): tune freq --plant writes a tuned.toml that runs from
any folder and meets what its report says; delays of any length; shipped config names on the CLI;
relay plots; no placeholder text in any report; one margin convention for relay and model designs.

References are computed here: the plant's K, T read off the expression by hand, a delay-differential
integration of the PI loop (RK4 with Hermite interpolation of the delayed states), closed-form delayed
step responses, and numpy's evaluation of C(j w) P(j w)."""
from __future__ import annotations

import json
import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy import optimize

from fopid.runtime.cli import main

SERVO = "0.9779*exp(-0.0013*s)/(s*(0.0798*s+1))"
K_E, T_E, TAU = 0.9779, 0.0798, 0.0013
#: What no report or console text may contain (a placeholder or a raw structure leaking through).
FORBIDDEN = re.compile(r"None|fit fit|n/a s\b|\{'|beyond the end s|\bnan\b|Td = None|GM None")


def _texts(folder: Path) -> dict:
    return {p.name: p.read_text() for p in Path(folder).rglob("*.md")}


def _no_placeholders(**texts):
    for name, text in texts.items():
        hit = FORBIDDEN.search(text)
        assert hit is None, f"{name}: {hit.group(0)!r} in ...{text[max(0, hit.start() - 80):hit.end() + 40]}..."


@pytest.fixture(scope="module")
def servo_design(tmp_path_factory):
    """tune freq --plant on the servo with a 1.3 ms delay (PI^lambda D^alpha, w_c 20, phi_m 60, flat)."""
    out = tmp_path_factory.mktemp("plant") / "o"
    rc = main(["tune", "freq", "--plant", SERVO, "--wc", "20", "--pm", "60", "--flat", "--out", str(out), "--quiet"])
    return rc, out


def test_plant_design_writes_a_tuned_toml_that_runs_from_another_folder(servo_design, tmp_path, monkeypatch, capsys):
    rc, out = servo_design
    res = json.loads((out / "design.json").read_text())
    doc = tomllib.loads((out / "tuned.toml").read_text())
    # the servo config's own I/O: configs/lino_servo_piv.toml's encoder, read here from the file
    piv = tomllib.loads((Path(__file__).parents[2] / "configs" / "lino_servo_piv.toml").read_text())
    counts = piv["io"]["encoder_counts_per_rev"]
    assert counts == 4096 and doc["io"].get("encoder_counts_per_rev", counts) == counts
    # the command limits are in its [spec] (the design paths' defaults: 1 %, 0.1 V rms)
    assert doc["spec"]["chatter_pct"] == 1.0 and doc["spec"]["command_noise_v_rms"] == 0.1
    # the steady-state error limit: 1 % of the step or one encoder count (2 pi / 4096 rad), whichever is larger
    assert doc["spec"]["steady_state_error_rad"] == pytest.approx(max(0.01 * doc["reference"]["r"], 2 * math.pi / counts),
                                                                  rel=5e-3)
    # the plant's K, T and delay, read off the expression here: K e^{-tau s}/(s (T s + 1))
    assert doc["experiment"]["model"] == "lino_servo"
    assert doc["plant"]["K_E"] == pytest.approx(K_E, rel=1e-12) and doc["plant"]["T_E"] == pytest.approx(T_E, rel=1e-12)
    assert doc["experiment"]["period"] == pytest.approx(TAU, rel=1e-12) and doc["io"]["delay"] is True
    c = doc["controller"]
    assert c["family"] == "PIlDa" and c["Kp"][0] == pytest.approx(res["controller"]["Kp"], rel=1e-12)
    # the [spec] is the exact loop's step with the stated room
    assert doc["spec"]["overshoot_pct"] == pytest.approx(res["step"]["design"]["overshoot_pct"] + 2.0, abs=1e-3)
    assert doc["spec"]["settling_time_s"] == pytest.approx(1.25 * res["step"]["design"]["settling_time"], rel=1e-3)
    rig = res["rig"]
    report = (out / "report.md").read_text()
    assert f"meets its [spec]: {'yes' if rig['meets'] else 'no'}" in report
    # from another folder: fopid simulate, analyze and export controller take it
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert main(["simulate", str(out / "tuned.toml"), "--out", "sim"]) == 0
    m = json.loads((elsewhere / "sim" / "metrics.json").read_text())["joints"][0]
    # what the report says the run meets, clause by clause, is what fopid simulate measures
    assert m["specification"]["meets_specification"] == rig["meets"]
    assert set(rig["clauses"]) == set(doc["spec"]) == {"overshoot_pct", "settling_time_s", "steady_state_error_rad",
                                                       "chatter_pct", "command_noise_v_rms"}
    for key, said in rig["clauses"].items():
        got = m["specification"][key]
        assert got["holds"] == said["holds"]
        assert (got["value"] is None) == (said["value"] is None)
        if said["value"] is not None:
            assert got["value"] == pytest.approx(said["value"], rel=1e-12, abs=1e-15)
        # the verdict recomputed here from the figure and the file's limit
        value = abs(m[key]) if key == "steady_state_error_rad" else m[key]
        inclusive = key in ("steady_state_error_rad", "chatter_pct", "command_noise_v_rms")
        assert said["holds"] == (value is not None and (value <= doc["spec"][key] if inclusive
                                                        else value < doc["spec"][key]))
        assert f"{'holds' if said['holds'] else 'does not hold'} |" in report
    # the exit code and the command failures follow the command clauses measured by fopid simulate
    missed = [k for k in ("chatter_pct", "command_noise_v_rms") if not m["specification"][k]["holds"]]
    assert sorted(f.split(": ", 1)[1].split(" ", 1)[0] for f in res["command_failures"]) == sorted(missed)
    assert rc == (3 if missed or not res["meets"] else 0)
    assert main(["analyze", str(out / "tuned.toml"), "--out", "an", "--no-run", "--no-plots"]) == 0
    assert main(["export", "controller", str(out / "tuned.toml"), "--out", "c", "--no-target"]) == 0
    assert (elsewhere / "c" / "fopid_controller.c").is_file()
    capsys.readouterr()


def test_a_degenerate_design_is_noted(tmp_path, capsys):
    """No delay, PI^lambda D^alpha at w_c 20, phi_m 60, flat: the search lands T_d on its bound 100 s with a
    controller zero on the plant's pole -1/T."""
    out = tmp_path / "o"
    # exit 3: on lino_servo_piv's 4096-count encoder this design chatters beyond the 1 % command limit
    assert main(["tune", "freq", "--plant", "0.9779/(s*(0.0798*s+1))", "--wc", "20", "--pm", "60", "--flat",
                 "--out", str(out), "--quiet"]) == 3
    stdout = capsys.readouterr().out
    res = json.loads((out / "design.json").read_text())
    g = res["controller"]
    # independent: C(p) at the plant's pole p = -1/T on the principal branch, against its terms' sizes
    p = complex(-1 / T_E)
    terms = [g["Kp"], g["ki"] * p ** -g["lam"], g["kd"] * p ** g["alpha"]]
    cancels = abs(sum(terms)) < 0.01 * sum(abs(t) for t in terms)
    on_bound = abs(g["Td"] - 100.0) <= 1e-3 * 100
    assert cancels and on_bound  # the case this test is about
    report = (out / "report.md").read_text()
    assert "The design degenerates" in report
    for text in (report, stdout):
        assert "Td = 100 s^alpha is on its upper bound 100" in text
        assert "pole cancellation" in text and "-12.5313" in text
    assert "Td = None" not in stdout and "Ti = 0.000797917 s^lambda" in stdout


def _chatter_pct(u: np.ndarray, step_v: float) -> float:
    """Chatter recomputed here (docs/command_noise.md): the share [%] of samples k at which the command's
    increment reverses sign with both increments larger than ``step_v``."""
    du = np.diff(u)
    rev = (du[1:] * du[:-1] < 0) & (np.abs(du[1:]) > step_v) & (np.abs(du[:-1]) > step_v)
    return 100.0 * np.count_nonzero(rev) / u.size


def test_plant_design_holds_the_command_limits_or_exits_3(tmp_path, capsys):
    """Issue 28: the --plant tuned.toml carries the design paths' command limits (or the flags') and the run
    is judged against them; the brief's design (no --flat) chatters on the 4096-count encoder: exit 3."""
    out = tmp_path / "a"
    rc = main(["tune", "freq", "--plant", SERVO, "--wc", "20", "--pm", "60", "--out", str(out), "--quiet"])
    cap = capsys.readouterr()
    doc = tomllib.loads((out / "tuned.toml").read_text())
    assert doc["spec"]["chatter_pct"] == 1.0 and doc["spec"]["command_noise_v_rms"] == 0.1
    assert doc["io"].get("encoder_counts_per_rev", 4096) == 4096
    res = json.loads((out / "design.json").read_text())
    # chatter from the run's own command, recomputed here: 1 % of the +-10 V DAC (F = 10 V) is the threshold
    sim = tmp_path / "sim"
    assert main(["simulate", str(out / "tuned.toml"), "--out", str(sim)]) in (0, 3)
    capsys.readouterr()
    tr = np.genfromtxt(sim / "trajectory.csv", delimiter=",", names=True)
    ucol = [n for n in tr.dtype.names if n.startswith("u")][0]
    chatter = _chatter_pct(tr[ucol], 0.01 * 10.0)
    assert chatter > 1.0  # the case this test is about: well beyond the limit
    assert rc == 3 and "chatter_pct" in cap.err and "--spec-chatter" in cap.err
    assert any(f.startswith("joint 1: chatter_pct") for f in res["command_failures"])
    report = (out / "report.md").read_text()
    assert "NOT met" in report and "derivative_filter_n" in report and "setpoint_weight_d = 0" in report
    assert "4096-count encoder" in report and "4096-count encoder" in cap.out
    # the flags set the limits in the [spec]; loose enough, the command clauses hold
    out2 = tmp_path / "b"
    main(["tune", "freq", "--plant", SERVO, "--wc", "20", "--pm", "60", "--out", str(out2), "--quiet",
          "--spec-chatter", "60", "--spec-command-noise", "2"])
    capsys.readouterr()
    doc2 = tomllib.loads((out2 / "tuned.toml").read_text())
    assert doc2["spec"]["chatter_pct"] == 60.0 and doc2["spec"]["command_noise_v_rms"] == 2.0
    assert json.loads((out2 / "design.json").read_text())["command_failures"] == []


def _pi_delay_loop(kp, ki, t_end, m=8):
    """y of the unit step of the loop C = kp + ki/s around K e^{-tau s}/(s (T s + 1)), by RK4 on a step
    tau/m from t = tau (before it y = 0 and the integral of the error is t), the delayed states by cubic
    Hermite interpolation of the stored ones. Returns (t, y)."""
    h = TAU / m
    n = int(math.ceil(t_end / h))
    ts = h * np.arange(n + 1)
    Y, V, Z = np.zeros(n + 1), np.zeros(n + 1), ts.copy()  # y, y', integral of 1 - y

    def delayed(s):
        """(y, z) at time s >= 0 (stored, or the known start for s <= tau)."""
        if s <= TAU:
            return 0.0, s
        i = min(int(s / h), n - 1)
        x = (s - ts[i]) / h
        h00, h10, h01, h11 = 2 * x**3 - 3 * x**2 + 1, x**3 - 2 * x**2 + x, -2 * x**3 + 3 * x**2, x**3 - x**2
        y = h00 * Y[i] + h10 * h * V[i] + h01 * Y[i + 1] + h11 * h * V[i + 1]
        z = h00 * Z[i] + h10 * h * (1 - Y[i]) + h01 * Z[i + 1] + h11 * h * (1 - Y[i + 1])
        return y, z

    def f(t, y, v, z):
        yd, zd = delayed(t - TAU)
        u = kp * (1 - yd) + ki * zd
        return v, (K_E * u - v) / T_E, 1 - y

    for i in range(m, n):
        t, y, v, z = ts[i], Y[i], V[i], Z[i]
        k1 = f(t, y, v, z)
        k2 = f(t + h / 2, y + h / 2 * k1[0], v + h / 2 * k1[1], z + h / 2 * k1[2])
        k3 = f(t + h / 2, y + h / 2 * k2[0], v + h / 2 * k2[1], z + h / 2 * k2[2])
        k4 = f(t + h, y + h * k3[0], v + h * k3[1], z + h * k3[2])
        Y[i + 1] = y + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        V[i + 1] = v + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        Z[i + 1] = z + h / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
    return ts, Y


def test_a_delay_of_1_3_ms_and_the_step_against_a_delay_differential_integration(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["tune", "freq", "--plant", SERVO, "--wc", "5", "--pm", "60", "--family", "PI", "--out", str(out),
                 "--quiet"]) == 0
    res = json.loads((out / "design.json").read_text())
    assert res["step_grid"]["exact"] is True
    g = res["controller"]
    t, y = _pi_delay_loop(g["Kp"], g["ki"], 2.5, m=4)  # the peak is within 2.5 s (w_c = 5 rad/s)
    over = 100 * (np.max(y) - 1)
    assert res["step"]["design"]["overshoot_pct"] == pytest.approx(over, abs=2e-4)
    k = np.argmax(y >= 0.9)  # the 90 % crossing, interpolated
    t90 = t[k - 1] + (0.9 - y[k - 1]) / (y[k] - y[k - 1]) * (t[k] - t[k - 1])
    assert res["step"]["design"]["peak_time"] > t90
    capsys.readouterr()


def _lag_step(t, tau, T):
    s = np.clip(t - tau, 0, None)
    return np.where(t >= tau, 1 - np.exp(-s / T), 0.0)


@pytest.mark.parametrize("taus, wc, limit, accuracy", [
    ((0.0013, 0.0013 * math.sqrt(2)), 5.0, 2e-3, 2e-6),  # incommensurate (h = 1.3 ms: 8e-7 measured)
    ((1e-7,), 0.05, 1e-6, 1e-7),                         # shorter than 12 periods/2^20 (4e-8 measured)
    ((0.0013, 0.0021), 5.0, 0, 1e-8)])                   # commensurate: a common whole step, exact
def test_steps_with_delays_of_any_length_against_the_closed_form(taus, wc, limit, accuracy):
    from fopid.runtime.design.delay_grid import error_estimate, plant_step_grid, step_model
    from fopid.runtime.lti import fotf, step

    T = 0.5
    G = fotf(" + ".join(f"exp(-{tau!r}*s)/({T}*s+1)" for tau in taus))
    from fopid.runtime.design.delay_grid import MAX_GRID
    from fopid.runtime.lti.timeresp import MAX_POINTS

    t, note = plant_step_grid(G, wc)
    assert MAX_GRID == MAX_POINTS and t.size <= MAX_POINTS
    y = step(step_model(G, t), t)
    exact = sum(_lag_step(t, tau, T) for tau in taus)
    err = float(np.max(np.abs(y - exact)))
    est = error_estimate(t, y, note)
    if len(taus) == 2 and taus[1] == 0.0021:
        assert note["exact"] and err < 1e-8
    else:
        assert not note["exact"] and 0 < note["max_f1f"] <= 0.25
        # the stated accuracy holds, and is small: the delayed input interpolated between whole steps
        assert err <= est + 1e-9 and est < limit and err < accuracy


def test_shipped_config_names_are_taken_and_an_unknown_one_lists_them(tmp_path, monkeypatch, capsys):
    from importlib import resources

    monkeypatch.chdir(tmp_path)  # no configs/ here: the installed ones
    assert main(["analyze", "lino_servo_piv", "--out", "an", "--no-run", "--no-plots"]) == 0
    assert main(["export", "controller", "lino_servo_piv.toml", "--out", "c", "--no-target"]) == 0
    capsys.readouterr()
    assert main(["simulate", "no_such_config", "--out", "s"]) == 2
    err = capsys.readouterr().err
    shipped = sorted(p.stem for p in Path(str(resources.files("fopid.configs"))).glob("*.toml"))
    assert "no_such_config" in err and len(err.strip().splitlines()) == 1
    assert all(name in err for name in shipped) and "rojas_fopd" in shipped
    assert not (tmp_path / "s").exists()


def _pm_crossover(C, P, lo, hi):
    """(PM [deg], w_c) of L = C P by numpy: |L| = 1 bracketed on a log grid, Brent's root, PM = 180 + arg L."""
    w = np.geomspace(lo, hi, 4000)
    mag = np.abs(C(w) * P(w))
    i = int(np.flatnonzero(np.diff(np.sign(mag - 1)))[0])
    wc = optimize.brentq(lambda x: abs(C(np.array([x]))[0] * P(np.array([x]))[0]) - 1, w[i], w[i + 1], xtol=1e-14)
    return 180 + math.degrees(np.angle(C(np.array([wc]))[0] * P(np.array([wc]))[0])), wc


@pytest.mark.slow
def test_relay_writes_its_plots_and_reports_margins_as_tune_freq(tmp_path, capsys):
    from fopid.runtime import load_model

    out = tmp_path / "relay"
    assert main(["tune", "relay", "lino_servo_piv", "--out", str(out), "--quiet"]) == 0
    res = json.loads((out / "design.json").read_text())
    for name in ("relay_joint1.png", "step_joint1.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"({name})" in (out / "report.md").read_text()
    jj = res["joints"][0]
    wc = jj["wc_rad_s"]
    fq = tmp_path / "freq"
    assert main(["tune", "freq", "lino_servo_piv", "--wc", repr(wc), "--pm", "45", "--family", "PIl", "--flat",
                 "--out", str(fq), "--quiet"]) == 0
    fres = json.loads((fq / "design.json").read_text())
    # the rig's plant, independently: K_E/(s (T_E s + 1)) with the 1 ms hold (1 - e^{-jwh})/(jwh), no I/O delay
    mdl = load_model("lino_servo")
    p = mdl.parameters()
    names = list(mdl.PARAMETER_NAMES)
    K, T = float(p[names.index("K_E")]), float(p[names.index("T_E")])
    h = 1e-3
    P = lambda w: K / (1j * w * (1j * w * T + 1)) * (1 - np.exp(-1j * w * h)) / (1j * w * h)  # noqa: E731

    def C_of(c):
        return lambda w: c["Kp"] * (1 + 1 / (c["Ti"] * (1j * w) ** c["lam"]))

    rows = [(jj["controller"], jj["relay_design_on_model"]["margins"]), (jj["model_design"]["controller"],
            jj["model_design"]["margins"]), (fres["joints"][0]["controller"], fres["joints"][0]["margins"])]
    for c, m in rows:
        pm, w0 = _pm_crossover(C_of(c), P, wc / 100, wc * 100)
        assert m["phase_margin_deg"] == pytest.approx(pm, abs=1e-3)
        assert m["gain_crossover"] == pytest.approx(w0, rel=1e-6)
    # the model-based design of the relay run is tune freq's design of the joint: same gains, same margins
    assert jj["model_design"]["controller"]["Kp"] == pytest.approx(fres["joints"][0]["controller"]["Kp"], rel=1e-6)
    report = (out / "report.md").read_text()
    assert f"| {jj['relay_design_on_model']['margins']['phase_margin_deg']:.2f} |" in report
    _no_placeholders(**{f"relay/{k}": v for k, v in _texts(out).items()},
                     **{f"freq/{k}": v for k, v in _texts(fq).items()}, stdout=capsys.readouterr().out)


def test_no_placeholder_text_in_the_reports(servo_design, tmp_path, capsys):
    """Every report and console text of the plant path (delay, no delay, degenerate, infeasible, a plant
    without a servo model) and of identify servo on a simulated run."""
    _, out = servo_design
    texts = {f"servo/{k}": v for k, v in _texts(out).items()}
    runs = {"pil": ["--plant", "2.3*exp(-0.0013*s)/(0.5*s+1)", "--wc", "5", "--pm", "60", "--family", "PIl", "--flat"],
            "infeasible": ["--plant", "1/(s*(s+1))", "--wc", "100", "--pm", "60", "--family", "PI", "--flat"]}
    for name, args in runs.items():
        main(["tune", "freq", *args, "--out", str(tmp_path / name), "--quiet"])
        texts.update({f"{name}/{k}": v for k, v in _texts(tmp_path / name).items()})
        texts[f"{name}/stdout"] = capsys.readouterr().out
    assert "No tuned.toml: the plant is not of the servo form" in texts["pil/report.md"]
    assert main(["simulate", "lino_servo_piv", "--out", str(tmp_path / "sim")]) == 0
    assert main(["identify", "servo", str(tmp_path / "sim" / "trajectory.csv"), "--out", str(tmp_path / "id"),
                 "--delay"]) == 0
    texts.update({f"identify/{k}": v for k, v in _texts(tmp_path / "id").items()})
    texts["console"] = capsys.readouterr().out
    _no_placeholders(**texts)


def test_step_plots_span_the_transient_and_no_sampled_tells_its_default(capsys):
    from fopid.runtime.design.freq_report import plot_span

    t = np.linspace(0, 3.77, 5801)
    k = plot_span(t, [{"settling_time": 0.361}, {"settling_time_s": 0.2}, None])
    assert 2.5 * 0.361 <= t[k - 1] < 2.5 * 0.361 + 2 * (t[1] - t[0])  # 2.5 x the slowest settling
    assert plot_span(t, [{"settling_time": 0.361}, {"settling_time": None}]) == t.size  # one never settles
    assert t[plot_span(t, [{"settling_time": 1e-4}]) - 1] >= 0.05 * t[-1]  # at least 5 % of the grid
    with pytest.raises(SystemExit):
        main(["tune", "freq", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--no-sampled the continuous plant only (default: off, a CONFIG is designed on its sampled loop" in text


@pytest.mark.slow
def test_a_tuned_toml_finds_a_model_named_relative_to_its_config_from_any_folder(tmp_path, monkeypatch, capsys):
    """A config naming ../mod/servo.toml (a model file, derived on first use): tune freq's tuned.toml, written
    in another folder, runs in fopid simulate from a third."""
    root = Path(__file__).resolve().parents[2]
    (tmp_path / "mod").mkdir()
    (tmp_path / "cfg").mkdir()
    (tmp_path / "mod" / "servo.toml").write_text((root / "models" / "lino_servo.toml").read_text())
    text = (root / "configs" / "lino_servo_piv.toml").read_text().replace('model = "lino_servo"',
                                                                          'model = "../mod/servo.toml"')
    (tmp_path / "cfg" / "c.toml").write_text(text.replace("duration = 8.0", "duration = 2.0"))
    monkeypatch.chdir(tmp_path)
    assert main(["tune", "freq", "cfg/c.toml", "--wc", "5", "--pm", "45", "--family", "PIl", "--flat",
                 "--out", "deep/out", "--quiet"]) == 0
    doc = tomllib.loads((tmp_path / "deep" / "out" / "tuned.toml").read_text())
    assert doc["experiment"]["model"] == "../../mod/servo.toml"
    (tmp_path / "third").mkdir()
    monkeypatch.chdir(tmp_path / "third")
    assert main(["simulate", str(tmp_path / "deep" / "out" / "tuned.toml"), "--out", "s"]) == 0
    assert main(["export", "controller", "../deep/out/tuned.toml", "--out", "c", "--no-target"]) == 0
    capsys.readouterr()
