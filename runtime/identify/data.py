"""Rig data for identification: reading and checking a CSV log.

Two layouts, told apart by the header:

- the identification format: ``t`` [s, uniform], ``u1..un`` [V, the input applied to the
  amplifier; N m for a torque-driven model], ``y1..yn`` [rad, or m for a prismatic joint,
  the measured positions]; other columns are ignored;
- fopid's own ``trajectory.csv`` (:mod:`fopid.runtime.sim.trajectory`): its applied inputs
  ``ua1..uan`` and measured positions ``y1..yn`` are used (``u1..un`` there is the
  controller's output, before the DAC, delay and amplifier limit).

Checks, each a :class:`DataError` naming the column, the row (1-based data rows, after the
header) and what is allowed: a missing ``t``, ``u`` or ``y`` column or a gap in their
numbering, a cell that is not a number, NaN or infinity, ``t`` not strictly increasing or
not uniform (every step within 0.1 % of the mean step, so that a dropped sample is found
while printed rounding is not), a period outside [1e-6, 1] s, fewer than
:data:`MIN_SAMPLES` or more than :data:`MAX_ROWS` rows, more than 12 joints.
"""
from __future__ import annotations

import csv
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fopid.generated import _clib
from fopid.generated import controller as gc

from ..sim.bounds import echo
from ..sim.readfile import numeric_csv

__all__ = ["MAX_ROWS", "MIN_SAMPLES", "MAX_JOINTS", "UNIFORM_RTOL", "PERIOD_RANGE", "DataError",
           "Data", "read_csv", "check_joints", "write_csv"]

#: Rows of a log, at most: the samples of one simulated run (the generated kernel's limit).
MAX_ROWS = _clib.MAX_SAMPLES
#: Rows of a log, at least (any fit needs a few filter windows and a held-back part).
MIN_SAMPLES = 100
#: Joints of a log, at most: the models' (and the generated controller's) limit.
MAX_JOINTS = gc.MAX_JOINTS
#: Allowed deviation of one time step from the mean step, relative.
UNIFORM_RTOL = 1e-3
PERIOD_RANGE = (1e-6, 1.0)


class DataError(ValueError):
    """A log that cannot be used: the message names the file, the column or row, and what is allowed."""


@dataclass
class Data:
    """A checked log: t [s] (N,), u (N, n) inputs, y (N, n) positions; ``period`` [s]."""

    t: np.ndarray
    u: np.ndarray
    y: np.ndarray
    period: float
    source: str = ""
    layout: str = "columns"          # "columns" (t, u, y) or "trajectory" (fopid's trajectory.csv)
    ignored: list[str] = field(default_factory=list)

    @property
    def n_joints(self) -> int:
        return self.u.shape[1]

    @property
    def samples(self) -> int:
        return self.t.size

    def joint(self, j: int) -> "Data":
        """The log of joint j (0-based) alone."""
        return Data(self.t, self.u[:, j:j + 1], self.y[:, j:j + 1], self.period, self.source, self.layout,
                    self.ignored)

    def describe(self) -> dict:
        return {"file": self.source, "layout": self.layout, "samples": int(self.samples), "period_s": self.period,
                "duration_s": float(self.t[-1] - self.t[0]), "joints": int(self.n_joints)}


def _numbered(header: list[str], prefix: str, where: str) -> list[int]:
    found = [(h, m.group(1)) for h in header if (m := re.fullmatch(rf"{prefix}(\d+)", h))]
    for h, digits in found:
        if len(digits) > 6:  # (and past Python's int-from-text limit of 4300 digits)
            raise DataError(f"data: {where}: column {echo(h)}: a joint number of {len(digits)} digits; allowed: "
                            f"joints 1 .. {MAX_JOINTS}")
    return sorted(int(d) for _, d in found)


def _columns(header: list[str], where: str) -> tuple[list[str], list[int], int, bool]:
    """The used columns of a log's header (t, inputs, positions), their indices, the joint count and
    whether it is fopid's trajectory.csv; a DataError naming the column otherwise."""
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise DataError(f"data: {where}: column {echo(dup[0])} appears twice in the header")
    if "t" not in header:
        raise DataError(f"data: {where}: no column 't' [s] in the header {echo(header[:8])}; expected t, u1..un, "
                        "y1..yn")
    trajectory = "ua1" in header
    u_name = "ua" if trajectory else "u"
    ui, yi = _numbered(header, u_name, where), _numbered(header, "y", where)
    if not ui:
        raise DataError(f"data: {where}: no input column {u_name}1 in the header; expected t, u1..un, y1..yn "
                        "(or fopid's trajectory.csv with ua1..uan)")
    n = max(ui + yi)
    if n > MAX_JOINTS:
        raise DataError(f"data: {where}: {n} joints; allowed: at most {MAX_JOINTS}")
    for name, have in ((u_name, ui), ("y", yi)):
        missing = [j for j in range(1, n + 1) if j not in have]
        if missing:
            given = f"{u_name}1..{u_name}{max(ui)}" if ui else "none"
            raise DataError(f"data: {where}: column {name}{missing[0]} is missing ({given} and "
                            f"{'y1..y%d' % max(yi) if yi else 'no y'} given; every joint needs {u_name}j and yj)")
    cols = ["t"] + [f"{u_name}{j}" for j in range(1, n + 1)] + [f"y{j}" for j in range(1, n + 1)]
    return cols, [header.index(c) for c in cols], n, trajectory


