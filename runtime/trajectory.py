"""Trajectory files: ``trajectory.csv``, one row per sample, written by both runtimes.

Columns: t [s]; r, q [rad]; qd [rad/s]; u controller output [V]; y measured [rad];
ua applied plant input [V], per joint (:data:`CSV_COLUMNS`). A run that stopped at
its first sample has a header and no rows.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .experiment import Run

CSV_COLUMNS = (["t"] + [f"r{j}" for j in (1, 2, 3)] + [f"q{j}" for j in (1, 2, 3)] + [f"qd{j}" for j in (1, 2, 3)]
               + [f"u{j}" for j in (1, 2, 3)] + [f"y{j}" for j in (1, 2, 3)] + [f"ua{j}" for j in (1, 2, 3)])


def write_trajectory(run: Run, path: Path) -> Path:
    """Write the samples of ``run`` to ``path`` (doubles printed so that they read back exactly)."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        data = np.column_stack([run.t, run.r, run.q, run.qd, run.u, run.y, run.ua])
        for row in data:
            w.writerow([repr(float(v)) for v in row])
    return path


def read_trajectory(path: Path, ex, stopped: str | None = None) -> Run:
    """Read a trajectory file written by either runtime back into a :class:`Run`."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows or rows[0] != CSV_COLUMNS:
        raise ValueError(f"{path}: not a fopid trajectory (header {rows[0] if rows else None!r})")
    data = np.array([[float(v) for v in r] for r in rows[1:]], dtype=float).reshape(-1, len(CSV_COLUMNS))
    c = {name: i for i, name in enumerate(CSV_COLUMNS)}
    cols = lambda p: data[:, [c[f"{p}{j}"] for j in (1, 2, 3)]]  # noqa: E731
    return Run(ex, data[:, 0], cols("r"), cols("q"), cols("qd"), cols("y"), cols("u"), cols("ua"), stopped)
