"""``make derive``: write every generated file, or check the checked-in ones.

The output is a pure function of the inputs (``derive/`` sources, templates and
``parameters.toml``) and of the pinned SymPy and CasADi versions, all recorded
in ``generated/manifest.json``.
"""
from __future__ import annotations

import hashlib
import importlib
import json
from pathlib import Path

import casadi as ca
import sympy as sp

from .generators import controller as controller_kernels, fo as fo_kernels, loop as loop_kernels
from .generators import manipulator as manipulator_kernels, metrics as metrics_kernels, servo as servo_kernels
from .generators import servoio as servoio_kernels, tuning as tuning_kernels
from .codegen import CFLAGS, LIMITS, STATUS_CODES, render

DERIVE_DIR = Path(__file__).resolve().parent
GENERATED_DIR = DERIVE_DIR.parent / "generated"
#: The shipped model files (``fopid.models``): each is derived into generated/ as a module.
MODELS_DIR = Path(importlib.import_module("fopid.models").__file__).resolve().parent

#: One entry per generated module: name -> function returning its files.
MODULES = {
    "manipulator": manipulator_kernels.files,
    "fo": fo_kernels.files,
    "controller": controller_kernels.files,
    "servo": servo_kernels.files,
    "servoio": servoio_kernels.files,
    "metrics": metrics_kernels.files,
    "tuning": tuning_kernels.files,
    "loop": loop_kernels.files,  # no C module: loop.py and the standalone program sim/sim_main.c
}
def shipped_models() -> dict[str, Path]:
    """Module name -> model file of every shipped model (``models/*.toml``)."""
    return {p.stem: p for p in sorted(MODELS_DIR.glob("*.toml"))}


def model_files(path: Path, module: str | None = None) -> dict[str, bytes]:
    """Generated files of one model file (TOML or URDF): its module and its identification regressor
    (``regressor_<module>``, :mod:`fopid.derive.regressor_kernels`)."""
    from .symbolic.chain import ChainModel
    from .generators.chain import files
    from .model_reader import load
    from .generators import regressor as regressor_kernels

    model = ChainModel(load(path))
    return {**files(model, module), **regressor_kernels.files(model, "regressor_" + (module or model.desc.name))}


#: Modules whose C calls another module's C.
DEPENDS = {"controller": ["fo"]}
#: What every chain model's C calls (its closed-loop kernel).
CHAIN_DEPENDS = ["controller", "servoio", "metrics"]


