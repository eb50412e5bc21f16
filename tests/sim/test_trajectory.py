"""Trajectory references (issue 27, item 3): ``[reference] kind = step|trapezoid|quintic|csv``.

References are independent of the code under test: the trapezoid (cruise and triangular) and the
quintic by their formulas written here, the csv interpolation by numpy.interp, the tracking figures
recomputed with numpy from trajectory.csv; the three loops (Python runtime, C runtime, batch kernel)
against each other bit for bit.
"""
from __future__ import annotations

import copy
import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from fopid.generated import reference as gref
from fopid.runtime.cli import main
from fopid.runtime.sim.batch import run_batch
from fopid.runtime.sim.c_runtime import run_c
from fopid.runtime.sim.config import ConfigError, load_experiment, parse_experiment
from fopid.runtime.sim.kernel import run_kernel
from fopid.runtime.sim.loop import run_python
from fopid.runtime.sim.metrics import run_metrics
from fopid.runtime.sim.reference import Reference, final_values, reference_config
from fopid.runtime.sim.spec import CLAUSES, Specification, check

ROOT = Path(__file__).resolve().parents[2]
BASE = tomllib.loads((ROOT / "configs" / "rojas_fopd_feedback.toml").read_text())


def config(duration=0.6, **reference) -> dict:
    data = copy.deepcopy(BASE)
    data["experiment"]["duration"] = duration
    data["reference"] = {"q0": [0.0, 0.1, -0.1], "r": [0.5, -0.2, 0.3], **reference}
    return data


def experiment(duration=0.6, **reference):
    return parse_experiment(config(duration, **reference), "traj", ROOT / "configs")


def evaluate(ref: Reference, q0, r, t) -> np.ndarray:
    """The generated reference at the times t: (len(t), joints)."""
    cfg = reference_config(ref, q0, r)
    out = np.empty((len(t), len(q0)))
    for k, tk in enumerate(t):
        gref.evaluate(cfg, float(tk), out[k])
    return out


# --- the profiles by formula ------------------------------------------------------------------

def trapezoid_by_formula(t, q0, r, v, a, t0):
    """Rest-to-rest trapezoid written from its definition: accelerate at a to v, cruise, decelerate;
    triangular (peak sqrt(D a) < v) when D < v^2 / a. Returns positions and the end time."""
    d = abs(r - q0)
    s = math.copysign(1.0, r - q0)
    if d >= v * v / a:
        ta, vp = v / a, v
        tc = (d - v * v / a) / v
    else:
        ta = math.sqrt(d / a)
        vp, tc = a * ta, 0.0
    T = 2 * ta + tc
    out = []
    for tk in t:
        tau = tk - t0
        if tau <= 0:
            x = 0.0
        elif tau < ta:
            x = a * tau ** 2 / 2
        elif tau < ta + tc:
            x = a * ta ** 2 / 2 + vp * (tau - ta)
        elif tau < T:
            x = d - a * (T - tau) ** 2 / 2
        else:
            x = d
        out.append(q0 + s * x)
    return np.array(out), t0 + T, vp


@pytest.mark.parametrize("q0, r, v, a", [(0.1, 0.9, 0.5, 2.0),     # cruise: D = 0.8 > v^2/a = 0.125
                                         (0.2, 0.15, 0.5, 2.0),    # triangular, downwards
                                         (-0.3, -0.3 + 0.125, 0.5, 2.0)])  # D = v^2/a exactly: no cruise
def test_the_trapezoid_is_the_formula_reaches_r_at_its_time_with_continuous_velocity(q0, r, v, a):
    t0, h = 0.2, 1e-4
    t = np.arange(0, 3.0, h)
    want, t_end, vp = trapezoid_by_formula(t, q0, r, v, a, t0)
    ref = Reference("trapezoid", t0, (v,), (a,))
    got = evaluate(ref, [q0], [r], t)[:, 0]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
    # the final value exactly from the computed end time on, not before
    r_final, t_end_c = final_values(reference_config(ref, [q0], [r]), 1)
    assert r_final[0] == r and t_end_c[0] == pytest.approx(t_end, rel=1e-15)
    after = evaluate(ref, [q0], [r], [t_end, t_end + 0.5])[:, 0]
    assert (after == r).all()
    assert evaluate(ref, [q0], [r], [t_end - 1e-3])[0, 0] != r
    # velocity: continuous (no jump larger than a h between samples), at most v_max, peak as computed
    vel = np.diff(got) / h
    assert np.abs(np.diff(vel)).max() <= a * h * 1.001
    assert np.abs(vel).max() <= v * (1 + 1e-9)
    assert np.abs(vel).max() == pytest.approx(vp, abs=a * h)
    assert vel[0] == 0 and vel[-1] == 0  # rest to rest


