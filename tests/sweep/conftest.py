"""One Dask cluster per test module for the sweeps that need a cluster but do not test its start
(``run_sweep(..., scheduler=address)``): an in-process cluster of one worker with two threads, as
``--workers 2`` lays it out (runtime/sweep/cluster.py), started once instead of once per sweep."""
from __future__ import annotations

import logging

import pytest


@pytest.fixture(scope="module")
def dask_scheduler():
    from dask.distributed import LocalCluster

    cluster = LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None,
                           silence_logs=logging.CRITICAL)
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()
