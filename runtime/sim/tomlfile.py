"""Reading TOML files (configs, sweep files) with errors that name the file, the line and the key.

The bytes come from the bounded reader (:mod:`fopid.runtime.sim.readfile`: a size limit per kind
of file, no device or FIFO).

``tomllib`` itself fails without naming a key on two inputs: arrays or inline tables nested
thousands deep (``RecursionError``) and integers of more than 4,300 digits (Python's
int-to-string limit, a ``ValueError``). Both are found again here by a small scanner of the text,
which reports the key they belong to; a mapping that is merely deep (from a sweep) is refused by
:func:`too_deep`.
"""
from __future__ import annotations

import re
import tomllib
from pathlib import Path

from .bounds import echo
from .readfile import NOUNS, read_text

__all__ = ["MAX_DEPTH", "MAX_DIGITS", "load_toml", "too_deep"]

#: Nesting of tables and lists, at most (a config's deepest key, ``io.joint_limits_rad[j][k]``, is 4 deep).
MAX_DEPTH = 16
#: Digits of a TOML integer, at most (Python's default int-to-string limit).
MAX_DIGITS = 4300

_KEY = re.compile(r'\s*((?:[A-Za-z0-9_-]+|"[^"\n]*"|\'[^\'\n]*\')(?:\s*\.\s*(?:[A-Za-z0-9_-]+|"[^"\n]*"|\'[^\'\n]*\'))*)\s*=')
_LONG_INT = re.compile(r"(?<![\w.])[+-]?\d[\d_]{%d,}" % MAX_DIGITS)


def _scan(text: str, stop):
    """Walk the TOML text outside strings and comments; call ``stop(pos, depth)`` at each
    bracket and at each value start; return (line, key) where it first returned True."""
    table, key, depth, i, n = "", "", 0, 0, len(text)
    line_start = True
    while i < n:
        c = text[i]
        if c == "\n":
            line_start = True
            i += 1
            continue
        if c in " \t\r":
            i += 1
            continue
        if c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        if line_start and depth == 0:
            line_start = False
            if c == "[":  # a table header
                j = text.find("\n", i)
                header = text[i:n if j < 0 else j].split("#")[0].strip()
                table = header.strip("[] ")
                key = ""
                i = n if j < 0 else j
                continue
            m = _KEY.match(text, i)
            if m:
                key = re.sub(r"\s+", "", m.group(1))
                i = m.end()
                if stop(i, depth):
                    break
                continue
        line_start = False
        if text.startswith(('"""', "'''"), i):
            j = text.find(text[i:i + 3], i + 3)
            i = n if j < 0 else j + 3
            continue
        if c in "\"'":
            j = i + 1
            while j < n and text[j] != c and text[j] != "\n":
                j += 2 if (c == '"' and text[j] == "\\") else 1
            i = j + 1
            continue
        if c in "[{":
            depth += 1
            if stop(i, depth):
                break
        elif c in "]}":
            depth = max(0, depth - 1)
        elif stop(i, depth):
            break
        i += 1
    else:
        return None
    return text.count("\n", 0, i) + 1, ".".join(x for x in (table, key) if x) or "(top level)"


def _locate_deep(text: str):
    return _scan(text, lambda i, d: d > MAX_DEPTH)


def _locate_long_int(text: str):
    return _scan(text, lambda i, d: _LONG_INT.match(text, i) is not None)


def load_toml(path: Path, what: str, error=ValueError, kind: str = "config") -> dict:
    """The TOML document at ``path``, a file of ``kind`` (its size limit:
    :data:`fopid.runtime.sim.readfile.LIMITS`); ``error(message)`` naming ``what`` (the file's
    role, e.g. ``config``) and the key otherwise. A document without a key (an empty file, or
    only comments) is refused: it would silently stand for every default."""
    path = Path(path)
    shown = echo(str(path))
    text = read_text(path, kind, error, what)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{what}: {shown} is not valid TOML: {exc}") from None
    except RecursionError:
        where = _locate_deep(text)
        at = f"{where[1]} (line {where[0]})" if where else "a value"
        raise error(f"{at}: nested deeper than {MAX_DEPTH} levels of lists and tables; allowed: at most "
                    f"{MAX_DEPTH} (in {what} {shown})") from None
    except ValueError as exc:  # an integer of more than 4,300 digits
        if "integer string conversion" not in str(exc):  # e.g. a date past its month's days
            raise error(f"{what}: {shown} is not valid TOML: {exc}") from None
        where = _locate_long_int(text)
        at = f"{where[1]} (line {where[0]})" if where else "an integer"
        raise error(f"{at}: an integer of more than {MAX_DIGITS} digits; allowed: numbers within the key's "
                    f"range (in {what} {shown})") from None
    if not doc:
        raise error(f"{what}: {shown} has no keys (empty, or only comments and blank lines); allowed: "
                    f"{NOUNS[kind]} with at least one key")
    return doc


def too_deep(v, path: str = "", depth: int = 0) -> str | None:
    """The path of the first value nested deeper than :data:`MAX_DEPTH` in a mapping, or None."""
    if depth > MAX_DEPTH:
        return path or "(top level)"
    if isinstance(v, dict):
        items = ((f"{path}.{k}" if path else str(k), x) for k, x in v.items())
    elif isinstance(v, list):
        items = ((f"{path}[{i}]", x) for i, x in enumerate(v))
    else:
        return None
    for p, x in items:
        if isinstance(x, (dict, list)) and (hit := too_deep(x, p, depth + 1)):
            return hit
    return None