def test_the_quintic_is_the_formula_rest_to_rest_in_its_duration():
    q0, r, T, t0, h = 0.4, -0.6, 0.8, 0.1, 1e-4
    t = np.arange(0, 1.5, h)
    x = np.clip((t - t0) / T, 0, 1)
    want = q0 + (r - q0) * (10 * x ** 3 - 15 * x ** 4 + 6 * x ** 5)
    ref = Reference("quintic", t0, duration_s=(T,))
    got = evaluate(ref, [q0], [r], t)[:, 0]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-14)  # Horner's form: a few ulps
    assert final_values(reference_config(ref, [q0], [r]), 1)[1][0] == pytest.approx(t0 + T)
    assert (got[t >= t0 + T] == r).all()
    vel = np.diff(got) / h
    # zero velocity at both ends, peak 15/8 (r - q0)/T at mid-course (the quintic's derivative at x = 1/2)
    assert abs(vel[int(t0 / h)]) < 1e-6 and abs(vel[int((t0 + T) / h) + 1]) < 1e-6
    assert np.abs(vel).max() == pytest.approx(15 / 8 * abs(r - q0) / T, rel=1e-6)


def test_the_csv_reference_is_numpy_interp_held_at_both_ends():
    rng = np.random.default_rng(4)
    tab_t = np.cumsum(rng.uniform(0.01, 0.2, 40)) + 0.05  # not uniform, starts after 0
    tab_r = rng.uniform(-1, 1, (40, 2))
    table = np.column_stack([tab_t, tab_r])
    ref = Reference("csv", table=table.tobytes())
    t = np.concatenate([[0.0, tab_t[0], tab_t[-1]], tab_t[5:8], rng.uniform(0, tab_t[-1] + 1, 500)])
    got = evaluate(ref, [0.0, 0.0], [0.0, 0.0], t)
    for j in range(2):
        want = np.interp(t, tab_t, tab_r[:, j])
        np.testing.assert_allclose(got[:, j], want, rtol=0, atol=1e-15)
    r_final, t_end = final_values(reference_config(ref, [0.0, 0.0], [0.0, 0.0]), 2)
    assert r_final.tolist() == tab_r[-1].tolist() and t_end[0] == tab_t[-1]


# --- the three loops ---------------------------------------------------------------------------

def test_python_c_runtime_and_batch_kernel_agree_bit_for_bit_on_a_trapezoid(tmp_path):
    ex = experiment(kind="trapezoid", v_max=[2.0, 1.0, 1.5], a_max=10.0, t0_s=0.05)
    py, kern, c = run_python(ex), run_kernel(ex), run_c(ex, tmp_path / "trajectory.csv")
    assert py.stopped is None and py.t.size == ex.samples + 1
    for g in ("r", "q", "qd", "y", "u", "ua"):
        np.testing.assert_array_equal(getattr(py, g), getattr(kern, g), err_msg=g)
        np.testing.assert_array_equal(getattr(py, g), getattr(c, g), err_msg=g)
    # r per sample is the profile written in this test
    for j in range(3):
        want, _, _ = trapezoid_by_formula(py.t, ex.q0[j], ex.r[j], [2.0, 1.0, 1.5][j], 10.0, 0.05)
        np.testing.assert_allclose(py.r[:, j], want, rtol=0, atol=1e-15)
    m = run_metrics(py)
    assert run_batch([ex]).run_metrics(0) == m == run_metrics(kern)


