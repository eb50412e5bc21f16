"""``make derive``: write every generated file, or check the checked-in ones.

The output is a pure function of the inputs (``derive/`` sources, templates and
``parameters.toml``) and of the pinned SymPy and CasADi versions, all recorded
in ``generated/manifest.json``.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import casadi as ca
import sympy as sp

from . import controller_kernels, fo_kernels, manipulator_kernels, servo_kernels, tuning_kernels
from .codegen import CFLAGS, LIMITS, render

DERIVE_DIR = Path(__file__).resolve().parent
GENERATED_DIR = DERIVE_DIR.parent / "generated"

#: One entry per generated module: name -> function returning its files.
MODULES = {
    "manipulator": manipulator_kernels.files,
    "fo": fo_kernels.files,
    "controller": controller_kernels.files,
    "servo": servo_kernels.files,
    "tuning": tuning_kernels.files,
}
#: Modules whose C calls another module's C.
DEPENDS = {"controller": ["fo"]}


def inputs_hash() -> str:
    h = hashlib.sha256()
    for p in sorted(DERIVE_DIR.rglob("*")):
        if p.is_file() and "__pycache__" not in p.parts and p.suffix in (".py", ".j2", ".toml"):
            h.update(p.relative_to(DERIVE_DIR).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def derive_all(modules=None) -> dict[str, bytes]:
    """All generated files as ``{name: bytes}``, manifest included."""
    names = list(modules or MODULES)
    files: dict[str, bytes] = {}
    for name in names:
        files.update(MODULES[name]())
    ctx = dict(casadi_version=ca.__version__, sympy_version=sp.__version__, modules=names, cflags=CFLAGS, depends=DEPENDS,
               limits=LIMITS)
    files["fopid_status.h"] = render("fopid_status.h.j2", **ctx)
    files["fopid_pybind.h"] = render("fopid_pybind.h.j2", **ctx)
    files["_clib.py"] = render("_clib.py.j2", **ctx)
    files["__init__.py"] = render("__init__.py.j2", **ctx)
    manifest = {
        "generator": "fopid.derive",
        "inputs_sha256": inputs_hash(),
        "sympy_version": sp.__version__,
        "casadi_version": ca.__version__,
        "cflags": list(CFLAGS),
        "files": {k: hashlib.sha256(v).hexdigest() for k, v in sorted(files.items())},
    }
    files["manifest.json"] = (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode()
    return files


def write(files: dict[str, bytes], out: Path = GENERATED_DIR) -> list[str]:
    """Write files, remove stale generated ones; return the names that changed."""
    out.mkdir(parents=True, exist_ok=True)
    changed = []
    for name, data in files.items():
        path = out / name
        if not path.exists() or path.read_bytes() != data:
            path.write_bytes(data)
            changed.append(name)
    for path in out.iterdir():
        if path.is_file() and path.name not in files:
            path.unlink()
            changed.append(path.name)
    return changed


def differences(files: dict[str, bytes], out: Path = GENERATED_DIR) -> list[str]:
    """Names whose checked-in bytes differ from ``files`` (missing, changed or stale)."""
    diff = [n for n, d in files.items() if not (out / n).exists() or (out / n).read_bytes() != d]
    if out.exists():
        diff += [p.name for p in out.iterdir() if p.is_file() and p.name not in files]
    return sorted(diff)
