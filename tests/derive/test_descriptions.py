"""The generators' descriptions (fopid.derive.generators: one ``Module`` per generated module) against
what is on disk: the checked-in generated/ folder, the templates folder and the C's own #include
lines are the independent references; nothing here is derived (fast)."""
from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from fopid.derive.codegen import TEMPLATES
from fopid.derive.generators import (CHAIN, DEPENDS, DESCRIPTIONS, MODULES, PACKAGE, REGRESSOR, RESERVED_NAMES,
                                     Module)

ROOT = Path(__file__).resolve().parents[2]
GENERATED = ROOT / "generated"
SHIPPED = sorted(p.stem for p in (ROOT / "models").glob("*.toml"))


def test_the_descriptions_declare_exactly_the_files_of_generated():
    on_disk = {p.relative_to(GENERATED).as_posix() for p in GENERATED.rglob("*")
               if p.is_file() and "__pycache__" not in p.parts}
    declared = {out for m in MODULES for out in m.outputs()} | set(PACKAGE.outputs()) | {"manifest.json"}
    declared |= {out for model in SHIPPED for m in (CHAIN, REGRESSOR) for out in m.outputs(model)}
    assert sorted(on_disk - declared) == [] and sorted(declared - on_disk) == []


def test_every_template_is_in_a_description_and_every_listed_one_exists():
    on_disk = {p.relative_to(TEMPLATES).as_posix() for p in TEMPLATES.rglob("*.j2")}
    listed = {t for m in DESCRIPTIONS for t in m.templates}
    # control_law.j2: macros imported by the fo and controller templates, never rendered by itself
    assert sorted(on_disk - listed) == ["control_law.j2"]
    assert sorted(listed - on_disk) == []
    # a group folder holds one generator's templates (module/: the C API every module shares)
    for m in DESCRIPTIONS:
        groups = {t.split("/")[0] for t in m.templates} - {"module"}
        assert len(groups) <= 1, (m.name, groups)


def _included_modules(module: str) -> set[str]:
    text = "".join((GENERATED / f"{module}_{part}").read_text() for part in ("api.c", "api.h"))
    return {m for m in re.findall(r'#include "(\w+)_api\.h"', text) if m != module}


@pytest.mark.parametrize("module", [m.name for m in MODULES if (GENERATED / f"{m.name}_api.c").exists()] + SHIPPED)
def test_depends_are_the_modules_whose_headers_the_c_includes(module):
    """The C of a module includes the API header of exactly the modules its description depends on."""
    depends = set(CHAIN.depends) if module in SHIPPED else set(DEPENDS.get(module, ()))
    assert _included_modules(module) == depends
    # the manifest records them (read from the descriptions) for every module it lists
    assert set(json.loads((GENERATED / "manifest.json").read_text())["modules"][module]) == depends


def test_every_name_of_generated_is_reserved():
    """A model named like a module or a folder of generated/ would overwrite it: all are reserved."""
    stems = {p.name.split("_api.")[0] for p in GENERATED.glob("*_api.c")} | {p.stem for p in GENERATED.glob("*.py")}
    fixed = stems - set(SHIPPED) - {f"regressor_{m}" for m in SHIPPED} - {"__init__", "_clib"}
    folders = {p.name for p in GENERATED.iterdir() if p.is_dir() and p.name != "__pycache__"}
    assert fixed | folders | {"fopid"} == set(RESERVED_NAMES)


def _toy(build) -> Module:
    return Module(name="toy", summary="a toy", templates={"tuning/tuning.py.j2": "{module}.py"}, build=build,
                  casadi=False)


def test_a_generator_that_writes_an_undeclared_file_is_refused():
    toy = _toy(lambda: {"toy.py": b"", "toy_extra.c": b""})
    with pytest.raises(RuntimeError, match=r"module toy: its generator wrote .*'toy_extra.c'.* declares \['toy.py'\]"):
        toy.files()
    assert _toy(lambda: {"toy.py": b"x"}).files() == {"toy.py": b"x"}


def test_a_template_outside_the_description_is_refused():
    with pytest.raises(KeyError, match="template fo/fo.py.j2 is not in its description"):
        _toy(dict).render("fo/fo.py.j2")


def test_a_per_model_description_names_its_module_after_the_model():
    assert REGRESSOR.module_name("planar2") == "regressor_planar2"
    assert "regressor_planar2_casadi.c" in REGRESSOR.outputs("planar2")
    assert CHAIN.claims == () and REGRESSOR.claims == ()  # a model may be named "chain" or "regressor"
    with pytest.raises(ValueError, match="needs the model's name"):
        CHAIN.outputs()