def test_the_tracking_figures_are_r_minus_q_of_trajectory_csv_and_the_step_figures_use_the_final_value(
        tmp_path, capsys):
    data = config(kind="quintic", duration_s=[0.3, 0.4, 0.2])
    data["reference"]["r"] = [0.5, -0.2, 0.3]
    cfg = tmp_path / "quintic.toml"
    cfg.write_text(tomli_w.dumps(data))
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "o")]) in (0, 3)
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    printed = capsys.readouterr().out
    assert printed.count("tracking (quintic): RMS ") == 3
    assert f"RMS {m['joints'][1]['tracking_rms_rad']:.2e} rad, max {m['joints'][1]['tracking_max_rad']:.2e} rad" in printed
    traj = np.genfromtxt(tmp_path / "o" / "trajectory.csv", delimiter=",", names=True)
    for j, jm in enumerate(m["joints"], start=1):
        e = traj[f"r{j}"] - traj[f"q{j}"]
        assert jm["tracking_rms_rad"] == pytest.approx(math.sqrt(np.mean(e ** 2)), rel=1e-12)
        assert jm["tracking_max_rad"] == pytest.approx(np.abs(e).max(), rel=1e-12)
        # the steady-state error is against the final value (the mean of the last 5 % of the samples)
        tail = max(1, int(0.05 * traj.size))
        r_final = data["reference"]["r"][j - 1]
        assert jm["steady_state_error_rad"] == pytest.approx(np.mean(r_final - traj[f"q{j}"][-tail:]), rel=1e-9, abs=1e-15)
    # the reference columns are the profile: at rest at q0 at t = 0, r at the end
    assert traj["r1"][0] == 0.0 and traj["r1"][-1] == 0.5


def test_a_step_is_todays_step_and_records_a_constant_r():
    a = experiment()
    b = experiment(kind="step")
    ra, rb = run_kernel(a), run_kernel(b)
    assert (ra.r == np.array(a.r)).all()
    for g in ("r", "q", "u"):
        np.testing.assert_array_equal(getattr(ra, g), getattr(rb, g))
    # a delayed step: q0 before t0, r from t0 on
    d = run_kernel(experiment(kind="step", t0_s=0.1))
    assert (d.r[d.t < 0.1] == np.array(a.q0)).all() and (d.r[d.t >= 0.1] == np.array(a.r)).all()
    before, after = d.t < 0.1, d.t >= 0.1
    moved = np.abs(d.q - np.array(a.q0)).max(axis=0)
    assert (np.abs(d.q[before] - np.array(a.q0)).max(axis=0) < 1e-2 * moved).all()  # held near q0 until t0
    assert after.any()


def test_a_csv_reference_runs_relative_to_its_config_and_the_c_runtime_carries_its_table(tmp_path):
    t = np.linspace(0, 0.4, 21)
    rows = np.column_stack([t, 0.5 * t, -0.2 * t, np.sin(5 * t) * 0.1])
    (tmp_path / "refs").mkdir()
    np.savetxt(tmp_path / "refs" / "r.csv", rows, delimiter=",", header="t,r1,r2,r3", comments="")
    data = config()
    data["reference"] = {"kind": "csv", "file": "refs/r.csv", "q0": 0.0}
    (tmp_path / "c.toml").write_text(tomli_w.dumps(data))
    ex = load_experiment(tmp_path / "c.toml")
    assert ex.r == tuple(rows[-1, 1:])  # the final values: the last row
    py, c = run_python(ex), run_c(ex)
    np.testing.assert_array_equal(py.r, c.r)
    np.testing.assert_array_equal(py.q, c.q)
    for j in range(3):
        np.testing.assert_allclose(py.r[:, j], np.interp(py.t, t, rows[:, 1 + j]), rtol=0, atol=1e-15)


# --- bad input ---------------------------------------------------------------------------------

def _csv(tmp_path, rows, header="t,r1,r2,r3"):
    p = tmp_path / "ref.csv"
    p.write_text(header + "\n" + "\n".join(",".join(repr(float(x)) for x in row) for row in rows) + "\n")
    return p


