"""Discrete fractional operators with explicit state, stepped by the generated C kernels.

:class:`GrunwaldLetnikov` (full or short memory) and :class:`RationalOperator`
(a discretized rational approximation, as second-order sections) share one
interface: ``step(u) -> y`` once per sample, ``filter(u)`` for a whole signal,
``reset()``, and ``state_size`` (doubles of state).
"""
from __future__ import annotations

import numpy as np

from fopid.generated import fo

from ..fo.approx import DiscreteFilter, check_positive, check_nu


__all__ = ["GrunwaldLetnikov", "RationalOperator"]

class GrunwaldLetnikov:
    """D^nu u(t_k) ~ h^-nu sum_{j=0}^{min(k, L)} w_j u_(k-j), w_j = (-1)^j binomial(nu, j).

    Parameters
    ----------
    nu : float
        The order: > 0 differentiates, < 0 integrates (order |nu|).
    period : float
        The sampling period h [s].
    memory : int, optional
        The short-memory length L [samples]; None for full memory (the whole run, up to
        ``fo.GL_CAPACITY`` samples).
    samples : int, optional
        The run's length [samples], checked against the full memory's capacity at construction (a
        full memory never silently becomes short: past ``GL_CAPACITY`` samples ``step`` raises
        ``ValueError``).
    """

    def __init__(self, nu: float, period: float = 1e-3, memory: int | None = None, samples: int | None = None):
        nu = check_nu(nu, "Grunwald-Letnikov")
        self.nu, self.period = nu, check_positive("period", period, "s")
        if memory is None:
            n = fo.GL_CAPACITY
            if samples is not None and not 0 <= samples <= fo.GL_CAPACITY:
                raise ValueError(_full_message(samples))
        else:
            if isinstance(memory, bool) or int(memory) != memory or not 1 <= memory <= fo.GL_CAPACITY - 1:
                raise ValueError(f"memory: {memory!r} samples is out of range; allowed: 1 .. {fo.GL_CAPACITY - 1}")
            n = int(memory) + 1
        self.memory = memory
        self.weights = fo.gl_weights(nu, n)
        self.scale = self.period ** (-nu)
        self.reset()

    def reset(self) -> None:
        self.hist = np.zeros(fo.GL_CAPACITY)
        self.k = 0

    @property
    def state_size(self) -> int:
        return fo.GL_CAPACITY if self.memory is None else self.memory + 1

    def step(self, u: float) -> float:
        if self.memory is None and self.k >= fo.GL_CAPACITY:
            raise ValueError(_full_message(self.k + 1))
        y = fo.gl_step(self.weights, self.hist, self.k, self.scale, u)
        self.k += 1
        return y

    def filter(self, u) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        if self.memory is None and self.k + u.size > fo.GL_CAPACITY:
            raise ValueError(_full_message(self.k + u.size))
        y = fo.gl_filter(self.weights, u, self.scale, self.hist, self.k)
        self.k += u.size
        return y


def _full_message(samples: int) -> str:
    # the same limit and advice as the configs' check (fopid.runtime.sim.config)
    return (f"memory: full memory holds at most {fo.GL_CAPACITY} samples, {samples} asked; "
            f"use a short memory (memory <= {fo.GL_CAPACITY - 1})")


class RationalOperator:
    """A discretized rational approximation of s^nu, stepped as second-order sections.

    Parameters
    ----------
    filt : DiscreteFilter
        The Tustin discretization of an approximation (``approximate(...).discretize(period)``).
    """

    def __init__(self, filt: DiscreteFilter):
        self.filter_design = filt
        self.sos = np.ascontiguousarray(filt.sos)
        self.reset()

    def reset(self) -> None:
        self.z = np.zeros(2 * self.sos.shape[0])

    @property
    def state_size(self) -> int:
        return self.z.size

    def step(self, u: float) -> float:
        return fo.sos_step(self.sos, self.z, u)

    def filter(self, u) -> np.ndarray:
        return fo.sos_filter(self.sos, u, self.z)
