"""The identification regressor u = Y(q, qd, qdd) phi(p) of every shipped model.

References, independent of the regressor's own construction (Newton-Euler in standard parameters,
CasADi): the model's generated inverse dynamics (Newton-Euler in the model's parameters), the
SymPy Lagrangian of ``fopid.derive.symbolic.chain`` evaluated with mpmath at 40 digits, and a
finite-difference Jacobian of the inverse dynamics with respect to the parameters (its rank is
what the data can identify, computed without the regressor's monomials).
"""
from __future__ import annotations

import importlib
from pathlib import Path

import mpmath
import numpy as np
import pytest
import sympy as sp

from fopid.derive.symbolic.chain import ChainModel
from fopid.derive.model_reader import load
from fopid.derive.symbolic.regressor import Regressor, laurent_terms, NotLaurent
from fopid.runtime import load_model
from fopid.runtime.identify.model import IdentificationError, linear_fit, load_regressor, select, Signals

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ("rojas3dof", "lino_servo", "planar2", "arm6")


def _random_params(m, rng, spread=(0.5, 2.0)):
    return m.parameters(**{k: (m.DEFAULTS[k] or 0.01) * rng.uniform(*spread) for k in m.PARAMETER_NAMES})


@pytest.mark.parametrize("name", SHIPPED)
def test_regressor_equals_the_inverse_dynamics_at_random_states_and_parameters(name):
    m, reg = load_model(name), load_regressor(load_model(name))
    rng = np.random.default_rng(2026)
    worst = 0.0
    for _ in range(300):
        p = _random_params(m, rng)
        q, qd, qdd = rng.uniform(-3, 3, m.n_joints), rng.uniform(-5, 5, m.n_joints), rng.uniform(-20, 20, m.n_joints)
        u = m.inverse_dynamics(q, qd, qdd, p)
        worst = max(worst, float(np.abs(reg.regressor(q, qd, qdd, p) @ reg.monomials(p) - u).max() / np.abs(u).max()))
    assert worst <= 1e-12
    # the batched C loop gives the same rows
    Q = rng.uniform(-3, 3, (7, m.n_joints))
    rows = reg.regressor_rows(Q, 2 * Q, -Q, p)
    for k in range(7):
        np.testing.assert_array_equal(rows[k], reg.regressor(Q[k], 2 * Q[k], -Q[k], p))


def test_monomials_are_products_of_powers_of_the_parameters():
    m = load_model("rojas3dof")
    reg = load_regressor(m)
    p = m.parameters()
    d = dict(zip(m.PARAMETER_NAMES, p))
    expect = [np.prod([d[k] ** float(e) for k, e in exps.items()]) for _, exps in reg.COLUMNS]
    np.testing.assert_allclose(reg.monomials(p), expect, rtol=1e-14)


