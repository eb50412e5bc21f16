"""The drive train of an experiment: two-inertia joints with gear backlash (``[gear]``) and the
armature current limit (``io.amplifier_current_limit_a``); docs/backlash.md.

The equations are the generated drive variant's (``fopid.derive.generators.drive``): per joint with
``gear.backlash_rad`` > 0 a motor side (theta, omega; the rotor and gear inertia reflected to the
joint) drives the link side (q, qd) through a dead band of total width ``backlash_rad`` and a contact
of stiffness ``contact_stiffness`` and damping ``contact_damping``. This module turns the validated
settings into the plant's parameter vector, state and variant, in one place for the three loops
(Python runtime, C runtime, batch kernel), and checks what RK4 can integrate. The config gives a
:class:`DriveSpec` (:func:`drive_spec`); :func:`resolve` makes it the run's :class:`Drive` at the run's
parameters (a sweep's or a fit's parameters: the defaults follow them), at parse time and per run:

- default ``motor_inertia``: the model's n^2 J_m + J_g (a model without motors has none: the key is
  then required);
- the link side keeps M(q) - diag(J_mot): positive definite at ``reference.q0``, or refused;
- default ``contact_stiffness``: k = J_red (:data:`DEFAULT_OMEGA_H` / h)^2 with J_red = J_mot J_link /
  (J_mot + J_link) at ``reference.q0`` and h = period / substeps: the contact's natural frequency
  at 0.5 / h, a fifth of RK4's stability limit (2.83 / h) and accurate (RK4's error per substep of
  an oscillator at omega h = 0.5 is below 3e-4 of its amplitude); default ``contact_damping``:
  c = 2 :data:`DEFAULT_ZETA` sqrt(k J_red);
- every contact mode's eigenvalues lambda (J_red lambda^2 + c lambda + k = 0) must lie in RK4's
  stability region, |1 + z + z^2/2 + z^3/6 + z^4/24| <= 1 with z = h lambda; otherwise the keys
  are refused (a link inertia that changes with the pose changes J_red: the check is at q0; over 300
  random poses of the shipped models J_red fell to at most 0.285 of its value at q = 0 (arm6's base),
  so the default's frequency rose at most 1.9x, well inside its margin of 5).

With every backlash 0 and no current limit the plant is today's (no drive: bit for bit).
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..sim.friction import loop_parameters

__all__ = ["DEFAULT_OMEGA_H", "DEFAULT_ZETA", "Drive", "DriveSpec", "NO_LIMIT", "drive_spec", "encoder_offset",
           "initial_state", "loop_vector", "plant_vector", "resolve", "rk4_stable", "variant"]

#: The current limit of "no limit" (the generated functions take finite numbers only): the largest double.
NO_LIMIT = sys.float_info.max
#: Default contact natural frequency times the substep (omega_c h).
DEFAULT_OMEGA_H = 0.5
#: Default damping ratio of the contact (restitution exp(-pi zeta / sqrt(1 - zeta^2)) = 0.37).
DEFAULT_ZETA = 0.3


@dataclass(frozen=True)
class Drive:
    """The drive parameters of a run (per joint tuples, SI units; :data:`DRIVE_FIELDS` of the model):
    half the dead band b [rad or m], contact stiffness [N m/rad], damping [N m s/rad], motor-side
    inertia [kg m^2], geared (1: two-inertia joint, 0: rigid), current limit [A] (:data:`NO_LIMIT`: none), and
    whether the encoders sit on the motor side."""

    half_backlash: tuple
    stiffness: tuple
    damping: tuple
    motor_inertia: tuple
    geared: tuple
    current_limit: tuple
    encoder_motor: bool

    def vector(self) -> list[float]:
        """The drive parameters in the generated layout (fields, then the encoder flag)."""
        return [float(v) for f in (self.half_backlash, self.stiffness, self.damping, self.motor_inertia, self.geared,
                                   self.current_limit) for v in f] + [float(self.encoder_motor)]


@dataclass(frozen=True)
class DriveSpec:
    """The drive settings of a config, before they meet the run's parameters (:func:`resolve`):
    ``backlash_rad`` per joint; ``motor_inertia``, ``contact_stiffness``, ``contact_damping`` per joint
    or None (the defaults); ``current_limit`` [A] or None; whether the encoders sit on the motor side."""

    backlash_rad: tuple
    motor_inertia: tuple | None
    contact_stiffness: tuple | None
    contact_damping: tuple | None
    current_limit: float | None
    encoder_motor: bool


def rk4_stable(z: complex) -> bool:
    """Whether h lambda = z lies in the classical RK4's region of absolute stability."""
    return abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24) <= 1 + 1e-12


def _contact_modes(j_red: float, k: float, c: float) -> np.ndarray:
    return np.roots([j_red, c, k])


