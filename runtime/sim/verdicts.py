"""Verdicts of the reproduction reports: a measured number against a stated criterion.

Every row of a ``fopid reproduce`` report is a :class:`Claim`: what the paper says,
what fopid measures, the criterion (in words, and as the comparison that decides),
and the verdict computed from the two. A verdict is never typed in: it can only be
"holds" or "does not hold", and it changes when the measurement crosses the
criterion's threshold.
"""
from __future__ import annotations

import math
import operator
from dataclasses import asdict, dataclass

__all__ = ["Criterion", "Claim", "judge", "all_of", "md_cell", "table"]

_OPS = {"<=": operator.le, "<": operator.lt, ">=": operator.ge, ">": operator.gt}


@dataclass(frozen=True)
class Criterion:
    """``quantity op threshold``, e.g. ``Criterion("max relative difference", "<=", 1e-3)``."""

    quantity: str
    op: str
    threshold: float
    unit: str = ""

    def __post_init__(self):
        if self.op not in _OPS:
            raise ValueError(f"op: {self.op!r} is not one of {', '.join(_OPS)}")

    def holds(self, value) -> bool:
        """True when the measured ``value`` meets the criterion; a missing or NaN value does not."""
        if value is None or (isinstance(value, float) and math.isnan(value)):
            return False
        return bool(_OPS[self.op](value, self.threshold))

    def holds_each(self, values):
        """:meth:`holds` of each entry of an array (NaN: a missing value, which does not hold)."""
        import numpy as np

        v = np.asarray(values, dtype=float)
        return _OPS[self.op](v, self.threshold) & ~np.isnan(v)

    def text(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        return f"{self.quantity} {self.op} {self.threshold:g}{unit}"


@dataclass(frozen=True)
class Claim:
    claim: str
    measured: str
    criterion: str
    value: float | None
    verdict: str

    def as_dict(self) -> dict:
        return asdict(self)


def judge(claim: str, measured: str, value, criterion: Criterion, note: str = "") -> dict:
    """A report row: the verdict is ``holds`` iff ``criterion.holds(value)``."""
    ok = criterion.holds(value)
    verdict = ("holds" if ok else "does not hold") + (f" ({note})" if note else "")
    v = None if value is None else float(value)
    return Claim(claim, measured, f"holds if {criterion.text()}", v, verdict).as_dict()


def all_of(claim: str, measured: str, parts: list[tuple[str, float | None, Criterion]]) -> dict:
    """A claim made of several clauses: holds iff every clause holds; says which failed."""
    failed = [name for name, v, c in parts if not c.holds(v)]
    text = "; ".join(f"{name}: {c.text()}" for name, _, c in parts)
    verdict = "holds" if not failed else "does not hold (" + ", ".join(failed) + ")"
    return Claim(claim, measured, f"holds if all of {text}", None if failed else 1.0, verdict).as_dict()


def md_cell(x) -> str:
    """``x`` as the text of a Markdown table cell: its own ``|`` (|e_ss|, say) escaped, not a column."""
    return str(x).replace("|", "\\|")


def table(claims: list[dict]) -> list[str]:
    """Markdown rows: claim | measured | criterion | verdict."""
    rows = ["| claim of the paper | fopid measures | criterion | verdict |", "|---|---|---|---|"]
    rows += [f"| {md_cell(c['claim'])} | {md_cell(c['measured'])} | {md_cell(c['criterion'])} | {md_cell(c['verdict'])} |"
             for c in claims]
    return rows
