"""Friction columns of ``fopid identify model``: the [friction] parameters of any joint from the regressor.

Friction acts at the model's input (issue 27: M q'' + P q' + d = u - f), so the identification equation
u = Y phi gains, for joint j's row only, f_j = F_c,j sign(qd_j) + B_j qd_j: a column sign(qd_j) for
``coulomb_v<j>`` [input units: V for the shipped models] and qd_j for ``viscous_v_s_per_rad<j>`` [V s/rad]
(added to the model's own damping, so it is collinear with the model's viscous parameters of that joint:
hold those). These columns are linear: their monomial is the parameter itself.

At rest the friction force is anything within +-F_s (it balances the other forces), and near a reversal
the zero-phase filter smears the step of F_c sign(qd) over about 1/f_c while sign(qd) of the filtered
velocity steps at once: joint j's rows are **excluded** (weight 0, not divided by anything) where
|qd_j| < :data:`REST_FRACTION` of its rms over the fit part, and within :data:`REVERSAL_WINDOW` / f_c
of a sign change of qd_j. The other joints' rows at those times stay. The static friction is not a
column (at rest the equation has no friction value): ``static_v<j>`` is refused, naming ``identify servo
--stiction``.
"""
from __future__ import annotations

import math
import re

import numpy as np

__all__ = ["FRICTION_KINDS", "REST_FRACTION", "REVERSAL_WINDOW", "split_names", "friction_columns"]

#: The friction parameters a joint can have identified (name prefix -> unit for an input in V).
FRICTION_KINDS = {"coulomb_v": "V", "viscous_v_s_per_rad": "V s/rad"}
#: Rows of a joint slower than this fraction of its rms velocity are at rest for its friction columns.
REST_FRACTION = 0.05
#: Rows within this many filter time constants (1/f_c) of a reversal are excluded.
REVERSAL_WINDOW = 1.0

_NAME = re.compile(r"(coulomb_v|viscous_v_s_per_rad|static_v|stribeck_rad_s)(\d+)")


def split_names(names: list[str], n_joints: int, input_unit: str = "V") -> tuple[list[str], list[tuple[str, str, int]]]:
    """(model parameter names, [(name, kind, joint 0-based)]) of a --params list."""
    model, fric = [], []
    for k in names:
        m = _NAME.fullmatch(k)
        if m is None:
            model.append(k)
            continue
        kind, j = m.group(1), int(m.group(2))
        if kind in ("static_v", "stribeck_rad_s"):
            raise ValueError(f"--params: {k}: the static friction (and the Stribeck velocity) are not in the regressor "
                             "(at rest the friction force is anything within +-static_v); identify them from one "
                             "joint's log with fopid identify servo --friction --stiction")
        if not 1 <= j <= n_joints:
            raise ValueError(f"--params: {k}: joint {j} is out of range; allowed: {kind}1 .. {kind}{n_joints}")
        fric.append((k, kind, j - 1))
    return model, fric


def friction_columns(sig, fric: list[tuple[str, str, int]], n_joints: int, cutoff_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """(columns (N, n, F), keep (N, n)) for the friction parameters ``fric`` on the filtered rows ``sig``."""
    N = sig.qd.shape[0]
    cols = np.zeros((N, n_joints, len(fric)))
    keep = np.ones((N, n_joints), bool)
    dt = float(np.median(np.diff(sig.t))) if N > 1 else 1.0
    w = int(math.ceil(REVERSAL_WINDOW / (cutoff_hz * dt)))
    for c, (_, kind, j) in enumerate(fric):
        v = sig.qd[:, j]
        if kind == "viscous_v_s_per_rad":
            cols[:, j, c] = v
            continue
        cols[:, j, c] = np.sign(v)
        rms = float(np.sqrt(np.mean(v[sig.fit] ** 2))) if np.any(sig.fit) else 0.0
        rest = np.abs(v) <= REST_FRACTION * rms
        flips = np.flatnonzero(np.sign(v[1:]) != np.sign(v[:-1]))
        near = np.zeros(N, bool)
        for f in flips:
            near[max(0, f - w + 1):f + w + 1] = True
        keep[:, j] &= ~(rest | near)
    return cols, keep
