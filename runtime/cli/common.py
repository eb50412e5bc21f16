"""What several command groups share: the default config, option parsing helpers."""
from __future__ import annotations

from pathlib import Path

from ..sim.shipped import DEFAULT_CONFIG, shipped_config

#: How the default config is named in help texts.
DEFAULT_CONFIG_HELP = f"configs/{DEFAULT_CONFIG}.toml"


class Interrupted(KeyboardInterrupt):
    """Ctrl-C, with the line to print (a command that says what it kept, e.g. the sweep's chunks)."""


def interrupted_line(exc: KeyboardInterrupt, folders) -> str:
    """The one line a command stopped by Ctrl-C prints (exit 130): what is left of its output."""
    if isinstance(exc, Interrupted) and exc.args:
        return f"fopid: {exc.args[0]}"
    from ..sim.outfolder import MARKER

    written = [str(f.path) for f in folders if f.written]
    if written:
        return (f"fopid: interrupted (Ctrl-C); {', '.join(written)} left incomplete (its {MARKER} says "
                "\"complete\": false); run the command again")
    return "fopid: interrupted (Ctrl-C); nothing written"


def config_or_default(config: str | None) -> Path:
    """The CONFIG argument, or the shipped default (paper 000's FOPD) when none is given."""
    return Path(config) if config else shipped_config(DEFAULT_CONFIG)


def floats(text: str, option: str) -> list[float]:
    """A comma-separated list of numbers given to ``option``."""
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise ValueError(f"{option}: {text!r} is not a comma-separated list of numbers") from None


class Choices:
    """An option's allowed values, read from the capability's own table on first use (argparse
    asks only when the option is given or its help shown), so that ``fopid`` starts without
    importing every capability and no choice list is retyped here."""

    def __init__(self, module: str, name: str):
        self._where = (module, name)
        self._values = None

    def _load(self) -> tuple:
        if self._values is None:
            import importlib

            module, name = self._where
            self._values = tuple(getattr(importlib.import_module(module), name))
        return self._values

    def __contains__(self, value) -> bool:
        return value in self._load()

    def __iter__(self):
        return iter(self._load())

    def __len__(self) -> int:
        return len(self._load())
