"""One rule for writing an optional number in a report or on the console: a figure that may be
missing (None: not measured, never reached, undefined) or infinite reads as words, never as
``None``, ``nan`` or ``n/a s`` (a unit follows a number only)."""
from __future__ import annotations

import math
import numbers

__all__ = ["num"]


def num(v, spec: str = ".4g", unit: str = "", none: str = "n/a", inf: str | None = None) -> str:
    """``v`` formatted by ``spec`` with `` unit``; ``none`` (no unit) for None or NaN; ``inf`` (no unit)
    for +-infinity when given, else ``inf``/``-inf`` with the unit.

    Examples
    --------
    >>> from fopid.runtime.sim.numtext import num
    >>> num(0.12345, ".3g", "s"), num(None, unit="s", none="not settled"), num(None, unit="dB", none="infinite")
    ('0.123 s', 'not settled', 'infinite')
    """
    u = f" {unit}" if unit else ""
    if v is None or isinstance(v, bool) or not isinstance(v, numbers.Real):
        return none if v is None else str(v)
    v = float(v)
    if math.isnan(v):
        return none
    if math.isinf(v):
        return inf if inf is not None else ("inf" if v > 0 else "-inf") + u
    return format(v, spec) + u
