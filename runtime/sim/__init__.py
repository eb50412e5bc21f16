"""Simulation: the plant models, the config schema and its limits, the joint controllers, the
servo I/O, the Python loop and the batch kernel over the generated C, trajectories, metrics,
the step-response specification, verdicts and plots.

May import: ``fo``, ``fopid.generated``. Imported by every other capability.
"""

from .._lazy import lazy_names

#: What a config runs on: the Python loop over the generated C (``loop``), or the standalone C program
#: (``c_runtime``).
RUNTIMES = ("python", "c")

__getattr__ = lazy_names(__name__, {'load_model': 'models', 'load_experiment': 'config', 'parse_experiment': 'config', 'run_python': 'loop', 'run_kernel': 'kernel', 'run_metrics': 'metrics'})
__all__ = ['RUNTIMES', 'load_model', 'load_experiment', 'parse_experiment', 'run_python', 'run_kernel', 'run_metrics']
