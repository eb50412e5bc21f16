"""The shipped configs and sweep files: ``configs/`` and ``sweeps/`` of the source tree, installed
with the wheel as the data packages ``fopid.configs`` and ``fopid.sweeps``.

A file of that name in the working folder's ``configs/`` (or ``sweeps/``) wins, so that a user
who edits a copy in a clone runs the copy.
"""
from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["DEFAULT_CONFIG", "DEFAULT_MODEL", "shipped_config", "shipped_sweep", "shipped_configs"]

# The defaults of the runtime, one home each (a config, the CLI and the open loop read them here).
#: The config that ``fopid simulate`` (and ``make run``) runs without one: paper 000's FOPD.
DEFAULT_CONFIG = "rojas_fopd"
#: The model a config without ``experiment.model`` runs, and the open loop's and the linearization's
#: without ``--model`` (paper 000's manipulator).
DEFAULT_MODEL = "rojas3dof"


def _folder(package: str) -> Path:
    return Path(str(resources.files(package)))


def shipped_config(name: str = DEFAULT_CONFIG) -> Path:
    """A shipped config by name: ``configs/NAME.toml`` of the working folder if there, else fopid's."""
    local = Path("configs") / f"{name}.toml"
    return local if local.exists() else _folder("fopid.configs") / f"{name}.toml"


def shipped_sweep(name: str) -> Path:
    """A shipped sweep file by name: ``sweeps/NAME.toml`` of the working folder if there, else fopid's."""
    local = Path("sweeps") / f"{name}.toml"
    return local if local.exists() else _folder("fopid.sweeps") / f"{name}.toml"


def shipped_configs() -> list[Path]:
    """Every shipped config, sorted by name."""
    return sorted(_folder("fopid.configs").glob("*.toml"))
