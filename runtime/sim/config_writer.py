"""The one writer of fopid's TOML files: every tuned.toml (``fopid tune spec``/``freq``/``relay``), the
identification's model.toml, config.toml and excitation.toml, and a sweep row's config.

The layout is that of the hand-written configs in configs/ (a test reproduces every one of them line
for line): a header comment, top-level keys, then each table as ``[table]``, a table inside a table as
``[table.sub]`` when it is one of :data:`SUBTABLES` (``[controller.operator]``), everything deeper as an
inline value, arrays on one line, arrays of tables as ``[[name]]``. Strings are TOML basic strings
with every control character escaped; a bare key is ASCII letters, digits, ``_`` and ``-`` only
(TOML 1.0), any other key is quoted. Files are written atomically (:func:`fopid.runtime.sim.outfolder.write_text`).
"""
from __future__ import annotations

import math
import numbers
import os
import re
from pathlib import Path

from .outfolder import write_text

__all__ = ["SUBTABLES", "rebased", "rebased_reference_file", "toml_text", "write_config"]

#: Tables inside a table written as ``[parent.name]`` sections rather than inline (the configs' style).
SUBTABLES = ("operator", "friction_compensation")

_BARE = re.compile(r"[A-Za-z0-9_-]+")
_ESCAPES = {"\\": "\\\\", '"': '\\"', "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


def _string(s: str) -> str:
    out = []
    for ch in s:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:  # TOML forbids raw control characters in a basic string
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _key(k) -> str:
    k = str(k)
    return k if _BARE.fullmatch(k) else _string(k)


def _value(v, where: str) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, numbers.Integral):
        return str(int(v))
    if isinstance(v, numbers.Real):
        v = float(v)  # a NumPy float prints as a plain number
        if not math.isfinite(v):
            raise ValueError(f"{where}: {v!r} is not a finite number (TOML configs hold finite numbers only)")
        return repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x, f"{where}[{i}]") for i, x in enumerate(v)) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x, f'{where}.{k}')}" for k, x in v.items()) + " }"
    raise ValueError(f"{where}: a {type(v).__name__} cannot be written to TOML; allowed: bool, int, float, str, "
                     "list, table")


def _is_table_array(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def toml_text(doc: dict, header: str = "") -> str:
    """The TOML text of ``doc`` in the layout of fopid's configs (module docstring).

    Parameters
    ----------
    doc : dict
        The document: str keys; values bool, int, float (finite), str, list, tuple or dict.
    header : str
        Text of the comment that opens the file, one ``#`` line per line of it ("" for none).

    Returns
    -------
    str
        The document; ``tomllib.loads`` of it equals ``doc`` (tuples read back as lists).

    Raises
    ------
    ValueError
        A non-finite number or a value of another type, naming its key (``controller.Kp[1]``).

    Examples
    --------
    >>> from fopid.runtime.sim.config_writer import toml_text
    >>> print(toml_text({"experiment": {"name": "a", "period": 0.001},
    ...                  "controller": {"Kp": [1.0, 2.0], "operator": {"order": 5}}}, "made by hand"), end="")
    # made by hand
    <BLANKLINE>
    [experiment]
    name = "a"
    period = 0.001
    <BLANKLINE>
    [controller]
    Kp = [1.0, 2.0]
    <BLANKLINE>
    [controller.operator]
    order = 5
    """
    out = ["# " + header.rstrip("\n").replace("\n", "\n# ") + "\n"] if header else []
    out += [f"{_key(k)} = {_value(v, str(k))}\n" for k, v in doc.items()
            if not isinstance(v, dict) and not _is_table_array(v)]

    def table(name: str, t: dict, array: bool = False):
        out.append(("\n" if out else "") + (f"[[{name}]]\n" if array else f"[{name}]\n"))
        subs = {}
        for k, v in t.items():
            if k in SUBTABLES and isinstance(v, dict) and not array:
                subs[k] = v
            else:
                out.append(f"{_key(k)} = {_value(v, f'{name}.{k}')}\n")
        for k, v in subs.items():
            table(f"{name}.{_key(k)}", v)

    for k, v in doc.items():
        if isinstance(v, dict):
            table(_key(k), v)
        elif _is_table_array(v):
            for item in v:
                table(_key(k), item, array=True)
    return "".join(out)


def rebased(doc: dict, source_dir, target_dir) -> dict:
    """``doc`` with its model path (``experiment.model``) made relative to ``target_dir`` instead of
    ``source_dir``: a config's relative path is read from the config's own folder, so a config
    written elsewhere must point to the same model file. A shipped model's name, an absolute path
    and a path that names no file are kept as written.

    Parameters
    ----------
    doc : dict
        A config document (not changed; a changed copy is returned).
    source_dir, target_dir : str or Path
        The folder of the config ``doc`` was read from, and that of the file it is written to.

    Returns
    -------
    dict
        ``doc``, or a copy with ``experiment.model`` re-based.
    """
    from .models import SHIPPED

    ex = doc.get("experiment")
    model = ex.get("model") if isinstance(ex, dict) else None
    if not isinstance(model, str) or not model or model in SHIPPED or Path(model).is_absolute():
        return doc
    file = Path(source_dir) / model
    if not file.exists():
        return doc
    return {**doc, "experiment": {**ex, "model": os.path.relpath(file.resolve(), Path(target_dir).resolve())}}


def rebased_reference_file(doc: dict, source_dir, target_dir) -> dict:
    """``doc`` with a relative ``reference.file`` (a csv reference, relative to its config) re-based from
    ``source_dir`` to ``target_dir``, as :func:`rebased` does the model path; kept when it names no file."""
    ref = doc.get("reference")
    file = ref.get("file") if isinstance(ref, dict) else None
    if not isinstance(file, str) or not file or Path(file).is_absolute() or not (Path(source_dir) / file).exists():
        return doc
    return {**doc, "reference": {**ref, "file": os.path.relpath((Path(source_dir) / file).resolve(),
                                                                 Path(target_dir).resolve())}}


def write_config(path, doc: dict, header: str = "", source_dir=None) -> Path:
    """Write :func:`toml_text` of ``doc`` at ``path`` atomically (a reader never sees half a file).

    Parameters
    ----------
    path : str or Path
        The file to write; its folder is created when missing.
    doc : dict
        The document (:func:`toml_text`).
    header : str
        Text of the opening comment (:func:`toml_text`).
    source_dir : str or Path, optional
        The folder of the config ``doc`` came from: its relative model path is re-based to ``path``'s
        folder (:func:`rebased`), so that the written file runs in ``fopid simulate`` from anywhere.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        A value TOML cannot hold (:func:`toml_text`).
    """
    if source_dir is not None:
        doc = rebased(doc, source_dir, Path(os.path.abspath(path)).parent)
        doc = rebased_reference_file(doc, source_dir, Path(os.path.abspath(path)).parent)
    return write_text(Path(path), toml_text(doc, header))
