"""Identification of a DC servo: theta/U = K/(s (T s + 1)) ([L] eq. 10: K_E, T_E), or the
fractional K/(s (T s^alpha + 1)), optionally with an input delay e^{-s tau}.

Output error: the parameters minimize sum_k (y_k - theta_k(p))^2 over the fit part of the log,
theta_k the exact response of the model to the logged input held over each period (ZOH, from
rest, :mod:`fopid.runtime.identify.simulate`), by scipy.optimize.least_squares (trust region
reflective, bounds below, at most :data:`MAX_EVALUATIONS` evaluations). The offset theta_0 is
estimated with them (the encoder's zero is arbitrary).

- Starting values: the equation-error fit of omega = K u - T omega' (least squares on
  velocity and acceleration of the zero-phase filtered positions, the same filter on u,
  :mod:`fopid.runtime.identify.filters`), alpha = 1.
- Delay (``delay=True``): the integer model fitted for every whole number of samples
  d = 0..max_delay, the best d kept, then tau refined continuously with the other parameters
  (the exact ZOH discretization with a fractional delay).
- Standard deviations: from the Jacobian J of the residuals at the solution,
  cov = s^2 (J^T J)^-1, s^2 = RSS/(N - p), inflated for the residuals' lag-1 autocorrelation
  (:mod:`fopid.runtime.identify.stats`; a quantized position's error is far from white); a
  residual that is mostly model error still makes them optimistic -- the report shows it.
- Fit: NRMSE = 100 ||y - theta|| / ||y - mean(y)|| [%] (fit % = 100 - NRMSE, Ljung's ``compare``)
  on the fit part and on the held-back part (the last ``validation`` fraction of the log,
  simulated on from the start, not used by the fit).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares, minimize_scalar

from . import DEFAULT_MAX_DELAY, DEFAULT_VALIDATION, VALIDATION_RANGE, filters
from .data import Data, DataError
from .simulate import simulate_fractional, simulate_integer
from .stats import ar1_factor, nrmse

__all__ = ["MAX_EVALUATIONS", "K_RANGE", "T_RANGE_PERIODS", "ALPHA_RANGE", "MAX_DELAY_SAMPLES",
           "VALUE_LIMIT", "FitError", "ServoFit", "identify_servo"]

#: Function evaluations of one least-squares fit, at most.
MAX_EVALUATIONS = 400
#: Allowed ranges: K [rad/(V s)], T [s^alpha], alpha, delay [samples].
K_RANGE = (1e-9, 1e9)
T_RANGE_PERIODS = (1e-2, 1e7)       # T within [0.01 h, 1e7 h]
ALPHA_RANGE = (0.05, 1.95)
MAX_DELAY_SAMPLES = 1000
#: Largest |u| [V] and |y| [rad] of a log: the fit squares and sums them (a residual of 1e300 overflows),
#: and no servo's input or position comes near it.
VALUE_LIMIT = 1e9


class FitError(ValueError):
    """A fit that cannot be made or trusted; the message says why and what to change."""


@dataclass
class ServoFit:
    fractional: bool
    parameters: dict
    std: dict
    std_white: dict
    residual_correlation: dict
    units: dict
    theta0: float
    theta0_std: float
    delay_s: float | None
    delay_std_s: float | None
    fits: dict
    condition_number: float
    correlation: list
    start: dict
    evaluations: int
    status: str
    residual_std: float
    t: np.ndarray = field(repr=False, default=None)
    y: np.ndarray = field(repr=False, default=None)
    u: np.ndarray = field(repr=False, default=None)
    model_y: np.ndarray = field(repr=False, default=None)
    n_fit: int = 0
    delay_grid: list = field(default_factory=list)
    filter: dict = field(default_factory=dict)

    def as_json(self, data: Data, joint: int) -> dict:
        out = {
            "kind": "servo",
            "model": ("K/(s (T s^alpha + 1))" if self.fractional else "K/(s (T s + 1))")
                     + (" e^(-s tau)" if self.delay_s is not None else ""),
            "reference": "Lino & Maione [L] eq. 10 (K = K_E, T = T_E)" + (", with T s^alpha" if self.fractional else ""),
            "parameters": self.parameters,
            "std": self.std,
            "std_white": self.std_white,
            "residual_correlation": self.residual_correlation,
            "units": self.units,
            "offset_rad": {"theta0": self.theta0, "std": self.theta0_std},
            "fits": self.fits,
            "condition_number": self.condition_number,
            "correlation": {"names": list(self.parameters) + (["delay_s"] if self.delay_s is not None else [])
                            + ["theta0"], "matrix": self.correlation},
            "start": self.start,
            "evaluations": self.evaluations,
            "status": self.status,
            "residual_std_rad": self.residual_std,
            "data": {**data.describe(), "joint": joint + 1, "fit_samples": self.n_fit},
            "starting_filter": self.filter,
        }
        if self.delay_s is not None:
            out["delay"] = {"delay_s": self.delay_s, "std_s": self.delay_std_s, "samples": self.delay_s / data.period,
                            "grid_cost": self.delay_grid}
        return out


def _starting_values(u: np.ndarray, y: np.ndarray, h: float) -> tuple[float, float, dict]:
    """(K, T) from omega = K u - T omega' on Savitzky-Golay filtered signals (equation error)."""
    n = y.size
    cutoff = min(20.0, 0.1 / h)
    for _ in range(8):  # a short log needs a higher cutoff (a shorter start-up)
        zf = filters.design_filter(cutoff, h)
        if zf.min_samples <= n:
            break
        cutoff = min(2.0 * cutoff, 0.2 / h)
    else:
        raise FitError(f"data: {n} samples are too few to start the fit (the filter needs {zf.min_samples})")
    inner = zf.inner(n)
    # the input held over [t_k, t_k + h) acts, to first order, at t_k + h/2: average neighbours onto t_k
    u_c = np.r_[u[0], 0.5 * (u[1:] + u[:-1])]
    _, om, dom = (a[inner] for a in zf.derivatives(y))
    uf = zf.apply(u_c)[inner]
    A = np.column_stack([uf, -dom])
    coef, *_ = np.linalg.lstsq(A, om, rcond=None)
    K, T = float(coef[0]), float(coef[1])
    info = {**zf.describe(), "K": K, "T": T}
    if not (math.isfinite(K) and K > 0):
        raise FitError(f"the starting fit gives K = {K:.4g} <= 0: the log shows no motion in the input's "
                       "direction (check the sign of u, the column order, or excite more)")
    T = T if (math.isfinite(T) and T > 0) else 10.0 * h
    return K, T, info


