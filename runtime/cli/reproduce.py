"""``fopid reproduce rojas|lino``: a paper's experiments and claims, with verdicts."""
from __future__ import annotations

from pathlib import Path

from .common import Choices


__all__ = ["run", "register"]

def run(args) -> int:
    args.out = args.out or f"out/reproduce-{args.paper}"
    if args.paper == "lino":
        from ..reproduce.lino import reproduce as reproduce_lino

        return reproduce_lino(Path(args.out))
    from ..reproduce.rojas import reproduce

    return reproduce(Path(args.out))


def register(sub) -> None:
    rp = sub.add_parser("reproduce", help="run a paper's experiments and write a report")
    rp.add_argument("paper", choices=Choices("fopid.runtime.reproduce", "PAPERS"), help="rojas: paper 000 (Rojas-Moreno & Jara-Sandoval); lino: paper 002 (Lino & Maione)")
    rp.add_argument("--out", default=None, help="output folder (default: out/reproduce-PAPER)")
    rp.set_defaults(func=run)
