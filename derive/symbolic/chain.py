"""Lagrange model of any serial chain of geared DC-motor joints, from a model description.

The generalization of eq. 48 of Rojas-Moreno & Jara-Sandoval (Section III) to n joints:

    M(q) q'' + P(q, q') q' + d(q) = u

- link kinematics: homogeneous transforms joint by joint (URDF conventions);
- M_link(q) = sum_j m_j Jv_j^T Jv_j + Jw_j^T R_j I_j R_j^T Jw_j from the link Jacobians
  (the kinetic energy of eqs. 30-32 for any chain) [kg m^2];
- g_link(q) = dU/dq with U = -sum_j m_j g^T p_j (eq. 32 for any gravity vector) [N m];
- C_link(q, q') from the Christoffel symbols of M_link (dM/dt - 2C skew-symmetric);
- per joint, the geared motor of eqs. 37-47: J_eq = n^2 J_m + J_g on the joint's
  coordinate, damping B_eq + n^2 K_m K_b / R_a (+ the joint's own viscous damping) and
  the torque (n K_m K_A / R_a) u; each row is then divided by n K_m K_A / R_a (eq. 48:
  the equation in volts). Without motors the input is the joint torque [N m].

A joint marked ``absolute`` is measured from the previous joint's reference (the paper's
q3 from the upward vertical): its link turns by q_j - q_(j-1) relative to its parent.

Fast numeric forms (the bias vector by differentiation, the Cholesky solve) are built in
:mod:`fopid.derive.generators.chain`; this module keeps the symbolic model the tests check.
"""
from __future__ import annotations

from functools import cached_property

import sympy as sp

from ..sources.model_file import ChainDescription

__all__ = ["ChainModel"]


