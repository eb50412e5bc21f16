"""One Dask cluster per test module for the sweeps that need a cluster but do not test its start
(``run_sweep(..., scheduler=address)``): the local cluster of ``--workers 2`` (runtime/sweep/cluster.py:
one in-process worker with two threads), started once instead of once per sweep."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="module")
def dask_scheduler():
    from fopid.runtime.sweep.cluster import local_cluster

    client, cluster = local_cluster(2)
    try:
        yield cluster.scheduler_address
    finally:
        client.close()
        cluster.close()
