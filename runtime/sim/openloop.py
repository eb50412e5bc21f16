"""Open-loop simulation of any model (paper 000's manipulator by default): the generated plant step,
one call per period, constant inputs."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .models import load_model
from .shipped import DEFAULT_MODEL

__all__ = ["DURATION_S", "PERIOD_S", "SUBSTEPS", "OpenLoopRun", "simulate_open_loop"]

#: The open loop's run when none is given: duration [s], period [s], RK4 substeps per period.
DURATION_S, PERIOD_S, SUBSTEPS = 2.0, 1e-3, 10


@dataclass
class OpenLoopRun:
    """An open-loop run (inputs applied, no controller: the counterpart of :class:`~fopid.runtime.sim.loop.Run`):
    t [s], x (q [rad or m], qd, ...), u [V or N m]; ``stopped`` says why a run ended early."""

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    stopped: str | None = None
    info: dict = field(default_factory=dict)

    n_joints: int = 3

    @property
    def q(self) -> np.ndarray:
        return self.x[:, :self.n_joints]

    @property
    def qd(self) -> np.ndarray:
        return self.x[:, self.n_joints:2 * self.n_joints]


def simulate_open_loop(x0, voltages, duration: float = DURATION_S, period: float = PERIOD_S, substeps: int = SUBSTEPS,
                       params=None, model=None) -> OpenLoopRun:
    """Apply constant inputs ``voltages`` [V, or N m without motors] from state ``x0`` (q, qd) for
    ``duration`` [s] to ``model`` (a name or path; default rojas3dof).

    A diverging state stops the run; the samples so far are kept and ``stopped`` says why.
    """
    from ..sim.config import MAX_SAMPLES

    if not (math.isfinite(period) and 1e-6 <= period <= 1.0):
        raise ValueError(f"period: {period!r} s is out of range; allowed: 1e-06 <= period <= 1 s")
    if not (math.isfinite(duration) and duration >= period):
        raise ValueError(f"duration: {duration!r} s is out of range; allowed: period <= duration (finite)")
    n = int(round(duration / period))
    if n > MAX_SAMPLES:
        raise ValueError(f"duration: {duration!r} s at period {period} s is {n} samples; allowed: at most "
                         f"{MAX_SAMPLES} samples per run")
    plant = model if hasattr(model, "plant_step") else load_model(model or DEFAULT_MODEL)
    nj = plant.n_joints
    x0, voltages = np.asarray(x0, dtype=float), np.asarray(voltages, dtype=float)
    if x0.shape != (2 * nj,):
        raise ValueError(f"q0: expected {nj} values (the joints of {plant.MODEL_NAME}), got {x0.size // 2}")
    if voltages.shape != (nj,):
        raise ValueError(f"voltage: expected {nj} values (the joints of {plant.MODEL_NAME}), got {voltages.size}")
    x = np.empty((n + 1, plant.N_STATES))
    x[0] = x0
    u = np.tile(voltages, (n + 1, 1))
    p = plant.parameters() if params is None else params
    stopped = None
    for k in range(n):
        try:
            x[k + 1] = plant.plant_step(x[k], u[k], period, substeps, p)
        except FloatingPointError as exc:
            stopped = f"diverged at t = {k * period:.4f} s: {exc}"
            n = k
            break
    t = np.arange(n + 1) * period
    return OpenLoopRun(t, x[: n + 1], u[: n + 1], stopped, {"model": plant.MODEL_NAME,
                                                            "joint_names": tuple(plant.joint_names)}, nj)
