"""Files that scripts read: strict JSON (the folders they are written into: :mod:`.outfolder`)."""
from __future__ import annotations

import json
import math
from pathlib import Path

from .outfolder import write_text


__all__ = ["strict_json", "finite_or_none", "to_python", "json_text", "write_json"]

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


def to_python(v):
    """numpy scalars and arrays as Python numbers and lists, recursively (what ``json``, TOML and
    pydantic take); non-finite values are kept (:func:`finite_or_none` drops them for JSON)."""
    import numpy as np

    if isinstance(v, np.ndarray):
        return [to_python(x) for x in v.tolist()]
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, dict):
        return {k: to_python(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [to_python(x) for x in v]
    if isinstance(v, Path):
        return str(v)
    return v


def json_text(out, indent: int | None = 2) -> str:
    """Strict JSON of a result: numpy values as numbers, every NaN or infinity as null (never the
    bare ``NaN``/``Infinity`` that Python writes by default and other languages refuse). The keys
    that may be null, and why, are listed in docs/simulate.md ("Strict JSON")."""
    return strict_json(finite_or_none(to_python(out)), indent)


def write_json(path: Path, out, indent: int | None = 2) -> Path:
    """Write :func:`json_text` of ``out`` (with a final newline) to ``path``."""
    write_text(path, json_text(out, indent) + "\n")  # atomic, never through a link
    return Path(path)
