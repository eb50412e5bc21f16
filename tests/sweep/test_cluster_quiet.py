"""A local cluster started while another one holds Dask's default HTTP port (another sweep or
search on this machine): Dask warns and takes another port; fopid serves no dashboard, so the
warning must not reach a `--quiet` user. Dask itself does warn (the first check), so the second
check can fail."""
from __future__ import annotations

import contextlib
import socket
import warnings

import pytest

from fopid.runtime.sweep import cluster


def _port_warnings(start) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        client, local = start()
        client.close()
        local.close()
    return [str(w.message) for w in caught if "already in use" in str(w.message)]


@pytest.mark.slow
def test_a_busy_dask_port_is_not_reported_by_a_local_cluster():
    with contextlib.ExitStack() as stack:
        holder = stack.enter_context(socket.socket())
        try:
            holder.bind(("0.0.0.0", 8787))
            holder.listen()
        except OSError:
            pass  # something on this machine holds it already: the same condition
        assert _port_warnings(lambda: cluster._local_cluster(1, 2))  # Dask warns
        assert not _port_warnings(lambda: cluster.local_cluster(2))  # fopid does not pass it on