class _Problem:
    """Residuals of one fit by variable projection (Golub & Pereyra 1973): theta = theta0 + K g(z),
    g the unit-gain response for the non-linear parameters z = (T[, alpha][, tau]); for each z the
    linear (K, theta0) are the least-squares solution, so the search is over z alone."""

    def __init__(self, u, y, h, n_fit, fractional, fit_delay, fixed_delay=0.0):
        self.u, self.y, self.h, self.n_fit = u, y, h, n_fit
        self.fractional, self.fit_delay, self.fixed_delay = fractional, fit_delay, fixed_delay
        self.znames = ["T"] + (["alpha"] if fractional else []) + (["delay_s"] if fit_delay else [])
        self.names = ["K"] + self.znames + ["theta0"]

    def response(self, z, n=None):
        d = dict(zip(self.znames, z))
        u = self.u if n is None else self.u[:n]
        tau = d.get("delay_s", self.fixed_delay)
        if self.fractional:
            return simulate_fractional(u, self.h, 1.0, d["T"], d["alpha"], tau)
        return simulate_integer(u, self.h, 1.0, d["T"], tau)

    def linear(self, g):
        """(K, theta0) minimizing ||y - theta0 - K g|| over the fit part."""
        yf = self.y[:self.n_fit]
        gm, ym = g.mean(), yf.mean()
        dg = g - gm
        den = float(dg @ dg)
        K = float(dg @ (yf - ym)) / den if den > 0 else 0.0
        return K, ym - K * gm

    def residuals(self, z):
        g = self.response(z, self.n_fit)
        if not np.isfinite(g).all():
            return np.full(self.n_fit, 1e6)
        K, th0 = self.linear(g)
        return th0 + K * g - self.y[:self.n_fit]

    def full(self, z):
        """All parameters (K, z..., theta0) at z, and the model output over the whole log."""
        g = self.response(z)
        K, th0 = self.linear(g[:self.n_fit])
        return np.r_[K, z, th0], th0 + K * g

    def jacobian(self, x):
        """d(theta)/d(K, z, theta0) over the fit part: K and theta0 exactly, z by central differences."""
        K, z = x[0], np.asarray(x[1:-1], float)
        g = self.response(z, self.n_fit)
        cols = [g]
        for i in range(z.size):
            dz = 1e-6 * max(abs(z[i]), self.h)
            zp, zm = z.copy(), z.copy()
            zp[i] += dz
            zm[i] -= dz
            cols.append(K * (self.response(zp, self.n_fit) - self.response(zm, self.n_fit)) / (2 * dz))
        cols.append(np.ones(self.n_fit))
        return np.column_stack(cols)


