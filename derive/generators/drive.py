"""The drive-train variant of a chain model's plant (part of :mod:`.chain`'s module): two-inertia
joints with gear backlash, and the armature current limit.

Per joint j with ``geared_j = 1`` the joint splits into a motor side (rotor and gear, reflected to
the joint coordinate: angle theta_j, speed omega_j, inertia J_mot_j) and the link side (q_j, qd_j),
coupled by a dead-band contact of total width 2 b_j (``gear.backlash_rad``), deflection
delta = theta - q::

    tau_c = max(0, k (delta - b) + c delta')   delta >  b   (the motor pushes the link forward)
          = min(0, k (delta + b) + c delta')   delta < -b   (backward)
          = 0                                  |delta| <= b (in the gap: no torque at all)

(the damping acts only in contact and never pulls: a contact can push, not stick). Then

    J_mot omega' = tau_in - D_mot omega - tau_c,          theta' = omega
    M_L(q) q''   = tau_c - C(q, qd) qd - g(q) - D_link qd

with M_L = M(q) - diag(J_mot) (the model's inertia less the motor side's), tau_in the motor torque
(n K_m K_A / R_a) u, or n K_m i_a with inductance, D_mot = n^2 B_m + B_g (+ n^2 K_m K_b / R_a, the
back-EMF, without inductance; with it the back-EMF K_b n omega enters the armature equation) and
D_link the joint's own damping. A joint with ``geared_j = 0`` stays rigid: its motor side is the
link (theta' = qd, omega' = q'', so theta = q to the bit), its input, inertia and damping act on
the link as in the rigid model. Torques are in N m (N for a prismatic joint).

State: x = (q, qd, [i_a,] theta, omega); the parameter vector is the model's followed by
:data:`DRIVE_FIELDS` (``n`` values each, field-major) and the encoder flag: ``p_ext`` =
(p, half_backlash[n], stiffness[n], damping[n], motor_inertia[n], geared[n], current_limit[n],
encoder_motor). The current limit I [A] is a current regulator's saturation: the torque is
n K_m clamp(i_a, -I, I), di_a/dt is 0 while i_a is at (or beyond) the limit and would leave it, and
i_a is projected onto [-I, I] after each RK4 substep (``module/plant_step_drive.c.j2``), so that no
recorded current exceeds it. The encoder flag is read by the closed loop (``encoder_motor`` != 0: the
encoders read theta, else q).
"""
from __future__ import annotations

import casadi as ca

from ..codegen import Kernel
from .manipulator import rk4

__all__ = ["DRIVE_FIELDS", "contact_torque", "drive_size", "kernels", "n_states"]

#: Per-joint fields of the drive parameters, in order (n values each): b = half the dead band
#: [rad], contact stiffness [N m/rad], contact damping [N m s/rad], motor-side inertia [kg m^2],
#: 1 for a two-inertia joint or 0 for a rigid one, armature current limit [A] (the largest double: none).
DRIVE_FIELDS = ("half_backlash", "stiffness", "damping", "motor_inertia", "geared", "current_limit")


def drive_size(n: int) -> int:
    """Doubles of the drive parameters of an n-joint model (the fields, then the encoder flag)."""
    return len(DRIVE_FIELDS) * n + 1


def n_states(n: int, inductance: bool) -> int:
    """States of the drive variant: (q, qd, [i_a,] theta, omega)."""
    return (5 if inductance else 4) * n


def contact_torque(delta, ddelta, b, k, c):
    """The dead-band contact's torque (module docstring)."""
    push = ca.fmax(0, k * (delta - b) + c * ddelta)
    pull = ca.fmin(0, k * (delta + b) + c * ddelta)
    return ca.if_else(delta > b, push, ca.if_else(delta < -b, pull, 0))


