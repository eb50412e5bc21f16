"""``fopid`` (the console script) and ``python -m fopid.runtime``: the command line.

The entry is outside ``fopid.runtime.cli`` so that a Ctrl-C while the command line's modules are
imported (NumPy and the capabilities, about 0.25 s) ends as an interrupt of a running command does:
one line, exit 130, no traceback (nothing is written before the imports end).
"""
from __future__ import annotations

import sys

__all__ = ["main"]


def main() -> int:
    """Run ``fopid`` with ``sys.argv``; returns the exit code (130 after Ctrl-C)."""
    try:
        from .cli import main as cli_main

        return cli_main()
    except KeyboardInterrupt:  # before the command's own handling (parsing, the first imports): nothing written
        print("fopid: interrupted (Ctrl-C) while starting; nothing written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
