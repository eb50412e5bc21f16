"""Hunting: the limit cycle a position loop with integral action falls into on a rig with friction.

A geared joint with static friction and an integral term does not settle: the integrator winds
up until the joint breaks away, overshoots, sticks and winds up again (stick-slip hunting). Its
figures, measured on the tail of a run (after the transient), are the limit cycle's amplitude
and period. fopid's definition, one place for every report that speaks of hunting:

* the window is the last ``tail`` (default half) of the run, where a loop that settles has settled;
* e = r - q there (rad; m for a prismatic joint), its mean removed;
* ``limit_cycle_amplitude_rad`` = (max e - min e) / 2 over the window;
* an oscillation period is counted between successive upward crossings of the mean with a
  hysteresis of a quarter of the amplitude (encoder counts and noise do not make crossings), and
  ``limit_cycle_period_s`` is the mean of the periods when the window holds at least two of them
  (None otherwise: no sustained cycle was seen);
* the joint *hunts* iff a period was found and the amplitude exceeds ``threshold_rad`` (the
  caller states it: typically a few encoder counts at the joint, below which an oscillation is
  quantization, not hunting).
"""
from __future__ import annotations

import numpy as np

__all__ = ["HUNTING_COUNTS", "HUNTING_TAIL", "hunting_threshold_rad", "limit_cycle", "run_hunting"]

#: The share of the run, at its end, in which hunting is measured.
HUNTING_TAIL = 0.5
#: The threshold of the reports: an oscillation of more than this many encoder counts at the joint
#: (half peak-to-peak) is hunting; one or two counts are the encoder's quantization.
HUNTING_COUNTS = 2


def limit_cycle(t, e, threshold_rad: float, tail: float = HUNTING_TAIL) -> dict:
    """The limit cycle of one joint's error over the tail of a run.

    Parameters
    ----------
    t : array_like
        Sample times [s], increasing.
    e : array_like
        The error r - q of the joint at those times [rad] (m for a prismatic joint).
    threshold_rad : float
        The amplitude above which a sustained oscillation counts as hunting [rad], > 0.
    tail : float
        The share of the run (0 < tail <= 1) at its end that is measured.

    Returns
    -------
    dict
        ``limit_cycle_amplitude_rad`` (half the peak-to-peak error in the window),
        ``limit_cycle_period_s`` (None when fewer than two periods were seen), ``hunting`` (bool)
        and ``window_s`` (the measured window's length).
    """
    if not (threshold_rad > 0.0) or not np.isfinite(threshold_rad):
        raise ValueError(f"threshold_rad: {threshold_rad!r} must be a finite number > 0")
    if not (0.0 < tail <= 1.0):
        raise ValueError(f"tail: {tail!r} must be in (0, 1]")
    t, e = np.asarray(t, dtype=float), np.asarray(e, dtype=float)
    if t.shape != e.shape or t.ndim != 1:
        raise ValueError(f"limit_cycle: t and e must be 1-D of one length, not {t.shape} and {e.shape}")
    if t.size < 4:
        return {"limit_cycle_amplitude_rad": None, "limit_cycle_period_s": None, "hunting": False, "window_s": 0.0}
    start = t[0] + (1.0 - tail) * (t[-1] - t[0])
    w = t >= start
    tw, ew = t[w], e[w] - np.mean(e[w])
    amplitude = 0.5 * float(np.max(ew) - np.min(ew))
    period = None
    if amplitude > 0.0:
        hyst = 0.25 * amplitude
        ups, armed = [], False
        for k in range(ew.size):  # a Schmitt trigger: below -hyst arms, above +hyst fires
            if ew[k] < -hyst:
                armed = True
            elif armed and ew[k] > hyst:
                ups.append(tw[k])
                armed = False
        if len(ups) >= 3:
            period = float(np.mean(np.diff(ups)))
    return {"limit_cycle_amplitude_rad": amplitude, "limit_cycle_period_s": period,
            "hunting": bool(period is not None and amplitude > threshold_rad),
            "window_s": float(tw[-1] - tw[0])}


def hunting_threshold_rad(ex, counts: float = HUNTING_COUNTS) -> list[float]:
    """Per joint, ``counts`` encoder counts at the joint [rad; m for a prismatic joint]: counts / (the
    servo I/O's counts per joint radian, n counts_per_rev / 2 pi with the encoder on the motor shaft).

    Raises
    ------
    ValueError
        ``io.encoder_counts_per_rev`` = 0 (no encoder resolution to state a threshold in).
    """
    from ..sim.loop import make_io  # the I/O's own counts-per-radian rule (imported late: loop is heavy)

    if ex.io.encoder_counts_per_rev <= 0:
        raise ValueError("io.encoder_counts_per_rev: 0 gives hunting no threshold; allowed: >= 1 counts per revolution")
    return [float(counts) / c for c in make_io(ex).count_scale]


def run_hunting(run, threshold_rad=None) -> list[dict]:
    """:func:`limit_cycle` of each joint of a run (e = r(t) - q), at :func:`hunting_threshold_rad` unless
    ``threshold_rad`` (one value per joint) is given; each dict also holds its ``threshold_rad``."""
    thr = hunting_threshold_rad(run.experiment) if threshold_rad is None else [float(v) for v in threshold_rad]
    out = []
    for j in range(run.q.shape[1]):
        lc = limit_cycle(run.t, run.r[:, j] - run.q[:, j], thr[j])
        lc["threshold_rad"] = thr[j]
        out.append(lc)
    return out