@pytest.mark.parametrize("name", ["lino_servo", "planar2", "rojas3dof"])
@pytest.mark.slow
def test_symbolic_regressor_equals_the_sympy_lagrangian(name):
    """Y_sym phi (Lagrange's equations applied to each standard parameter's energy) is ChainModel's
    inverse dynamics, at random states and random parameter values, to 40 digits; and the generated C
    (from Newton-Euler) is the symbolic Y to 1e-12."""
    cm = ChainModel(load(ROOT / "models" / f"{name}.toml"))
    rs = Regressor(cm)
    Y = rs.symbolic_matrix()
    diff = Y * sp.Matrix(rs.monomials()) - cm.inverse_dynamics_expr()
    params = [p.symbol for p in cm.desc.parameters]
    args = list(cm.q) + list(cm.qd) + list(cm.qdd) + params
    m = load_model(name)
    reg = load_regressor(m)
    kept = [c.label for c in rs.columns]
    gen_labels = [lab for lab, _ in reg.COLUMNS]
    assert set(gen_labels) <= set(kept) and set(kept) - set(gen_labels) == set(reg.ZERO_COLUMNS)
    rng = np.random.default_rng(7)
    with mpmath.workdps(40):
        f_diff = sp.lambdify(args, list(diff), modules="mpmath")
        f_id = sp.lambdify(args, list(cm.inverse_dynamics_expr()), modules="mpmath")
        f_y = sp.lambdify(args, list(Y), modules="mpmath")
        for _ in range(6):
            x = rng.uniform(-2, 2, 3 * cm.n)
            pv = np.array([float(p.value) * rng.uniform(0.5, 2.0) for p in cm.desc.parameters])
            vals = [mpmath.mpf(float(v)) for v in np.r_[x, pv]]
            ref = max(abs(v) for v in f_id(*vals))
            assert max(abs(v) for v in f_diff(*vals)) <= mpmath.mpf(10) ** -35 * ref
            ysym = np.array([float(v) for v in f_y(*vals)]).reshape(cm.n, len(kept))
            ygen = reg.regressor(x[:cm.n], x[cm.n:2 * cm.n], x[2 * cm.n:], m.parameters(**dict(zip(m.PARAMETER_NAMES, pv))))
            idx = [kept.index(lab) for lab in gen_labels]
            scale = np.abs(ysym).max()
            assert np.abs(ygen - ysym[:, idx]).max() <= 1e-12 * scale
            dropped = [kept.index(lab) for lab in reg.ZERO_COLUMNS]
            assert np.abs(ysym[:, dropped]).max(initial=0.0) <= 1e-12 * scale


def test_parameter_classes_of_the_shipped_models():
    r = load_regressor(load_model("rojas3dof"))
    assert set(r.KINEMATIC) == {"b", "d", "d1", "L_a"}          # joint origins
    assert set(r.ABSENT) == {"r_d", "L_b", "L_arm"}             # not in eq. 48 without inductance
    assert {"m3", "L3", "J3", "K_A", "R_a", "K_m", "n", "g"} <= set(r.LINEAR)
    s = load_regressor(load_model("lino_servo"))
    # [L] eq. 10 as a joint: (T_E/K_E) q'' + (1/K_E) q' = u -> monomials K_E^-1 T_E and K_E^-1
    assert sorted(lab for lab, _ in s.COLUMNS) == ["K_E^-1", "K_E^-1*T_E"]
    p = load_regressor(load_model("planar2"))
    assert p.KINEMATIC == ("l1",)


def test_laurent_expansion_refuses_what_is_not_a_sum_of_monomials():
    a, b, c = sp.symbols("a b c", positive=True)
    t = laurent_terms(a * (b + c) ** 2 / b + sp.sqrt(a), {a, b})
    assert t[((a, 1), (b, 1))] == 1 and t[((a, 1), (b, -1))] == c ** 2 and t[((a, sp.Rational(1, 2)),)] == 1
    with pytest.raises(NotLaurent) as e:
        laurent_terms(1 / (a + b) + c, {a, b})
    assert e.value.symbols == {a, b}
    with pytest.raises(NotLaurent):
        laurent_terms(sp.sin(a) * b, {a, b})


# --- identifiability against an independent numerical computation --------------------------------

def _fd_rank(m, names, rng, rtol=1e-6):
    """Rank of d u / d theta (central differences of the generated inverse dynamics at 60 random
    states), columns scaled by theta: what any data could identify, without the regressor."""
    p0 = dict(m.DEFAULTS)
    rows = []
    states = [(rng.uniform(-2, 2, m.n_joints), rng.uniform(-2, 2, m.n_joints), rng.uniform(-10, 10, m.n_joints))
              for _ in range(60)]
    for k in names:
        col = []
        h = 1e-6 * abs(p0[k])
        for q, qd, qdd in states:
            up = m.inverse_dynamics(q, qd, qdd, {**p0, k: p0[k] + h})
            um = m.inverse_dynamics(q, qd, qdd, {**p0, k: p0[k] - h})
            col.append((up - um) / (2 * h) * p0[k])
        rows.append(np.concatenate(col))
    J = np.array(rows).T
    J = J / np.linalg.norm(J, axis=0)
    sv = np.linalg.svd(J, compute_uv=False)
    return int(np.sum(sv > rtol * sv[0]))


