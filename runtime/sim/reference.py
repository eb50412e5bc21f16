"""Trajectory references: a config's ``[reference]`` as the generated reference's configuration.

The rules r(t) (step, trapezoid, quintic, csv table) live once, in the generated C
(:mod:`fopid.derive.generators.reference`, ``fopid.generated.reference``), which every loop calls
per sample: the Python runtime through its binding, the batch kernel and the standalone C runtime
directly. This module holds what a config gives (:class:`Reference`), builds the configuration
array (:func:`reference_config`), reads a csv reference (:func:`read_reference_csv`) and checks
that a profile ends within the run (:func:`check_reaches`).

Limits: a csv reference has at most ``fopid.generated.reference.MAX_ROWS`` rows (10 000; the C
runtime's ``sim_config.h`` carries the table, about 1 MB of C for three joints) and its file at
most the ``reference`` limit of :mod:`fopid.runtime.sim.readfile` (4 MiB).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from fopid.generated import reference as gref

from ..sim.bounds import echo
from ..sim.readfile import numeric_csv
from ..sim.units import position_units

__all__ = ["KINDS", "MAX_ROWS", "Reference", "reference_config", "final_values", "check_reaches",
           "read_reference_csv", "with_reference"]

KINDS = gref.KINDS
MAX_ROWS = gref.MAX_ROWS


@dataclass(frozen=True)
class Reference:
    """What a config's ``[reference]`` gives besides q0 and r: the kind, the start t0 [s] of the
    profile, per joint v_max [rad/s], a_max [rad/s^2] (trapezoid) or duration [s] (quintic), and for
    a csv reference its table (rows x (1 + n_joints) doubles, row-major, as bytes: hashable) and file."""

    kind: str = "step"
    t0_s: float = 0.0
    v_max: tuple | None = None
    a_max: tuple | None = None
    duration_s: tuple | None = None
    table: bytes = b""
    file: str | None = None

    def rows(self, n_joints: int) -> int:
        return len(self.table) // (8 * (1 + n_joints))


def reference_config(ref: Reference, q0, r) -> np.ndarray:
    """The generated reference's configuration (layout: ``fopid.generated.reference.JOINT_FIELDS`` per
    joint, the table's row count, its rows) of ``ref`` from ``q0`` to ``r`` per joint."""
    nj = len(q0)
    rows = ref.rows(nj)
    cfg = np.zeros(gref.config_size(nj, rows))
    per = cfg[:nj * gref.JOINT_SIZE].reshape(nj, gref.JOINT_SIZE)
    f = {name: i for i, name in enumerate(gref.JOINT_FIELDS)}
    per[:, f["kind"]] = KINDS.index(ref.kind)
    per[:, f["q0"]] = q0
    per[:, f["r"]] = r
    per[:, f["t0_s"]] = ref.t0_s
    for key in ("v_max", "a_max", "duration_s"):
        if getattr(ref, key) is not None:
            per[:, f[key]] = getattr(ref, key)
    cfg[nj * gref.JOINT_SIZE] = rows
    if rows:
        cfg[nj * gref.JOINT_SIZE + 1:] = np.frombuffer(ref.table, dtype=float)
    return cfg


def final_values(cfg: np.ndarray, n_joints: int) -> tuple[np.ndarray, np.ndarray]:
    """Each joint's final value and the time [s] from which the reference holds it (the generated rule)."""
    r_final, t_end = np.empty(n_joints), np.empty(n_joints)
    gref.final(cfg, r_final, t_end)
    return r_final, t_end


def check_reaches(ref: Reference, q0, r, duration: float, model, error) -> np.ndarray:
    """The configuration of ``ref`` (:func:`reference_config`), after checking that every joint's profile
    ends by the end of the run (``duration`` [s]); ``error(message)`` naming the key otherwise."""
    cfg = reference_config(ref, q0, r)
    nj = len(q0)
    r_final, t_end = final_values(cfg, nj)
    units = position_units(model)
    for j in range(nj):
        if not t_end[j] <= duration:
            key = {"trapezoid": f"reference.v_max[{j}], reference.a_max[{j}]", "quintic": f"reference.duration_s[{j}]",
                   "csv": "reference.file", "step": "reference.t0_s"}[ref.kind]
            raise error(f"{key}: joint {j + 1} reaches r = {r_final[j]:g} {units[j]} at t = {t_end[j]:.6g} s, after "
                        f"experiment.duration = {duration:g} s; allowed: a {ref.kind} reference that reaches its final "
                        "value within the run (a faster profile, an earlier reference.t0_s or a longer run)")
    return cfg


def with_reference(ex, r, error):
    """``ex`` with its joints' final values ``r`` (a design step from q0), its profile (kind, v_max, ...)
    the same and checked again; a csv reference's table fixes its final values (``error``)."""
    if ex.reference.kind == "csv":
        if tuple(r) == tuple(ex.r):
            return ex
        raise error("reference.r: not used by kind = 'csv' (the file's last row is the final value)")
    check_reaches(ex.reference, ex.q0, r, ex.duration, ex.model, error)
    return replace(ex, r=tuple(float(x) for x in r))


def read_reference_csv(path: Path, shown: str, n_joints: int, limits, model, error) -> bytes:
    """The table of a csv reference ``path`` (shown as ``shown``): header ``t, r1..rn``, at least one and
    at most :data:`MAX_ROWS` rows, every cell a finite number, t strictly increasing, each r within
    its joint's limits (``limits``: (low, high) per joint). Returned as the table's bytes
    (:attr:`Reference.table`); ``error(message)`` naming ``reference.file``, the row and column otherwise."""
    where = f"reference.file: {echo(shown)}"
    expected = ["t"] + [f"r{j}" for j in range(1, n_joints + 1)]

    def columns(header):
        if header != expected:
            raise error(f"{where}: header {echo(header[:8])}; expected {', '.join(expected)} (one column per joint)")
        return expected, range(len(expected))

    _, _, data = numeric_csv(path, "reference", error, "reference.file", where, ", ".join(expected), columns,
                             MAX_ROWS, skip_blank=True)
    rows = data.shape[0]
    if rows == 0:
        raise error(f"{where} has no rows; allowed: 1 .. {MAX_ROWS} rows of {', '.join(expected)}")
    bad = ~np.isfinite(data)
    if bad.any():
        k, c = map(int, np.argwhere(bad)[0])
        raise error(f"{where}: row {k + 1}, column {expected[c]}: {float(data[k, c])} (NaN or infinity); every cell "
                    "must be a finite number")
    dt = np.diff(data[:, 0])
    if (dt <= 0).any():
        k = int(np.flatnonzero(dt <= 0)[0])
        raise error(f"{where}: column t is not strictly increasing at row {k + 2} (t = {float(data[k + 1, 0])!r} "
                    f"after {float(data[k, 0])!r})")
    units = position_units(model)
    for j, (lo, hi) in enumerate(limits):
        col = data[:, 1 + j]
        out = np.flatnonzero(~((col >= lo) & (col <= hi)))
        if out.size:
            k = int(out[0])
            raise error(f"{where}: row {k + 1}, column r{j + 1}: {float(col[k])!r} {units[j]} is outside joint {j + 1}'s "
                        f"limits [{lo:g}, {hi:g}] {units[j]} (io.joint_limits_rad[{j}])")
    return data.tobytes()
