"""The papers' parameter tables, read exactly from ``parameters.toml``.

Every number the derivation uses lives in that one file, with its unit. Values
are decimal strings, read here as exact SymPy rationals so that the symbolic
reference evaluations carry no rounding from the data.
"""
from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import sympy as sp

__all__ = ["DATA_FILE", "TableEntry", "load_table"]

DATA_FILE = Path(__file__).with_name("parameters.toml")


@dataclass(frozen=True)
class TableEntry:
    """One entry of a paper's table: exact value, unit string and description.

    Parameters
    ----------
    name : str
        Its key in the table (the model's symbol).
    value : sympy.Rational
        Its exact value [its ``unit``].
    unit : str
        Its unit as written in ``parameters.toml``.
    description : str
        What it is.
    """

    name: str
    value: sp.Rational
    unit: str
    description: str

    @property
    def float(self) -> float:
        return float(self.value)


def load_table(section: str, path: Path = DATA_FILE) -> dict[str, TableEntry]:
    """The entries of one table (``rojas_table1`` or ``lino_servo``).

    Parameters
    ----------
    section : str
        The table's name in the file.
    path : pathlib.Path
        The data file (default :data:`DATA_FILE`).

    Returns
    -------
    dict of str to TableEntry
        The entries by name, in the file's order.

    Raises
    ------
    KeyError
        If the file has no such table.

    Examples
    --------
    >>> from fopid.derive.sources.parameters import load_table
    >>> load_table("rojas_table1")["g"].unit
    'm/s^2'
    """
    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    if section not in data:
        raise KeyError(f"section {section!r} not in {path.name}; have {sorted(data)}")
    out = {}
    for key, entry in data[section].items():
        if not isinstance(entry, dict):
            continue  # e.g. the 'source' string
        out[key] = TableEntry(key, sp.Rational(entry["value"]), entry["unit"], entry["description"])
    return out