def read_csv(path, min_samples: int = MIN_SAMPLES) -> Data:
    """Read and check a log (either layout: t, u1..un, y1..yn, or fopid's trajectory.csv).

    The file comes through fopid's bounded reader (:mod:`fopid.runtime.sim.readfile`: at most
    its ``csv`` limit, lines of at most ``MAX_LINE_CHARS``, no device, FIFO or folder; a
    UTF-8 byte-order mark is dropped); the rows are converted as they are read, so that a log
    at the row limit takes its doubles, not Python's lists of strings.

    Parameters
    ----------
    path : str or Path
        The CSV file.
    min_samples : int
        Fewest rows accepted.

    Returns
    -------
    Data
        t [s], u (inputs [V]), y (positions [rad]), period [s].

    Raises
    ------
    DataError
        A ValueError naming the file, the column or row, and what is allowed.
    """
    path = Path(path)
    where = str(path)
    found = {}

    def columns(header):
        cols, index, found["n"], found["trajectory"] = _columns(header, where)
        return cols, index

    header, cols, data = numeric_csv(path, "csv", DataError, "data", f"data: {where}", "t, u1..un, y1..yn", columns,
                                     MAX_ROWS)
    n, trajectory = found["n"], found["trajectory"]
    bad = ~np.isfinite(data)
    if bad.any():
        k, c = map(int, np.argwhere(bad)[0])
        raise DataError(f"data: {where}: row {k + 1}, column {cols[c]}: {data[k, c]} (NaN or infinity); "
                        "every cell must be a finite number")
    if data.shape[0] < min_samples:
        raise DataError(f"data: {where} has {data.shape[0]} rows; allowed: at least {min_samples} samples")
    t = data[:, 0]
    dt = np.diff(t)
    if (dt <= 0).any():
        k = int(np.flatnonzero(dt <= 0)[0])
        raise DataError(f"data: {where}: column t is not strictly increasing at row {k + 2} "
                        f"(t = {float(t[k + 1])!r} after {float(t[k])!r})")
    h = float((t[-1] - t[0]) / (t.size - 1))
    dev = np.abs(dt - h)
    if dev.max() > UNIFORM_RTOL * h:
        k = int(np.argmax(dev))
        raise DataError(f"data: {where}: column t is not uniform: the step at row {k + 2} is {dt[k]:.6g} s, the mean "
                        f"step {h:.6g} s; allowed: every step within {UNIFORM_RTOL:.1%} of the mean (a dropped or "
                        "repeated sample?)")
    if not PERIOD_RANGE[0] <= h <= PERIOD_RANGE[1]:
        raise DataError(f"data: {where}: the period {h:.6g} s is out of range; allowed: {PERIOD_RANGE[0]:g} .. "
                        f"{PERIOD_RANGE[1]:g} s")
    known = set(cols)
    return Data(t.copy(), data[:, 1:n + 1].copy(), data[:, n + 1:].copy(), h, where,
                "trajectory" if trajectory else "columns", [c for c in header if c not in known])


def check_joints(data: Data, n_model: int, model_name: str, joint_names=()) -> None:
    """The log has one input and one position per joint of the model."""
    if data.n_joints != n_model:
        names = f" ({', '.join(joint_names)})" if joint_names else ""
        u = "ua" if data.layout == "trajectory" else "u"
        raise DataError(f"data: {data.source} has {data.n_joints} joint(s) ({u}1..{u}{data.n_joints}, y1..y"
                        f"{data.n_joints}); model {model_name} has {n_model}{names}")


def write_csv(path, t, u, y) -> Path:
    """A log in the identification format (t, u1..un, y1..yn), doubles printed to read back exactly."""
    path = Path(path)
    t, u, y = np.asarray(t, float), np.atleast_2d(np.asarray(u, float)), np.atleast_2d(np.asarray(y, float))
    if u.shape[0] != t.size:
        u, y = u.T, y.T
    n = u.shape[1]
    from ..sim.outfolder import open_atomic

    with open_atomic(path, newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t"] + [f"u{j}" for j in range(1, n + 1)] + [f"y{j}" for j in range(1, n + 1)])
        for row in np.column_stack([t, u, y]):
            w.writerow([repr(float(v)) for v in row])
    return path