@pytest.mark.parametrize("reference, match", [
    ({"kind": "ramp"}, r"^reference\.kind: input should be 'step', 'trapezoid', 'quintic' or 'csv', got 'ramp'"),
    ({"kind": "trapezoid", "v_max": 0.0, "a_max": 1.0}, r"^reference\.v_max: 0\.0 is out of range; allowed: 0 < value "
                                                        r"<= 1000 rad/s"),
    ({"kind": "trapezoid", "v_max": 1.0, "a_max": -1.0}, r"^reference\.a_max: -1\.0 is out of range"),
    ({"kind": "quintic", "duration_s": 0.0}, r"^reference\.duration_s: 0\.0 is out of range"),
    ({"kind": "trapezoid", "v_max": [1.0, -2.0, 1.0], "a_max": 1.0}, r"^reference\.v_max\[1\]: -2\.0 is out of range"),
    ({"kind": "trapezoid", "v_max": 1.0}, r"^reference\.a_max: missing \(kind = 'trapezoid' takes reference\.v_max, "
                                          r"reference\.a_max\)"),
    ({"kind": "quintic", "v_max": 1.0}, r"^reference\.duration_s: missing \(kind = 'quintic' takes reference\.duration_s\)"),
    ({"kind": "csv"}, r"^reference\.file: missing"),
    # 0.5 rad at 0.2 rad/s takes longer than the 0.6 s run
    ({"kind": "trapezoid", "v_max": 0.2, "a_max": 10.0}, r"^reference\.v_max\[0\], reference\.a_max\[0\]: joint 1 "
                                                         r"reaches r = 0\.5 rad at t = 2\.52 s, after experiment\.duration"
                                                         r" = 0\.6 s; allowed"),
    ({"kind": "trapezoid", "v_max": 5.0, "a_max": [10.0, 10.0, 0.5]}, r"^reference\.v_max\[2\], reference\.a_max\[2\]"),
    ({"kind": "quintic", "duration_s": [0.2, 0.7, 0.2]}, r"^reference\.duration_s\[1\]: joint 2 reaches r = -0\.2 rad "
                                                         r"at t = 0\.7 s"),
    ({"kind": "step", "t0_s": 1.0}, r"^reference\.t0_s: joint 1 reaches r = 0\.5 rad at t = 1 s"),
])
def test_bad_references_are_refused_naming_the_key(reference, match):
    data = config(**reference)
    with pytest.raises(ConfigError, match=match):
        parse_experiment(data, "bad", ROOT / "configs")


@pytest.mark.parametrize("rows, header, limits, match", [
    ([[0, 0, 0, 0], [0.1, 0.2, 1.2, 0]], "t,r1,r2,r3", [[-3, 3], [-1, 1], [-3, 3]],
     r"row 2, column r2: 1\.2 rad is outside joint 2's limits \[-1, 1\] rad \(io\.joint_limits_rad\[1\]\)"),
    ([[0, 0, 0, 0], [0.2, 0, 0, 0], [0.2, 0.1, 0, 0]], "t,r1,r2,r3", None,
     r"column t is not strictly increasing at row 3 \(t = 0\.2 after 0\.2\)"),
    ([[0, 0, 0, 0], [0.1, float("nan"), 0, 0]], "t,r1,r2,r3", None, r"row 2, column r1: nan \(NaN or infinity\)"),
    ([[0, 0, 0]], "t,r1,r2", None, r"header \['t', 'r1', 'r2'\]; expected t, r1, r2, r3"),
    ([[0, 0, 0, 0], [0.9, 0, 0, 0]], "t,r1,r2,r3", None, r"^reference\.file: joint 1 reaches r = 0 rad at t = 0\.9 s"),
])
def test_bad_csv_references_are_refused_naming_the_file_row_and_column(tmp_path, rows, header, limits, match):
    data = config()
    data["reference"] = {"kind": "csv", "file": str(_csv(tmp_path, rows, header))}
    if limits:
        data["io"]["joint_limits_rad"] = limits
    with pytest.raises(ConfigError, match=match) as exc:
        parse_experiment(data, "bad", ROOT / "configs")
    assert str(exc.value).startswith("reference.file") and "\n" not in str(exc.value)


def test_a_csv_reference_is_bounded_and_takes_no_r(tmp_path):
    n = gref.MAX_ROWS + 1
    rows = np.column_stack([np.arange(n) * 1e-5, np.zeros((n, 3))])
    data = config()
    data["reference"] = {"kind": "csv", "file": str(_csv(tmp_path, rows))}
    with pytest.raises(ConfigError, match=rf"has more than {gref.MAX_ROWS} rows; allowed: at most {gref.MAX_ROWS}"):
        parse_experiment(data, "bad", ROOT / "configs")
    data["reference"] = {"kind": "csv", "file": str(_csv(tmp_path, rows[:3])), "r": 0.5}
    with pytest.raises(ConfigError, match=r"^reference\.r: not used by kind = 'csv'"):
        parse_experiment(data, "bad", ROOT / "configs")
    data["reference"] = {"kind": "csv", "file": "no/such.csv"}
    with pytest.raises(ConfigError, match=r"^reference\.file: .*does not exist"):
        parse_experiment(data, "bad", ROOT / "configs")


