"""The work limits, status codes and compiler flags of every generated C module: one table each,
rendered into ``fopid_status.h``, ``_clib.py`` and the exported controller's header, and read by the
model files' checks (:mod:`fopid.derive.sources`: a model has at most ``max_joints`` joints)."""
from __future__ import annotations

__all__ = ["CFLAGS", "LIMITS", "STATUS_CODES"]

CFLAGS = ("-O3", "-std=c99", "-Wall", "-Wextra", "-Werror", "-fPIC")
#: Work limits of one generated call, rendered into fopid_status.h and _clib.py (one place).
LIMITS = {"max_substeps": 100_000,  # RK4 substeps per plant step: 4e5 dynamics calls, ~25 ms
          "max_joints": 12,         # joints of a model, controllers of one step_n call, I/O channels
          "max_samples": 1_000_000,  # samples of one run: the Python runtime's arrays stay ~120 MB
          "max_batch_runs": 10_000}  # runs of one batch-kernel call (a sweep's largest chunk)
#: Status codes of every generated C function (fopid_status.h, fopid.generated.controller.STATUS and the
#: exported controller's header): (name, meaning); the code is the index.
STATUS_CODES = (
    ("OK", "done"),
    ("EINVAL", "an argument is out of range"),
    ("ENONFINITE", "a result is NaN or infinite"),
    ("ECAPACITY", "a fixed capacity is exhausted (full-memory GL history)"),
    ("EBADSAMPLE", "a bad sample: an input (t, r or y) non-finite or out of range; no state touched, u safe"),
)
