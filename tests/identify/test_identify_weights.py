"""How the joints are weighted in identification (runtime/identify/model.py, ``linear_fit``): each
joint's rows divided by its residual standard deviation from an ordinary pass. On two joints whose
noise differs 100-fold, the weighted estimate is far from the ordinary one, so a fit that weights
the joints otherwise (not at all, by sigma instead of 1/sigma, the weights in the wrong row order)
gives another answer. The reference: both passes written here with numpy's lstsq.
"""
from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from fopid.runtime.identify.model import Signals, linear_fit, select

TRUE = {"a": 2.0, "b": 3.0}
SIGMA = (0.01, 1.0)  # the joints' noise [V]


class TwoJointRegressor:
    """u_j = Y_j0 a + Y_j1 b: two columns, monomials a and b, rows given (ignores q, qd, qdd)."""

    N_COLUMNS = 2
    COLUMNS = (("a", {"a": Fraction(1)}), ("b", {"b": Fraction(1)}))

    def __init__(self, Y):
        self.Y = Y

    def regressor_rows(self, q, qd, qdd, params):
        return self.Y


def problem(n_rows=400, seed=4):
    rng = np.random.default_rng(seed)
    Y = rng.normal(size=(n_rows, 2, 2))
    Y[:, 1, :] += [1.5, -0.5]  # the joints see the parameters differently: the weights move the estimate
    u = Y @ np.array([TRUE["a"], TRUE["b"]]) + rng.normal(size=(n_rows, 2)) * SIGMA
    z = np.zeros((n_rows, 2))
    fit = np.arange(n_rows) < int(0.8 * n_rows)
    return Y, u, Signals(np.arange(n_rows) * 1e-2, z, z, z, u, fit, {}, 1)


def reference(Y, u, fit):
    A, b = Y[fit].reshape(-1, 2), u[fit].reshape(-1)
    ols, *_ = np.linalg.lstsq(A, b, rcond=None)
    sigma = np.sqrt(np.mean((u[fit] - Y[fit] @ ols) ** 2, axis=0))      # per joint
    w = (1.0 / sigma)[None, :].repeat(fit.sum(), axis=0).reshape(-1)    # row k*2 + j belongs to joint j
    wls, *_ = np.linalg.lstsq(A * w[:, None], b * w, rcond=None)
    return ols, sigma, wls


def test_each_joint_is_weighted_by_the_inverse_of_its_residual_std():
    Y, u, sig = problem()
    reg = TwoJointRegressor(Y)
    sel = select(reg, {}, ["a", "b"])
    fit = linear_fit(reg, sel, sig, np.zeros(0), dict(TRUE), {"a": (0.0, True), "b": (0.0, True)})
    ols, sigma, wls = reference(Y, u, sig.fit)
    assert fit.joint_sigma == pytest.approx(sigma, rel=1e-10)
    assert sigma[1] / sigma[0] > 10  # the case is what it claims (the ordinary fit spreads joint 2's noise)
    assert fit.theta == pytest.approx(wls, rel=1e-8)
    # the ordinary (or wrongly weighted) estimate is visibly elsewhere: 100x the tolerance above and more
    assert np.max(np.abs(ols - wls) / np.abs(wls)) > 1e-4
    assert np.max(np.abs(fit.theta - ols) / np.abs(wls)) > 1e-4
    # the noisy joint's weight is small: the estimate is close to what joint 1 alone gives
    alone, *_ = np.linalg.lstsq(Y[sig.fit, 0, :], u[sig.fit, 0], rcond=None)
    assert np.max(np.abs(fit.theta - alone)) < np.max(np.abs(ols - alone))