# --- spec clauses, sweeps and tune spec ---------------------------------------------------------

def test_tracking_clauses_are_spec_keys_and_flags_and_judge_the_figures():
    assert CLAUSES["tracking_rms_rad"].flag == "--spec-tracking-rms"
    assert CLAUSES["tracking_max_rad"].flag == "--spec-tracking-max"
    data = config(kind="trapezoid", v_max=2.0, a_max=10.0)
    data["spec"] = {"tracking_rms_rad": 0.05, "tracking_max_rad": 1e-3}
    ex = parse_experiment(data, "spec", ROOT / "configs")
    m = run_metrics(run_kernel(ex))
    for jm in m["joints"]:
        s = jm["specification"]
        assert s["tracking_rms_rad"]["holds"] == (jm["tracking_rms_rad"] <= 0.05)
        assert s["tracking_max_rad"]["value"] == jm["tracking_max_rad"] and not s["tracking_max_rad"]["holds"]
    only = dict(overshoot_pct=None, settling_time_s=None, steady_state_error_rad=None)
    assert check(Specification(**only, tracking_max_rad=1.0), {"tracking_max_rad": 0.5})["meets_specification"]
    assert not check(Specification(**only, tracking_rms_rad=0.1), {"tracking_rms_rad": 0.2})["meets_specification"]
    with pytest.raises(ConfigError, match=r"^spec\.tracking_rms_rad: -1\.0 is out of range"):
        parse_experiment({**data, "spec": {"tracking_rms_rad": -1.0}}, "spec", ROOT / "configs")


def test_a_sweep_varies_the_kind_and_one_joints_v_max(tmp_path):
    from fopid.runtime.sweep.runner import run_chunk

    base = config(kind="trapezoid", v_max=2.0, a_max=10.0)
    (tmp_path / "base.toml").write_text(tomli_w.dumps(base))
    (tmp_path / "s.toml").write_text('[sweep]\nbase = "base.toml"\nmethod = "grid"\n'
                                     '[[sweep.vary]]\npath = "reference.v_max[1]"\nvalues = [1.0, 2.0]\n')
    rows = run_chunk(str(tmp_path / "s.toml"), [0, 1])
    ex1 = parse_experiment(config(kind="trapezoid", v_max=[2.0, 1.0, 2.0], a_max=10.0), "x", ROOT / "configs")
    want = run_metrics(run_kernel(ex1))["joints"][1]
    assert rows[0]["joint2.tracking_rms_rad"] == want["tracking_rms_rad"]
    assert 0 < rows[0]["joint2.tracking_rms_rad"] < rows[1]["joint2.tracking_rms_rad"]  # faster: lags more
    # the kind over one base config (the step ignores v_max and a_max): the step's row is today's step
    (tmp_path / "k.toml").write_text('[sweep]\nbase = "base.toml"\nmethod = "grid"\n'
                                     '[[sweep.vary]]\npath = "reference.kind"\nvalues = ["step", "trapezoid"]\n')
    rows = run_chunk(str(tmp_path / "k.toml"), [0, 1])
    step = run_metrics(run_kernel(experiment()))["joints"]
    assert [rows[0][f"joint{j}.overshoot_pct"] for j in (1, 2, 3)] == [m["overshoot_pct"] for m in step]
    assert rows[1]["joint1.tracking_max_rad"] < rows[0]["joint1.tracking_max_rad"] == 0.5  # a step's error starts at 0.5


def test_tune_spec_designs_each_step_on_the_configs_trajectory():
    from fopid.runtime.design.search import DesignError, make_problem, run_candidate

    data = config(duration=0.8, kind="trapezoid", v_max=2.0, a_max=10.0)
    problem = make_problem(data, ROOT / "configs", steps=[0.2, -0.4], spec=Specification(tracking_rms_rad=0.05))
    assert problem.steps == ((0.2, 0.2, 0.2), (-0.4, -0.4, -0.4), (0.5, -0.30000000000000004, 0.4))
    res = run_candidate(problem, data["controller"], detail=True)
    assert len(res["runs"]) == 3 and "tracking_rms_rad" in res["worst"]
    for run, step in zip(res["runs"], problem.steps):
        ex = problem.experiment(data["controller"], step, 0)
        assert ex.reference.kind == "trapezoid"
        want = run_metrics(run_kernel(parse_experiment(problem.config(data["controller"], step, {}), "c",
                                                       ROOT / "configs")))["joints"]
        assert [j["tracking_rms_rad"] for j in run["joints"]] == [j["tracking_rms_rad"] for j in want]
    # a design step the profile cannot reach within the run is refused, naming the key
    with pytest.raises(DesignError, match=r"--steps: the step .* reference\.v_max\[0\], reference\.a_max\[0\]"):
        make_problem(config(duration=0.8, kind="trapezoid", v_max=0.5, a_max=10.0, r=0.3, q0=0.0), ROOT / "configs",
                     steps=[2.0])


