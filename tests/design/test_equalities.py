"""The frequency design's equalities solved exactly (design/frequency.py solve_equalities, also used
by relay auto-tuning): the gains they give, evaluated as a controller, meet the crossover, the phase
margin and the flat phase; checked numerically on C(j w), not with the equations solved."""
from __future__ import annotations

import cmath
import math

import pytest

from fopid.runtime.design.frequency import DESIGN_FAMILIES, gains_of_solution, solve_equalities


def _C(g, w):
    s = 1j * w
    return g.kp + g.ki * s ** -g.lam + g.kd * s ** g.alpha


@pytest.mark.parametrize("P, sigma, lam, alpha", [(0.2 * cmath.exp(-2.1j), -0.4, 0.6, 0.4),
                                                   (3.0 * cmath.exp(-1.7j), -0.9, 0.8, 0.7)])
def test_the_solved_gains_meet_crossover_margin_and_flat_phase(P, sigma, lam, alpha):
    wc, pm = 2.5, math.radians(50.0)
    target = cmath.exp(1j * (pm - math.pi))          # L(j w_c) the specification asks for
    theta = cmath.phase(target / P)
    fam = DESIGN_FAMILIES["PIlDa"]
    sol = solve_equalities(fam, theta, sigma, lam, alpha, None, flat=True)
    g = gains_of_solution(fam, wc, 1 / abs(P), lam, alpha, sol)
    L = _C(g, wc) * P
    assert abs(L - target) < 1e-12
    # flat phase of L = C P: w d arg C/d w = -sigma (the plant's slope, per unit ln w), by central differences
    h = 1e-5
    slope = (cmath.phase(_C(g, wc * math.exp(h))) - cmath.phase(_C(g, wc * math.exp(-h)))) / (2 * h)
    assert slope == pytest.approx(-sigma, abs=1e-7)


def test_without_flatness_a_pid_misses_the_slope_and_a_pi_lambda_reports_its_residual():
    P, sigma, wc = 0.5 * cmath.exp(-2.0j), -0.3, 1.0
    theta = cmath.phase(cmath.exp(1j * (math.radians(45) - math.pi)) / P)
    pid = DESIGN_FAMILIES["PID"]
    sol = solve_equalities(pid, theta, sigma, 1.0, 1.0, 0.3, flat=False)  # x_d free: given
    g = gains_of_solution(pid, wc, 1 / abs(P), 1.0, 1.0, sol)
    assert abs(_C(g, wc) * P - cmath.exp(1j * (math.radians(45) - math.pi))) < 1e-12
    assert g.kd == pytest.approx(0.3 / abs(P) / wc)  # k_d = x_d R w_c^-alpha
    # PI^lambda, flat: three equations, two gains; the residual is the flatness error of the solution
    pil = DESIGN_FAMILIES["PIl"]
    xp, xi, xd, res = solve_equalities(pil, theta, sigma, 0.5, 1.0)
    g = gains_of_solution(pil, wc, 1 / abs(P), 0.5, 1.0, (xp, xi, xd, res))
    h = 1e-5
    slope = (cmath.phase(_C(g, wc * math.exp(h))) - cmath.phase(_C(g, wc * math.exp(-h)))) / (2 * h)
    # the flatness row's left side is w d arg C/d w at w_c, so the residual is the slope's error
    assert xd == 0.0 and abs(_C(g, wc) * P - cmath.exp(1j * (math.radians(45) - math.pi))) < 1e-12
    assert res == pytest.approx(slope + sigma, abs=1e-7) and abs(res) > 1e-3
