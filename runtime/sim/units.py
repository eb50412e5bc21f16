"""Units per joint, from the model's joint kinds: a revolute joint's position is in rad, a prismatic
joint's in m (its velocity m/s, its gain V/m, its limits m). Config keys keep their names
(``io.joint_limits_rad``, ``steady_state_error_rad``): the number is in the joint's own unit."""
from __future__ import annotations


__all__ = ["joint_kinds", "position_units", "velocity_units", "common"]

def joint_kinds(model) -> tuple:
    """``revolute`` or ``prismatic`` per joint (older generated folders have no kinds: revolute)."""
    return tuple(getattr(model, "joint_kinds", None) or ("revolute",) * model.n_joints)


def position_units(model) -> list[str]:
    return ["m" if k == "prismatic" else "rad" for k in joint_kinds(model)]


def velocity_units(model) -> list[str]:
    return [f"{u}/s" for u in position_units(model)]


def common(units) -> str:
    """One unit for a figure or a message that covers several joints: the unit, or 'rad or m'."""
    units = list(dict.fromkeys(units))
    return units[0] if len(units) == 1 else " or ".join(units)
