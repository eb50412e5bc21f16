"""Single-joint linearization of a model with motors (paper 000's manipulator, [R] eq. 48, by
default) as DC servos ([L] eq. 10), one per joint.

Independent-joint view: about a pose q* at rest, with the other joints held by their
own loops, joint j obeys M_jj(q*) qdd_j + P_jj(q*, 0) qd_j + k_g q_j = u_j, with
P_jj the motor's friction and back-EMF damping (eq. 48: Coriolis terms vanish at rest)
and k_g = dd_j/dq_j the gravity stiffness. With k_g neglected this is
K_E/(s (1 + T_E s)), K_E = 1/P_jj [rad/(V s)], T_E = M_jj/P_jj [s]; M_jj includes the
rotor and gear inertia J_eq. The neglected stiffness is reported (a destabilising
k_g < 0 near the upright pose, since q = 0 points the arm up).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .models import load_model
from .shipped import DEFAULT_MODEL


__all__ = ["JointServo", "joint_servos"]

@dataclass(frozen=True)
class JointServo:
    joint: int                # 0-based
    K_E: float                # rad/(V s)
    T_E: float                # s
    gravity_stiffness: float  # k_g = dd_j/dq_j [V/rad], neglected by the servo form


def joint_servos(q_star=None, params=None, model=None) -> list[JointServo]:
    """One servo per joint of ``model`` (a name, a path or a loaded model; default rojas3dof) about the
    pose ``q_star`` (default: all joints at 0)."""
    plant = model if hasattr(model, "mass_matrix") else load_model(model or DEFAULT_MODEL)
    n = plant.n_joints
    q = np.zeros(n) if q_star is None else np.asarray(q_star, dtype=float)
    if q.shape != (n,):
        raise ValueError(f"q_star: expected {n} values (the joints of {plant.MODEL_NAME}), got {q.size}")
    M = plant.mass_matrix(q, params)
    P = plant.coriolis_matrix(q, np.zeros(n), params)
    # at the equilibrium input u = d(q*), qdd = M^-1 (u - d(q)) = 0, so d qdd/dq = -M^-1 dd/dq exactly
    A, _ = plant.state_jacobians(np.r_[q, np.zeros(n)], plant.gravity_vector(q, params), params)
    dd_dq = -M @ A[n:2 * n, 0:n]
    return [JointServo(j, 1.0 / P[j, j], M[j, j] / P[j, j], float(dd_dq[j, j])) for j in range(n)]
