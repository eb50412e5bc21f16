"""Trajectory files: ``trajectory.csv``, one row per sample, written by both runtimes.

Columns: t [s], then per joint the groups of ``fopid.generated.loop.CSV_GROUPS`` (r, q [rad];
qd [rad/s]; u controller output [V]; y measured [rad]; ua applied plant input [V]): one table,
rendered into the C runtime's writer too (:func:`csv_columns`). A run that stopped at its first
sample has a header and no rows.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from fopid.generated.loop import CSV_GROUPS, CSV_NUMBER, csv_columns

from ..sim.loop import Run

GROUPS = tuple(g for g, _, _ in CSV_GROUPS)
__all__ = ["GROUPS", "csv_columns", "read_trajectory", "write_trajectory"]


def write_trajectory(run: Run, path: Path) -> Path:
    """Write the samples of ``run`` to ``path``: every number in ``CSV_NUMBER`` format (read back
    exactly; the C runtime prints the same bytes for the same run)."""
    from .outfolder import open_atomic

    with open_atomic(path, newline="") as fh:
        fh.write(",".join(csv_columns(run.q.shape[1])) + "\n")
        data = np.column_stack([run.t] + [getattr(run, g) for g in GROUPS])
        np.savetxt(fh, data, fmt=CSV_NUMBER, delimiter=",")
    return path


#: Lines of a trajectory file parsed at once (about 25 MB of text for three joints).
READ_BATCH = 50_000


def read_trajectory(path: Path, ex, stopped: str | None = None) -> Run:
    """Read a trajectory file written by either runtime back into a :class:`Run`.

    Streamed: batches of :data:`READ_BATCH` lines parsed by numpy into one array of at most
    ``ex.samples + 1`` rows, so that 10^6 samples take about twice their doubles (300 MB for three
    joints), not Python's lists of strings (2.9 GB)."""
    import itertools

    n = ex.n_joints
    columns = csv_columns(n)
    ncol = len(columns)
    with open(path, newline="") as fh:
        header = fh.readline().rstrip("\r\n").split(",")
        if header != columns:
            shown = header if header != [""] else None
            raise ValueError(f"{path}: not a fopid trajectory of {n} joints (header {shown!r})")
        data = np.empty((ex.samples + 1, ncol))
        rows = 0
        while True:
            lines = list(itertools.islice(fh, READ_BATCH))
            if not lines:
                break
            block = np.array(",".join(x.strip() for x in lines).split(","), dtype=float)
            if block.size != len(lines) * ncol or rows + len(lines) > data.shape[0]:
                raise ValueError(f"{path}: not a fopid trajectory of {n} joints (a row without {ncol} values, "
                                 f"or more than {data.shape[0]} rows)")
            data[rows:rows + len(lines)] = block.reshape(-1, ncol)
            rows += len(lines)
            del block, lines
    data = data[:rows]
    c = {name: i for i, name in enumerate(columns)}
    cols = lambda p: data[:, c[f"{p}1"]:c[f"{p}{n}"] + 1].copy()  # noqa: E731  (a group's columns are adjacent)
    return Run(ex, data[:, 0].copy(), cols("r"), cols("q"), cols("qd"), cols("y"), cols("u"), cols("ua"), stopped)