def drive_spec(model, gear, io, inductance: bool, friction: bool = False) -> DriveSpec | None:
    """The drive settings of a config, or None (today's rigid plant): checked as far as they do not
    depend on the run's parameters (:func:`resolve` checks the rest).

    Parameters
    ----------
    model : module
        The generated model.
    gear : object
        The ``[gear]`` table (``backlash_rad``, ``motor_inertia``, ``contact_stiffness``,
        ``contact_damping``; per joint lists, None: the default).
    io : object
        The ``[io]`` table (``ideal``, ``encoder_side``, ``amplifier_current_limit_a``).
    inductance : bool
        ``experiment.inductance``.
    friction : bool
        Whether the run has friction (``[friction]`` or the model file's defaults): the drive variant
        has no friction model (the stiction solver is the rigid plant's), so a drive with friction is
        refused, naming the drive's key and the friction's.

    Raises
    ------
    ValueError
        One line naming the key and the allowed range.
    """
    limit = io.amplifier_current_limit_a
    if limit is not None and not inductance:
        raise ValueError("io.amplifier_current_limit_a: a current limit needs the armature current; allowed: with "
                         "experiment.inductance = true" + ("" if model.HAS_INDUCTANCE else
                                                             f" (model {model.MODEL_NAME!r} has no armature "
                                                             "inductance, motor.L_arm: no current limit)"))
    backlash = tuple(float(b) for b in gear.backlash_rad)
    limited = limit is not None and not io.ideal
    if not any(b > 0 for b in backlash):
        for key in ("motor_inertia", "contact_stiffness", "contact_damping"):
            if getattr(gear, key) is not None:
                raise ValueError(f"gear.{key}: not used without gear.backlash_rad > 0; remove it")
        if not limited:
            return None
    if friction:
        # the exact stiction (docs/friction.md) is solved for the rigid plant's joints; on a two-inertia
        # joint a geared servo's friction acts on the motor side, whose stick/slip events are not solved
        key = "gear.backlash_rad" if any(b > 0 for b in backlash) else "io.amplifier_current_limit_a"
        raise ValueError(f"{key}: the drive variant (backlash, current limit) has no friction model: it is not "
                         "combined with friction (friction.coulomb_v, static_v or viscous_v_s_per_rad not 0, from "
                         "the config's [friction] or the model file's defaults), because the exact stiction is "
                         "solved on the rigid plant only; allowed: either the drive or friction "
                         "(docs/backlash.md, docs/friction.md)")
    per = lambda v: None if v is None else tuple(float(x) for x in v)  # noqa: E731
    return DriveSpec(backlash, per(gear.motor_inertia), per(gear.contact_stiffness), per(gear.contact_damping),
                     float(limit) if limited else None, io.encoder_side == "motor")


def resolve(ex) -> Drive | None:
    """The drive parameters of a run: its :class:`DriveSpec` at its parameters, period, substeps and
    ``reference.q0`` (the defaults and checks of the module's docstring); None without a drive.

    Raises
    ------
    ValueError
        One line naming the key and the allowed range.
    """
    spec = ex.drive
    if spec is None:
        return None
    return _resolve(ex.model, tuple(ex.model.parameters(**ex.params)), spec, ex.period / ex.substeps, tuple(ex.q0))


@lru_cache(maxsize=256)
def _resolve(model, params: tuple, spec: DriveSpec, h: float, q0: tuple) -> Drive:
    n = model.n_joints
    params = np.array(params)
    backlash = spec.backlash_rad
    geared = [1.0 if b > 0 else 0.0 for b in backlash]
    rotor = model.motor_inertia(params)
    jm = [float(v) for v in (spec.motor_inertia if spec.motor_inertia is not None else rotor)]
    scale = model.voltage_scale(params)
    M = model.mass_matrix(np.asarray(q0, dtype=float), params) / scale[:, None]  # N m s^2/rad: the model's inertia
    for j in range(n):
        if geared[j] and not jm[j] > 0:
            raise ValueError(f"gear.motor_inertia[{j}]: joint {j + 1} has no rotor inertia in model "
                             f"{model.MODEL_NAME!r}; allowed: give the motor side's inertia (> 0, kg m^2 reflected to the "
                             "joint) with gear.backlash_rad > 0")
    ML = M - np.diag([g * v for g, v in zip(geared, jm)])
    for j in range(n):
        if geared[j] and not ML[j, j] > 1e-9 * M[j, j]:
            raise ValueError(f"gear.motor_inertia[{j}]: {jm[j]:.6g} kg m^2 leaves the link side of joint {j + 1} no "
                             f"inertia (the model's inertia there is {M[j, j]:.6g} kg m^2 at reference.q0); allowed: "
                             f"0 < value < {M[j, j]:.6g}")
    eig = np.linalg.eigvalsh(0.5 * (ML + ML.T))
    if not eig.min() > 1e-12 * max(1.0, float(np.abs(eig).max())):
        raise ValueError("gear.motor_inertia: the link side's inertia M(q0) - diag(motor_inertia) is not positive "
                         "definite; allowed: smaller motor-side inertias")
    ML_inv = np.linalg.inv(ML)
    j_red = [1.0 / (1.0 / jm[j] + ML_inv[j, j]) if geared[j] else 0.0 for j in range(n)]
    omega = DEFAULT_OMEGA_H / h
    k = list(spec.contact_stiffness) if spec.contact_stiffness is not None else \
        [j_red[j] * omega**2 for j in range(n)]
    c = list(spec.contact_damping) if spec.contact_damping is not None else \
        [2 * DEFAULT_ZETA * math.sqrt(k[j] * j_red[j]) for j in range(n)]
    zeta = DEFAULT_ZETA if spec.contact_damping is None else None  # default damping: follows k
    for j in range(n):
        if not geared[j]:
            continue
        modes = _contact_modes(j_red[j], k[j], c[j])
        if all(rk4_stable(h * lam) for lam in modes):
            continue
        fast = float(np.abs(modes).max())
        k_max = _largest_stable(j_red[j], h, c[j], zeta)
        where = (f"gives joint {j + 1}'s contact a mode at {fast:.4g} rad/s that RK4 cannot integrate at the substep "
                 f"h = {h:.4g} s (experiment.period / experiment.substeps; |lambda| h = {fast * h:.3g}); allowed: ")
        if k_max > 0:
            raise ValueError(f"gear.contact_stiffness[{j}]: {k[j]:.6g} N m/rad with gear.contact_damping[{j}] = "
                             f"{c[j]:.6g} N m s/rad {where}contact_stiffness <= {k_max:.4g} N m/rad "
                             + ("at this damping" if zeta is None else f"(damping ratio {zeta:g})")
                             + ", or more experiment.substeps")
        raise ValueError(f"gear.contact_damping[{j}]: {c[j]:.6g} N m s/rad {where}a smaller contact_damping "
                         f"(below {_largest_damping(j_red[j], h):.4g} N m s/rad), or more experiment.substeps")
    lim = NO_LIMIT if spec.current_limit is None else spec.current_limit
    return Drive(tuple(0.5 * b for b in backlash), tuple(float(k[j]) if geared[j] else 0.0 for j in range(n)),
                 tuple(float(c[j]) if geared[j] else 0.0 for j in range(n)), tuple(jm), tuple(geared), (lim,) * n,
                 spec.encoder_motor)


