"""PNG plots of FOTFs: Bode, Nyquist and Nichols charts (matplotlib, Agg canvas, no display).

Each function takes one system or a list of them (with ``labels``), draws the exact
response (:func:`fopid.runtime.lti.freq.freqresp`, unwrapped phase) and writes a PNG.
Figures are built on their own Agg canvas: no global pyplot state, nothing shown.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..sim.outfolder import savefig
from .fotf import as_system
from .freq import bode, frequency_range, freqresp


__all__ = ["new_figure", "save_figure", "bode_png", "nyquist_png", "nichols_png", "step_png"]

def new_figure(rows: int = 1, size=(7, 5)):
    """A matplotlib Figure on the Agg canvas (no display needed) with ``rows`` axes stacked, sharing x;
    ``size``: (width, height) [inch]. Returns (figure, axes)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, 1, sharex=rows > 1)
    return fig, axes


def _systems(systems, labels):
    items = systems if isinstance(systems, (list, tuple)) else [systems]
    items = [as_system(g) for g in items]
    if labels is None:
        labels = [str(g) if len(str(g)) <= 60 else f"G{i + 1}" for i, g in enumerate(items)]
    if len(labels) != len(items):
        raise ValueError(f"labels: {len(labels)} labels for {len(items)} systems")
    return items, labels


def _grid(items, w):
    if w is not None:
        return np.asarray(w, dtype=float)
    lo = min(frequency_range(g)[0] for g in items)
    hi = max(frequency_range(g)[1] for g in items)
    return np.logspace(np.log10(lo), np.log10(hi), int(np.log10(hi / lo) * 100) + 1)


def save_figure(fig, path) -> Path:
    """Write ``fig`` as a PNG at ``path`` (atomically, at 110 dpi, with the margins of every lti plot);
    returns the path."""
    path = Path(path)
    # fixed margins: tight_layout measures every tick label of the log axes (most of the plot's cost)
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.09, top=0.93, hspace=0.12)
    savefig(fig, path, dpi=110)
    return path


def bode_png(systems, path, w=None, labels=None, title: str | None = None, marks=None, extra=()) -> Path:
    """Bode diagram (magnitude [dB], phase [deg] against w [rad/s]) of one or more systems.

    Parameters
    ----------
    systems : FOTF or list of FOTF
        The systems drawn (or anything :func:`~fopid.runtime.lti.fotf.as_system` takes).
    path : str or Path
        The PNG written (atomically).
    w : array_like, optional
        Frequencies [rad/s]; default the systems' :func:`~fopid.runtime.lti.freq.frequency_range`.
    labels : list of str, optional
        One legend label per system.
    title : str, optional
        The plot's title.
    marks : dict, optional
        {label: frequency [rad/s]} drawn as vertical lines (e.g. crossovers).
    extra : sequence
        Further curves as (w [rad/s], complex response, unwrapped phase [rad], label), e.g. a sampled loop.

    Returns
    -------
    Path
    """
    items, labels = _systems(systems, labels)
    w = _grid(items, w)
    fig, (a1, a2) = new_figure(2, (7, 6))
    for g, lab in zip(items, labels):
        b = bode(g, w)
        a1.semilogx(b.w, b.mag_db, label=lab)
        a2.semilogx(b.w, b.phase_deg, label=lab)
    for ww, v, ph, lab in extra:
        with np.errstate(divide="ignore", invalid="ignore"):
            a1.semilogx(ww, 20 * np.log10(np.abs(v)), ls="--", label=lab)
        a2.semilogx(ww, np.degrees(ph), ls="--", label=lab)
    for lab, x in (marks or {}).items():
        if x is not None and np.isfinite(x):
            for ax in (a1, a2):
                ax.axvline(x, color="0.5", lw=0.8, ls=":")
            a1.annotate(lab, (x, a1.get_ylim()[1]), fontsize=7, rotation=90, va="top")
    a1.set_ylabel("magnitude [dB]")
    a2.set_ylabel("phase [deg]")
    a2.set_xlabel("frequency [rad/s]")
    for ax in (a1, a2):
        ax.grid(True, alpha=0.3)
    a1.legend(loc="best", fontsize=8)
    if title:
        a1.set_title(title)
    return save_figure(fig, path)


def nyquist_png(systems, path, w=None, labels=None, title: str | None = None, zoom: float | None = 5.0,
                extra=()) -> Path:
    """Nyquist plot of G(j w) for w > 0 (solid) and its mirror (dashed), the point -1 and the unit circle.

    Parameters
    ----------
    systems : FOTF or list of FOTF
        The systems drawn (or anything :func:`~fopid.runtime.lti.fotf.as_system` takes).
    path : str or Path
        The PNG written (atomically).
    w : array_like, optional
        Frequencies [rad/s]; default the systems' :func:`~fopid.runtime.lti.freq.frequency_range`.
    labels : list of str, optional
        One legend label per system.
    title : str, optional
        The plot's title.
    zoom : float, optional
        Axis half-width around the origin (None: the whole curve).
    extra : sequence
        Further curves as (complex response, label).

    Returns
    -------
    Path
    """
    items, labels = _systems(systems, labels)
    w = _grid(items, w)
    fig, ax = new_figure(1, (6, 6))
    curves = [(freqresp(g, w), lab) for g, lab in zip(items, labels)] + list(extra)
    for v, lab in curves:
        line, = ax.plot(v.real, v.imag, label=lab)
        ax.plot(v.real, -v.imag, ls="--", lw=0.8, color=line.get_color())
    th = np.linspace(0, 2 * np.pi, 361)
    ax.plot(np.cos(th), np.sin(th), color="0.6", lw=0.6)
    ax.plot([-1], [0], "r+", ms=12)
    if zoom:
        ax.set_xlim(-zoom, zoom)
        ax.set_ylim(-zoom, zoom)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("Re")
    ax.set_ylabel("Im")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title)
    return save_figure(fig, path)


def nichols_png(systems, path, w=None, labels=None, title: str | None = None) -> Path:
    """Nichols chart: magnitude [dB] against unwrapped phase [deg], with the critical point (-180 deg, 0 dB).

    Parameters
    ----------
    systems : FOTF or list of FOTF
        The systems drawn (or anything :func:`~fopid.runtime.lti.fotf.as_system` takes).
    path : str or Path
        The PNG written (atomically).
    w : array_like, optional
        Frequencies [rad/s]; default the systems' :func:`~fopid.runtime.lti.freq.frequency_range`.
    labels : list of str, optional
        One legend label per system.
    title : str, optional
        The plot's title.

    Returns
    -------
    Path
    """
    items, labels = _systems(systems, labels)
    w = _grid(items, w)
    fig, ax = new_figure(1, (7, 5))
    for g, lab in zip(items, labels):
        b = bode(g, w)
        ax.plot(b.phase_deg, b.mag_db, label=lab)
    ax.plot([-180], [0], "r+", ms=12)
    ax.set_xlabel("phase [deg]")
    ax.set_ylabel("magnitude [dB]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title)
    return save_figure(fig, path)


def step_png(t, ys, path, labels=None, title: str | None = None, ylabel: str = "output") -> Path:
    """Time responses ys (one array or a list) against t [s]."""
    ys = ys if isinstance(ys, (list, tuple)) else [ys]
    labels = labels or [None] * len(ys)
    fig, ax = new_figure(1, (7, 4))
    for y, lab in zip(ys, labels):
        ax.plot(t if np.ndim(t) == 1 and len(t) == len(y) else t[:len(y)], y, label=lab)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if any(labels):
        ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title)
    return save_figure(fig, path)