def _fit(problem: _Problem, z0, lo, hi):
    z0 = np.clip(np.asarray(z0, float), lo, hi)
    try:
        with np.errstate(over="ignore", invalid="ignore"):  # a non-finite trial is refused below, not warned
            return least_squares(problem.residuals, z0, bounds=(lo, hi), x_scale=np.maximum(np.abs(z0), 1e-6),
                                 method="trf", max_nfev=MAX_EVALUATIONS, xtol=1e-12, ftol=1e-12, gtol=1e-10)
    except (ValueError, np.linalg.LinAlgError):
        # the solver's own message ("Residuals are not finite", "array must not contain infs") says nothing
        # about the log: name the fit and what to change
        raise FitError(f"the least-squares fit of {', '.join(problem.znames)} overflowed or met a non-finite residual "
                       f"(start {', '.join(f'{v:.4g}' for v in z0)}): the log's scale or excitation is outside "
                       "what the model can fit (check its units: rad and V, and that u moves the servo)") from None


def identify_servo(data: Data, joint: int = 0, fractional: bool = False, delay: bool = False,
                   validation: float = DEFAULT_VALIDATION, max_delay: int = DEFAULT_MAX_DELAY) -> ServoFit:
    """Fit the servo model K/(s (T s + 1)), or K/(s (T s^alpha + 1)), to one joint of a log by
    output error (module docstring).

    Parameters
    ----------
    data : Data
        The log (:func:`~fopid.runtime.identify.data.read_csv`).
    joint : int
        The joint, 0-based.
    fractional : bool
        Fit the fractional model (alpha free).
    delay : bool
        Also fit an input delay [samples], on a grid up to ``max_delay``.
    validation : float
        The final fraction of the log held back for validation (0 .. 0.5).
    max_delay : int
        Largest delay of the grid [samples].

    Returns
    -------
    ServoFit
        K [rad/(V s)], T [s] (and alpha, delay), their standard deviations, the fit and validation errors.

    Raises
    ------
    ValueError
        An option out of range or a log that cannot be fitted, named.
    """
    if not 0 <= joint < data.n_joints:
        raise DataError(f"--joint: {joint + 1} is out of range; allowed: 1 .. {data.n_joints} (the joints of "
                        f"{data.source})")
    if not (VALIDATION_RANGE[0] <= validation <= VALIDATION_RANGE[1]):
        raise ValueError(f"--validation: {validation!r} is out of range; allowed: {VALIDATION_RANGE[0]} .. "
                         f"{VALIDATION_RANGE[1]} (the held-back fraction of the log)")
    if not (isinstance(max_delay, int) and 0 <= max_delay <= MAX_DELAY_SAMPLES):
        raise ValueError(f"--max-delay: {max_delay!r} is out of range; allowed: integer 0 .. {MAX_DELAY_SAMPLES} "
                         "samples")
    h, u, y = data.period, data.u[:, joint], data.y[:, joint]
    for col, unit, v in ((f"u{joint + 1}", "V", u), (f"y{joint + 1}", "rad", y)):
        k = int(np.argmax(np.abs(v)))
        if not abs(v[k]) <= VALUE_LIMIT:
            raise DataError(f"data: {data.source}: column {col} reaches {v[k]:.4g} {unit} at row {k + 1}; allowed: "
                            f"|{col[0]}| <= {VALUE_LIMIT:g} {unit} (positions in rad, inputs in V: rescale the log)")
    n = y.size
    n_fit = int(round(n * (1.0 - validation)))
    if n_fit < 50 or (validation > 0 and n - n_fit < 20):
        raise DataError(f"data: {data.source} has {n} samples; with --validation {validation} that leaves {n_fit} to "
                        f"fit and {n - n_fit} to validate; allowed: at least 50 and 20")
    max_delay = min(max_delay, max(0, n_fit // 4 - 1))
    if not np.any(u[:n_fit] != 0):
        raise DataError(f"data: column u{joint + 1} is zero over the fit part: nothing excites the servo")
    K0, T0, finfo = _starting_values(u[:n_fit], y[:n_fit], h)
    lo_T, hi_T = T_RANGE_PERIODS[0] * h, T_RANGE_PERIODS[1] * h
    T0 = float(np.clip(T0, lo_T, hi_T))

    # the integer model first (cheap: a linear filter); with a delay, over whole samples d = 0..max_delay
    grid, tau0 = [], 0.0
    delays = range(max_delay + 1) if delay else [0]
    best = None
    T_free = float(_fit(_Problem(u, y, h, n_fit, False, False), [T0], [lo_T], [hi_T]).x[0])
    for d in delays:
        # per whole-sample delay, the best T by a bounded scalar search in log T (K, theta0 projected)
        p = _Problem(u, y, h, n_fit, False, False, fixed_delay=d * h)
        cost = lambda lt: float(np.sum(p.residuals([math.exp(lt)]) ** 2))  # noqa: E731
        lt_lo, lt_hi = math.log(max(lo_T, T_free / 4)), math.log(min(hi_T, T_free * 4))
        with np.errstate(over="ignore", invalid="ignore"):
            m = minimize_scalar(cost, bounds=(lt_lo, lt_hi), method="bounded", options={"xatol": 1e-5, "maxiter": 100})
        grid.append({"samples": d, "rss": float(m.fun)})
        if best is None or m.fun < best[0]:
            best = (float(m.fun), d, math.exp(float(m.x)))
        if d > 5 and m.fun > 4 * best[0] and d > best[1] + 5:
            break  # well past the minimum
    _, d_best, T_int = best
    tau0 = d_best * h
    problem = _Problem(u, y, h, n_fit, fractional, delay)
    z0 = [T_int] + ([1.0] if fractional else []) + ([tau0] if delay else [])
    lo = [lo_T] + ([ALPHA_RANGE[0]] if fractional else []) + ([max(0.0, tau0 - h)] if delay else [])
    hi = [hi_T] + ([ALPHA_RANGE[1]] if fractional else []) + ([tau0 + h] if delay else [])
    sol = _fit(problem, z0, lo, hi)
    x, yhat = problem.full(sol.x)
    if not x[0] > 0:
        raise FitError(f"the fit gives K = {x[0]:.4g} <= 0: the log shows no motion in the input's direction "
                       "(check the sign of u and the column order)")
    names = problem.names
    J = problem.jacobian(x)
    r = yhat[:n_fit] - y[:n_fit]
    dof = n_fit - x.size
    s2 = float(r @ r) / max(dof, 1)
    Js = J * np.where(np.abs(x) > 0, np.abs(x), 1.0)
    sv = np.linalg.svd(Js / np.linalg.norm(Js, axis=0), compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    if not cond < 1e12:
        raise FitError("the fit's Jacobian is (nearly) singular: the log does not determine the parameters "
                       "(excite more: a step, PRBS or chirp that moves the servo)")
    cov = s2 * np.linalg.inv(J.T @ J)
    std_white = np.sqrt(np.maximum(np.diag(cov), 0.0))
    inflate, rho = ar1_factor(r, x.size)
    std = std_white * inflate
    dscale = np.where(std_white > 0, std_white, 1.0)
    corr = cov / np.outer(dscale, dscale)
    params = {k: float(v) for k, v in zip(names, x) if k not in ("theta0", "delay_s")}
    stds = {k: float(v) for k, v in zip(names, std) if k not in ("theta0", "delay_s")}
    stds_white = {k: float(v) for k, v in zip(names, std_white) if k not in ("theta0", "delay_s")}
    units = {"K": "rad/(V s)", "T": "s^alpha" if fractional else "s"}
    if fractional:
        units["alpha"] = "1"
    fits = {"fit": {**nrmse(y[:n_fit], yhat[:n_fit]), "t_s": [float(data.t[0]), float(data.t[n_fit - 1])]}}
    if n_fit < n:
        fits["validation"] = {**nrmse(y[n_fit:], yhat[n_fit:]), "t_s": [float(data.t[n_fit]), float(data.t[-1])]}
    sol_nfev = sol.nfev
    ti = names.index("theta0")
    di = names.index("delay_s") if delay else None
    return ServoFit(fractional, params, stds, stds_white, {"lag1_autocorrelation": rho, "std_factor": inflate}, units, float(x[ti]), float(std[ti]),
                    float(x[di]) if delay else None, float(std[di]) if delay else None, fits, cond,
                    corr.tolist(), {"K": K0, "T": T0, **({"delay_s": tau0} if delay else {})}, int(sol_nfev),
                    sol.message, math.sqrt(s2), data.t, y, u, yhat, n_fit, grid, finfo)
