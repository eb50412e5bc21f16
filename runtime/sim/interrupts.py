"""Ctrl-C that cannot be lost: SIGINT raises KeyboardInterrupt as Python does, and is remembered, so
that one raised inside a finalizer or an importlib callback (Python prints "Exception ignored" and goes
on) still stops a long command at its next check (a sweep's chunk, a search's generation). One rule
for every command: ``fopid``'s main watches the whole command; long loops call :func:`check`.
"""
from __future__ import annotations

import contextlib
import signal
import threading

__all__ = ["CtrlC", "check", "watching"]


class CtrlC:
    """SIGINT raises KeyboardInterrupt and sets :attr:`seen` (only in the main thread, where signals
    are delivered, and not where SIGINT is ignored: a background job of a non-interactive shell)."""

    def __init__(self):
        self.seen = False
        self.previous = None
        if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
            self.previous = signal.signal(signal.SIGINT, self._handler)

    def _handler(self, signum, frame):
        self.seen = True
        raise KeyboardInterrupt

    def check(self) -> None:
        """Raise KeyboardInterrupt if a SIGINT came (also one swallowed where it was raised)."""
        if self.seen:
            raise KeyboardInterrupt

    def restore(self) -> None:
        if self.previous is not None:
            signal.signal(signal.SIGINT, self.previous)
            self.previous = None


_WATCHING: list[CtrlC] = []


def check() -> None:
    """Raise KeyboardInterrupt if a SIGINT came during the command being watched (no-op otherwise)."""
    for latch in _WATCHING:
        latch.check()


@contextlib.contextmanager
def watching():
    """Watch SIGINT for the block; a SIGINT swallowed in it raises KeyboardInterrupt when the block ends."""
    latch = CtrlC()
    _WATCHING.append(latch)
    try:
        yield latch
        latch.check()
    finally:
        _WATCHING.remove(latch)
        latch.restore()
