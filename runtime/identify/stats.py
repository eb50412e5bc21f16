"""Fit statistics shared by the servo and model identifications.

- NRMSE [%] = 100 ||y - yhat|| / ||y - mean y|| and fit [%] = 100 - NRMSE (Ljung, *System
  Identification*, 2nd ed., the ``compare`` criterion);
- standard deviations: cov = s^2 (J^T J)^-1 with s^2 = RSS/(m - p) assumes white residuals.
  Residuals of sampled, quantized positions are not white (a quantization error changes
  slowly); :func:`ar1_factor` inflates the standard deviations by sqrt((1 + rho)/(1 - rho)),
  rho the residuals' lag-1 autocorrelation -- the effective number of samples of an AR(1)
  sequence, m (1 - rho)/(1 + rho) (e.g. Box, Jenkins & Reinsel, *Time Series Analysis*, the
  variance of the mean of an AR(1) process). Both are reported: ``std`` is the corrected one,
  ``std_white`` the formula's.
- whiteness (:func:`whiteness`): the residuals' lag-1 autocorrelation and the Ljung-Box
  portmanteau statistic Q = m (m + 2) sum_{k=1..H} rho_k^2/(m - k) over H = :func:`ljung_box_lags`
  lags, chi-squared with H degrees of freedom under whiteness (Ljung & Box, Biometrika 65, 1978);
  p < :data:`WHITE_P` is "not white". An output-error residual that is not white is a systematic
  error (unmodelled friction, delay or dynamics) unless it is of the size of the encoder's
  quantization (a slowly changing quantization error is correlated too): :func:`quantization_step`
  finds the lattice of a quantized log. Nor is it one when the fit is exact (rms <= :data:`EXACT_RTOL` of
  the signal's: noise-free data inside the model class, the residual the simulators' rounding).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.stats import chi2


__all__ = ["nrmse", "ar1_factor", "WHITE_P", "MAX_LAGS", "QUANT_RMS_FACTOR", "QUANT_PRINT_RTOL", "QUANT_MAX_TOL", "EXACT_RTOL", "filter_rho_limit", "systematic", "ljung_box_lags", "ljung_box", "quantization_step",
           "whiteness"]

#: A Ljung-Box p-value below this is "not white".
WHITE_P = 0.01
#: Lags of the Ljung-Box statistic, at most.
MAX_LAGS = 20
#: A non-white residual whose rms is within this factor of a quantization error's (step/sqrt(12)) is the
#: encoder's, not a model error.
QUANT_RMS_FACTOR = 1.3
#: A quantized log's values sit on their lattice to within this fraction of the largest |y| (a CSV printed
#: with 8 or more significant digits; 9 digits round by at most 5e-10 of the value).
QUANT_PRINT_RTOL = 1e-8
#: A lattice tolerance above this fraction of the step is not a test of a lattice.
QUANT_MAX_TOL = 0.05
#: A residual whose rms is at most this fraction of the signal's (its rms about the mean) is an exact fit --
#: noise-free data inside the model class, left with the simulators' rounding -- whose correlation says nothing
#: of a model error.
EXACT_RTOL = 1e-9

def nrmse(y: np.ndarray, yhat: np.ndarray) -> dict:
    """NRMSE and fit [%] of a prediction; ``rms`` [units of y]; None where y does not vary."""
    den = float(np.linalg.norm(y - y.mean()))
    num = float(np.linalg.norm(y - yhat))
    rms = num / math.sqrt(max(y.size, 1))
    if den == 0.0:
        return {"nrmse_pct": None, "fit_pct": None, "rms": rms, "samples": int(y.size)}
    e = 100.0 * num / den
    return {"nrmse_pct": e, "fit_pct": 100.0 - e, "rms": rms, "samples": int(y.size)}


def ar1_factor(residuals: np.ndarray, n_params: int) -> tuple[float, float]:
    """(factor, rho): the standard deviations' inflation for lag-1 correlated residuals.

    ``residuals``: (samples,) or (samples, channels), each channel a time series; rho is pooled
    over the channels, clipped to [0, 1); the factor is at most sqrt(samples / n_params)."""
    r = np.asarray(residuals, float)
    if r.ndim == 1:
        r = r[:, None]
    den = float(np.sum(r * r))
    if r.shape[0] < 3 or den == 0.0:
        return 1.0, 0.0
    rho = float(np.sum(r[1:] * r[:-1]) / den)
    rho = min(max(rho, 0.0), 1.0 - 1e-12)
    cap = math.sqrt(max(r.shape[0] / max(n_params, 1), 1.0))
    return min(math.sqrt((1.0 + rho) / (1.0 - rho)), cap), rho


def ljung_box_lags(m: int) -> int:
    """H = min(MAX_LAGS, m // 5) lags for m samples (at least 1)."""
    return max(1, min(MAX_LAGS, m // 5))


def ljung_box(residuals: np.ndarray, lags: int | None = None) -> dict:
    """Ljung-Box Q and its p-value (chi-squared, ``lags`` degrees of freedom) of one residual series.

    rho_k = sum_t e_t e_(t-k) / sum_t e_t^2 with e the residuals minus their mean."""
    e = np.asarray(residuals, float).ravel()
    m = e.size
    h = ljung_box_lags(m) if lags is None else int(lags)
    e = e - e.mean()
    den = float(e @ e)
    if m < 3 or den == 0.0:
        return {"q": 0.0, "lags": h, "p_value": 1.0}
    k = np.arange(1, h + 1)
    rho = np.array([float(e[j:] @ e[:-j]) / den for j in k])
    q = float(m * (m + 2) * np.sum(rho ** 2 / (m - k)))
    return {"q": q, "lags": h, "p_value": float(chi2.sf(q, h))}


def quantization_step(y: np.ndarray) -> float | None:
    """The lattice step of quantized positions, or None (noise after quantization, or a smooth log).

    Every distinct value is a whole multiple n of one step from the smallest, to within 1e-6 of the step plus
    :data:`QUANT_PRINT_RTOL` of the largest |y| -- a log printed with 9 significant digits rounds each count
    by up to 5e-10 of its magnitude, which at 20 rad is 3e-5 of a 4096-count step. The step is the least-
    squares slope of the values on their counts (the smallest difference alone carries that rounding too);
    a tolerance above :data:`QUANT_MAX_TOL` of the step cannot tell a lattice from a smooth log: None."""
    v = np.unique(np.asarray(y, float).ravel())
    if v.size < 3 or v.size > 0.5 * np.asarray(y).size:
        return None
    d = np.diff(v)
    step = float(d.min())
    if not step > 0:
        return None
    x = v - v[0]
    n = np.round(x / step)
    if float(n @ n) > 0:
        step = float(n @ x) / float(n @ n)       # the lattice's step, fitted on the counts
        n = np.round(x / step)
    tol = 1e-6 * step + QUANT_PRINT_RTOL * float(np.abs(v).max())
    if tol > QUANT_MAX_TOL * step:
        return None
    return step if float(np.abs(x - n * step).max()) <= tol else None


def whiteness(residuals: np.ndarray, quant_step: float | None = None, scale: float | None = None) -> dict:
    """The residuals' whiteness: lag-1 autocorrelation, Ljung-Box (per channel; the smallest p-value
    counts), rms, whether a non-white residual is of the size of the quantization, and (with ``scale``, the
    signal's rms about its mean, in the residuals' units) whether the fit is exact: rms <= EXACT_RTOL scale.

    ``residuals``: (samples,) or (samples, channels)."""
    r = np.asarray(residuals, float)
    if r.ndim == 1:
        r = r[:, None]
    den = float(np.sum(r * r))
    rho = float(np.sum(r[1:] * r[:-1]) / den) if den > 0 and r.shape[0] > 2 else 0.0
    boxes = [ljung_box(r[:, c]) for c in range(r.shape[1])]
    worst = min(boxes, key=lambda b: b["p_value"])
    rms = float(math.sqrt(den / max(r.size, 1)))
    white = worst["p_value"] >= WHITE_P
    # a quantization error of step q has rms q/sqrt(12); up to QUANT_RMS_FACTOR times that the residual is
    # the encoder's (with a little noise before the quantizer), beyond it a model error
    quant = bool(quant_step is not None and rms <= QUANT_RMS_FACTOR * quant_step / math.sqrt(12.0))
    out = {"lag1_autocorrelation": rho, "ljung_box": worst, "white": bool(white), "white_p_threshold": WHITE_P,
           "rms": rms, "quantization_step": quant_step, "quantization_level": quant,
           "exact": bool(scale is not None and scale > 0 and rms <= EXACT_RTOL * scale)}
    # the most correlated channel (a pooled rho averages one joint's model error with another's white residual)
    per = [float(r[1:, c] @ r[:-1, c] / (r[:, c] @ r[:, c])) if r.shape[0] > 2 and r[:, c] @ r[:, c] > 0 else 0.0
           for c in range(r.shape[1])]
    out["lag1_worst"] = max(per) if per else rho
    if r.shape[1] > 1:
        out["ljung_box_per_channel"] = boxes
        out["lag1_per_channel"] = per
    return out


def systematic(white: dict) -> bool:
    """Whether a :func:`whiteness` verdict shows a model error: not white, not of the quantization's size,
    and (for filtered, decimated rows: ``white["filter_rho"]``) correlated beyond what the filter gives."""
    lim = white.get("filter_rho")
    return (not white["white"] and not white["quantization_level"] and not white.get("exact", False)
            and (lim is None or white["lag1_worst"] > lim))


def filter_rho_limit(order: int, spacing_fc: float, rows: int) -> float:
    """The lag-1 autocorrelation a residual of filtered, decimated rows may have without a model error: that of
    white noise through the zero-phase Butterworth filter (power spectrum 1/(1 + x^(2 order))^2, x = f/f_c) at
    the rows' spacing tau (``spacing_fc`` = tau f_c), rho_f = int P(x) cos(2 pi x tau f_c) dx / int P(x) dx
    (0.677 for order 4 at tau = 1/(4 f_c)), plus two standard errors of a lag-1 estimate over ``rows`` rows,
    2 (1 - rho_f^2)/sqrt(rows)."""
    from scipy.integrate import quad

    P = lambda x: 1.0 / (1.0 + x ** (2 * order)) ** 2  # noqa: E731
    num = quad(lambda x: P(x) * math.cos(2 * math.pi * x * spacing_fc), 0.0, 50.0, limit=400)[0]
    rho = num / quad(P, 0.0, 50.0, limit=400)[0]
    return min(rho + 2.0 * (1.0 - rho * rho) / math.sqrt(max(rows, 1)), 1.0)
