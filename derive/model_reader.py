"""Reading a model from its file: a TOML model file (:mod:`fopid.derive.sources.model_file`) or a URDF
(:mod:`fopid.derive.sources.urdf`, with the TOML motor table of ``model.urdf`` or none for a bare URDF).

The one entry point of the derive stage for a model on disk; the two formats import the shared
description from ``model_file`` and nothing imports back (no circle). It sits above the
subpackages: a model may not take a name of ``generated/`` that a generator's description claims
(:data:`fopid.derive.generators.RESERVED_NAMES`).
"""
from __future__ import annotations

import keyword
import re
from pathlib import Path

from pydantic import ValidationError

from .generators import RESERVED_NAMES
from .sources.model_file import (NAME, NAME_RULE, ChainDescription, ModelError, ModelFile, check_name, describe,
                                 friction_table, read_toml, schema_error)
from .sources.urdf import chain_from_urdf

__all__ = ["RESERVED_NAMES", "check_model_name", "load", "name_from"]


def check_model_name(value, where: str = "model.name") -> str:
    """A model's name: a name (:func:`~fopid.derive.sources.model_file.check_name`), none of
    :data:`RESERVED_NAMES`, no Python keyword; a ModelError otherwise."""
    check_name(value, where)
    if value in RESERVED_NAMES:
        raise ModelError(f"{where}: {value!r} is the name of one of fopid's own generated modules; allowed: any "
                         f"other name ({NAME_RULE}; not {', '.join(RESERVED_NAMES)} or a Python keyword)")
    if keyword.iskeyword(value) or keyword.issoftkeyword(value):
        raise ModelError(f"{where}: {value!r} is a Python keyword; allowed: any other name ({NAME_RULE})")
    return value


def load(path) -> ChainDescription:
    """Read a model: a TOML model file, or a URDF (torque-driven joints, no motor table)."""
    path = Path(path)
    if path.suffix.lower() == ".urdf":
        return chain_from_urdf(path, ModelFile.model_validate({"model": {"name": name_from(path)}}), path)
    data = read_toml(path)
    try:
        mf = ModelFile.model_validate(data)
    except ValidationError as exc:
        raise schema_error(exc) from None
    check_model_name(mf.model.name)
    if mf.model.urdf is not None:
        if mf.joints:
            raise ModelError("joints: a model with model.urdf takes its joints from the URDF; remove [[joints]]")
        d = chain_from_urdf(path.parent / mf.model.urdf, mf, path)
    else:
        if mf.motors:
            raise ModelError("motors: only for model.urdf models; give each joint its [joints.motor]")
        d = describe(mf, str(path))
    d.friction = friction_table(mf.friction, len(d.joints))
    return d


def name_from(path: Path) -> str:
    """The model name of a bare URDF: its file name made a valid, unreserved name."""
    stem = re.sub(r"_+", "_", re.sub(r"[^A-Za-z0-9_]", "_", path.stem))[:40]
    if not re.match(NAME, stem) or stem in RESERVED_NAMES or keyword.iskeyword(stem) or keyword.issoftkeyword(stem):
        stem = ("model_" + stem.strip("_"))[:40].rstrip("_") if stem.strip("_") else "model"
    return stem
