"""Step figures of merit from a trajectory, written here with numpy from their definitions (the
README's and :func:`fopid.runtime.sim.metrics.step_metrics`' docstring), independent of the
generated C that computes them for the runtime; the reference of tests/sim/test_metrics.py and
tests/sim/test_batch.py."""
from __future__ import annotations

import numpy as np

BAND, TAIL, RISE = 0.02, 0.05, (0.1, 0.9)


def reference_figures(t, q, r: float, q0: float, u, ua=None) -> dict:
    """One joint's figures (None: no value) of positions q [rad] at times t [s] (uniform)."""
    t, q, u = (np.asarray(a, dtype=float) for a in (t, q, u))
    ua = u if ua is None else np.asarray(ua, dtype=float)
    n = t.size
    if n == 0:
        return dict.fromkeys(("overshoot_pct", "rise_time_s", "settling_time_s", "steady_state_error_rad",
                              "peak_command_v", "peak_applied_v", "peak_rate_v_per_s", "iae", "itae",
                              "control_energy_v2s"))
    h = t[1] - t[0] if n > 1 else 0.0
    step = r - q0
    moves = abs(step) > 1e-9  # a step of at most 1e-9 rad is no step (the documented tolerance)
    size = abs(step) if moves else 1.0
    e = r - q
    out = {"overshoot_pct": None, "rise_time_s": None, "settling_time_s": None}
    if moves:
        sgn = np.sign(step)
        out["overshoot_pct"] = 100 * max(0.0, float(np.max(sgn * (q - r)))) / size
        frac = sgn * (q - q0) / size
        lo, hi = np.flatnonzero(frac >= RISE[0]), np.flatnonzero(frac >= RISE[1])
        if lo.size and hi.size:
            out["rise_time_s"] = float(t[hi[0]] - t[lo[0]])
        outside = np.flatnonzero(np.abs(e) > BAND * size)   # on the band's edge counts as inside
        if not outside.size:
            out["settling_time_s"] = 0.0
        elif outside[-1] < n - 1:
            out["settling_time_s"] = float(t[outside[-1] + 1])  # the first sample of the final stay inside
    tail = max(1, int(TAIL * n))
    out["steady_state_error_rad"] = float(np.mean(e[n - tail:]))
    out["peak_command_v"] = float(np.max(np.abs(u)))
    out["peak_applied_v"] = float(np.max(np.abs(ua)))
    out["peak_rate_v_per_s"] = float(np.max(np.abs(np.diff(u)))) / h if n > 1 else 0.0
    out["iae"] = h * float(np.sum(np.abs(e)))
    out["itae"] = h * float(np.sum(np.abs(e) * t))
    out["control_energy_v2s"] = h * float(np.sum(u * u))
    return out


def assert_figures_match(got: dict, want: dict, rel: float = 1e-9, abs_: float = 1e-15, where: str = "") -> None:
    """Every figure of ``want`` in ``got``: both None, or equal to ``rel`` (another order of the sums'
    rounding) or ``abs_`` (a mean that cancels to about zero)."""
    for k, v in want.items():
        g = got[k]
        if v is None or g is None:
            assert g is None and v is None, f"{where} {k}: {g} != {v}"
        else:
            assert abs(g - v) <= rel * abs(v) + abs_, f"{where} {k}: {g} != {v}"
