"""Allowed ranges of numeric settings, stated once and used by the config schema and the
Python API alike, so that both refuse the same values with the same words."""
from __future__ import annotations

import math
from dataclasses import dataclass


__all__ = ["Bounds", "ECHO_LIMIT", "echo", "NOISE_STD"]

@dataclass(frozen=True)
class Bounds:
    """lo <= value <= hi (``lo_open``/``hi_open`` make an end strict; None: unbounded), in ``unit``."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    unit: str = ""

    def contains(self, v: float) -> bool:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (isinstance(v, float) and math.isnan(v)):
            return False  # (math.isnan of an int past 1e308 overflows)
        if self.lo is not None and (v < self.lo or (self.lo_open and v == self.lo)):
            return False
        return not (self.hi is not None and (v > self.hi or (self.hi_open and v == self.hi)))

    def text(self) -> str:
        u = f" {self.unit}" if self.unit and self.unit != "1" else ""
        if self.hi is None:
            return f"{'>' if self.lo_open else '>='} {self.lo:g}{u}"
        if self.lo is None:
            return f"{'<' if self.hi_open else '<='} {self.hi:g}{u}"
        return f"{self.lo:g} {'<' if self.lo_open else '<='} value {'<' if self.hi_open else '<='} {self.hi:g}{u}"

    def check(self, name: str, v: float) -> float:
        """``v``, or ``ValueError`` naming ``name`` and the allowed range."""
        if not self.contains(v):
            raise ValueError(f"{name}: {echo(v)} is out of range; allowed: {self.text()}")
        return v


#: Characters of a bad value that an error message repeats, at most (a 10^6-element list is 8 MB).
ECHO_LIMIT = 100


def echo(v, limit: int = ECHO_LIMIT) -> str:
    """``repr(v)`` for an error message, cut to ``limit`` characters with "…" and the full length."""
    if isinstance(v, int) and not isinstance(v, bool) and abs(v) > 10 ** limit:
        return f"an integer of about {int(v.bit_length() * 0.30103) + 1} digits"  # str() of it may be refused
    if isinstance(v, (list, tuple, dict)) and len(v) > limit:
        kind = type(v).__name__
        return f"{repr(v[:3] if not isinstance(v, dict) else dict(list(v.items())[:3]))[:limit]}… (a {kind} of {len(v)} items)"
    text = repr(v)
    return text if len(text) <= limit else f"{text[:limit]}… ({len(text)} characters)"


#: Standard deviation of the encoder noise [rad]: the config's ``io.noise_std_rad`` and ``--noise``.
NOISE_STD = Bounds(0.0, 1.0, unit="rad")
