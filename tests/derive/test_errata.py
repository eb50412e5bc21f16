"""Every claim of docs/errata.md about Rojas-Moreno & Jara-Sandoval's Section III,
checked symbolically: derivation (fopid.derive.symbolic.manipulator) versus the printed
equations (fopid.derive.symbolic.printed)."""
from __future__ import annotations

import pytest
import sympy as sp

from fopid.derive.symbolic import manipulator as sym
from fopid.derive.symbolic import printed as pr

P = sym.P
k = P["R_a"] / (P["n"] * P["K_m"] * P["K_A"])
q1, q2, q3 = sym.q
qd1, qd2, qd3 = sym.qd


def zero(e) -> bool:
    return sp.simplify(sp.expand(e)) == 0


@pytest.fixture(scope="module")
def m(sym_model):
    return sym_model  # derived once per session (tests/conftest.py)


def test_eq35_has_two_dimensionally_inconsistent_extra_terms():
    diff = pr.printed_V2() - sym.link_energies()["V2"]
    assert zero(diff - P["m2"] * qd1**2 * (1 + 2 * P["L2"] * sp.sin(q2)) / 2)


def test_eq36_matches_the_derivation():
    assert zero(pr.printed_V3() - sym.link_energies()["V3"])


@pytest.mark.slow
def test_printed_mass_matrix_matches_with_K_a_read_as_R_a(m):
    Mp = pr.evident_reading(pr.printed_mass_matrix())
    assert all(zero(e) for e in Mp - m.mass_matrix)
    # read as the amplifier gain K_A instead, M22 is K_A/R_a times too large
    M22_KA = pr.printed_mass_matrix()[1, 1].subs(pr.K_a_printed, P["K_A"])
    assert zero(M22_KA / m.mass_matrix[1, 1] - P["K_A"] / P["R_a"])
    assert pr.printed_mass_matrix()[1, 1].has(pr.K_a_printed)


def test_printed_gravity_vector_matches(m):
    assert all(zero(e) for e in pr.printed_gravity_vector() - m.gravity_vector)


def test_printed_P_qd_differs_in_exactly_the_three_listed_ways(m):
    diff = (pr.printed_coriolis_matrix() - m.coriolis_matrix) * sym.qd
    # row 1: spurious back-EMF term of P12: k n^2 K_m K_b / R_a qd2 = (K_b n / K_A) qd2
    assert zero(diff[0] - P["K_b"] * P["n"] / P["K_A"] * qd2)
    # row 2: P21 lacks cos q2 in its m2 L2^2 term
    assert zero(diff[1] - k * P["m2"] * P["L2"] ** 2 * (sp.cos(q2) - 1) * sp.sin(q2) * qd1**2)
    # row 3: P32 has qd3 where the derivation has qd2
    assert zero(diff[2] - k * P["m3"] * P["L3"] * P["L_a"] * qd2 * (qd2 - qd3) * sp.sin(q2 - q3))


def test_spurious_back_emf_coupling_is_0353_volt_per_rad_s_with_table1():
    val = (P["K_b"] * P["n"] / P["K_A"]).subs(sym.table1_values())
    assert abs(float(val) - 0.0458 * 65.5 / 8.5) < 1e-15
    assert round(float(val), 3) == 0.353


@pytest.mark.slow
def test_printed_P_entries_that_differ_as_matrices(m):
    D = (pr.printed_coriolis_matrix() - m.coriolis_matrix).applyfunc(lambda e: sp.simplify(sp.expand(e)))
    differing = {(i + 1, j + 1) for i in range(3) for j in range(3) if D[i, j] != 0}
    assert differing == {(1, 1), (1, 2), (1, 3), (2, 1), (3, 2)}


@pytest.mark.slow
def test_printed_row1_factorization_is_valid_but_not_skew(m):
    """Without its back-EMF term the printed row 1 gives the derived P qd, but the printed P
    (with the P21, P32 errors corrected) does not make dM/dt - 2P skew-symmetric."""
    Pp = pr.printed_coriolis_matrix()
    emf = k * P["n"] ** 2 * P["K_m"] * P["K_b"] / P["R_a"]
    Pfix = Pp.copy()
    Pfix[0, 1] -= emf
    Pfix[1, 0] = -k * (P["m2"] * P["L2"] ** 2 * sp.sin(q2) * sp.cos(q2) + P["m3"] * P["L_a"] ** 2 * sp.sin(q2) * sp.cos(q2)
                       + P["m3"] * P["L_a"] * P["L3"] * sp.sin(q3) * sp.cos(q2)) * qd1
    Pfix[2, 1] = k * P["m3"] * P["L3"] * P["L_a"] * qd2 * sp.sin(q3 - q2)
    assert all(zero(e) for e in (Pfix - m.coriolis_matrix) * sym.qd)
    Mdot = sum((m.mass_matrix.diff(a) * b for a, b in zip(sym.q, sym.qd)), sp.zeros(3, 3))
    N = Mdot - 2 * (Pfix - m.damping_matrix)
    assert not all(zero(e) for e in N + N.T)


def test_generated_scalars_equal_the_symbolic_ones(m):
    from fopid.generated import manipulator as gen

    vals = sym.table1_values()
    assert gen.voltage_scale() == pytest.approx(float(m.voltage_scale.subs(vals)), rel=1e-15)
    assert gen.printed_p12_excess() == pytest.approx(0.0458 * 65.5 / 8.5, rel=1e-15)
    assert gen.voltage_scale({"n": 50.0}) == pytest.approx(2.49 / (50.0 * 0.0458 * 8.5), rel=1e-15)