def _largest_stable(j_red: float, h: float, c: float, zeta: float | None) -> float:
    """The largest contact stiffness RK4 integrates at substep h, with the damping c fixed or (``zeta``
    given) c = 2 zeta sqrt(k J_red); 0 if none does. By bisection (60 halvings: to double precision)."""
    def stable(k):
        cc = c if zeta is None else 2 * zeta * math.sqrt(k * j_red)
        return all(rk4_stable(h * lam) for lam in _contact_modes(j_red, k, cc))

    if not stable(1e-300):
        return 0.0
    lo, hi = 0.0, j_red * (4.0 / h) ** 2  # |lambda| h = 4 is outside the region for any damping
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def _largest_damping(j_red: float, h: float) -> float:
    """The largest contact damping RK4 integrates at substep h (the contact's real mode -c/J_red must stay
    above RK4's real stability limit, -2.785/h)."""
    lo, hi = 0.0, j_red * 4.0 / h
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if rk4_stable(-h * mid / j_red) else (lo, mid)
    return lo


def variant(ex) -> tuple[int, str]:
    """(states, suffix of the generated functions) of the experiment's plant: ``""``, ``"_inductance"``,
    ``"_drive"`` or ``"_inductance_drive"``."""
    m = ex.model
    if ex.drive is None:
        return (m.N_STATES_INDUCTANCE, "_inductance") if ex.inductance else (m.N_STATES, "")
    return (m.N_STATES_INDUCTANCE_DRIVE, "_inductance_drive") if ex.inductance else (m.N_STATES_DRIVE, "_drive")


def plant_vector(ex) -> np.ndarray:
    """The parameter vector the plant's generated functions take: the model's, then the drive's."""
    p = ex.model.parameters(**ex.params)
    return p if ex.drive is None else np.concatenate([p, resolve(ex).vector()])


def loop_vector(ex) -> np.ndarray:
    """The parameter vector of the closed-loop kernels: with a drive :func:`plant_vector`; without one
    the model's parameters, then the friction fr (runtime/sim/friction.py; the drive variant has none)."""
    if ex.drive is not None:
        return plant_vector(ex)
    return loop_parameters(ex, ex.model.parameters(**ex.params))


def initial_state(ex) -> np.ndarray:
    """x0: q0, qd0 (then zero currents); the motor side of a two-inertia joint starts at the link's
    position and speed (theta0 = q0, omega0 = qd0: in the middle of the dead band)."""
    nx, _ = variant(ex)
    nj = ex.n_joints
    x = np.zeros(nx)
    x[:nj], x[nj:2 * nj] = ex.q0, ex.qd0
    if ex.drive is not None:
        x[nx - 2 * nj:nx - nj], x[nx - nj:] = ex.q0, ex.qd0
    return x


def encoder_offset(ex) -> int:
    """Where the encoders' positions start in the state: q (0) or the motor side's theta."""
    nx, _ = variant(ex)
    return nx - 2 * ex.n_joints if ex.drive is not None and ex.drive.encoder_motor else 0
