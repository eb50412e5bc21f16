"""Physical validity of a model's links, joints and motors, at the model's parameter values.

A rigid body has a mass m >= 0 and, about its centre of mass, an inertia tensor that is
symmetric positive semi-definite with principal moments that obey the triangle inequality
(each at most the sum of the other two: I_zz = int (x^2 + y^2) dm <= I_xx + I_yy, and
likewise for each axis). A link of mass 0 carries no inertia (a massless frame). A model
file may mark an inertia ``idealized`` (a paper's model that gives only the moment about
the joint axis, as the Rojas-Moreno & Jara-Sandoval manipulator of eqs. 30-32): then only
positive semi-definiteness is required.

Geared DC motors (eqs. 37-47 of Rojas-Moreno & Jara-Sandoval): the gear ratio n, the
armature resistance R_a, the torque constant K_m and the amplifier gain K_A are > 0 (the
input scale R_a/(n K_m K_A) must be finite and positive), the back-EMF constant K_b, the
rotor and gearbox inertias J_m, J_g and frictions B_m, B_g are >= 0, an armature
inductance L_arm is > 0. Joint damping is >= 0.

Every check raises :class:`ValueError` with a message that starts with ``where`` and says
the allowed range; the callers turn it into a ``ModelError``.
"""
from __future__ import annotations

import numpy as np

__all__ = ["MOTOR_RULES", "TOLERANCE", "check_damping", "check_link", "check_motor"]

#: Motor constants: (meaning and unit, strictly positive?).
MOTOR_RULES = {
    "n": ("gear ratio", True),
    "R_a": ("armature resistance [ohm]", True),
    "K_m": ("torque constant [N m/A]", True),
    "K_b": ("back-EMF constant [V s/rad]", False),
    "K_A": ("amplifier gain", True),
    "J_m": ("rotor inertia [kg m^2]", False),
    "B_m": ("rotor viscous friction [N m s/rad]", False),
    "J_g": ("gearbox inertia [kg m^2]", False),
    "B_g": ("gearbox viscous friction [N m s/rad]", False),
    "L_arm": ("armature inductance [H]", True),
}
#: Relative tolerance of the inertia checks (rounding of published decimal data).
TOLERANCE = 1e-9


def check_link(mass: float, inertia, where: str, idealized: bool = False, hint: str = "") -> None:
    """Check the inertial data of one link for a rigid body.

    Parameters
    ----------
    mass : float
        The link's mass [kg].
    inertia : array_like
        Its 3x3 inertia about the centre of mass [kg m^2].
    where : str
        The link's place in the file, which the message names.
    idealized : bool
        Allow a massless inertia and skip the triangle inequality (a paper's moment about the joint
        axis only).
    hint : str
        Appended to the messages of those two checks (how to declare an idealized link).

    Returns
    -------
    None

    Raises
    ------
    ValueError
        Not finite, a negative mass, an asymmetric or not positive semi-definite tensor, a non-zero
        inertia without mass, or principal moments that break the triangle inequality.

    Examples
    --------
    >>> from fopid.derive.sources.physical import check_link
    >>> check_link(1.0, [[1, 0, 0], [0, 1, 0], [0, 0, 3]], "joints[0].link")
    Traceback (most recent call last):
    ...
    ValueError: joints[0].link.inertia: principal moments 1, 1, 3 kg m^2 break the triangle inequality ...
    """
    I = np.asarray(inertia, dtype=float).reshape(3, 3)
    if not (np.isfinite(mass) and np.isfinite(I).all()):
        raise ValueError(f"{where}: mass or inertia is not finite; allowed: finite numbers")
    if mass < 0:
        raise ValueError(f"{where}.mass: {mass:.6g} is negative; allowed: >= 0 kg")
    if np.abs(I - I.T).max() > TOLERANCE * max(np.abs(I).max(), 1e-300):
        raise ValueError(f"{where}.inertia: the tensor is not symmetric; allowed: a symmetric 3x3 tensor")
    moments = np.linalg.eigvalsh(0.5 * (I + I.T))  # ascending
    scale = float(np.abs(moments).max())
    shown = ", ".join(f"{v:.6g}" for v in moments)
    if moments[0] < -TOLERANCE * scale:
        raise ValueError(f"{where}.inertia: not positive semi-definite (principal moments {shown} kg m^2); "
                         "allowed: principal moments >= 0")
    if mass == 0 and scale > 0 and not idealized:
        raise ValueError(f"{where}: mass 0 with a non-zero inertia (principal moments {shown} kg m^2); allowed: a "
                         f"mass > 0 with it, or no inertia (a massless link){hint}")
    if not idealized and moments[0] + moments[1] < moments[2] - TOLERANCE * scale:
        raise ValueError(f"{where}.inertia: principal moments {shown} kg m^2 break the triangle inequality "
                         f"({moments[0]:.6g} + {moments[1]:.6g} < {moments[2]:.6g}); allowed: each principal moment "
                         f"at most the sum of the other two (a rigid body){hint}")


def check_motor(values: dict[str, float], where: str, joint: str = "") -> None:
    """Check the constants of one geared DC motor by :data:`MOTOR_RULES`.

    Parameters
    ----------
    values : dict of str to float
        Each constant's value by key (``L_arm`` may be missing), in the units of the rules.
    where : str
        The motor's place in the file, which the message names.
    joint : str
        The joint's name, added to the message ("" for none).

    Returns
    -------
    None

    Raises
    ------
    ValueError
        Naming the first constant that is not finite, or not > 0 (or >= 0) as its rule says.
    """
    for key, v in values.items():
        what, positive = MOTOR_RULES[key]
        if not np.isfinite(v) or (v <= 0 if positive else v < 0):
            of = f" (joint {joint!r})" if joint else ""
            raise ValueError(f"{where}.{key}{of}: {v:.6g} ({what}); allowed: {'> 0' if positive else '>= 0'}")


def check_damping(value: float, where: str) -> None:
    """Check a joint's viscous damping: finite and >= 0.

    Parameters
    ----------
    value : float
        The damping [N m s/rad] (N s/m for a prismatic joint).
    where : str
        Its place in the file, which the message names.

    Returns
    -------
    None

    Raises
    ------
    ValueError
        If it is negative or not finite.
    """
    if not np.isfinite(value) or value < 0:
        raise ValueError(f"{where}: {value:.6g} (viscous damping [N m s/rad]); allowed: >= 0")
