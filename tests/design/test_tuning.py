"""Lino & Maione's PI^nu tuning: symbolic derivation, generated formulas, exact analysis,
the discrete controller, and bad input."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
import sympy as sp

from fopid.derive.generators import servo as servo_kernels
from fopid.derive.symbolic import tuning as tu
from fopid.generated import controller as gc
from fopid.generated import manipulator as plant
from fopid.generated import tuning as tg
from fopid.runtime.sim.controllers import config_vector
from fopid.runtime.sim.linearize import joint_servos
from fopid.runtime.sim.metrics import run_metrics
from fopid.runtime.reproduce.lino_servo import controller_for, run_servo
from fopid.runtime.design.loop_shaping import DesignError, analyse_piv, design_piv

RNG = np.random.default_rng(5)


def zero(e):
    return sp.simplify(e) == 0


@pytest.mark.slow
def test_eq13_follows_from_eqs_9_and_10():
    g = 1 / tu.open_loop_jw()
    assert zero(sp.expand_complex(g * sp.conjugate(g)) - tu.inverse_loop_gain_squared())


def test_eq21_solves_phi1_equals_phi3_at_u_C():
    uc = tu.u_B / tu.UC_RATIO
    assert zero(tu.derived_a().subs(tu.u_C, uc) - tu.printed_a().subs(tu.u_C, uc))


@pytest.mark.slow
def test_eq22_solves_A_B_equals_eps():
    assert zero(tu.derived_K_I() - tu.printed_K_I())


def test_eq20_is_the_margin_at_u_C_when_a_is_eq21():
    """pi + angle G(j u_C/T_E) = phi_1 + (1 - nu) pi/2 - phi_3 (eq. 15) reduces to eq. 20 with T_C = a~ T_C0."""
    uc = tu.u_B / tu.UC_RATIO
    expr = tu.margin_at(uc).subs(tu.T_C, tu.a * tu.T_C0()).subs(tu.a, tu.printed_a().subs(tu.u_C, uc))
    for nu_v in (sp.Rational(1, 5), sp.Rational(1, 2)):
        val = expr.subs({tu.nu: nu_v, tu.u_B: sp.Rational(7, 100), tu.T_E: sp.Rational(798, 10000)})
        assert abs(sp.N(val - tu.formula_phase_margin().subs(tu.nu, nu_v), 30)) < 1e-25


def test_servo_state_space_realises_eq10():
    x, f, u = servo_kernels.state_space()
    A, B = f.jacobian(x), f.jacobian(sp.Matrix([u]))
    s = sp.Symbol("s")
    tf = (sp.Matrix([[1, 0]]) * (s * sp.eye(2) - A).inv() * B)[0]
    assert zero(tf - tu.K_E / (s * (1 + tu.T_E * s)))


@pytest.mark.parametrize("trial", range(25))
def test_generated_formulas_against_a_direct_evaluation_of_eqs_18_to_22(trial):
    nu = RNG.uniform(0.1, 0.6)
    uB, eps, KE, TE = RNG.uniform(0.02, 0.1), RNG.uniform(0.001, 0.05), RNG.uniform(0.3, 3), RNG.uniform(0.02, 0.2)
    th = nu * math.pi / 2
    uC = uB / 1.7
    a = 1 / (1.7 ** (1 - nu) * (math.sin(th) - uC * math.cos(th)))                      # eq. 21
    Tc = a * uB ** (1 - nu) * TE**nu                                                   # eq. 19
    x = (uB / TE) ** nu * Tc
    Bv = (1 + uB**2) / (1 + x**2 + 2 * x * math.cos(th))                               # eq. 18
    Ki = (uB / TE) ** (1 + nu) * math.sqrt(Bv / eps) / KE                              # eq. 22
    assert tg.a_tilde(nu, uB) == pytest.approx(a, rel=1e-13)
    assert tg.T_C(nu, uB, TE, a) == pytest.approx(Tc, rel=1e-13)
    assert tg.B(uB, nu, TE, Tc) == pytest.approx(Bv, rel=1e-13)
    assert tg.K_I(nu, uB, TE, KE, eps, a) == pytest.approx(Ki, rel=1e-13)
    assert tg.A(uB, nu, TE, KE, Ki) * Bv == pytest.approx(eps, rel=1e-12)             # eq. 16
    d = design_piv(nu, uB, eps, KE, TE)
    # eq. 22 makes |G(j u_B/T_E)| = 1/sqrt(eps); eq. 21 makes pi + angle G(j u_C/T_E) = eq. 20
    assert abs(d.open_loop(uB / TE)) == pytest.approx(1 / math.sqrt(eps), rel=1e-12)
    assert math.pi + d.phase(uC / TE)[0] == pytest.approx(tg.formula_pm(nu), rel=1e-12)


def test_phase_formula_is_the_continuous_angle_of_the_exact_response():
    d = design_piv(0.4)
    w = np.logspace(-3, 3, 500)
    diff = d.phase(w) - np.angle(d.open_loop(w))
    assert np.allclose(np.mod(diff + np.pi, 2 * np.pi) - np.pi, 0, atol=1e-12)


@pytest.mark.parametrize("nu", [0.2, 0.3, 0.4, 0.5, 0.6])
def test_margins_by_root_finding_against_a_dense_evaluation(nu):
    d = design_piv(nu)
    a = analyse_piv(d)
    w = np.logspace(-1, 2, 400001)  # dense: relative step 1.7e-5
    mag = np.abs(d.open_loop(w))
    i = int(np.argmin(np.abs(np.log(mag))))
    assert a.crossover_rad_s == pytest.approx(w[i], rel=2e-5)
    assert a.pm_exact_deg == pytest.approx(180 + np.degrees(d.phase(w[i])[0]), abs=1e-3)
    F = np.abs(d.open_loop(w) / (1 + d.open_loop(w)))
    j = int(np.argmin(np.abs(F - 1 / math.sqrt(2))))
    assert a.bandwidth_rad_s == pytest.approx(w[j], rel=2e-5)
    assert abs(abs(d.open_loop(a.crossover_rad_s)) - 1) < 1e-12


@pytest.mark.parametrize("nu", [0.2, 0.5])
def test_python_control_agrees_on_the_rational_approximation(nu):
    a = analyse_piv(design_piv(nu))
    assert a.pm_control_deg == pytest.approx(a.pm_approx_deg, abs=1e-6)
    assert a.crossover_control_rad_s == pytest.approx(a.crossover_approx_rad_s, rel=1e-6)
    assert abs(a.pm_approx_deg - a.pm_exact_deg) < 0.5  # N = 5 centred at 1 rad/s


def test_measured_margin_is_below_the_formula_for_the_papers_designs():
    for nu in (0.2, 0.3, 0.4, 0.5, 0.6):
        d = design_piv(nu)
        a = analyse_piv(d)
        assert a.pm_exact_deg < d.formula_pm_deg - 5
        assert a.crossover_rad_s * d.T_E > d.u_B  # the crossover lies above u_B, not at u_B/1.7


def test_discrete_controller_frequency_response_near_crossover():
    """Drive the generated discrete PI^nu (Maione N = 5, Tustin 1 ms) with e = sin(w t) at the
    crossover; its steady-state gain and phase match K_P + K_I (j w)^-nu of the design."""
    d = design_piv(0.5)
    wc = analyse_piv(d).crossover_rad_s
    T = 1e-3
    c = controller_for(d, T, saturation_v=math.inf)
    cfg, state = config_vector(c, T), np.zeros(gc.STATE_SIZE)
    for w in (0.5 * wc, wc, 2 * wc):
        state[:] = 0
        periods = 2 * math.pi / w
        n_settle = int(60 / T)
        n_fit = int(round(10 * periods / T))
        t = np.arange(n_settle + n_fit) * T
        u = np.array([gc.step(cfg, state, tk, math.sin(w * tk), 0.0) for tk in t])
        tt, uu = t[n_settle:], u[n_settle:]
        # least squares on sin, cos: u = A sin + B cos
        M = np.column_stack([np.sin(w * tt), np.cos(w * tt)])
        (A, B), *_ = np.linalg.lstsq(M, uu, rcond=None)
        got = complex(A, B)  # gain * exp(j phase) relative to sin
        want = d.K_P + d.K_I * (1j * w) ** -d.nu
        assert abs(abs(got) / abs(want) - 1) < 0.01
        assert abs(math.degrees(np.angle(got / want))) < 1.0


@pytest.mark.parametrize("kwargs, field", [
    ({"nu": 0.0}, "nu"), ({"nu": 1.0}, "nu"), ({"nu": 1.5}, "nu"), ({"nu": 0.5, "eps": 0.0}, "eps"),
    ({"nu": 0.5, "eps": -1.0}, "eps"), ({"nu": 0.5, "u_B": 0.0}, "ub"), ({"nu": 0.5, "u_B": -0.07}, "ub"),
    ({"nu": 0.9}, "a"), ({"nu": 0.01, "u_B": 0.07}, "a"), ({"nu": 0.5, "K_E": 0.0}, "ke"),
])
def test_bad_designs_name_the_cause(kwargs, field):
    with pytest.raises(DesignError, match=rf"^{field}:"):
        design_piv(**kwargs)


def test_unstable_loop_is_reported():
    with pytest.raises(DesignError, match="unstable"):
        analyse_piv(design_piv(0.5), gain=1e4)


def test_phase_margin_falls_as_the_loop_gain_rises():
    d = design_piv(0.4)
    pms = [analyse_piv(d, gain=k).pm_exact_deg for k in (0.5, 1.0, 2.0)]
    assert pms[0] > pms[1] > pms[2]


@pytest.mark.slow
def test_cli_tune_piv_json():
    r = subprocess.run([sys.executable, "-m", "fopid.runtime.cli", "tune", "piv", "--nu", "0.5", "--json"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    for key in ("a", "T_C", "K_I", "K_P", "formula_pm_deg", "crossover_rad_s", "pm_exact_deg", "pm_approx_deg",
                "bandwidth_rad_s"):
        assert key in out
    assert out["formula_pm_deg"] == pytest.approx(45.0)
    assert out["K_P"] == pytest.approx(out["K_I"] * out["T_C"])
    r = subprocess.run([sys.executable, "-m", "fopid.runtime.cli", "tune", "piv", "--nu", "0.9"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "error: a:" in r.stderr


def test_servo_loop_step_response_settles_on_the_reference():
    run = run_servo(design_piv(0.3), r=1.0, duration=8.0)
    m = run_metrics(run)["joints"][0]
    assert run.stopped is None
    assert abs(m["steady_state_error_rad"]) < 5e-3  # a few encoder counts (2 pi/4096 = 1.5e-3 rad)
    assert 0 < m["overshoot_pct"] < 60


@pytest.mark.slow
def test_joint_linearization_against_the_symbolic_model(sym_model):
    """K_E = 1/P_jj, T_E = M_jj/P_jj and k_g = dd_j/dq_j at rest, from the SymPy model with Table I."""
    from fopid.derive.symbolic import manipulator as sym

    m = sym_model  # derived once per session (tests/conftest.py)
    q = [sp.Rational(1, 5), sp.Rational(1, 2), sp.Rational(2, 5)]
    vals = {**sym.table1_values(), **dict(zip(sym.q, q)), **{v: 0 for v in sym.qd}}
    for s in joint_servos([float(v) for v in q]):
        j = s.joint
        Pjj = float(m.coriolis_matrix[j, j].subs(vals))
        Mjj = float(m.mass_matrix[j, j].subs(vals))
        kg = float(m.gravity_vector[j].diff(sym.q[j]).subs(vals))
        assert s.K_E == pytest.approx(1 / Pjj, rel=1e-12)
        assert s.T_E == pytest.approx(Mjj / Pjj, rel=1e-12)
        assert s.gravity_stiffness == pytest.approx(kg, rel=1e-9, abs=1e-14)