def _states_signals(m, rng, n=400):
    q, qd, qdd = rng.uniform(-2, 2, (n, m.n_joints)), rng.uniform(-2, 2, (n, m.n_joints)), rng.uniform(-10, 10, (n, m.n_joints))
    u = np.array([m.inverse_dynamics(q[k], qd[k], qdd[k]) for k in range(n)])
    return Signals(np.arange(n), q, qd, qdd, u + 1e-9 * rng.standard_normal(u.shape), np.ones(n, bool), {}, 1)


@pytest.mark.parametrize("name, names, identifiable", [
    ("rojas3dof", ["m3", "L3", "J3"], True),
    ("rojas3dof", ["J_m", "J_g"], False),        # both only as n^2 J_m + J_g
    ("rojas3dof", ["R_a", "K_m"], False),        # only as R_a/K_m (eq. 48 in volts)
    ("rojas3dof", ["B_m", "B_g", "K_b"], False),  # all in n^2 B_m + B_g + n^2 K_m K_b/R_a
    ("rojas3dof", ["n", "K_A"], True),
    ("planar2", ["m2", "c2", "I2", "J_g"], True),
    ("planar2", ["m2", "I2", "c2", "J_g", "J_m"], False),
    ("lino_servo", ["K_E", "T_E"], True),
    ("arm6", ["K_A", "J_big", "J_small"], True),
    ("arm6", ["R_big", "K_big"], True),          # K_big is also the back-EMF constant: separable
])
def test_identifiability_agrees_with_a_finite_difference_rank(name, names, identifiable):
    m = load_model(name)
    rng = np.random.default_rng(11)
    fd_full = _fd_rank(m, names, rng) == len(names)
    assert fd_full == identifiable
    reg = load_regressor(m)
    sel = select(reg, dict(m.DEFAULTS), names)
    sig = _states_signals(m, np.random.default_rng(12))
    start = {k: m.DEFAULTS[k] * 1.3 for k in names}
    if identifiable:
        lf = linear_fit(reg, sel, sig, m.parameters(), start, m.BOUNDS)
        np.testing.assert_allclose(lf.theta, [m.DEFAULTS[k] for k in names], rtol=1e-6)
    else:
        with pytest.raises(IdentificationError, match="determine"):
            linear_fit(reg, sel, sig, m.parameters(), start, m.BOUNDS)


def test_refusal_names_the_combination():
    m = load_model("rojas3dof")
    reg = load_regressor(m)
    sig = _states_signals(m, np.random.default_rng(3))
    with pytest.raises(IdentificationError) as e:
        linear_fit(reg, select(reg, dict(m.DEFAULTS), ["J_m", "J_g"]), sig, m.parameters(),
                   {"J_m": 1e-5, "J_g": 0.05}, m.BOUNDS)
    # n^2 = 65.5^2 = 4290.25: the data determine J_g + 4290.25 J_m only
    assert "J_g" in str(e.value) and "4290.25*J_m" in str(e.value)
    with pytest.raises(IdentificationError) as e:
        linear_fit(reg, select(reg, dict(m.DEFAULTS), ["R_a", "K_m"]), sig, m.parameters(),
                   {"R_a": 2.0, "K_m": 0.05}, m.BOUNDS)
    assert "R_a*K_m^-1" in str(e.value)


def test_the_generated_module_is_found_for_a_derived_folder(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "p2"
    subprocess.run([sys.executable, "-m", "fopid.derive", "--model", str(ROOT / "models" / "planar2.toml"), "--out",
                    str(out)], check=True, capture_output=True)
    m = load_model(out)
    reg = load_regressor(m)
    shipped = importlib.import_module("fopid.generated.regressor_planar2")
    assert reg is not shipped and reg.COLUMNS == shipped.COLUMNS
    q = np.array([0.3, -0.2])
    np.testing.assert_array_equal(reg.regressor(q, q, q, m.parameters()), shipped.regressor(q, q, q, m.parameters()))