def kernels(ck, inductances, solve) -> list[Kernel]:
    """The drive variant's state derivative and RK4 substep for each rigid variant of ``ck``
    (a :class:`~.chain.ChainKernels`): ``_drive`` and, with inductance, ``_inductance_drive``;
    ``solve(M, b)`` = M^-1 b (the chain's L D L^T solve: one solver)."""
    n, c = ck.n, ck.conv
    d = ck.model.desc
    e = ca.SX.sym("e", drive_size(n))
    fld = {name: e[i * n:(i + 1) * n] for i, name in enumerate(DRIVE_FIELDS)}
    b, k, cc, Jm, g = (fld[f] for f in DRIVE_FIELDS[:5])
    pe = ca.vertcat(ck.p, e)
    Q, QD, U = ck.Q, ck.QD, ck.U
    TH, OM = ca.SX.sym("theta", n), ca.SX.sym("omega", n)
    motors = [j.motor for j in d.joints]
    D_link = ca.vertcat(*[c(j.damping) for j in d.joints])
    mech = ca.vertcat(*[c(m.n**2 * m.B_m + m.B_g) if m else ca.SX(0) for m in motors])
    out = []
    for inductance in inductances:
        if inductance:
            n_ = ca.vertcat(*[c(m.n) for m in motors])
            Km, Kb, KA, Ra, La = (ca.vertcat(*[c(getattr(m, a)) for m in motors]) for a in ("K_m", "K_b", "K_A", "R_a", "L_arm"))
            lim = fld["current_limit"]
            tau_in = n_ * Km * ca.fmin(ca.fmax(ck.I, -lim), lim)  # the torque of the current within the limit
            D_mot = mech
            speed = g * OM + (1 - g) * QD  # the motor's speed: the back-EMF's
            di = (KA * U - Ra * ck.I - Kb * n_ * speed) / La
            # at the limit the amplifier's current regulator holds the current: no rise beyond it
            di = ca.if_else(ca.logic_and(ck.I >= lim, di > 0), 0, ca.if_else(ca.logic_and(ck.I <= -lim, di < 0), 0, di))
        else:
            tau_in = ck.gain * U
            D_mot = ca.vertcat(*[c(m.n**2 * m.B_m + m.B_g + m.n**2 * m.K_m * m.K_b / m.R_a) if m else ca.SX(0)
                                 for m in motors])  # the motor's viscous friction and back-EMF
        tau_c = g * contact_torque(TH - Q, OM - QD, b, k, cc)
        M_L = ck.M_total - ca.diag(g * Jm)
        link_force = g * tau_c + (1 - g) * tau_in - ck.rigid_bias - (D_link + (1 - g) * D_mot) * QD
        qdd = solve(M_L, link_force)
        omd = g * (tau_in - D_mot * OM - tau_c) / (Jm + (1 - g)) + (1 - g) * qdd
        thd = g * OM + (1 - g) * QD
        if inductance:
            x = ca.vertcat(Q, QD, ck.I, TH, OM)
            f = ca.vertcat(QD, qdd, di, thd, omd)
            sfx, label = "_inductance_drive", "x = (q, qd, i_a, theta, omega)"
        else:
            x = ca.vertcat(Q, QD, TH, OM)
            f = ca.vertcat(QD, qdd, thd, omd)
            sfx, label = "_drive", "x = (q, qd, theta, omega)"
        xs = ca.SX.sym("x", x.shape[0])
        f_x = ca.substitute(f, x, xs)
        fun = ca.Function("f", [xs, U, pe], [f_x])
        h = ca.SX.sym("h")
        out += [
            Kernel("state_derivative" + sfx, [("x", xs), ("u", U), ("p", pe)], [("xdot", f_x)],
                   f"dx/dt = f(x, u) of the two-inertia drive (generators/drive.py), {label}."),
            Kernel("rk4_substep" + sfx, [("x", xs), ("u", U), ("p", pe), ("h", h)],
                   [("x_next", rk4(lambda z: fun(z, U, pe), xs, h))], f"One RK4 step of length h [s], {label}."),
        ]
    return out
