"""Bad logs are clear errors naming the column, the row and what is allowed; good ones read exactly."""
from __future__ import annotations

import numpy as np
import pytest

from fopid.runtime.identify.data import DataError, check_joints, read_csv, write_csv


def _log(tmp_path, text: str, name="log.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _good(n=200, joints=1, h=1e-3):
    t = np.arange(n) * h
    u = np.sin(t)[:, None] * np.arange(1, joints + 1)
    y = np.cos(t)[:, None] * np.arange(1, joints + 1)
    return t, u, y


def test_a_good_log_reads_back_exactly(tmp_path):
    t, u, y = _good(joints=2)
    d = read_csv(write_csv(tmp_path / "a.csv", t, u, y))
    assert d.n_joints == 2 and d.samples == t.size and d.layout == "columns"
    np.testing.assert_array_equal(d.u, u)
    np.testing.assert_array_equal(d.y, y)
    assert d.period == pytest.approx(1e-3, rel=1e-12)


def test_fopids_trajectory_csv_uses_the_applied_input(tmp_path):
    from fopid.runtime.sim.config import load_experiment
    from fopid.runtime.sim.kernel import run_kernel
    from fopid.runtime.sim.shipped import shipped_config
    from fopid.runtime.sim.trajectory import write_trajectory

    ex = load_experiment(shipped_config("planar2_fopid"))
    run = run_kernel(ex)
    d = read_csv(write_trajectory(run, tmp_path / "trajectory.csv"))
    assert d.layout == "trajectory" and d.n_joints == 2
    np.testing.assert_array_equal(d.u, run.ua)   # ua (after DAC, delay, limit), not the controller's u
    np.testing.assert_array_equal(d.y, run.y)
    assert "u1" in d.ignored and "q1" in d.ignored


@pytest.mark.parametrize("edit, message", [
    (lambda rows: rows.__setitem__(50, "0.05,nan,0.3"), "row 50, column u1: nan"),
    (lambda rows: rows.__setitem__(50, "0.05,inf,0.3"), "row 50, column u1: inf"),
    (lambda rows: rows.__setitem__(70, "0.07,1.0,abc"), "row 70, column y1: 'abc' is not a number"),
    (lambda rows: rows.__setitem__(70, "0.07,1.0"), "row 70 has 2 cells; the header has 3"),
    (lambda rows: rows.__setitem__(90, "0.0894,1.0,1.0"), "column t is not uniform: the step at row 90"),
    (lambda rows: rows.pop(120), "column t is not uniform"),
    (lambda rows: rows.__setitem__(30, "0.0275,1.0,1.0"), "column t is not strictly increasing at row 30"),
])
def test_bad_cells_name_row_and_column(tmp_path, edit, message):
    rows = ["t,u1,y1"] + [f"{k * 1e-3!r},1.0,{k * 1e-4!r}" for k in range(200)]
    edit(rows)
    with pytest.raises(DataError, match=message.replace("(", r"\(")):
        read_csv(_log(tmp_path, "\n".join(rows) + "\n"))


@pytest.mark.parametrize("header, message", [
    ("u1,y1", "no column 't'"),
    ("t,y1", "no input column u1"),
    ("t,u1", "column y1 is missing"),
    ("t,u1,u2,y1", "column y2 is missing"),
    ("t,u1,u3,y1,y2,y3", "column u2 is missing"),
    ("t,u1,y1,y1", "column 'y1' appears twice"),
])
def test_missing_columns_are_named(tmp_path, header, message):
    cols = header.split(",")
    rows = [header] + [",".join(f"{k * 1e-3!r}" if c == "t" else "0.5" for c in cols) for k in range(150)]
    with pytest.raises(DataError, match=message):
        read_csv(_log(tmp_path, "\n".join(rows) + "\n"))


def test_too_short_too_slow_empty_and_missing_files(tmp_path):
    rows = ["t,u1,y1"] + [f"{k * 1e-3!r},1.0,0.0" for k in range(20)]
    with pytest.raises(DataError, match="has 20 rows; allowed: at least 100 samples"):
        read_csv(_log(tmp_path, "\n".join(rows) + "\n"))
    rows = ["t,u1,y1"] + [f"{k * 2.0!r},1.0,0.0" for k in range(150)]
    with pytest.raises(DataError, match="the period 2 s is out of range; allowed: 1e-06 .. 1 s"):
        read_csv(_log(tmp_path, "\n".join(rows) + "\n"))
    with pytest.raises(DataError, match="is empty"):
        read_csv(_log(tmp_path, ""))
    with pytest.raises(DataError, match="does not exist"):
        read_csv(tmp_path / "nope.csv")
    with pytest.raises(DataError, match="is a directory"):
        read_csv(tmp_path)


def test_wrong_joint_count_names_the_model(tmp_path):
    t, u, y = _good(joints=2)
    d = read_csv(write_csv(tmp_path / "a.csv", t, u, y))
    with pytest.raises(DataError, match=r"has 2 joint\(s\) \(u1..u2, y1..y2\); model rojas3dof has 3 \(base, arm, forearm\)"):
        check_joints(d, 3, "rojas3dof", ("base", "arm", "forearm"))


def test_cli_reports_bad_data_in_one_line(tmp_path, capsys):
    from fopid.runtime.cli import main

    rows = ["t,u1,y1"] + [f"{k * 1e-3!r},1.0,{'nan' if k == 77 else '0.0'}" for k in range(200)]
    p = _log(tmp_path, "\n".join(rows) + "\n")
    assert main(["identify", "servo", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("fopid: error: data:") and "row 78, column y1" in err and err.count("\n") == 1
    t, u, y = _good(joints=2)
    write_csv(tmp_path / "two.csv", t, u, y)
    assert main(["identify", "model", "rojas3dof", str(tmp_path / "two.csv"), "--params", "m3", "--out",
                 str(tmp_path / "o2")]) == 2
    assert "model rojas3dof has 3" in capsys.readouterr().err
    assert main(["identify", "servo", str(tmp_path / "two.csv"), "--out", str(tmp_path / "o3")]) == 2
    assert "--joint" in capsys.readouterr().err


@pytest.mark.slow
def test_identification_runs_without_sympy_or_the_derive_stage():
    """The runtime never imports fopid.derive (no SymPy at run time): identify and excite included."""
    import subprocess
    import sys

    code = ("import sys, fopid.runtime.identify.model, fopid.runtime.identify.servo, fopid.runtime.identify.excite, "
            "fopid.runtime.identify.report, fopid.runtime.cli.identify; "
            "bad = [m for m in sys.modules if m == 'sympy' or m.startswith('fopid.derive')]; "
            "sys.exit(1 if bad else 0)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
