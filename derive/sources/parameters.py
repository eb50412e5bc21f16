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
    """One table entry: exact value, unit string and description."""

    name: str
    value: sp.Rational
    unit: str
    description: str

    @property
    def float(self) -> float:
        return float(self.value)


def load_table(section: str, path: Path = DATA_FILE) -> dict[str, TableEntry]:
    """Return the entries of one table (``rojas_table1`` or ``lino_servo``)."""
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
