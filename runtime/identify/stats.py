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
"""
from __future__ import annotations

import math

import numpy as np


__all__ = ["nrmse", "ar1_factor"]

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
