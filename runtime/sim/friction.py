"""Friction with exact stiction in the plant: the ``[friction]`` table of a config (docs/friction.md).

Per joint, in the model's input units (V for the shipped models: the input voltage that just balances
the friction; N m or N for a torque-driven model), acting at the input, M q'' + P q' + d = u - f:
``coulomb_v`` (kinetic), ``static_v`` (breakaway, >= coulomb_v; default coulomb_v),
``stribeck_rad_s`` (the velocity of the decay from static to kinetic; m/s for a prismatic joint) and
``viscous_v_s_per_rad`` (added to the model's own). The model file may give per-joint defaults;
the config's values override them. The generated plant step solves the stiction exactly
(``plant_step_friction`` of the model's C); the rule that checks the values is the model's generated
``friction_vector``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Friction", "friction_of", "loop_parameters"]


@dataclass(frozen=True)
class Friction:
    """The validated friction of an experiment: per-joint tuples (``ex.friction.coulomb_v[j]``)."""

    coulomb_v: tuple
    static_v: tuple
    stribeck_rad_s: tuple
    viscous_v_s_per_rad: tuple

    @classmethod
    def from_vector(cls, model, fr) -> "Friction":
        n = model.n_joints
        return cls(*(tuple(float(v) for v in fr[k * n:(k + 1) * n]) for k in range(4)))

    def vector(self) -> np.ndarray:
        """fr of the generated C: the four per-joint blocks in :data:`FRICTION_NAMES` order."""
        return np.array([*self.coulomb_v, *self.static_v, *self.stribeck_rad_s, *self.viscous_v_s_per_rad])

    @property
    def active(self) -> bool:
        """Any Coulomb, static or viscous friction (else the plant step is the frictionless one)."""
        return any(any(v != 0.0 for v in t) for t in (self.coulomb_v, self.static_v, self.viscous_v_s_per_rad))


def friction_of(ex) -> Friction:
    """The experiment's friction (the model file's defaults for an experiment built without one)."""
    fr = getattr(ex, "friction", None)
    return fr if fr is not None else Friction.from_vector(ex.model, ex.model.friction_vector())


def loop_parameters(ex, params) -> np.ndarray:
    """The closed-loop kernels' parameter vector: the model's ``params``, then the friction fr."""
    return np.concatenate([np.asarray(params, dtype=float), friction_of(ex).vector()])
