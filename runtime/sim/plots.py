"""PNG plots of runs (matplotlib, no display needed)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

__all__ = ["fixed_margins", "plot_positions_and_voltages", "plot_run"]

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .outfolder import savefig  # noqa: E402
from .units import common, position_units  # noqa: E402


def fixed_margins(fig, left: float = 0.8, right: float = 0.2, bottom: float = 0.5, top: float = 0.35,
                  wgap: float = 0.6, hgap: float = 0.45) -> None:
    """The figure's margins and the gaps between its axes, in inches, set at once (room for tick
    labels, axis labels and a title). ``tight_layout`` would draw the figure once more to measure
    every label: on a 2-core machine a third to a half of a plot's time."""
    w, h = fig.get_size_inches()
    rows, cols = fig.axes[0].get_subplotspec().get_gridspec().get_geometry()
    aw = (w - left - right - (cols - 1) * wgap) / cols
    ah = (h - bottom - top - (rows - 1) * hgap) / rows
    fig.subplots_adjust(left=left / w, right=1 - right / w, bottom=bottom / h, top=1 - top / h,
                        wspace=wgap / aw if cols > 1 else 0.2, hspace=hgap / ah if rows > 1 else 0.2)


def _joint_label(run, j: int) -> str:
    names = getattr(run.experiment.model, "joint_names", None) if run is not None else None
    return f"{names[j]} q{j + 1}" if names else f"q{j + 1}"


def plot_positions_and_voltages(t, q, u, path: Path, title: str, r=None, labels=None, unit: str = "V",
                                position_unit: str = "rad") -> Path:
    """Joint positions [rad, or m for prismatic joints] (and references) above the inputs (armature
    voltages [V] or torques)."""
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for j in range(q.shape[1]):
        line, = ax1.plot(t, q[:, j], label=labels[j] if labels else f"q{j + 1}")
        if r is not None:
            ax1.plot(t, r[:, j], "--", color=line.get_color(), lw=0.8)
        ax2.plot(t, u[:, j], color=line.get_color(), label=f"u{j + 1}")
    ax1.set_ylabel(f"position [{position_unit}]")
    ax1.legend(loc="best")
    ax1.grid(True, alpha=0.3)
    ax2.set_ylabel(f"input [{unit}]")
    ax2.set_xlabel("time [s]")
    ax2.grid(True, alpha=0.3)
    ax2.legend(loc="best")
    fig.suptitle(title)
    fixed_margins(fig, top=0.5, hgap=0.25)
    savefig(fig, path, dpi=120)
    plt.close(fig)
    return path


def plot_run(run, out_dir: Path) -> list[Path]:
    """Figures of a closed-loop run like [R] Figs. 4-5 and 10-13: all joints' positions and
    voltages, then one figure per joint."""
    out_dir = Path(out_dir)
    title = run.experiment.name + (f" (stopped: {run.stopped})" if run.stopped else "")
    n = run.q.shape[1]
    unit = getattr(run.experiment.model, "input_unit", "V")
    pos = position_units(run.experiment.model)
    paths = [plot_positions_and_voltages(run.t, run.q, run.u, out_dir / "positions_voltages.png", title, r=run.r,
                                         labels=[_joint_label(run, j) for j in range(n)], unit=unit,
                                         position_unit=common(pos))]
    for j in range(n):
        fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
        ax1.plot(run.t, run.q[:, j], label=f"q{j + 1}")
        ax1.plot(run.t, run.r[:, j], "--", lw=0.8, label=f"r{j + 1}")
        ax1.set_ylabel(f"position [{pos[j]}]")
        ax1.grid(True, alpha=0.3)
        ax1.legend(loc="best")
        ax2.plot(run.t, run.u[:, j], color="C3", label=f"u{j + 1}")
        ax2.set_ylabel(f"input [{unit}]")
        ax2.set_xlabel("time [s]")
        ax2.grid(True, alpha=0.3)
        fig.suptitle(f"{run.experiment.name}: {_joint_label(run, j)}")
        fixed_margins(fig, top=0.5, hgap=0.25)
        p = out_dir / f"joint{j + 1}.png"
        savefig(fig, p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths
