"""The open loop and the joint linearization on any model (issue 16, item 11), not only rojas3dof's
three joints. References: scipy's adaptive integrator on the model's forward dynamics, and paper
002's servo constants (K_E = 0.9779 rad/(V s), T_E = 0.0798 s) for the lino_servo model."""
from __future__ import annotations

import csv

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fopid.runtime.cli import main
from fopid.runtime.sim.linearize import joint_servos
from fopid.runtime.sim.models import load_model


def test_open_loop_of_a_two_joint_model(tmp_path, capsys):
    assert main(["simulate", "--open-loop", "--model", "planar2", "--voltage", "1", "-1", "--duration", "0.05",
                 "--out", str(tmp_path / "o")]) == 0
    with open(tmp_path / "o" / "trajectory.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["t", "q1", "q2", "qd1", "qd2", "u1", "u2"] and len(rows) == 52
    q_end = np.array([float(v) for v in rows[-1][1:3]])
    m = load_model("planar2")
    sol = solve_ivp(lambda t, x: np.r_[x[2:], m.forward_dynamics(x[:2], x[2:], np.array([1.0, -1.0]))],
                    (0.0, 0.05), np.zeros(4), rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(q_end, sol.y[:2, -1], rtol=1e-6, atol=1e-9)
    assert np.abs(q_end).min() > 1e-3  # both joints moved
    assert (tmp_path / "o" / "positions.png").is_file()


@pytest.mark.parametrize("argv, message", [
    (["--model", "planar2", "--q0", "0", "0", "0"], "--q0: 3 values; allowed: one per joint (2) or a single number"),
    (["--voltage", "1", "1"], "--voltage: 2 values; allowed: one per joint (3)"),
    (["--model", "no_such_model"], "--model: 'no_such_model' is not a shipped model"),
])
def test_open_loop_values_must_match_the_models_joints(tmp_path, capsys, argv, message):
    assert main(["simulate", "--open-loop", *argv, "--duration", "0.01", "--out", str(tmp_path / "o")]) == 2
    assert message in capsys.readouterr().err


def test_joint_servos_of_any_model():
    (servo,) = joint_servos(model="lino_servo")
    assert servo.K_E == pytest.approx(0.9779, rel=1e-4) and servo.T_E == pytest.approx(0.0798, rel=1e-4)
    two = joint_servos(model="planar2")
    assert len(two) == 2 and all(s.gravity_stiffness == 0.0 for s in two)  # a horizontal planar arm
    with pytest.raises(ValueError, match=r"q_star: expected 2 values"):
        joint_servos((0.0, 0.0, 0.0), model="planar2")
