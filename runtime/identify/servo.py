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
- Friction (``friction=True``): Coulomb friction F_c at the input, u - F_c sign(omega), with exact
  sticking, and with ``stiction=True`` a breakaway F_s >= F_c (:mod:`fopid.runtime.identify.friction`;
  theta - theta_0 stays linear in K, so K and theta_0 are still projected). Start: the equation error
  omega = K u - K F_c sign(omega) - T omega' on the filtered signals (rows moving faster than
  :data:`MOVING_FRACTION` of the rms velocity). F_s moves the breakaway only from one sample to
  another (the cost is a staircase in it): F_s - F_c is found by a bounded scalar search (a grid of
  :data:`STATIC_GRID` points, then Brent's method, alternating with refits of the others), its standard
  deviation from the width of that profile where it rises by s^2 (:func:`_static_search`).
  With ``delay``, the grid fits (T, F_c) at each whole-sample delay (:func:`_friction_delay_grid`: the
  starting F_c held would bias the grid's best delay), and with ``stiction`` the grid, the joint fit and
  the F_s search are redone with the found F_s until the delay settles (at most :data:`STICTION_ROUNDS`).
- Residuals and warnings (:mod:`fopid.runtime.identify.stats`, :mod:`fopid.runtime.identify.diagnose`):
  the residuals' lag-1 autocorrelation and Ljung-Box p-value; warnings when they are not white, when a
  parameter ends on its search bound, when the standard deviations assume white residuals that are not.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares, minimize_scalar

from . import DEFAULT_MAX_DELAY, DEFAULT_VALIDATION, VALIDATION_RANGE, filters
from .data import Data, DataError
from .diagnose import bound_warnings, residual_warnings
from .friction import simulate_friction
from .simulate import simulate_fractional, simulate_integer
from .stats import ar1_factor, nrmse, quantization_step, whiteness

__all__ = ["MAX_EVALUATIONS", "K_RANGE", "T_RANGE_PERIODS", "ALPHA_RANGE", "MAX_DELAY_SAMPLES",
           "VALUE_LIMIT", "MOVING_FRACTION", "STATIC_GRID", "MIN_MOVING_SAMPLES", "servo_causes", "FitError", "ServoFit", "identify_servo"]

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
#: Friction fit: rows of the starting equation error move faster than this fraction of the rms velocity;
#: the static friction's grid points; a log must move (|omega| above this fraction of its peak) on at least
#: MIN_MOVING_SAMPLES samples.
MOVING_FRACTION = 0.1
STATIC_GRID = 16
STATIC_BRENT = 15
#: The static friction's fine grid between the coarse grid's neighbours (held evaluations).
STATIC_FINE = 101
MIN_MOVING_SAMPLES = 50
#: Evaluations of each (T, F_c) fit of the friction model's delay grid, at most (a grid of up to max_delay + 1
#: such fits, twice with --stiction: at most 2 (max_delay + 1) GRID_EVALUATIONS evaluations).
GRID_EVALUATIONS = 60
#: --stiction with --delay: rounds of (delay grid with the found F_s, joint fit, F_s search), at most.
STICTION_ROUNDS = 3
#: Whole-sample delays on each side of the fit's that the friction model is fitted at too, the lowest residual
#: kept (the grid holds some parameters, and its best delay can be off by one or two).
NEIGHBOUR_DELAYS = 2
#: With --stiction, rounds of (joint fit, static search) at the winning delay, at most.
NEIGHBOUR_ROUNDS = 3
#: Times the delay's refinement window may move when the delay ends on one of its edges.
MAX_DELAY_WALKS = 3


def servo_causes(friction: bool, stiction: bool, delay: bool) -> str:
    """What a systematic residual of this servo fit usually is (the warnings' sentence): the effects the
    fit did not model, each with the option that models it."""
    parts = []
    if not friction:
        parts.append("unmodelled friction (a geared servo: fit it with --friction, --stiction)")
    else:
        parts.append(("" if stiction else "static friction (--stiction) or ")
                     + "friction that is not Coulomb's (Stribeck, position-dependent)")
    if not delay:
        parts.append("an input delay (--delay)")
    parts.append("dynamics the model lacks (backlash, a second time constant)")
    return ", ".join(parts[:-1]) + " or " + parts[-1]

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
    residuals: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)
    friction: dict | None = None

    @property
    def model_text(self) -> str:
        text = "K/(s (T s^alpha + 1))" if self.fractional else "K/(s (T s + 1))"
        text += " e^(-s tau)" if self.delay_s is not None else ""
        if self.friction is not None:
            text += (", Coulomb friction u - F_c sign(omega)" + (" and static friction F_s" if "static_v" in self.parameters
                                                                 else "") + " at the input")
        return text

    def as_json(self, data: Data, joint: int) -> dict:
        out = {
            "kind": "servo",
            "model": self.model_text,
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
            "residuals": self.residuals,
            "warnings": self.warnings,
        }
        if self.friction is not None:
            out["friction"] = self.friction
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

    def __init__(self, u, y, h, n_fit, fractional, fit_delay, fixed_delay=0.0, friction=False, static_excess=0.0):
        self.u, self.y, self.h, self.n_fit = u, y, h, n_fit
        self.fractional, self.fit_delay, self.fixed_delay = fractional, fit_delay, fixed_delay
        self.friction, self.static_excess = friction, static_excess
        self.znames = (["T"] + (["alpha"] if fractional else []) + (["coulomb_v"] if friction else [])
                       + (["delay_s"] if fit_delay else []))
        self.names = ["K"] + self.znames + ["theta0"]

    def response(self, z, n=None):
        d = dict(zip(self.znames, z))
        u = self.u if n is None else self.u[:n]
        tau = d.get("delay_s", self.fixed_delay)
        if self.friction:
            fc = d["coulomb_v"]
            return simulate_friction(u, self.h, d["T"], fc, fc + self.static_excess, tau)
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


def _friction_start(u: np.ndarray, y: np.ndarray, h: float, cutoff_hz: float) -> tuple[float, float, float]:
    """(K, T, F_c) from omega = K u - K F_c sign(omega) - T omega' (equation error, filtered signals, the rows
    moving faster than MOVING_FRACTION of the rms velocity: at rest and near a reversal sign(omega) is not the
    friction's sign); a DataError when the log hardly moves."""
    zf = filters.design_filter(cutoff_hz, h)
    inner = zf.inner(y.size)
    u_c = np.r_[u[0], 0.5 * (u[1:] + u[:-1])]
    _, om, dom = (a[inner] for a in zf.derivatives(y))
    uf = zf.apply(u_c)[inner]
    peak = float(np.abs(om).max()) if om.size else 0.0
    rms = float(np.sqrt(np.mean(om ** 2))) if om.size else 0.0
    rows = np.abs(om) > MOVING_FRACTION * rms
    if not peak > 0 or int(np.sum(np.abs(om) > MOVING_FRACTION * peak)) < MIN_MOVING_SAMPLES:
        raise DataError(f"data: the log hardly moves (fewer than {MIN_MOVING_SAMPLES} samples faster than "
                        f"{MOVING_FRACTION:g} of its peak velocity): --friction needs the servo to move, at several "
                        "speeds (steps or a PRBS of several levels)")
    A = np.column_stack([uf[rows], -np.sign(om[rows]), -dom[rows]])
    coef, *_ = np.linalg.lstsq(A, om[rows], rcond=None)
    K, KF, T = (float(c) for c in coef)
    if not (math.isfinite(K) and K > 0):
        raise FitError(f"the starting fit gives K = {K:.4g} <= 0: the log shows no motion in the input's "
                       "direction (check the sign of u, the column order, or excite more)")
    Fc = KF / K if math.isfinite(KF) else 0.0
    return K, T, min(max(Fc, 0.0), float(np.abs(u).max()))


def _fit(problem: _Problem, z0, lo, hi, max_nfev: int = MAX_EVALUATIONS):
    z0 = np.clip(np.asarray(z0, float), lo, hi)
    try:
        with np.errstate(over="ignore", invalid="ignore"):  # a non-finite trial is refused below, not warned
            return least_squares(problem.residuals, z0, bounds=(lo, hi), x_scale=np.maximum(np.abs(z0), 1e-6),
                                 method="trf", max_nfev=max_nfev, xtol=1e-12, ftol=1e-12, gtol=1e-10)
    except (ValueError, np.linalg.LinAlgError):
        # the solver's own message ("Residuals are not finite", "array must not contain infs") says nothing
        # about the log: name the fit and what to change
        raise FitError(f"the least-squares fit of {', '.join(problem.znames)} overflowed or met a non-finite residual "
                       f"(start {', '.join(f'{v:.4g}' for v in z0)}): the log's scale or excitation is outside "
                       "what the model can fit (check its units: rad and V, and that u moves the servo)") from None


def identify_servo(data: Data, joint: int = 0, fractional: bool = False, delay: bool = False,
                   validation: float = DEFAULT_VALIDATION, max_delay: int = DEFAULT_MAX_DELAY,
                   friction: bool = False, stiction: bool = False) -> ServoFit:
    """Fit the servo model K/(s (T s + 1)), or K/(s (T s^alpha + 1)), to one joint of a log by
    output error (module docstring), optionally with Coulomb (and static) friction at the input.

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
    friction : bool
        Fit Coulomb friction F_c [V] at the input, u - F_c sign(omega), with exact sticking (integer model).
    stiction : bool
        Also fit the static friction (breakaway) F_s >= F_c [V] (with ``friction``).

    Returns
    -------
    ServoFit
        K [rad/(V s)], T [s] (and alpha, coulomb_v [V], static_v [V], delay), their standard deviations, the fit
        and validation errors, the residuals' whiteness and the warnings.

    Raises
    ------
    ValueError
        An option out of range or a log that cannot be fitted, named.
    """
    if stiction and not friction:
        raise ValueError("--stiction: needs --friction (the static friction is the breakaway of the Coulomb "
                         "friction model)")
    if friction and fractional:
        raise ValueError("--friction: the friction model is fitted with the integer servo K/(s (T s + 1)) only; "
                         "drop --fractional")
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
    if friction and int(np.count_nonzero(np.diff(y[:n_fit]))) < MIN_MOVING_SAMPLES:
        raise DataError(f"data: column y{joint + 1} changes on {int(np.count_nonzero(np.diff(y[:n_fit])))} samples of "
                        f"the fit part; allowed: at least {MIN_MOVING_SAMPLES}: --friction needs a log in which the "
                        "servo moves (the input never overcame the friction?), at several speeds")
    K0, T0, finfo = _starting_values(u[:n_fit], y[:n_fit], h)
    lo_T, hi_T = T_RANGE_PERIODS[0] * h, T_RANGE_PERIODS[1] * h
    T0 = float(np.clip(T0, lo_T, hi_T))
    u_max = float(np.abs(u[:n_fit]).max())
    Fc0 = 0.0
    if friction:
        K0, T0f, Fc0 = _friction_start(u[:n_fit], y[:n_fit], h, finfo["cutoff_hz"])
        T0 = float(np.clip(T0f, lo_T, hi_T)) if math.isfinite(T0f) and T0f > 0 else T0

    # the integer model first (cheap: a linear filter); with a delay, over whole samples d = 0..max_delay
    # (with friction the grid's model is the friction model, its (T, F_c) fitted at each delay: _friction_delay_grid)
    grid, tau0 = [], 0.0
    delays = range(max_delay + 1) if delay else [0]
    best = None
    T_free = float(_fit(_Problem(u, y, h, n_fit, False, False), [T0], [lo_T], [hi_T]).x[0])
    Fc_int = Fc0
    if friction and delay:
        # friction: (T, F_c) fitted at every grid delay (a delay's cost with the starting F_c is biased: the
        # friction's stops look like delay), _friction_delay_grid
        grid, (_, d_best, T_int, Fc_int), nfev_grid = _friction_delay_grid(u, y, h, n_fit, delays, T0, Fc0, 0.0,
                                                                           lo_T, hi_T, u_max)
    else:
        nfev_grid = 0
        for d in delays:
            # per whole-sample delay, the best T by a bounded scalar search in log T (K, theta0 projected)
            if friction:
                p = _Problem(u, y, h, n_fit, False, False, fixed_delay=d * h, friction=True)
                cost = lambda lt: float(np.sum(p.residuals([math.exp(lt), Fc0]) ** 2))  # noqa: E731
            else:
                p = _Problem(u, y, h, n_fit, False, False, fixed_delay=d * h)
                cost = lambda lt: float(np.sum(p.residuals([math.exp(lt)]) ** 2))  # noqa: E731
            lt_lo, lt_hi = math.log(max(lo_T, T_free / 4)), math.log(min(hi_T, T_free * 4))
            with np.errstate(over="ignore", invalid="ignore"):
                m = minimize_scalar(cost, bounds=(lt_lo, lt_hi), method="bounded",
                                    options={"xatol": 1e-5, "maxiter": 100})
            grid.append({"samples": d, "rss": float(m.fun)})
            if best is None or m.fun < best[0]:
                best = (float(m.fun), d, math.exp(float(m.x)))
            if d > 5 and m.fun > 4 * best[0] and d > best[1] + 5:
                break  # well past the minimum
        _, d_best, T_int = best
    tau0 = d_best * h
    problem = _Problem(u, y, h, n_fit, fractional, delay, friction=friction)
    z0 = ([T_int] + ([1.0] if fractional else []) + ([max(Fc_int, 1e-3 * u_max)] if friction else [])
          + ([tau0] if delay else []))
    lo = ([lo_T] + ([ALPHA_RANGE[0]] if fractional else []) + ([0.0] if friction else [])
          + ([max(0.0, tau0 - h)] if delay else []))
    hi = ([hi_T] + ([ALPHA_RANGE[1]] if fractional else []) + ([u_max] if friction else [])
          + ([tau0 + h] if delay else []))
    sol = _fit(problem, z0, lo, hi)
    nfev = int(sol.nfev) + nfev_grid
    if delay:
        sol, extra = _walk_delay(problem, sol, lo, hi, h, max_delay)
        nfev += extra
    static = None
    if stiction:
        sol, static, extra = _static_search(problem, sol, lo, hi, u_max)
        nfev += extra
        if delay:
            # the grid's model had no breakaway (F_s = F_c), which also looks like delay: the grid again with the
            # found F_s - F_c, the joint fit in the window around its best delay, the search there -- until the
            # delay stays within 0.01 sample, at most STICTION_ROUNDS rounds
            di = problem.znames.index("delay_s")
            for _ in range(STICTION_ROUNDS):
                tau_before = float(sol.x[di])
                grid, (_, d2, T2, F2), extra = _friction_delay_grid(
                    u, y, h, n_fit, delays, float(sol.x[0]), float(sol.x[1]), static["excess"], lo_T, hi_T, u_max)
                nfev += extra
                lo[di], hi[di] = max(0.0, (d2 - 1) * h), (d2 + 1) * h
                s2_ = _fit(problem, [T2, F2, d2 * h], lo, hi)
                s2_, extra = _walk_delay(problem, s2_, lo, hi, h, max_delay)
                nfev += int(s2_.nfev) + extra
                sol, static, extra = _static_search(problem, s2_, lo, hi, u_max)
                nfev += extra
                if abs(float(sol.x[di]) - tau_before) <= 0.01 * h:
                    break
    if friction and delay:
        # the grid's delay is fitted with some parameters held; the whole model's fit at the neighbouring whole
        # delays decides (NEIGHBOUR_DELAYS each side, every parameter free in a window of one sample)
        sol, static, extra = _neighbour_delays(problem, sol, static, lo, hi, h, max_delay, stiction, u_max)
        nfev += extra
    x, yhat = problem.full(sol.x)
    if not x[0] > 0:
        raise FitError(f"the fit gives K = {x[0]:.4g} <= 0: the log shows no motion in the input's direction "
                       "(check the sign of u and the column order)")
    names = problem.names
    J = problem.jacobian(x)
    r = yhat[:n_fit] - y[:n_fit]
    dof = n_fit - x.size - (1 if stiction else 0)
    s2 = float(r @ r) / max(dof, 1)
    Js = J * np.where(np.abs(x) > 0, np.abs(x), 1.0)
    sv = np.linalg.svd(Js / np.where(np.linalg.norm(Js, axis=0) > 0, np.linalg.norm(Js, axis=0), 1.0),
                       compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    if not cond < 1e12:
        raise FitError("the fit's Jacobian is (nearly) singular: the log does not determine the parameters "
                       "(excite more: a step, PRBS or chirp that moves the servo"
                       + (", at several speeds for friction" if friction else "") + ")")
    cov = s2 * np.linalg.inv(J.T @ J)
    std_white = np.sqrt(np.maximum(np.diag(cov), 0.0))
    inflate, rho = ar1_factor(r, x.size)
    white = whiteness(r, quantization_step(y[:n_fit]), scale=float(np.std(y[:n_fit])))
    if white["exact"]:
        inflate = 1.0   # an exact fit's residual is rounding: its correlation is no AR(1) error to inflate for
    std = std_white * inflate
    dscale = np.where(std_white > 0, std_white, 1.0)
    corr = cov / np.outer(dscale, dscale)
    params = {k: float(v) for k, v in zip(names, x) if k not in ("theta0", "delay_s")}
    stds = {k: float(v) for k, v in zip(names, std) if k not in ("theta0", "delay_s")}
    stds_white = {k: float(v) for k, v in zip(names, std_white) if k not in ("theta0", "delay_s")}
    units = {"K": "rad/(V s)", "T": "s^alpha" if fractional else "s"}
    if fractional:
        units["alpha"] = "1"
    fric_info = None
    if friction:
        units["coulomb_v"] = "V"
        fric_info = {"model": "u - F_c sign(omega) at the input, exact sticking while |u| <= F_s"
                              + (" (F_s = F_c: Coulomb alone)" if not stiction else ""),
                     "start": {"K": K0, "T": T0, "coulomb_v": Fc0}}
        if stiction:
            params["static_v"] = params["coulomb_v"] + static["excess"]
            sd = None if static["std_white"] is None else math.hypot(static["std_white"], stds_white["coulomb_v"])
            stds_white["static_v"] = sd
            stds["static_v"] = None if sd is None else sd * inflate
            units["static_v"] = "V"
            fric_info["static_search"] = {k: v for k, v in static.items() if k != "points"}
    fits = {"fit": {**nrmse(y[:n_fit], yhat[:n_fit]), "t_s": [float(data.t[0]), float(data.t[n_fit - 1])]}}
    if n_fit < n:
        fits["validation"] = {**nrmse(y[n_fit:], yhat[n_fit:]), "t_s": [float(data.t[n_fit]), float(data.t[-1])]}
    white["std_factor"] = inflate
    causes = servo_causes(friction, stiction, delay)
    warns = residual_warnings(white, inflate, causes)
    zb = dict(zip(problem.znames, zip(lo, hi)))
    if delay and zb["delay_s"][0] == 0.0:
        zb["delay_s"] = (-math.inf, zb["delay_s"][1])   # no delay at all is an answer, not a bound
    zvals = dict(zip(problem.znames, map(float, sol.x)))
    warns += bound_warnings(zvals, zb, {**units, "delay_s": "s"}, zvals)
    if stiction:
        if static["on_bound"]:
            warns.append(f"static_v ended on its search bound ({static['on_bound']}): "
                         + ("no breakaway above the Coulomb friction is seen (F_s = F_c)" if static["on_bound"] == "lower"
                            else "the log never breaks away below its largest input")
                         + "; static friction needs rest-to-motion transitions under a slowly rising input")
        if static["std_white"] is None:
            warns.append("static_v: the residuals hardly change with it, so it has no standard deviation: the log "
                         "has too few rest-to-motion transitions under a slowly rising input")
        elif stds["static_v"] > 0.5 * max(params["static_v"] - params["coulomb_v"], 1e-12):
            warns.append(f"static_v is poorly determined (std {stds['static_v']:.3g} V against F_s - F_c = "
                         f"{params['static_v'] - params['coulomb_v']:.3g} V): the log's rest-to-motion transitions "
                         "start under inputs well above the breakaway; record slow input ramps from rest")
    ti = names.index("theta0")
    di = names.index("delay_s") if delay else None
    return ServoFit(fractional, params, stds, stds_white, {"lag1_autocorrelation": rho, "std_factor": inflate}, units,
                    float(x[ti]), float(std[ti]),
                    float(x[di]) if delay else None, float(std[di]) if delay else None, fits, cond,
                    corr.tolist(), {"K": K0, "T": T0, **({"delay_s": tau0} if delay else {}),
                                    **({"coulomb_v": Fc0} if friction else {})}, nfev,
                    sol.message, math.sqrt(s2), data.t, y, u, yhat, n_fit, grid, finfo, white, warns, fric_info)


def _neighbour_delays(problem: _Problem, sol, static, lo, hi, h: float, max_delay: int, stiction: bool, u_max: float):
    """The friction model's fit with its delay started at each whole sample within NEIGHBOUR_DELAYS of the
    fit's (a window of one sample each, every parameter free; with --stiction the static friction searched
    again at each, since its staircase and the delay trade off): the lowest residual wins; (solution,
    static, evaluations). ``lo``, ``hi`` and ``problem.static_excess`` are left at the winner's."""
    di = problem.znames.index("delay_s")
    cost = lambda z: float(np.sum(problem.residuals(z) ** 2))  # noqa: E731
    excess0 = problem.static_excess
    best = (cost(sol.x), sol, static, (lo[di], hi[di]), excess0)
    nfev = 0
    d0 = int(round(float(sol.x[di]) / h))
    for d in range(max(0, d0 - NEIGHBOUR_DELAYS), min(max_delay, d0 + NEIGHBOUR_DELAYS) + 1):
        if abs(d * h - float(sol.x[di])) < 0.5 * h:
            continue  # the fit's own sample
        lo_d, hi_d = list(lo), list(hi)
        lo_d[di], hi_d[di] = max(0.0, (d - 0.5) * h), (d + 0.5) * h
        z0 = np.array(sol.x, float)
        z0[di] = d * h
        problem.static_excess = excess0
        s_d = _fit(problem, z0, lo_d, hi_d)
        nfev += int(s_d.nfev)
        st_d = static
        if stiction:
            s_d, st_d, extra = _static_search(problem, s_d, lo_d, hi_d, u_max)
            nfev += extra
        c = cost(s_d.x)
        if c < best[0]:
            best = (c, s_d, st_d, (lo_d[di], hi_d[di]), problem.static_excess)
    _, sol, static, (lo[di], hi[di]), problem.static_excess = best
    if stiction:
        for _ in range(NEIGHBOUR_ROUNDS):  # the winner's parameters and static friction refined in turn
            before = cost(sol.x)
            s2 = _fit(problem, sol.x, lo, hi)
            s2, st2, extra = _static_search(problem, s2, lo, hi, u_max)
            nfev += int(s2.nfev) + extra
            if not cost(s2.x) < before:
                break
            sol, static = s2, st2
    return sol, static, nfev


def _walk_delay(problem: _Problem, sol, lo, hi, h: float, max_delay: int):
    """A delay on an edge of its window [d - 1, d + 1] samples (the grid's d is off by one or more): move the
    window there and refit, at most MAX_DELAY_WALKS times; (solution, evaluations). ``lo``, ``hi`` updated."""
    di = problem.znames.index("delay_s")
    nfev = 0
    for _ in range(MAX_DELAY_WALKS):
        tau = float(sol.x[di])
        edge = lo[di] if tau <= lo[di] + 1e-9 * h and lo[di] > 0 else hi[di] if tau >= hi[di] - 1e-9 * h else None
        if edge is None or edge >= (max_delay + 1) * h:
            break
        lo[di], hi[di] = max(0.0, edge - h), edge + h
        sol = _fit(problem, np.array(sol.x, float), lo, hi)
        nfev += int(sol.nfev)
    return sol, nfev


def _friction_delay_grid(u, y, h, n_fit, delays, T0, Fc0, excess, lo_T, hi_T, u_max):
    """(grid, (RSS, d, T, F_c) of the best d, evaluations): for each whole-sample delay d, (T, F_c) fitted by
    least squares at that fixed delay (F_s - F_c = ``excess`` held), warm started from the previous d, at most
    :data:`GRID_EVALUATIONS` evaluations each; the grid stops well past its minimum (as the linear one)."""
    grid, best, nfev = [], None, 0
    z = [T0, max(Fc0, 1e-3 * u_max)]
    for d in delays:
        p = _Problem(u, y, h, n_fit, False, False, fixed_delay=d * h, friction=True, static_excess=excess)
        s_ = _fit(p, z, [lo_T, 0.0], [hi_T, u_max], max_nfev=GRID_EVALUATIONS)
        nfev += int(s_.nfev)
        rss = float(2.0 * s_.cost)
        grid.append({"samples": d, "rss": rss})
        if best is None or rss < best[0]:
            best = (rss, d, float(s_.x[0]), float(s_.x[1]))
            z = list(map(float, s_.x))
        if d > 5 and rss > 4 * best[0] and d > best[1] + 5:
            break
    return grid, best, nfev


def _static_search(problem: _Problem, sol, lo, hi, u_max: float):
    """F_s - F_c: a grid of STATIC_GRID points on [0, u_max - F_c] with the other parameters held (a bracket),
    a fine grid of STATIC_FINE held points between the best point's neighbours, then Brent's method between the
    best fine point's neighbours (at most :data:`STATIC_BRENT` iterations), the
    others refitted at each of its points (warm started). Its standard deviation: half the width of the
    interval where RSS - RSS_min <= s^2 (one parameter's likelihood interval), the others held at the
    solution (a conditional deviation), each edge bracketed by doubling from 1e-4 of the range (at most 12
    steps)."""
    fc = float(sol.x[problem.znames.index("coulomb_v")])
    top = max(u_max - fc, 0.0)
    count = [0]
    z = np.asarray(sol.x, float)
    refits = {}

    def held(e):
        problem.static_excess = float(e)
        count[0] += 1
        return float(np.sum(problem.residuals(z) ** 2))

    def refit(e):
        e = float(e)
        if e not in refits:
            problem.static_excess = e
            s_ = _fit(problem, z, lo, hi)
            count[0] += int(s_.nfev)
            refits[e] = (float(2.0 * s_.cost), s_)
        return refits[e][0]

    grid = np.linspace(0.0, top, STATIC_GRID)
    b = int(np.argmin([held(g) for g in grid]))
    a_, c_ = float(grid[max(b - 1, 0)]), float(grid[min(b + 1, grid.size - 1)])
    # the cost is a staircase in F_s (Brent's method stalls on a flat step): a fine grid of STATIC_FINE held
    # points between the coarse neighbours first, Brent's then between the fine neighbours
    fine = np.linspace(a_, c_, STATIC_FINE)
    bf = int(np.argmin([held(g) for g in fine]))
    a_, c_ = float(fine[max(bf - 1, 0)]), float(fine[min(bf + 1, fine.size - 1)])
    refit(fine[bf])
    if c_ > a_:
        minimize_scalar(refit, bounds=(a_, c_), method="bounded",
                        options={"xatol": 1e-4 * max(top, 1e-9), "maxiter": STATIC_BRENT})
    dF, (cmin, s_best) = min(refits.items(), key=lambda kv: (kv[1][0], kv[0]))
    z = np.asarray(s_best.x, float)
    problem.static_excess = dF
    m = problem.n_fit - len(problem.names) - 1
    s2 = cmin / max(m, 1)
    edges = []
    for sgn in (-1.0, 1.0):
        step, edge = 1e-4 * max(top, 1e-9), None
        for _ in range(12):
            e = min(max(dF + sgn * step, 0.0), top)
            if held(e) - cmin > s2:
                edge = e
                break
            if e in (0.0, top):
                break
            step *= 2.0
        edges.append(edge)
    problem.static_excess = dF
    sd = 0.5 * (edges[1] - edges[0]) if None not in edges else None
    on = "lower" if dF <= 1e-9 * max(top, 1e-12) else ("upper" if dF >= top * (1 - 1e-9) and top > 0 else None)
    return s_best, {"excess": dF, "std_white": sd, "grid": grid.tolist(), "on_bound": on,
                    "refits": len(refits)}, count[0]