class ChainModel:
    """Symbolic model of a :class:`ChainDescription` (the n-joint eq. 48 of [R]).

    Attributes are SymPy matrices in ``q, qd, qdd, u, i_a`` (n-vectors of symbols q1.., qd1.., ...)
    and the parameter symbols, computed on first use.

    Parameters
    ----------
    desc : ChainDescription
        The chain: joints, links, motors and gravity.
    """

    def __init__(self, desc: ChainDescription):
        self.desc = desc
        n = self.n = len(desc.joints)
        vec = lambda p: sp.Matrix([sp.Symbol(f"{p}{i + 1}", real=True) for i in range(n)])  # noqa: E731
        self.q, self.qd, self.qdd, self.u, self.i_a = vec("q"), vec("qd"), vec("qdd"), vec("u"), vec("i")

    # --- kinematics ----------------------------------------------------------------------
    @cached_property
    def coordinate_map(self) -> sp.Matrix:
        """T with theta = T q: the relative joint motions from the coordinates (absolute joints)."""
        T = sp.eye(self.n)
        for j, jt in enumerate(self.desc.joints):
            if jt.absolute:
                T[j, j - 1] = -1
        return T

    @cached_property
    def theta(self) -> sp.Matrix:
        return self.coordinate_map * self.q

    @cached_property
    def frames(self) -> list[tuple[sp.Matrix, sp.Matrix]]:
        """(R_j, o_j): rotation and origin of each joint's frame in the world, after its motion."""
        R, o = sp.eye(3), sp.zeros(3, 1)
        out = []
        for jt, th in zip(self.desc.joints, self.theta):
            o = o + R * jt.xyz
            R = R * jt.rotation
            if jt.kind == "revolute":
                R = R * _axis_rotation(jt.axis, th)
            else:
                o = o + R * jt.axis * th
            out.append((R, o))
        return out

    @cached_property
    def com_positions(self) -> list[sp.Matrix]:
        """Centre of mass of each link in the world [m]."""
        return [o + R * jt.link.com for (R, o), jt in zip(self.frames, self.desc.joints)]

    @cached_property
    def joint_axes_world(self) -> list[sp.Matrix]:
        return [R * jt.axis for (R, _), jt in zip(self.frames, self.desc.joints)]

    def angular_jacobian(self, j: int) -> sp.Matrix:
        """Jw_j: omega_j = Jw_j qd (3 x n) [rad/s per rad/s]."""
        cols = sp.zeros(3, self.n)
        for k in range(j + 1):
            if self.desc.joints[k].kind == "revolute":
                cols[:, k] = self.joint_axes_world[k]
        return cols * self.coordinate_map

    def linear_jacobian(self, j: int) -> sp.Matrix:
        return self.com_positions[j].jacobian(self.q)

    # --- Lagrangian terms -----------------------------------------------------------------
    @cached_property
    def mass_matrix_link(self) -> sp.Matrix:
        """M_link(q) [kg m^2] (or kg for prismatic rows) from the link Jacobians."""
        M = sp.zeros(self.n, self.n)
        for j, jt in enumerate(self.desc.joints):
            Jv, Jw = self.linear_jacobian(j), self.angular_jacobian(j)
            R = self.frames[j][0]
            M += jt.link.mass * (Jv.T * Jv) + Jw.T * (R * jt.link.inertia * R.T) * Jw
        return M

    @cached_property
    def potential(self) -> sp.Expr:
        """U(q) = -sum_j m_j g^T p_j [J]."""
        g = self.desc.gravity
        return -sum(((jt.link.mass * g.T * p)[0] for jt, p in zip(self.desc.joints, self.com_positions)),
                    sp.Integer(0))

    @cached_property
    def gravity_link(self) -> sp.Matrix:
        """dU/dq [N m]."""
        return sp.Matrix([self.potential.diff(qi) for qi in self.q])

    @cached_property
    def coriolis_link(self) -> sp.Matrix:
        """Christoffel C_link(q, qd): C_ij = sum_k (M_ij,k + M_ik,j - M_jk,i)/2 qd_k."""
        M, q, qd, n = self.mass_matrix_link, self.q, self.qd, self.n
        dM = [M.diff(qk) for qk in q]
        return sp.Matrix(n, n, lambda i, j: sum(sp.Rational(1, 2) * (dM[k][i, j] + dM[j][i, k] - dM[i][j, k]) * qd[k]
                                               for k in range(n)))

    # --- motors ---------------------------------------------------------------------------
    @cached_property
    def rotor_inertia(self) -> sp.Matrix:
        """diag(n^2 J_m + J_g) [kg m^2]."""
        return sp.diag(*[(m.n**2 * m.J_m + m.J_g) if (m := jt.motor) else 0 for jt in self.desc.joints])

    @cached_property
    def damping(self) -> sp.Matrix:
        """diag(n^2 B_m + B_g + n^2 K_m K_b / R_a + joint damping) [N m s/rad]."""
        out = []
        for jt in self.desc.joints:
            m = jt.motor
            out.append(jt.damping + ((m.n**2 * m.B_m + m.B_g + m.n**2 * m.K_m * m.K_b / m.R_a) if m else 0))
        return sp.diag(*out)

    @cached_property
    def voltage_gain(self) -> sp.Matrix:
        """Per joint n K_m K_A / R_a [N m/V] (1 without motors: the input is the torque)."""
        return sp.Matrix([(m.n * m.K_m * m.K_A / m.R_a) if (m := jt.motor) else sp.Integer(1)
                          for jt in self.desc.joints])

    @cached_property
    def voltage_scale(self) -> sp.Matrix:
        """Per joint R_a/(n K_m K_A) [V/(N m)]: torque -> armature command."""
        return self.voltage_gain.applyfunc(lambda e: 1 / e)

    # --- eq. 48, any n --------------------------------------------------------------------
    @cached_property
    def mass_matrix_total(self) -> sp.Matrix:
        return self.mass_matrix_link + self.rotor_inertia

    def _rows_in_volts(self, A: sp.Matrix) -> sp.Matrix:
        S = sp.diag(*self.voltage_scale)
        return S * A

    @cached_property
    def mass_matrix(self) -> sp.Matrix:
        return self._rows_in_volts(self.mass_matrix_total)

    @cached_property
    def coriolis_matrix(self) -> sp.Matrix:
        return self._rows_in_volts(self.coriolis_link + self.damping)

    @cached_property
    def gravity_vector(self) -> sp.Matrix:
        return self._rows_in_volts(self.gravity_link)

    @cached_property
    def kinetic(self) -> sp.Expr:
        """(1/2) qd^T (M_link + diag J_eq) qd [J]."""
        return (sp.Rational(1, 2) * self.qd.T * self.mass_matrix_total * self.qd)[0]

    def inverse_dynamics_expr(self) -> sp.Matrix:
        return self.mass_matrix * self.qdd + self.coriolis_matrix * self.qd + self.gravity_vector


def _axis_rotation(axis: sp.Matrix, th) -> sp.Matrix:
    """Rotation by th about the unit ``axis`` (Rodrigues); exact for the coordinate axes."""
    x, y, z = axis
    if (x, y, z) == (0, 0, 1):
        return sp.Matrix([[sp.cos(th), -sp.sin(th), 0], [sp.sin(th), sp.cos(th), 0], [0, 0, 1]])
    if (x, y, z) == (0, 1, 0):
        return sp.Matrix([[sp.cos(th), 0, sp.sin(th)], [0, 1, 0], [-sp.sin(th), 0, sp.cos(th)]])
    if (x, y, z) == (1, 0, 0):
        return sp.Matrix([[1, 0, 0], [0, sp.cos(th), -sp.sin(th)], [0, sp.sin(th), sp.cos(th)]])
    K = sp.Matrix([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return sp.eye(3) + sp.sin(th) * K + (1 - sp.cos(th)) * K * K