def inputs_hash(extra: list[Path] = ()) -> str:
    h = hashlib.sha256()
    for p in sorted(DERIVE_DIR.rglob("*")):
        if p.is_file() and "__pycache__" not in p.parts and p.suffix in (".py", ".j2", ".toml"):
            h.update(p.relative_to(DERIVE_DIR).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    for p in (list(extra) if extra else sorted(MODELS_DIR.glob("*"))):
        if p.is_file():
            h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def derive_all(modules=None) -> dict[str, bytes]:
    """All generated files as ``{name: bytes}``, manifest included."""
    names = list(modules or MODULES)
    files: dict[str, bytes] = {}
    for name in names:
        files.update(MODULES[name]())
    if modules is None:
        for name, path in shipped_models().items():
            files.update(model_files(path, name))
        names += list(shipped_models())
    depends = {**DEPENDS, **{m: CHAIN_DEPENDS for m in shipped_models()}} if modules is None else DEPENDS
    ctx = dict(casadi_version=ca.__version__, sympy_version=sp.__version__, modules=names, cflags=CFLAGS, depends=depends,
               limits=LIMITS, status_codes=STATUS_CODES, stop_codes=loop_kernels.STOP_CODES, status_size=len(loop_kernels.STATUS_FIELDS))
    files["fopid_status.h"] = render("package/fopid_status.h.j2", **ctx)
    files["fopid_pybind.h"] = render("package/fopid_pybind.h.j2", **ctx)
    files["_clib.py"] = render("package/_clib.py.j2", **ctx)
    files["__init__.py"] = render("package/__init__.py.j2", **ctx)
    manifest = {
        "generator": "fopid.derive",
        "inputs_sha256": inputs_hash(),
        "sympy_version": sp.__version__,
        "casadi_version": ca.__version__,
        "cflags": list(CFLAGS),
        "models": list(shipped_models()) if modules is None else [],
        "files": {k: hashlib.sha256(v).hexdigest() for k, v in sorted(files.items())},
    }
    files["manifest.json"] = (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode()
    return files


def derive_model(path: Path) -> dict[str, bytes]:
    """The generated folder of a user's model: the same kinds of files as generated/ (CasADi C,
    plain C API, binding, Python API) and a manifest with the model file's hash."""
    from .model_reader import load

    path = Path(path)
    name = load(path).name
    files = model_files(path, name)
    sources = [path]
    from .sources.model_file import read_toml
    if path.suffix.lower() != ".urdf":
        urdf = read_toml(path).get("model", {}).get("urdf")
        if urdf:
            sources.append(path.parent / urdf)
    manifest = {
        "generator": "fopid.derive", "model": name, "module": name, "depends": CHAIN_DEPENDS,
        "model_files": {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sources},
        "inputs_sha256": inputs_hash(sources), "sympy_version": sp.__version__, "casadi_version": ca.__version__,
        "cflags": list(CFLAGS), "files": {k: hashlib.sha256(v).hexdigest() for k, v in sorted(files.items())},
    }
    files["manifest.json"] = (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode()
    return files


#: Folders of generated/ that hold files, not modules: the export's law kernels, the standalone program.
SUBFOLDERS = ("export", "sim")


def _existing(out: Path, prune: str | None) -> list[str]:
    """Names (relative to ``out``) of the files there that count as generated. ``prune``: in a user's
    folder, only files named ``<prune>_*`` or ``<prune>.py``."""
    if not out.exists():
        return []
    names = [p.name for p in out.iterdir() if p.is_file()
             and (prune is None or p.name.startswith(prune + "_") or p.name == prune + ".py")]
    if prune is None:
        names += [f"{d}/{p.name}" for d in SUBFOLDERS if (out / d).is_dir() for p in (out / d).iterdir() if p.is_file()]
    return names


def previous_files(out: Path) -> list[str]:
    """The files that the manifest of a user's model folder ``out`` lists (another model's, or an older
    derivation's): cleared before a derivation into it, so that its manifest lists exactly what is there."""
    from fopid.runtime.sim.outfolder import read_json_nofollow

    manifest = read_json_nofollow(Path(out) / "manifest.json")
    listed = manifest.get("files") if isinstance(manifest, dict) else None
    return [n for n in listed if isinstance(n, str)] if isinstance(listed, dict) else []


def write(files: dict[str, bytes], out: Path = GENERATED_DIR, prune: str | None = None) -> list[str]:
    """Write files, remove stale generated ones; return the names that changed. ``prune``: in a
    user's folder, only files named ``<prune>_*`` or ``<prune>.py`` count as generated, and the files
    its previous manifest listed that ``files`` has not are removed. Each file is written atomically
    (a temporary name renamed into place: never through a link planted at its name)."""
    from fopid.runtime.sim.outfolder import remove_listed, write_bytes

    changed = []
    if prune is not None:
        changed += remove_listed(out, [n for n in previous_files(out) if n not in files])
    for name, data in files.items():
        path = out / name
        if path.is_symlink() or not path.exists() or path.read_bytes() != data:
            write_bytes(path, data)
            changed.append(name)
    for name in _existing(out, prune):
        if name not in files:
            (out / name).unlink()
            changed.append(name)
    return changed


def differences(files: dict[str, bytes], out: Path = GENERATED_DIR, prune: str | None = None) -> list[str]:
    """Names whose checked-in bytes differ from ``files`` (missing, changed or stale)."""
    diff = [n for n, d in files.items() if not (out / n).exists() or (out / n).read_bytes() != d]
    diff += [n for n in _existing(out, prune) if n not in files]
    return sorted(diff)
