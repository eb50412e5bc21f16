"""Shared fixtures: the symbolic model and its high-precision (mpmath) evaluation.

The references here are SymPy expressions evaluated with mpmath at 40 digits,
independent of CasADi and of the generated C.
"""
from __future__ import annotations

import functools

import mpmath
import numpy as np
import pytest
import sympy as sp

from fopid.derive.symbolic import manipulator as sym
from fopid.generated import manipulator as gen

mpmath.mp.dps = 40

PARAM_SYMBOLS = [sym.P[k] for k in sym.PARAMETER_NAMES]


@functools.lru_cache(maxsize=None)
def model() -> sym.ManipulatorModel:
    return sym.ManipulatorModel()


def mp_function(args, expr):
    """Lambdify the entries of ``expr`` (row-major) over the flat symbol list ``args``, for mpmath."""
    entries = list(sp.Matrix(expr)) if not isinstance(expr, (list, tuple)) else list(expr)
    return sp.lambdify(list(args), entries, modules="mpmath")


def mp_eval(fn, *values) -> list:
    """Evaluate at double inputs converted exactly to mpf; returns a list of mpf."""
    flat = [mpmath.mpf(float(v)) for arr in values for v in np.ravel(arr)]
    return [mpmath.mpf(v) for v in fn(*flat)]


def rel_err(a, ref) -> float:
    """Normwise relative error max|a - ref| / max|ref| (ref in mpmath precision).

    The scale is at least the smallest normal double (2.2e-308): a reference below it has no
    double to be compared with (qd = 4e-293 gives a kinetic energy of 8e-587), and the error
    is then measured against what doubles can represent."""
    ref = np.asarray(ref, dtype=object).ravel()
    a = np.asarray(a, dtype=float).ravel()
    scale = max(max(abs(r) for r in ref), mpmath.mpf(np.finfo(float).tiny))
    num = max(abs(mpmath.mpf(float(x)) - r) for x, r in zip(a, ref))
    return float(num / scale) if scale != 0 else float(num)


@pytest.fixture(scope="session")
def sym_model():
    return model()


@pytest.fixture(scope="session")
def defaults() -> np.ndarray:
    return gen.parameters()


def pytest_collection_modifyitems(session, config, items):
    """Files holding slow tests (``@pytest.mark.slow``) first, the rest in their order: on several
    workers (``make test``: a file's tests stay on one worker) the long files start at once instead
    of one of them finishing alone at the end."""
    slow_files = {item.path for item in items if item.get_closest_marker("slow")}
    items.sort(key=lambda item: item.path not in slow_files)
