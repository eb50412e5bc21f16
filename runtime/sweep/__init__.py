"""Sweeps: thousands of closed-loop runs of one base config with values varied, on Dask
(a LocalCluster or a scheduler address), chunked Parquet with resume.

May import: ``sim``, ``fo``, ``fopid.generated``.
"""

from .._lazy import lazy_names

__getattr__ = lazy_names(__name__, {'Sweep': 'runner', 'run_sweep': 'runner'})
__all__ = ['Sweep', 'run_sweep']
