"""Physical properties of the manipulator model and of the generated plant step."""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from sympy.physics.mechanics import LagrangesMethod, dynamicsymbols

from fopid.derive.symbolic import manipulator as sym
from fopid.generated import manipulator as gen

RNG = np.random.default_rng(20261213)


def random_states(n):
    q = RNG.uniform(-np.pi, np.pi, (n, 3))
    qd = RNG.uniform(-5, 5, (n, 3))
    return q, qd


def test_mass_matrix_symmetric_positive_definite_over_joint_ranges():
    q, _ = random_states(3000)
    q = np.vstack([q, [[0, 0, 0], [0, np.pi / 2, -np.pi / 2], [1, np.pi, np.pi]]])
    for qi in q:
        M = gen.mass_matrix(qi)
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0


def test_mass_matrix_positive_definite_symbolically(sym_model):
    """Leading principal minors of M are positive for every q: sums of squares plus J terms."""
    M = sym_model.mass_matrix_link
    # M11 - J1 = m2 (L2 sin q2)^2 + m3 (La sin q2 + L3 sin q3)^2 >= 0
    q2, q3 = sym.q[1], sym.q[2]
    rho = sym.P["m2"] * (sym.P["L2"] * sp.sin(q2)) ** 2 + sym.P["m3"] * (sym.P["L_a"] * sp.sin(q2) + sym.P["L3"] * sp.sin(q3)) ** 2
    assert sp.expand(M[0, 0] - sym.P["J1"] - rho) == 0
    # det of the 2x2 block minus a manifestly positive expression is zero
    det = sp.expand(sp.trigsimp(M[1:, 1:].det()))
    m3, La, L3 = sym.P["m3"], sym.P["L_a"], sym.P["L3"]
    positive = (sp.expand((sym.P["J2"] + sym.P["m2"] * sym.P["L2"] ** 2) * (sym.P["J3"] + m3 * L3**2)
                + sym.P["J3"] * m3 * La**2 + m3**2 * La**2 * L3**2 * sp.sin(q2 - q3) ** 2))
    assert sp.simplify(det - positive) == 0


@pytest.mark.slow
def test_lagrange_equations_match_an_independent_lagrangesmethod(sym_model):
    """sympy.physics.mechanics' LagrangesMethod on eqs. 30-34 typed afresh gives the same M and forcing."""
    t = dynamicsymbols._t
    q1, q2, q3 = dynamicsymbols("q1 q2 q3")
    p = sym.P
    h = p["b"] + p["d"] + p["d1"]
    r2 = [p["L2"] * sp.sin(q2) * sp.cos(q1), p["L2"] * sp.sin(q2) * sp.sin(q1), h + p["L2"] * sp.cos(q2)]
    rho = p["L_a"] * sp.sin(q2) + p["L3"] * sp.sin(q3)
    r3 = [rho * sp.cos(q1), rho * sp.sin(q1), h + p["L_a"] * sp.cos(q2) + p["L3"] * sp.cos(q3)]
    v2 = sum(sp.diff(c, t) ** 2 for c in r2)
    v3 = sum(sp.diff(c, t) ** 2 for c in r3)
    T = (p["J1"] * q1.diff(t) ** 2 + p["J2"] * q2.diff(t) ** 2 + p["J3"] * q3.diff(t) ** 2 + p["m2"] * v2 + p["m3"] * v3) / 2
    U = p["m1"] * p["g"] * p["L1"] + p["m2"] * p["g"] * r2[2] + p["m3"] * p["g"] * r3[2]
    lm = LagrangesMethod(T - U, [q1, q2, q3])
    lm.form_lagranges_equations()
    subs = {}
    for k, (qq, s_q, s_qd) in enumerate(zip((q1, q2, q3), sym.q, sym.qd)):
        subs[qq.diff(t)] = s_qd
    subs2 = {qq: s for qq, s in zip((q1, q2, q3), sym.q)}
    Mref = lm.mass_matrix.subs(subs).subs(subs2)
    Fref = lm.forcing.subs(subs).subs(subs2)
    model = sym_model  # derived once per session (tests/conftest.py)
    assert (Mref - model.mass_matrix_link).applyfunc(sp.simplify) == sp.zeros(3, 3)
    F = -(model.coriolis_link * sym.qd + model.gravity_link)
    assert (Fref - F).applyfunc(lambda e: sp.simplify(sp.expand(e))) == sp.zeros(3, 1)


@pytest.mark.slow
def test_lagrange_residual_vanishes(sym_model):
    assert sym.lagrange_residual(sym_model) == sp.zeros(3, 1)


