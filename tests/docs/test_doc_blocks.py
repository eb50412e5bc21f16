"""Every fenced ```python block of the README and docs/*.md runs (issue 16, item 13), the blocks of one
file in order in one namespace, in a temporary folder; and docs/configs.md documents every key of
the config schema (taken from the pydantic models, so that the docs and the schema cannot drift),
docs/models.md every key of a model file's link inertia."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def python_blocks(path: Path) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", path.read_text(), re.M | re.S)


@pytest.mark.parametrize("path", [p for p in DOCS if python_blocks(p)], ids=lambda p: p.name)
@pytest.mark.slow
def test_python_blocks_run(path, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    ns: dict = {"__name__": f"doc_{path.stem}"}
    for i, block in enumerate(python_blocks(path)):
        try:
            exec(compile(block, f"{path.name}, python block {i + 1}", "exec"), ns)
        except Exception as exc:  # noqa: BLE001 - report which block
            raise AssertionError(f"{path.name}, python block {i + 1} fails: {type(exc).__name__}: {exc}") from exc


def schema_keys() -> set[str]:
    from pydantic import BaseModel

    from fopid.runtime.sim.config import schema_for
    from fopid.runtime.sim.models import load_model

    root = schema_for(load_model("rojas3dof"))
    keys = set()
    for section, field in root.model_fields.items():
        if section == "plant":
            continue  # the model's parameters: listed per model by the docs, checked below
        ann = field.annotation
        cls = ann if isinstance(ann, type) and issubclass(ann, BaseModel) else None
        if section == "faults":
            from fopid.runtime.sim.config import FaultSection as cls  # noqa: N813
        for k, f in cls.model_fields.items():
            sub = f.annotation
            if isinstance(sub, type) and issubclass(sub, BaseModel):
                keys |= {f"{section}.{k}.{kk}" for kk in sub.model_fields}
            else:
                keys.add(f"{section}.{k}")
    return keys


def test_every_config_key_is_documented():
    text = (ROOT / "docs" / "configs.md").read_text()
    documented = set(re.findall(r"`([a-z]+(?:\.[A-Za-z0-9_]+)+)`", text))
    missing = sorted(k for k in schema_keys() if k not in documented)
    assert not missing, f"docs/configs.md does not document: {missing}"
    from fopid.runtime.sim.models import load_model

    for name in ("rojas3dof", "planar2"):  # [plant]: every parameter of the shipped models named
        m = load_model(name)
        assert all(f"`plant.{k}`" in text or f"`{k}`" in text for k in m.PARAMETER_NAMES), name


def test_every_inertia_key_of_a_model_file_is_documented():
    from fopid.derive.sources.model_file import Inertia

    text = (ROOT / "docs" / "models.md").read_text()
    assert all(f"`{k}`" in text or f"{k} =" in text for k in Inertia.model_fields), list(Inertia.model_fields)
