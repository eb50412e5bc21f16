"""``make derive``: write every generated file, or check the checked-in ones.

The pipeline reads the generators' descriptions (:mod:`fopid.derive.generators`): it derives the
fixed modules (:data:`~fopid.derive.generators.MODULES`) in order, each shipped model's module and
regressor (:data:`~fopid.derive.generators.CHAIN`, :data:`~fopid.derive.generators.REGRESSOR`),
then the package files (:data:`~fopid.derive.generators.PACKAGE`) with the modules' dependencies.

The output is a pure function of the inputs (``derive/`` sources, templates and
``sources/parameters.toml``) and of the pinned SymPy and CasADi versions, all recorded
in ``generated/manifest.json``.
"""
from __future__ import annotations

import hashlib
import importlib
import json
from pathlib import Path

import casadi as ca
import sympy as sp

from .codegen import CFLAGS
from .generators import CHAIN, DEPENDS, MODULES as DESCRIPTIONS, PACKAGE, REGRESSOR
from .model_reader import load
from .sources.model_file import read_toml
from .symbolic.chain import ChainModel

__all__ = ["DERIVE_DIR", "GENERATED_DIR", "MODELS_DIR", "MODULES", "SUBFOLDERS", "derive_all", "derive_model",
           "differences", "inputs_hash", "model_files", "previous_files", "shipped_models", "write"]

DERIVE_DIR = Path(__file__).resolve().parent
GENERATED_DIR = DERIVE_DIR.parent / "generated"
#: The shipped model files (``fopid.models``): each is derived into generated/ as a module.
MODELS_DIR = Path(importlib.import_module("fopid.models").__file__).resolve().parent

#: The fixed generated modules by name (their descriptions, :data:`fopid.derive.generators.MODULES`).
MODULES = {m.name: m for m in DESCRIPTIONS}


def shipped_models() -> dict[str, Path]:
    """Module name -> model file of every shipped model (``models/*.toml``)."""
    return {p.stem: p for p in sorted(MODELS_DIR.glob("*.toml"))}


def model_files(path: Path, module: str | None = None) -> dict[str, bytes]:
    """Generated files of one model file (TOML or URDF): its module and its identification regressor
    (``regressor_<module>``, :mod:`fopid.derive.generators.regressor`)."""
    model = ChainModel(load(path))
    module = module or model.desc.name
    return {**CHAIN.files(model, module, model=module),
            **REGRESSOR.files(model, REGRESSOR.module_name(module), model=module)}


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
    """All generated files as ``{name: bytes}``, manifest included (``modules``: only these fixed modules
    by name, without the shipped models)."""
    names = list(modules or MODULES)
    files: dict[str, bytes] = {}
    for name in names:
        files.update(MODULES[name].files())
    if modules is None:
        for name, path in shipped_models().items():
            files.update(model_files(path, name))
        names += list(shipped_models())
    depends = {**DEPENDS, **{m: list(CHAIN.depends) for m in shipped_models()}} if modules is None else DEPENDS
    files.update(PACKAGE.files(names, depends))
    manifest = {
        "generator": "fopid.derive",
        "inputs_sha256": inputs_hash(),
        "sympy_version": sp.__version__,
        "casadi_version": ca.__version__,
        "cflags": list(CFLAGS),
        "models": list(shipped_models()) if modules is None else [],
        # from the generators' descriptions: each module derived, and the modules its C calls
        "modules": {name: depends.get(name, []) for name in names},
        "files": {k: hashlib.sha256(v).hexdigest() for k, v in sorted(files.items())},
    }
    files["manifest.json"] = (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode()
    return files


def derive_model(path: Path) -> dict[str, bytes]:
    """The generated folder of a user's model: the same kinds of files as generated/ (CasADi C,
    plain C API, binding, Python API) and a manifest with the model file's hash."""
    path = Path(path)
    name = load(path).name
    files = model_files(path, name)
    sources = [path]
    if path.suffix.lower() != ".urdf":
        urdf = read_toml(path).get("model", {}).get("urdf")
        if urdf:
            sources.append(path.parent / urdf)
    manifest = {
        "generator": "fopid.derive", "model": name, "module": name, "depends": list(CHAIN.depends),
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