def test_a_written_config_keeps_its_csv_reference_from_another_folder(tmp_path):
    from fopid.runtime.sim.config_writer import write_config

    (tmp_path / "a" / "refs").mkdir(parents=True)
    t = np.linspace(0, 0.5, 6)
    np.savetxt(tmp_path / "a" / "refs" / "r.csv", np.column_stack([t, 0.2 * t, 0 * t, -0.2 * t]), delimiter=",",
               header="t,r1,r2,r3", comments="")
    data = config()
    data["reference"] = {"kind": "csv", "file": "refs/r.csv"}
    data["experiment"]["model"] = "rojas3dof"
    out = write_config(tmp_path / "b" / "deep" / "tuned.toml", data, source_dir=tmp_path / "a")
    assert tomllib.loads(out.read_text())["reference"]["file"] == "../../a/refs/r.csv"
    assert load_experiment(out).r == (0.1, 0.0, -0.1)


@pytest.mark.slow
def test_tune_spec_on_a_trapezoid_config_writes_a_tuned_config_that_simulate_runs(tmp_path):
    data = config(duration=0.8, kind="trapezoid", v_max=2.0, a_max=10.0)
    (tmp_path / "c.toml").write_text(tomli_w.dumps(data))
    out = tmp_path / "t"
    code = main(["tune", "spec", str(tmp_path / "c.toml"), "--out", str(out), "--family", "PD", "--budget", "8",
                 "--workers", "1", "--quiet", "--steps", "0.3", "--spec-tracking-rms", "0.05"])
    assert code in (0, 3)
    tuned = tomllib.loads((out / "tuned.toml").read_text())
    assert tuned["reference"]["kind"] == "trapezoid" and tuned["spec"]["tracking_rms_rad"] == 0.05
    assert main(["simulate", str(out / "tuned.toml"), "--out", str(tmp_path / "s")]) in (0, 3)
    m = json.loads((tmp_path / "s" / "metrics.json").read_text())
    assert all("tracking_rms_rad" in j["specification"] for j in m["joints"])


def test_a_csv_reference_at_the_row_limit_fits_the_file_limit_whatever_its_digits():
    """The byte limit never refuses a table the row limit accepts: 12 joints, every cell the longest repr
    of a double, CR LF ends, MAX_ROWS rows."""
    from fopid.runtime.sim.readfile import LIMITS, MAX_LINE_CHARS

    widest = repr(-2.2250738585072014e-308)
    row = len(",".join([widest] * 13)) + 2
    header = len(",".join(["t"] + [f"r{j}" for j in range(1, 13)])) + 2
    assert len(widest) == 24 and header + gref.MAX_ROWS * row <= LIMITS["reference"] and row <= MAX_LINE_CHARS


def test_the_generated_reference_refuses_a_configuration_that_does_not_hold_together():
    cfg = reference_config(Reference("trapezoid", 0.0, (1.0,), (2.0,)), [0.0], [0.5])
    out = np.empty(1)
    gref.evaluate(cfg, 0.1, out)
    assert out[0] == pytest.approx(0.5 * 2.0 * 0.1 ** 2, rel=1e-15)
    for bad in (np.r_[cfg, 0.0],                                   # a length the row count does not give
                np.where(np.arange(cfg.size) == 0, 7.0, cfg),      # an unknown kind code
                np.where(np.arange(cfg.size) == 4, 0.0, cfg),      # v_max = 0
                np.where(np.arange(cfg.size) == 7, 0.5, cfg)):     # a row count that is not an integer
        with pytest.raises(ValueError):
            gref.evaluate(bad, 0.1, out)
