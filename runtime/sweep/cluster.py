"""The Dask client of a sweep or a design: a local cluster of a checked size, or a scheduler address
reached within a timeout; Ctrl-C reaches this process only, never the local workers.

Local layout (:func:`layout`): ``--workers N`` runs up to N tasks at once, as threads of worker processes,
at most :data:`THREADS_PER_PROCESS` per process. The batch kernel releases the GIL for a whole run
(the Python of a run, its set-up and figures, is about a fifth of it), so up to that many threads share
one process at nearly the speed of as many processes, without spawning them (2.8 s on 2 cores) or
sending results between them; past it, more processes, since the Python parts would queue on one GIL.
One process is this one (no worker processes at all).

Limits (docs/sweeps.md, "Workers, limits, memory"): 1 to :func:`max_workers` local workers (4 per core, at
most 64: past that the machine runs out of file descriptors long before it runs faster); a scheduler
must answer within ``--connect-timeout`` seconds (default :data:`CONNECT_TIMEOUT_S`).
"""
from __future__ import annotations

import contextlib
import logging
import math
import os
import signal
import warnings

from ..sim.bounds import echo

__all__ = ["CONNECT_TIMEOUT_S", "MAX_CONNECT_TIMEOUT_S", "WORKER_CAP", "THREADS_PER_PROCESS",
           "layout", "max_workers", "check_workers", "check_timeout", "quiet_dask", "connect",
           "slots", "local_cluster"]

#: Seconds to wait for a scheduler at ``--scheduler`` (a dead address fails after this).
CONNECT_TIMEOUT_S = 10.0
#: Longest ``--connect-timeout`` accepted [s].
MAX_CONNECT_TIMEOUT_S = 600.0
#: Absolute cap on local workers, whatever the cores.
WORKER_CAP = 64
#: Threads of one local worker process (see the module's docstring).
THREADS_PER_PROCESS = 4


def layout(workers: int) -> tuple[int, int]:
    """(processes, threads per process) of ``workers`` parallel tasks: threads of as few processes as
    :data:`THREADS_PER_PROCESS` allows, the same number in each (Dask's local clusters are uniform), never
    more slots than asked (7 workers: 2 processes of 3 threads), so that the memory bound of
    ``--trajectories``, checked for ``workers`` slots, holds."""
    processes = -(-workers // THREADS_PER_PROCESS)
    return processes, workers // processes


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
def quiet_dask():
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
    with quiet_dask():
        try:
            return Client(scheduler, timeout=timeout_s)
        except (OSError, TimeoutError) as exc:
            raise ValueError(f"{option}: no Dask scheduler answered at {scheduler} within {timeout_s:g} s "
                             f"(--connect-timeout; {type(exc).__name__})") from None
        except (MemoryError, ValueError, TypeError, EOFError, KeyError) as exc:
            raise ValueError(f"{option}: {scheduler} answered but is not a Dask scheduler "
                             f"({type(exc).__name__} reading its reply)") from None


def slots(client) -> int:
    """Tasks a client's cluster runs at once: the threads of all its workers (at least 1)."""
    return max(1, sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values()))


def local_cluster(workers: int):
    """(client, cluster) running ``workers`` tasks at once (:func:`layout`). With one process, its
    worker threads run in this process; with more, the worker processes ignore SIGINT: a Ctrl-C at the
    terminal reaches the whole process group, and only this process should answer it (the workers
    would print KeyboardInterrupt tracebacks; the cluster is closed here)."""
    processes, threads = layout(workers)
    # another cluster on this machine holds Dask's default HTTP port: Dask then takes another one and
    # warns; no dashboard is served here, so that is not the user's business (--quiet stays quiet)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r"Port \d+ is already in use", category=UserWarning)
        return _local_cluster(processes, threads)


def _local_cluster(processes: int, threads: int):
    from dask.distributed import Client, LocalCluster

    # silence_logs: the workers' logs of tasks cancelled by Ctrl-C and of heartbeats to a scheduler that is
    # closing are not the user's business (a failing task reaches the client as its exception)
    if processes == 1:
        cluster = LocalCluster(n_workers=1, threads_per_worker=threads, processes=False, dashboard_address=None,
                               silence_logs=logging.CRITICAL)
        return Client(cluster), cluster
    previous = signal.getsignal(signal.SIGINT)
    restore = previous is not None
    if restore:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # inherited by the spawned nannies and workers
    try:
        cluster = LocalCluster(n_workers=processes, threads_per_worker=threads, processes=True, dashboard_address=None,
                               silence_logs=logging.CRITICAL)
    finally:
        if restore:
            signal.signal(signal.SIGINT, previous)
    return Client(cluster), cluster
