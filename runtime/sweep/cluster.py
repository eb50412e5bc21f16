"""The Dask client of a sweep or a design: a local cluster of a checked size, or a scheduler address
reached within a timeout; Ctrl-C reaches this process only, never the local workers.

Limits (README, "Sweeps and Monte Carlo"): 1 to :func:`max_workers` local workers (4 per core, at
most 64: each worker is a process with its own open files and a copy of the compiled kernel; past
that the machine runs out of file descriptors long before it runs faster); a scheduler must answer
within ``--connect-timeout`` seconds (default :data:`CONNECT_TIMEOUT_S`).
"""
from __future__ import annotations

import contextlib
import logging
import math
import os
import signal

from ..sim.bounds import echo

#: Seconds to wait for a scheduler at ``--scheduler`` (a dead address fails after this).
CONNECT_TIMEOUT_S = 10.0
#: Longest ``--connect-timeout`` accepted [s].
MAX_CONNECT_TIMEOUT_S = 600.0
#: Absolute cap on local workers, whatever the cores.
WORKER_CAP = 64


def max_workers() -> int:
    """Local workers allowed on this machine: 4 per core, at most :data:`WORKER_CAP`."""
    return min(WORKER_CAP, 4 * (os.cpu_count() or 1))


def check_workers(workers, option: str = "--workers") -> int:
    """``workers`` (None: one per core) as a checked count; ValueError naming ``option`` otherwise."""
    if workers is None:
        return os.cpu_count() or 1
    cap = max_workers()
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= cap:
        raise ValueError(f"{option}: {workers!r} is out of range; allowed: 1 .. {cap} (4 per core, at most "
                         f"{WORKER_CAP})")
    return workers


def check_timeout(seconds, option: str = "--connect-timeout") -> float:
    if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and 0 < seconds <= MAX_CONNECT_TIMEOUT_S):
        raise ValueError(f"{option}: {seconds!r} is out of range; allowed: 0 < seconds <= {MAX_CONNECT_TIMEOUT_S:g}")
    return float(seconds)


@contextlib.contextmanager
def _quiet_dask():
    """distributed logs a connection failure with a traceback of its own; the error we raise says it."""
    loggers = [logging.getLogger(n) for n in ("distributed", "distributed.comm", "distributed.client",
                                               "distributed.core", "tornado", "asyncio")]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for lg, lv in zip(loggers, levels):
            lg.setLevel(lv)


def _probe(scheduler: str, timeout_s: float, option: str) -> None:
    """Check that a Dask scheduler listens at a ``tcp://`` address before the client tries: a Dask
    server speaks first, an 8-byte message length of its handshake (small). A service that says
    nothing (an HTTP server waits for a request: the client would wait forever) or something else
    (the client would allocate its "length": MemoryError) is refused here, within ``timeout_s``."""
    import socket
    import struct
    import time

    scheme, _, rest = scheduler.rpartition("://")
    if scheme not in ("", "tcp"):
        return  # tls://, ucx://, inproc://: left to the client and its timeout
    host, _, port = rest.rpartition(":")
    host = host.strip("[]")
    if not host or not port.isdigit():
        raise ValueError(f"{option}: {echo(scheduler)} is not an address; allowed: tcp://HOST:PORT")
    deadline = time.monotonic() + timeout_s
    try:
        with socket.create_connection((host, int(port)), timeout=timeout_s) as sock:
            head = b""
            while len(head) < 8:
                sock.settimeout(max(0.01, deadline - time.monotonic()))
                chunk = sock.recv(8 - len(head))
                if not chunk:
                    break
                head += chunk
    except socket.timeout:
        if "sock" in locals():
            raise ValueError(f"{option}: {scheduler} accepted the connection but is not a Dask scheduler (it sent "
                             f"no handshake within {timeout_s:g} s, --connect-timeout)") from None
        raise ValueError(f"{option}: no Dask scheduler answered at {scheduler} within {timeout_s:g} s "
                         "(--connect-timeout)") from None
    except OSError as exc:
        raise ValueError(f"{option}: no Dask scheduler answered at {scheduler} ({exc.strerror or exc})") from None
    if len(head) < 8 or not 0 < struct.unpack("<Q", head)[0] < (1 << 24):
        raise ValueError(f"{option}: {scheduler} answered but is not a Dask scheduler (its first bytes "
                         f"{echo(head)} are not a Dask handshake)")


def connect(scheduler: str, timeout_s: float = CONNECT_TIMEOUT_S, option: str = "--scheduler"):
    """A client of the scheduler at ``scheduler``; a clear error naming ``option`` when nothing answers
    within ``timeout_s`` or what answers is not a Dask scheduler."""
    from dask.distributed import Client

    timeout_s = check_timeout(timeout_s)
    _probe(scheduler, timeout_s, option)
    with _quiet_dask():
        try:
            return Client(scheduler, timeout=timeout_s)
        except (OSError, TimeoutError) as exc:
            raise ValueError(f"{option}: no Dask scheduler answered at {scheduler} within {timeout_s:g} s "
                             f"(--connect-timeout; {type(exc).__name__})") from None
        except (MemoryError, ValueError, TypeError, EOFError, KeyError) as exc:
            raise ValueError(f"{option}: {scheduler} answered but is not a Dask scheduler "
                             f"({type(exc).__name__} reading its reply)") from None


def local_cluster(workers: int):
    """(client, cluster) of ``workers`` local worker processes that ignore SIGINT: a Ctrl-C at the
    terminal reaches the whole process group, and only this process should answer it (the workers
    would print KeyboardInterrupt tracebacks; the cluster is closed here)."""
    from dask.distributed import Client, LocalCluster

    previous = signal.getsignal(signal.SIGINT)
    restore = previous is not None
    if restore:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # inherited by the spawned nannies and workers
    try:
        # silence_logs: the workers' logs of tasks cancelled by Ctrl-C and of heartbeats to a scheduler that is
        # closing are not the user's business (a failing task reaches the client as its exception)
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.CRITICAL)
    finally:
        if restore:
            signal.signal(signal.SIGINT, previous)
    return Client(cluster), cluster
