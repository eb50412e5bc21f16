"""Lagrange model of the 3-DOF angular manipulator with geared DC motors.

Rojas-Moreno & Jara-Sandoval, Section III. The model is built from the physics:
link kinematics (eqs. 33-34) -> energies (eqs. 30-32) -> Lagrange equations
(eqs. 24-29) -> joint torques, then the armature/gear model (eqs. 37-47)
converts torques into armature voltages, giving eq. 48,

    M(q) q'' + P(q, q') q' + d(q) = u          [u in volts]

with P = C + D: C the Coriolis/centrifugal matrix built from Christoffel symbols
(so that dM/dt - 2C is skew-symmetric) and D the diagonal viscous + back-EMF
damping. The printed matrices of eq. 48 are in :mod:`fopid.derive.symbolic.printed` and
their differences from this derivation in ``docs/errata.md``.

Angles (rad): q1 base about the vertical axis; q2 arm and q3 forearm measured
from the upward vertical (eqs. 33-34: z = ... + L cos q), so q = 0 is the
upright, gravitationally unstable pose.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import sympy as sp

from ..sources.parameters import load_table

__all__ = ["Actuator", "ManipulatorModel", "N_JOINTS", "P", "PARAMETER_NAMES", "actuator", "christoffel_coriolis",
           "i_a", "lagrange_residual", "lagrangian", "link_energies", "link_positions", "q", "qd", "qdd",
           "table1_values", "u"]

#: Table I entries used by the model, in the order of the generated parameter vector.
PARAMETER_NAMES = (
    "m1", "m2", "m3", "d", "b", "d1", "L_a", "L1", "L2", "L3",
    "J1", "J2", "J3", "J_m", "J_g", "B_m", "B_g", "n", "R_a", "L_arm",
    "K_A", "K_m", "K_b", "g",
)

#: Symbol for each parameter (named as in the data file).
P = {name: sp.Symbol(name, positive=True) for name in PARAMETER_NAMES}

N_JOINTS = 3


def _vec(prefix: str) -> sp.Matrix:
    return sp.Matrix([sp.Symbol(f"{prefix}{i + 1}", real=True) for i in range(N_JOINTS)])


#: Joint angles q [rad], rates qd [rad/s], accelerations qdd [rad/s^2],
#: armature voltages u [V] (before the amplifier gain K_A), armature currents i [A].
q, qd, qdd, u, i_a = _vec("q"), _vec("qd"), _vec("qdd"), _vec("u"), _vec("i")


def table1_values() -> dict[sp.Symbol, sp.Rational]:
    """Exact Table I values of [R] keyed by the model's symbols.

    Returns
    -------
    dict of sympy.Symbol to sympy.Rational
        The value of each :data:`PARAMETER_NAMES` entry, in SI units (as in ``parameters.toml``).
    """
    table = load_table("rojas_table1")
    return {P[k]: table[k].value for k in PARAMETER_NAMES}


def link_positions() -> tuple[sp.Matrix, sp.Matrix]:
    """Centres of mass of arm and forearm in base coordinates [m] ([R] eqs. 33, 34).

    Returns
    -------
    r2, r3 : sympy.Matrix
        3x1 positions [m] of the arm's and the forearm's centre of mass, functions of :data:`q`.
    """
    q1, q2, q3 = q
    h = P["b"] + P["d"] + P["d1"]
    rho2 = P["L2"] * sp.sin(q2)
    rho3 = P["L_a"] * sp.sin(q2) + P["L3"] * sp.sin(q3)
    r2 = sp.Matrix([rho2 * sp.cos(q1), rho2 * sp.sin(q1), h + P["L2"] * sp.cos(q2)])
    r3 = sp.Matrix([rho3 * sp.cos(q1), rho3 * sp.sin(q1), h + P["L_a"] * sp.cos(q2) + P["L3"] * sp.cos(q3)])
    return r2, r3


def _speed_squared(r: sp.Matrix) -> sp.Expr:
    v = r.jacobian(q) * qd
    return sp.expand(sp.trigsimp(sp.expand((v.T * v)[0])))


def link_energies() -> dict[str, sp.Expr]:
    """Kinetic V_i and potential U_i energies of base, arm, forearm [J] ([R] eqs. 30-32).

    Returns
    -------
    dict of str to sympy.Expr
        ``"V1", "V2", "V3", "U1", "U2", "U3"`` [J], functions of :data:`q` and :data:`qd`.
    """
    r2, r3 = link_positions()
    g = P["g"]
    return {
        "V1": sp.Rational(1, 2) * P["J1"] * qd[0] ** 2,
        "V2": sp.Rational(1, 2) * P["J2"] * qd[1] ** 2 + sp.Rational(1, 2) * P["m2"] * _speed_squared(r2),
        "V3": sp.Rational(1, 2) * P["J3"] * qd[2] ** 2 + sp.Rational(1, 2) * P["m3"] * _speed_squared(r3),
        "U1": P["m1"] * g * P["L1"],
        "U2": P["m2"] * g * r2[2],
        "U3": P["m3"] * g * r3[2],
    }


def lagrangian() -> sp.Expr:
    """L = V - U ([R] eqs. 24, 26) [J].

    Returns
    -------
    sympy.Expr
        The links' Lagrangian [J] (rotors and gears not included).
    """
    e = link_energies()
    return e["V1"] + e["V2"] + e["V3"] - (e["U1"] + e["U2"] + e["U3"])


def christoffel_coriolis(M: sp.Matrix) -> sp.Matrix:
    """C(q, qd) with C_ij = sum_k Gamma_ijk qd_k, Gamma_ijk = (M_ij,k + M_ik,j - M_jk,i)/2.

    With this C, dM/dt - 2 C is skew-symmetric.

    Parameters
    ----------
    M : sympy.Matrix
        An n x n mass matrix, a function of the first n of :data:`q`.

    Returns
    -------
    sympy.Matrix
        The n x n Coriolis/centrifugal matrix (units of M per second).
    """
    n = M.shape[0]
    C = sp.zeros(n, n)
    for i in range(n):
        for j in range(n):
            C[i, j] = sum(
                sp.Rational(1, 2) * (M[i, j].diff(q[k]) + M[i, k].diff(q[j]) - M[j, k].diff(q[i])) * qd[k]
                for k in range(n)
            )
    return C.applyfunc(sp.expand)


@dataclass(frozen=True)
class Actuator:
    """Geared DC motor of one joint ([R] eqs. 37-47), armature inductance neglected.

    Torque delivered to the link ([R] eq. 45):
    T = -J_eq q'' - (B_eq + n^2 K_m K_b / R_a) q' + (n K_m K_A / R_a) u.

    Parameters
    ----------
    J_eq : sympy.Expr
        Reflected inertia n^2 J_m + J_g [kg m^2].
    B_eq : sympy.Expr
        Reflected viscous friction n^2 B_m + B_g [N m s/rad].
    back_emf_damping : sympy.Expr
        The back-EMF's damping n^2 K_m K_b / R_a [N m s/rad].
    voltage_gain : sympy.Expr
        Torque per input volt n K_m K_A / R_a [N m/V].
    """

    J_eq: sp.Expr  # kg m^2, n^2 J_m + J_g
    B_eq: sp.Expr  # N m s/rad, n^2 B_m + B_g
    back_emf_damping: sp.Expr  # N m s/rad, n^2 K_m K_b / R_a
    voltage_gain: sp.Expr  # N m/V, n K_m K_A / R_a


def actuator() -> Actuator:
    """The joints' common :class:`Actuator` in the symbols :data:`P`.

    Returns
    -------
    Actuator
        Its four coefficients as expressions of Table I's symbols.
    """
    n, Km, Kb, KA, Ra = P["n"], P["K_m"], P["K_b"], P["K_A"], P["R_a"]
    return Actuator(
        J_eq=n**2 * P["J_m"] + P["J_g"],
        B_eq=n**2 * P["B_m"] + P["B_g"],
        back_emf_damping=n**2 * Km * Kb / Ra,
        voltage_gain=n * Km * KA / Ra,
    )


class ManipulatorModel:
    """Symbolic eq. 48 of the manipulator, derived from first principles.

    Attributes are SymPy matrices in the symbols ``q, qd, qdd, u, i_a`` and ``P``.
    Link terms (``*_link``) are in N m; eq.-48 terms are scaled by
    R_a/(n K_m K_A) and are in volts.
    """

    @cached_property
    def energies(self) -> dict[str, sp.Expr]:
        return link_energies()

    @cached_property
    def kinetic_link(self) -> sp.Expr:
        e = self.energies
        return e["V1"] + e["V2"] + e["V3"]

    @cached_property
    def potential(self) -> sp.Expr:
        e = self.energies
        return e["U1"] + e["U2"] + e["U3"]

    @cached_property
    def mass_matrix_link(self) -> sp.Matrix:
        """Link inertia matrix [kg m^2], Hessian of V in qd."""
        H = sp.hessian(self.kinetic_link, qd)
        return H.applyfunc(lambda e: sp.trigsimp(sp.expand(e)))

    @cached_property
    def coriolis_link(self) -> sp.Matrix:
        return christoffel_coriolis(self.mass_matrix_link)

    @cached_property
    def gravity_link(self) -> sp.Matrix:
        """dU/dq [N m]."""
        return sp.Matrix([sp.expand(self.potential.diff(qi)) for qi in q])

    @cached_property
    def actuator(self) -> Actuator:
        return actuator()

    @cached_property
    def kinetic(self) -> sp.Expr:
        """Total kinetic energy including rotors and gears, (1/2) J_eq qd_i^2 each [J]."""
        return self.kinetic_link + sp.Rational(1, 2) * self.actuator.J_eq * sum(v**2 for v in qd)

    @cached_property
    def voltage_scale(self) -> sp.Expr:
        """R_a / (n K_m K_A) [V/(N m)]: turns joint torques into armature voltages (eq. 48)."""
        return 1 / self.actuator.voltage_gain

    # --- eq. 48 -----------------------------------------------------------------
    @cached_property
    def mass_matrix(self) -> sp.Matrix:
        """M(q) of eq. 48 [V s^2/rad]."""
        a = self.actuator
        return (self.voltage_scale * (self.mass_matrix_link + a.J_eq * sp.eye(N_JOINTS))).applyfunc(sp.expand)

    @cached_property
    def coriolis_part(self) -> sp.Matrix:
        """Christoffel part of P [V s/rad]; dM/dt - 2 C is skew-symmetric."""
        return (self.voltage_scale * self.coriolis_link).applyfunc(sp.expand)

    @cached_property
    def damping_matrix(self) -> sp.Matrix:
        """Diagonal of P: (B_eq + n^2 K_m K_b / R_a) R_a/(n K_m K_A) [V s/rad]."""
        a = self.actuator
        return sp.expand(self.voltage_scale * (a.B_eq + a.back_emf_damping)) * sp.eye(N_JOINTS)

    @cached_property
    def coriolis_matrix(self) -> sp.Matrix:
        """P(q, qd) of eq. 48 [V s/rad]."""
        return self.coriolis_part + self.damping_matrix

    @cached_property
    def gravity_vector(self) -> sp.Matrix:
        """d(q) of eq. 48 [V]."""
        return (self.voltage_scale * self.gravity_link).applyfunc(sp.expand)

    @cached_property
    def inverse_dynamics(self) -> sp.Matrix:
        """u = M qdd + P qd + d [V]."""
        return self.mass_matrix * qdd + self.coriolis_matrix * qd + self.gravity_vector

    @cached_property
    def forward_dynamics(self) -> sp.Matrix:
        """qdd = M^-1 (u - P qd - d) [rad/s^2].

        Evaluated in the torque form (M_link + J_eq I)^-1 (n K_m K_A/R_a u - (C_link + B) qd - g_link),
        in which the voltage factor of eq. 48 cancels: the same function with fewer operations.
        """
        a = self.actuator
        Mt = self.mass_matrix_link + a.J_eq * sp.eye(N_JOINTS)
        h = (self.coriolis_link * qd).applyfunc(lambda e: sp.factor_terms(sp.expand(e)))
        torque = a.voltage_gain * u - h - (a.B_eq + a.back_emf_damping) * qd - self.gravity_link
        return _solve(Mt, torque)

    # --- state space ------------------------------------------------------------
    def state(self, inductance: bool = False) -> sp.Matrix:
        """x = (q, qd) [rad, rad/s], or (q, qd, i_a) [.., A] with armature inductance."""
        return sp.Matrix.vstack(q, qd, i_a) if inductance else sp.Matrix.vstack(q, qd)

    def state_derivative(self, inductance: bool = False) -> sp.Matrix:
        """f(x, u) of dx/dt = f(x, u).

        With ``inductance`` each joint gets its armature current as a state,
        L_arm di/dt = K_A u - R_a i - K_b n qd (eq. 37 with the L_arm di/dt term the
        paper neglects), and the link sees the torque n K_m i (eqs. 41-44).
        """
        if not inductance:
            return sp.Matrix.vstack(qd, self.forward_dynamics)
        a = self.actuator
        Mt = self.mass_matrix_link + a.J_eq * sp.eye(N_JOINTS)
        torque = P["n"] * P["K_m"] * i_a - (a.B_eq * qd) - self.coriolis_link * qd - self.gravity_link
        acc = _solve(Mt, torque)
        di = (P["K_A"] * u - P["R_a"] * i_a - P["K_b"] * P["n"] * qd) / P["L_arm"]
        return sp.Matrix.vstack(qd, acc, di.applyfunc(sp.expand))


def _solve(M: sp.Matrix, rhs: sp.Matrix) -> sp.Matrix:
    """Solve M x = rhs symbolically; M is block-diagonal (1 + 2x2) here, so LU stays small."""
    return M.LUsolve(rhs)


def lagrange_residual(model: ManipulatorModel) -> sp.Matrix:
    """d/dt(dL/dqd) - dL/dq - (M_link qdd + C_link qd + g_link), which must vanish ([R] eqs. 25, 27-29).

    Parameters
    ----------
    model : ManipulatorModel
        The model whose link matrices are checked against Lagrange's equations.

    Returns
    -------
    sympy.Matrix
        3x1, simplified: zeros when the model is right [N m].
    """
    L = lagrangian()
    out = []
    for k in range(N_JOINTS):
        dLdqd = L.diff(qd[k])
        ddt = sum(dLdqd.diff(q[j]) * qd[j] + dLdqd.diff(qd[j]) * qdd[j] for j in range(N_JOINTS))
        out.append(ddt - L.diff(q[k]))
    lhs = sp.Matrix(out)
    ref = model.mass_matrix_link * qdd + model.coriolis_link * qd + model.gravity_link
    return (lhs - ref).applyfunc(lambda e: sp.simplify(sp.expand(e)))