def test_mdot_minus_2c_is_skew_symmetric_symbolically(sym_model):
    M, C = sym_model.mass_matrix, sym_model.coriolis_part
    Mdot = sum((M.diff(qk) * qdk for qk, qdk in zip(sym.q, sym.qd)), sp.zeros(3, 3))
    N = Mdot - 2 * C
    assert (N + N.T).applyfunc(lambda e: sp.simplify(sp.expand(e))) == sp.zeros(3, 3)


def test_mdot_minus_2c_is_skew_symmetric_numerically(defaults):
    """With the generated M and P: dM/dt by central differences along qd, C = P - damping."""
    p = dict(zip(gen.PARAMETER_NAMES, defaults))
    damping = (p["n"] ** 2 * p["B_m"] + p["B_g"] + p["n"] ** 2 * p["K_m"] * p["K_b"] / p["R_a"]) * p["R_a"] / (
        p["n"] * p["K_m"] * p["K_A"])
    q, qd = random_states(200)
    eps = 1e-6
    for qi, qdi in zip(q, qd):
        Mdot = (gen.mass_matrix(qi + eps * qdi) - gen.mass_matrix(qi - eps * qdi)) / (2 * eps)
        C = gen.coriolis_matrix(qi, qdi) - damping * np.eye(3)
        N = Mdot - 2 * C
        assert np.abs(N + N.T).max() < 1e-8 * max(1.0, np.abs(N).max())
        # the Christoffel part alone is not trivially zero
    assert np.abs(C).max() > 1e-4


def test_inverse_dynamics_inverts_forward_dynamics():
    q, qd = random_states(500)
    u = RNG.uniform(-10, 10, (500, 3))
    for qi, qdi, ui in zip(q, qd, u):
        qdd = gen.forward_dynamics(qi, qdi, ui)
        np.testing.assert_allclose(gen.inverse_dynamics(qi, qdi, qdd), ui, rtol=0, atol=1e-12 * 10)


def test_plant_step_conserves_energy_without_losses():
    """B_m = B_g = 0 and K_b = 0 (no viscous friction, no back-EMF), u = 0: the total
    mechanical energy stays constant. RK4 at 0.1 ms over 5 s: drift below 1e-12 relative."""
    p = gen.parameters(B_m=0.0, B_g=0.0, K_b=0.0)
    x = np.array([0.3, 0.4, -0.6, 2.0, -1.0, 1.5])
    e0 = sum(gen.energy(x[:3], x[3:], p))
    drift = 0.0
    for _ in range(5000):
        x = gen.plant_step(x, np.zeros(3), 1e-3, 10, p)
        drift = max(drift, abs(sum(gen.energy(x[:3], x[3:], p)) - e0))
    assert np.abs(x[3:]).max() > 0.5  # it really moved
    assert drift / abs(e0) < 1e-12  # measured: 7e-15


def test_damping_dissipates_energy(defaults):
    x = np.array([0.3, 0.4, -0.6, 2.0, -1.0, 1.5])
    e = [sum(gen.energy(x[:3], x[3:]))]
    for _ in range(200):
        x = gen.plant_step(x, np.zeros(3), 1e-3, 10)
        e.append(sum(gen.energy(x[:3], x[3:])))
    assert np.all(np.diff(e) < 0)


def test_inductance_model_tends_to_the_reduced_model():
    """As L_arm -> 0 the 9-state model (with armature currents) approaches eq. 48."""
    u = np.array([2.0, -1.0, 1.5])
    x6 = np.array([0.1, 0.2, -0.2, 0.0, 0.0, 0.0])
    errs = []
    for L in (1e-3, 1e-4):
        p = gen.parameters(L_arm=L)
        a, b = x6.copy(), np.r_[x6, 0, 0, 0]
        for _ in range(300):
            a = gen.plant_step(a, u, 1e-3, 10, p)
            b = gen.plant_step(b, u, 1e-3, 40, p, inductance=True)
        errs.append(np.abs(a[:3] - b[:3]).max())
    assert errs[1] < errs[0] / 5
    assert errs[1] < 1e-4


def test_inductance_steady_current_is_stall_current():
    """At standstill with the joints held, di/dt = 0 gives i = K_A u / R_a (eq. 37)."""
    p = dict(zip(gen.PARAMETER_NAMES, gen.parameters()))
    u = np.array([1.0, -2.0, 0.5])
    x = np.r_[0, 0, 0, 0, 0, 0, p["K_A"] * u / p["R_a"]]
    f = gen.state_derivative(x, u, inductance=True)
    np.testing.assert_allclose(f[6:], 0, atol=1e-12)
