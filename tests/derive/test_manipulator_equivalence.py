"""Symbolic versus generated: every generated manipulator function against the SymPy
expression evaluated with mpmath at 40 digits, at thousands of random states and
parameter sets (hypothesis). Acceptance: normwise relative error <= 1e-12.
"""
from __future__ import annotations

import functools

import mpmath
import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fopid.derive.symbolic import manipulator as sym
from fopid.derive.generators.manipulator import rk4
from fopid.generated import manipulator as gen

from conftest import PARAM_SYMBOLS, model, mp_eval, mp_function, rel_err

TOL = 1e-12
EXAMPLES = 250  # per function; 7 properties below -> 1,750 evaluations in all, each against 40 digits

finite = dict(allow_nan=False, allow_infinity=False)
angles = st.lists(st.floats(-np.pi, np.pi, **finite), min_size=3, max_size=3)
rates = st.lists(st.floats(-8.0, 8.0, **finite), min_size=3, max_size=3)
volts = st.lists(st.floats(-10.0, 10.0, **finite), min_size=3, max_size=3)
currents = st.lists(st.floats(-3.0, 3.0, **finite), min_size=3, max_size=3)
# each parameter scaled by a factor in [0.5, 2] of its Table I value
scales = st.lists(st.floats(0.5, 2.0, **finite), min_size=len(gen.PARAMETER_NAMES),
                  max_size=len(gen.PARAMETER_NAMES))

hyp = settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
               suppress_health_check=[HealthCheck.too_slow])


def _params(s):
    return gen.parameters(**{k: gen.DEFAULTS[k] * f for k, f in zip(gen.PARAMETER_NAMES, s)})


@functools.lru_cache(maxsize=None)
def ref(name: str):
    m = model()
    q, qd, qdd, u = list(sym.q), list(sym.qd), list(sym.qdd), list(sym.u)
    table = {
        "mass_matrix": (q, m.mass_matrix),
        "coriolis_matrix": (q + qd, m.coriolis_matrix),
        "gravity_vector": (q, m.gravity_vector),
        # eq. 48 solved literally in volts (the generated code uses the cheaper torque form)
        "forward_dynamics": (q + qd + u, m.mass_matrix.LUsolve(
            sym.u - m.coriolis_matrix * sym.qd - m.gravity_vector)),
        "inverse_dynamics": (q + qd + qdd, m.inverse_dynamics),
        "energy": (q + qd, [m.kinetic, m.potential]),
    }
    for ind, sfx in ((False, ""), (True, "_inductance")):
        x = list(m.state(ind))
        f = m.state_derivative(ind)
        table["state_derivative" + sfx] = (x + u, f)
        table["state_jacobians" + sfx] = (x + u, list(f.jacobian(x)) + list(f.jacobian(u)))
    args, expr = table[name]
    return mp_function(args + PARAM_SYMBOLS, expr)


@hyp
@given(angles, rates, volts, scales)
@pytest.mark.slow
def test_mass_coriolis_gravity(q, qd, u, s):
    p = _params(s)
    assert rel_err(gen.mass_matrix(q, p), mp_eval(ref("mass_matrix"), q, p)) <= TOL
    assert rel_err(gen.coriolis_matrix(q, qd, p), mp_eval(ref("coriolis_matrix"), q, qd, p)) <= TOL
    assert rel_err(gen.gravity_vector(q, p), mp_eval(ref("gravity_vector"), q, p)) <= TOL


@hyp
@given(angles, rates, volts, scales)
def test_forward_dynamics(q, qd, u, s):
    p = _params(s)
    assert rel_err(gen.forward_dynamics(q, qd, u, p), mp_eval(ref("forward_dynamics"), q, qd, u, p)) <= TOL


@hyp
@given(angles, rates, st.lists(st.floats(-200.0, 200.0, **finite), min_size=3, max_size=3), scales)
def test_inverse_dynamics(q, qd, qdd, s):
    p = _params(s)
    assert rel_err(gen.inverse_dynamics(q, qd, qdd, p), mp_eval(ref("inverse_dynamics"), q, qd, qdd, p)) <= TOL


@hyp
@given(angles, rates, scales)
@pytest.mark.slow
def test_energy(q, qd, s):
    p = _params(s)
    kin, pot = gen.energy(q, qd, p)
    r = mp_eval(ref("energy"), q, qd, p)
    assert rel_err([kin], [r[0]]) <= TOL
    assert rel_err([pot], [r[1]]) <= TOL


@hyp
@given(angles, rates, volts, currents, scales, st.booleans())
@pytest.mark.slow
def test_state_derivative_and_jacobians(q, qd, u, i, s, inductance):
    p = _params(s)
    sfx = "_inductance" if inductance else ""
    x = q + qd + (i if inductance else [])
    assert rel_err(gen.state_derivative(x, u, p, inductance), mp_eval(ref("state_derivative" + sfx), x, u, p)) <= TOL
    A, B = gen.state_jacobians(x, u, p, inductance)
    r = mp_eval(ref("state_jacobians" + sfx), x, u, p)
    nx = len(x)
    assert rel_err(A, r[: nx * nx]) <= TOL
    assert rel_err(B, r[nx * nx:]) <= TOL


@settings(max_examples=60, deadline=None, derandomize=True)
@given(angles, rates, volts, scales, st.integers(1, 12))
@pytest.mark.slow
def test_plant_step_is_rk4_of_the_symbolic_model(q, qd, u, s, substeps):
    """The generated plant step against RK4 of the SymPy right-hand side in mpmath arithmetic."""
    p = _params(s)
    period = 1e-3
    x = np.array(q + qd, dtype=float)
    f = ref("state_derivative")
    h = mpmath.mpf(period) / substeps
    xs = [mpmath.mpf(float(v)) for v in x]
    up = [mpmath.mpf(float(v)) for v in list(u) + list(p)]

    def rhs(z):
        return np.array(f(*z, *up), dtype=object)

    z = np.array(xs, dtype=object)
    for _ in range(substeps):
        z = rk4(rhs, z, h)
    assert rel_err(gen.plant_step(x, u, period, substeps, p), list(z)) <= TOL
