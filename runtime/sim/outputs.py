"""Output folders and files that scripts read: checked before a run, strict JSON after it."""
from __future__ import annotations

import json
import math
from pathlib import Path

from .bounds import echo


def writable_folder(out: Path, option: str = "--out") -> Path:
    """Create ``out`` (if needed) and check that files can be written there; a clear error otherwise.

    Called before a run, so that a bad output folder loses no computed result."""
    out = Path(out)
    try:
        if out.exists() and not out.is_dir():
            raise ValueError(f"{option}: {echo(str(out))} exists and is not a folder")
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".fopid-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:  # also a path too long for the system
        raise ValueError(f"{option}: {echo(str(out))} is not a writable folder ({exc.strerror})") from None
    return out


def _first_non_finite(v, path: str):
    if isinstance(v, float) and not math.isfinite(v):
        return path or "(top level)"
    if isinstance(v, dict):
        return next((b for k, x in v.items() if (b := _first_non_finite(x, f"{path}.{k}" if path else str(k)))), None)
    if isinstance(v, (list, tuple)):
        return next((b for i, x in enumerate(v) if (b := _first_non_finite(x, f"{path}[{i}]"))), None)
    return None


def strict_json(out, indent: int | None = 2) -> str:
    """JSON with a clear error naming the first non-finite entry instead of bare NaN/Infinity
    (which is not JSON: ``json.loads`` of other languages refuses it)."""
    where = _first_non_finite(out, "")
    if where:
        raise ValueError(f"{where}: the result is not finite for these inputs (NaN or infinity)")
    return json.dumps(out, indent=indent, allow_nan=False)


def finite_or_none(v):
    """``v`` with every non-finite float replaced by None (JSON null), recursively: for results
    where infinity has a meaning (no crossing, an unbounded ratio) that the key's docs state."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: finite_or_none(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [finite_or_none(x) for x in v]
    return v


def _plain(v):
    """numpy scalars and arrays as Python numbers and lists (what ``json`` writes)."""
    import numpy as np

    if isinstance(v, np.ndarray):
        return [_plain(x) for x in v.tolist()]
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, Path):
        return str(v)
    return v


def json_text(out, indent: int | None = 2) -> str:
    """Strict JSON of a result: numpy values as numbers, every NaN or infinity as null (never the
    bare ``NaN``/``Infinity`` that Python writes by default and other languages refuse). The keys
    that may be null, and why, are listed in the README ("Outputs are strict JSON")."""
    return strict_json(finite_or_none(_plain(out)), indent)


def write_json(path: Path, out, indent: int | None = 2) -> Path:
    """Write :func:`json_text` of ``out`` (with a final newline) to ``path``."""
    Path(path).write_text(json_text(out, indent) + "\n")
    return Path(path)
