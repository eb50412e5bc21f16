"""CasADi kernels of a chain model: what a model's generated folder contains.

The symbolic model (:class:`~fopid.derive.symbolic.chain.ChainModel`) gives the link data, U(q) and
the motor terms in SymPy; they are translated to CasADi (shared sub-expressions become one
node each) and the dynamics are built there, sized for real arms:

- M(q) by the composite-rigid-body algorithm; the tests hold it to the symbolic
  M_link = sum_j m_j Jv_j^T Jv_j + Jw_j^T I_j Jw_j of ChainModel;

- the bias vector h(q, qd) = C(q, qd) qd + g(q) by a recursive Newton-Euler pass
  (Luh, Walker & Paul 1980) over the same link data, in CasADi: O(n) operations, no
  symbolic expansion on the fast path;
- forward dynamics by a fixed-size L D L^T factorization of M (symmetric positive
  definite), pivots from the tip to the base, unrolled in the generated C: smaller and more
  accurate than a generic symbolic inverse, and without the square roots of Cholesky;
- C(q, qd) itself as (1/2) d(h - g)/d(qd): h - g = sum_jk Gamma_ijk qd_j qd_k with the
  Christoffel symbols Gamma_ijk symmetric in j, k, so its qd-Jacobian is exactly 2 C
  (the C for which dM/dt - 2C is skew-symmetric).

Every kernel takes the parameter vector ``p`` (order of the model's parameters), so a
user overrides parameters without re-deriving.
"""
from __future__ import annotations

import casadi as ca
import sympy as sp

from ..codegen import MODULE_TEMPLATES, Binding, Kernel, scalar
from ..codegen.sym2casadi import SympyToCasadi
from ..sources.model_file import ModelError
from ..symbolic.chain import ChainModel
from ..symbolic.newton_euler import backward_pass, joint_motions, link_frames, skew
from .description import MODEL, Module
from .loop import ROW_GROUPS, STOP_CODES
from .manipulator import rk4
from . import drive as drive_kernels

__all__ = ["ChainKernels", "DEFAULT_STRIBECK_RAD_S", "MODULE", "check_positive_definite", "files", "friction_defaults",
           "ldlt_solve", "parameter_table"]


def ldlt_solve(M: ca.SX, b: ca.SX, tip_first: bool = True) -> ca.SX:
    """x with M x = b for a symmetric positive-definite M, by an unrolled M = L D L^T factorization
    (Golub & Van Loan, Matrix Computations, alg. 4.1.2): no square roots and one division per pivot
    (1/d_j, then products), where Cholesky takes n square roots and n(n+1)/2 + 2n divisions.

    ``tip_first``: pivots from the last coordinate to the first (M = U D U^T, the elimination order
    of the articulated-body algorithm): on arm6 it measured 11-16 % faster than base-first in the
    same C loop (fewer operations: a structural zero of M, arm6's wrist_2-wrist_3 entry, stays out
    of the factor, where base-first elimination fills it in; and the tip's entries, which the
    composite-body pass finishes first, start the factorization); base-first L D L^T measured 17 %
    faster than Cholesky."""
    n = M.shape[0]
    order = list(reversed(range(n))) if tip_first else list(range(n))
    Mp = [[M[order[i], order[j]] for j in range(n)] for i in range(n)]
    L = [[None] * n for _ in range(n)]
    d_inv = [None] * n
    d = [None] * n
    for j in range(n):
        ld = [L[j][k] * d[k] for k in range(j)]  # l_jk d_k, shared by the column below
        d[j] = Mp[j][j] - sum((L[j][k] * ld[k] for k in range(j)), ca.SX(0))
        d_inv[j] = 1 / d[j]
        for i in range(j + 1, n):
            L[i][j] = (Mp[i][j] - sum((L[i][k] * ld[k] for k in range(j)), ca.SX(0))) * d_inv[j]
    y = [None] * n
    for i in range(n):  # L y = b
        y[i] = b[order[i]] - sum((L[i][k] * y[k] for k in range(i)), ca.SX(0))
    x = [None] * n
    for i in reversed(range(n)):  # D L^T x = y
        x[i] = y[i] * d_inv[i] - sum((L[k][i] * x[k] for k in range(i + 1, n)), ca.SX(0))
    out = [None] * n
    for i, k in enumerate(order):
        out[k] = x[i]
    return ca.vertcat(*out)


class ChainKernels:
    """The SX graphs of one model (q, qd, qdd, u, i_a, p symbols and the derived terms)."""

    def __init__(self, model: ChainModel):
        self.model = model
        d = model.desc
        n = self.n = model.n
        self.params = [p.name for p in d.parameters]
        self.p = ca.SX.sym("p", len(self.params))
        sx = {k: ca.SX.sym(k, n) for k in ("q", "qd", "qdd", "u", "i_a")}
        self.Q, self.QD, self.QDD, self.U, self.I = (sx[k] for k in ("q", "qd", "qdd", "u", "i_a"))
        mapping = {p.symbol: self.p[j] for j, p in enumerate(d.parameters)}
        for name, vec in (("q", model.q), ("qd", model.qd), ("qdd", model.qdd), ("u", model.u), ("i_a", model.i_a)):
            mapping.update({vec[j]: sx[name][j] for j in range(n)})
        self.conv = SympyToCasadi(mapping)
        c = self.conv
        self.frames = self._link_frames()  # one sin/cos per joint, shared by CRBA and Newton-Euler
        self.M_link = self.crba()
        self.rotor = c(model.rotor_inertia)
        self.M_total = self.M_link + self.rotor
        self.U_pot = c(sp.Matrix([model.potential]))
        self.g_link = ca.gradient(self.U_pot, self.Q)
        self.D = c(model.damping)
        self.gain = c(model.voltage_gain)
        self.scale = c(model.voltage_scale)
        self.rigid_bias = self.rnea(self.QD, ca.SX.zeros(self.n), gravity=True)  # C_link qd + g_link
        self.coriolis_qd = self.rnea(self.QD, ca.SX.zeros(self.n), gravity=False)
        self.bias = self.rigid_bias + ca.mtimes(self.D, self.QD)

    def _link_frames(self):
        """(T, per joint (R_i, p_i, axis_i)): the coordinate map and the rotation and origin of frame i
        in frame i-1 after the motion, built once (the SX graph does not merge a second sin(q_i))."""
        T = ca.DM(sp.matrix2numpy(self.model.coordinate_map, dtype=float))
        return T, list(link_frames(self.model.desc, self.conv, ca.mtimes(T, self.Q)))

    def crba(self) -> ca.SX:
        """M_link(q) by the composite-rigid-body algorithm (Walker & Orin 1982) in joint frames:
        a third of the operations of the Jacobian form for a six-joint arm; the symbolic Jacobian
        form (ChainModel.mass_matrix_link) is what the tests hold it to."""
        d, c, n = self.model.desc, self.conv, self.n
        T, frames = self.frames
        comp = []
        for jt in d.joints:
            m, com, Ic = c(jt.link.mass), c(jt.link.com), c(jt.link.inertia)
            comp.append([m, m * com, _symmetric(Ic - m * ca.mtimes(skew(com), skew(com)))])  # about the joint origin
        for i in reversed(range(1, n)):  # composite bodies, tip to base, each in its joint's frame
            m, h, Io = comp[i]
            R, p, _ = frames[i]
            hR = ca.mtimes(R, h)
            P, H = skew(p), skew(hR)
            PH = ca.mtimes(P, H)  # H P = (P H)^T for skew P, H
            I_parent = _symmetric(ca.mtimes(ca.mtimes(R, Io), R.T) - PH - PH.T - m * ca.mtimes(P, P))
            pm, ph, pI = comp[i - 1]
            comp[i - 1] = [pm + m, ph + hR + m * p, pI + I_parent]
        M = ca.SX(n, n)
        for i in range(n):
            m, h, Io = comp[i]
            a = frames[i][2]
            revolute = d.joints[i].kind == "revolute"
            f, nn = (ca.cross(a, h), ca.mtimes(Io, a)) if revolute else (m * a, ca.cross(h, a))
            for j in range(i, -1, -1):  # the force of a unit motion of joint i, seen by joints j <= i
                M[i, j] = ca.dot(frames[j][2], nn if d.joints[j].kind == "revolute" else f)
                M[j, i] = M[i, j]
                if j > 0:
                    R, p, _ = frames[j]
                    f = ca.mtimes(R, f)
                    nn = ca.mtimes(R, nn) + ca.cross(p, f)
        return ca.mtimes(ca.mtimes(T.T, M), T)

    def per_motor(self, key: str, default) -> ca.SX:
        return ca.vertcat(*[self.conv(getattr(j.motor, key)) if j.motor else ca.SX(default)
                            for j in self.model.desc.joints])

    def rnea(self, qd: ca.SX, qdd: ca.SX, gravity: bool = True) -> ca.SX:
        """Generalized forces of the links (no rotors, no damping) for (q, qd, qdd) [N m], by
        the recursive Newton-Euler algorithm in joint frames; coordinates q map to the relative
        joint motions theta = T q (absolute joints), and forces back by T^T."""
        d, c = self.model.desc, self.conv
        T, frames = self.frames
        thd, thdd = ca.mtimes(T, qd), ca.mtimes(T, qdd)
        g = c(d.gravity) if gravity else ca.SX.zeros(3)
        Rs, ps, Fs, Ns, cs, axes = [], [], [], [], [], []
        for jt, R, p, ax, w, dw, a in joint_motions(d, c, None, thd, thdd, -g, frames):  # base: a_0 = -g: gravity
            com, I, m = c(jt.link.com), c(jt.link.inertia), c(jt.link.mass)
            ac = a + ca.cross(dw, com) + ca.cross(w, ca.cross(w, com))
            Fs.append(m * ac)
            Ns.append(ca.mtimes(I, dw) + ca.cross(w, ca.mtimes(I, w)))
            Rs.append(R)
            ps.append(p)
            cs.append(com)
            axes.append(ax)
        return backward_pass(d, T, Rs, ps, Fs, Ns, axes, coms=cs)

    def coriolis_link(self) -> ca.SX:
        """Christoffel C(q, qd) = (1/2) d(C qd)/d(qd) (rotor inertia is constant: the same C)."""
        return 0.5 * ca.jacobian(self.coriolis_qd, self.QD)

    def rows_in_volts(self, A: ca.SX) -> ca.SX:
        return ca.mtimes(ca.diag(self.scale), A)

    def forward(self, u_torque: ca.SX, damping_qd: ca.SX | None = None) -> ca.SX:
        bias = self.bias if damping_qd is None else self.rigid_bias + damping_qd
        return ldlt_solve(self.M_total, u_torque - bias)

    def inductance_dynamics(self):
        """x = (q, qd, i_a): L_arm di/dt = K_A u - R_a i - K_b n qd; the link sees n K_m i."""
        d, c = self.model.desc, self.conv
        motors = [j.motor for j in d.joints]
        n_ = ca.vertcat(*[c(m.n) for m in motors])
        Km = ca.vertcat(*[c(m.K_m) for m in motors])
        Kb = ca.vertcat(*[c(m.K_b) for m in motors])
        KA = ca.vertcat(*[c(m.K_A) for m in motors])
        Ra = ca.vertcat(*[c(m.R_a) for m in motors])
        La = ca.vertcat(*[c(m.L_arm) for m in motors])
        mech = ca.vertcat(*[c(m.n**2 * m.B_m + m.B_g + j.damping) for m, j in zip(motors, d.joints)])
        acc = self.forward(n_ * Km * self.I, mech * self.QD)
        di = (KA * self.U - Ra * self.I - Kb * n_ * self.QD) / La
        return acc, di

    def friction_kernel(self, inductance: bool, sfx: str, label: str) -> Kernel:
        """``friction_dynamics``: dx/dt with a friction force f at the input and some joints stuck, and the
        force that holds each stuck joint (docs/friction.md).

        Inputs: x, u, p, f (per joint the friction force [input units], M q'' + P q' + d = u - f, a torque
        gain_i f_i; the plant step's C evaluates the friction law for it) and free (per joint 1: free,
        0: stuck). Stuck joints are constrained to qdd_i = 0: their rows and columns of M are replaced by
        the identity, so that the free joints obey M_FF qdd_F = rhs_F, and the holding force is what the
        unconstrained equation leaves over, hold = scale (rhs - M qdd) [input units] (0 on free joints)."""
        n, Q, QD, U, p = self.n, self.Q, self.QD, self.U, self.p
        f, w = ca.SX.sym("f", n), ca.SX.sym("w", n)
        if inductance:
            d, c = self.model.desc, self.conv
            nkm = ca.vertcat(*[c(j.motor.n * j.motor.K_m) for j in d.joints])
            mech = ca.vertcat(*[c(j.motor.n**2 * j.motor.B_m + j.motor.B_g + j.damping) for j in d.joints])
            drive = nkm * self.I - (self.rigid_bias + mech * QD)
            _, di = self.inductance_dynamics()
            x = ca.vertcat(Q, QD, self.I)
        else:
            drive = self.gain * U - self.bias
            x = ca.vertcat(Q, QD)
        rhs = drive - self.gain * f
        M = self.M_total
        Mm = ca.SX(n, n)
        for i in range(n):
            for j in range(n):
                Mm[i, j] = w[i] * w[j] * M[i, j] + ((1 - w[i]) if i == j else 0)
        qdd = ldlt_solve(Mm, w * rhs)
        hold = self.scale * (rhs - ca.mtimes(M, qdd))
        xdot = ca.vertcat(QD, qdd, di) if inductance else ca.vertcat(QD, qdd)
        xs = ca.SX.sym("x", x.shape[0])
        # both outputs in one substitution: they share M, the bias forces and the solve (two would copy them)
        both = ca.substitute(ca.vertcat(xdot, hold), x, xs)
        nx = x.shape[0]
        return Kernel("friction_dynamics" + sfx, [("x", xs), ("u", U), ("p", p), ("f", f), ("free", w)],
                      [("xdot", both[:nx]), ("hold", both[nx:])],
                      f"dx/dt with friction forces f [input units] and joints free = 0 stuck (1 free), and the "
                      f"holding forces of the stuck joints [input units], {label}; docs/friction.md.")

    def kernels(self) -> list[Kernel]:
        n, Q, QD, QDD, U, p = self.n, self.Q, self.QD, self.QDD, self.U, self.p
        volts = self.model.desc.has_motors
        unit = "V" if volts else "N m"
        M = self.rows_in_volts(self.M_total)
        P = self.rows_in_volts(self.coriolis_link() + self.D)
        g = self.rows_in_volts(self.g_link)
        qdd = self.forward(self.gain * U)
        kin = 0.5 * ca.dot(QD, ca.mtimes(self.M_total, QD))
        out = [
            Kernel("mass_matrix", [("q", Q), ("p", p)], [("M", M)],
                   f"M(q) [{unit} s^2/rad], row-major {n}x{n} (eq. 48 for this chain)."),
            Kernel("coriolis_matrix", [("q", Q), ("qd", QD), ("p", p)], [("P", P)],
                   f"P(q, qd) [{unit} s/rad], row-major {n}x{n}: Christoffel part + damping."),
            Kernel("gravity_vector", [("q", Q), ("p", p)], [("d", g)], f"d(q) [{unit}]."),
            Kernel("forward_dynamics", [("q", Q), ("qd", QD), ("u", U), ("p", p)], [("qdd", qdd)],
                   "qdd [rad/s^2] by the bias vector and an L D L^T solve."),
            Kernel("inverse_dynamics", [("q", Q), ("qd", QD), ("qdd", QDD), ("p", p)],
                   [("u", self.rows_in_volts(self.rnea(QD, QDD) + ca.mtimes(self.rotor, QDD)
                                             + ca.mtimes(self.D, QD)))], f"u [{unit}] by Newton-Euler."),
            Kernel("energy", [("q", Q), ("qd", QD), ("p", p)], [("E", ca.vertcat(kin, self.U_pot))],
                   "(kinetic incl. rotors and gears, potential) energy [J]."),
            Kernel("voltage_scale", [("p", p)], [("s", self.scale)],
                   "Per joint the factor from torque [N m] to input units (R_a/(n K_m K_A); 1 without motors)."),
            Kernel("gear_ratio", [("p", p)], [("n", self.per_motor("n", 1))],
                   "Per joint the gear ratio n (1 without motors): encoders on the motor shaft see n q."),
            Kernel("amplifier_gain", [("p", p)], [("K_A", self.per_motor("K_A", 1))],
                   "Per joint the amplifier gain K_A (1 without motors)."),
            Kernel("motor_inertia", [("p", p)], [("J", ca.diag(self.rotor))],
                   "Per joint the rotor and gear inertia n^2 J_m + J_g reflected to the joint [kg m^2] (0 without motors)."),
        ]
        variants = [(False, "")] + ([(True, "_inductance")] if self.model.desc.has_inductance else [])
        for inductance, sfx in variants:
            if inductance:
                x = ca.vertcat(Q, QD, self.I)
                acc, di = self.inductance_dynamics()
                f = ca.vertcat(QD, acc, di)
                label = "x = (q, qd, i_a)"
            else:
                x = ca.vertcat(Q, QD)
                f = ca.vertcat(QD, qdd)
                label = "x = (q, qd)"
            xs = ca.SX.sym("x", x.shape[0])
            f_x = ca.substitute(f, x, xs)
            fun = ca.Function("f", [xs, U, p], [f_x])
            h = ca.SX.sym("h")
            out += [
                self.friction_kernel(inductance, sfx, label),
                Kernel("state_derivative" + sfx, [("x", xs), ("u", U), ("p", p)], [("xdot", f_x)],
                       f"dx/dt = f(x, u), {label}."),
                Kernel("state_jacobians" + sfx, [("x", xs), ("u", U), ("p", p)],
                       [("A", ca.jacobian(f_x, xs)), ("B", ca.jacobian(f_x, U))], "df/dx and df/du, row-major."),
                Kernel("rk4_substep" + sfx, [("x", xs), ("u", U), ("p", p), ("h", h)],
                       [("x_next", rk4(lambda z: fun(z, U, p), xs, h))], f"One RK4 step of length h [s], {label}."),
            ]
        out += drive_kernels.kernels(self, [ind for ind, _ in variants], ldlt_solve)
        return out


def _symmetric(A: ca.SX) -> ca.SX:
    """A symmetric matrix from its upper triangle: the lower entries' nodes go unused, so the
    generated code computes each pair once (SX does not see that two products are equal)."""
    n = A.shape[0]
    out = ca.SX(n, n)
    for i in range(n):
        for j in range(i, n):
            out[i, j] = A[i, j]
            out[j, i] = A[i, j]
    return out


#: The Stribeck velocity [rad/s, m/s] when neither a config nor the model file gives one (docs/friction.md).
DEFAULT_STRIBECK_RAD_S = 0.01


def friction_defaults(d) -> dict[str, list]:
    """Per friction key the model file's per-joint values (:func:`~fopid.derive.sources.model_file.friction_table`;
    not given: 0, and None for static_v (= coulomb_v) and stribeck_rad_s (the default))."""
    keys = ("coulomb_v", "static_v", "stribeck_rad_s", "viscous_v_s_per_rad")
    none = {"static_v", "stribeck_rad_s"}
    table = getattr(d, "friction", None) or {}
    return {k: [v if v is not None or k in none else 0.0 for v in table.get(k, [None] * len(d.joints))] for k in keys}


def parameter_table(model: ChainModel) -> list[dict]:
    return [{"name": p.name, "value": p.value, "unit": p.unit, "description": p.description,
             "lower": p.lower, "strict": p.strict} for p in model.desc.parameters]


def check_positive_definite(ck: ChainKernels) -> None:
    """M(q) at the model's parameter values must be symmetric positive definite (the L D L^T
    solve relies on it): checked at q = 0 and at 20 seeded poses; a ``ModelError`` otherwise."""
    import numpy as np

    d = ck.model.desc
    Mf = ca.Function("M", [ck.Q, ck.p], [ck.M_total])
    terms = ca.Function("terms", [ck.Q, ck.QD, ck.p], [ck.bias, ck.scale, ck.gain])
    pv = np.array([float(p.value) for p in d.parameters])
    rng = np.random.default_rng(0)
    for q in [np.zeros(ck.n)] + [rng.uniform(-np.pi, np.pi, ck.n) for _ in range(20)]:
        M = np.array(Mf(q, pv))
        if not np.isfinite(M).all() or not all(np.isfinite(np.array(t)).all() for t in terms(q, np.ones(ck.n), pv)):
            raise ModelError(f"model {d.name}: M(q), the bias forces or the input scale are not finite at q = "
                             f"{np.round(q, 3).tolist()}: the model's values overflow double precision (reduce "
                             "the magnitudes of masses, lengths, inertias and motor constants)")
        eig = np.linalg.eigvalsh(0.5 * (M + M.T))
        if eig.min() <= 1e-12 * max(1.0, float(np.abs(eig).max())):
            flat = [d.joints[i].name for i in range(ck.n) if not M[i, i] > 0]
            raise ModelError(
                f"model {d.name}: M(q) is not positive definite at q = {np.round(q, 3).tolist()} (smallest "
                f"eigenvalue {eig.min():.3g}); "
                + (f"joint(s) {', '.join(flat)} move no mass or inertia and have no rotor inertia"
                   if flat else "a coordinate moves no inertia of its own (check masses, inertias and axes)"))


def files(model: ChainModel, module: str | None = None) -> dict[str, bytes]:
    """All generated files of one model (module name: the model's name)."""
    module = module or model.desc.name
    ck = ChainKernels(model)
    check_positive_definite(ck)
    ks = ck.kernels()
    n = model.n
    rigid = [(2 * n, "")] + ([(3 * n, "_inductance")] if model.desc.has_inductance else [])
    # the drive variants (generators/drive.py): two-inertia joints with backlash, the current limit (no
    # friction there yet: runtime/sim/drive.py refuses the combination)
    drive = [(drive_kernels.n_states(n, ind), sfx + "_drive", ind) for (_, sfx), ind in zip(rigid, (False, True))]
    npar_drive = len(ck.params) + drive_kernels.drive_size(n)
    plant_c = "".join(MODULE.render("module/plant_step.c.j2", module=module, nx=nx, nj=n, suffix=sfx,
                                    friction=True).decode()
                      + MODULE.render("chain/closed_loop.c.j2", module=module, nx=nx, nj=n, suffix=sfx,
                               row_groups=ROW_GROUPS, n_params=len(ck.params), encoder_offset="",
                               friction=True).decode()
                      for nx, sfx in rigid)
    plant_c += "".join(
        MODULE.render("module/plant_step_drive.c.j2", module=module, nx=nx, nj=n, suffix=sfx, inductance=ind,
                      n_params=len(ck.params),
                      current_limit_field=drive_kernels.DRIVE_FIELDS.index("current_limit")).decode()
        + MODULE.render("chain/closed_loop.c.j2", module=module, nx=nx, nj=n, suffix=sfx, row_groups=ROW_GROUPS,
                        n_params=npar_drive, friction=False,
                        encoder_offset=f"(p[{npar_drive - 1}] != 0.0 ? {nx - 2 * n} : 0)").decode()
        for nx, sfx, ind in drive)
    # (states, suffix, the loops' p: the model's parameters then the friction fr / the drive's, the plant step's p, friction)
    variants = [(nx, sfx, len(ck.params) + 4 * n, len(ck.params), True) for nx, sfx in rigid] + \
        [(nx, sfx, npar_drive, npar_drive, False) for nx, sfx, _ in drive]
    plant_h = '#include "controller_api.h"\n#include "servoio_api.h"\n#include "reference_api.h"\n#include "metrics_api.h"\n\n' + "".join(
        f"int fopid_{module}_plant_step{sfx}(const double *x, const double *u, const double *p,\n"
        f"        double period, int substeps, double *x_next);  /* {nx} states */\n"
        + (f"/* The plant step with friction fr[{4 * n}] = (F_c, F_s, v_s, b_v) per joint; see api.c. */\n"
           f"int fopid_{module}_plant_step_friction{sfx}(const double *x, const double *u, const double *p,\n"
           f"        const double *fr, double period, int substeps, double *x_next);\n" if fric else "")
        + f"/* Samples k_first .. min(k_end, n_samples + 1) - 1 of a closed-loop run, from x (updated); see api.c. */\n"
        f"int fopid_{module}_closed_loop_segment{sfx}(const double *p, const double *ctrl_cfg, const double *io_cfg,\n"
        f"        const double *ref_cfg, const double *lim_lo, const double *lim_hi, int io_cfg_len, int ref_cfg_len,\n"
        f"        double period, int substeps,\n"
        f"        long long k_first, long long k_end, long long n_samples, double *x, double *ctrl_state,\n"
        f"        double *io_state, double *traj, double *status);\n"
        f"/* One whole closed-loop run (the batch kernel); see api.c. */\n"
        f"int fopid_{module}_closed_loop{sfx}(const double *p, const double *ctrl_cfg, const double *io_cfg,\n"
        f"        const double *x0, const double *ref_cfg, const double *lim_lo, const double *lim_hi, int io_cfg_len,\n"
        f"        int ref_cfg_len, double period, int substeps, long long n_samples, double *ctrl_state, double *io_state,\n"
        f"        double *traj, double *status);\n"
        f"/* n_runs whole runs with their figures of merit (sweeps, design steps); see api.c. */\n"
        f"int fopid_{module}_closed_loop_batch{sfx}(const double *p, const double *ctrl_cfg, const double *ctrl_of_run,\n"
        f"        const double *io_cfg, const double *io_state0, const double *x0, const double *ref_cfg, const double *lim_lo,\n"
        f"        const double *lim_hi, const double *t, int n_runs, int n_ctrl, int io_cfg_len, int ref_cfg_len, double period,\n"
        f"        int substeps,\n"
        f"        long long n_samples, double *ctrl_state, double *io_state, double *traj, double *status, double *metrics);\n"
        for nx, sfx, _, _, fric in variants)
    loops = [Binding("closed_loop" + sfx,
                     [{"name": "p", "size": npar}, {"name": "ctrl_cfg", "size": f"{n} * (Py_ssize_t)FOPID_CTRL_CFG_SIZE",
                                                    "trusted": True},
                      {"name": "io_cfg", "size": "io_cfg_len", "trusted": True}, {"name": "x0", "size": nx},
                      {"name": "ref_cfg", "size": "ref_cfg_len", "trusted": True}, {"name": "lim_lo", "size": n, "trusted": True},
                      {"name": "lim_hi", "size": n, "trusted": True}],
                     [{"name": "ctrl_state", "size": f"{n} * (Py_ssize_t)FOPID_CTRL_STATE_SIZE"},
                      {"name": "io_state", "size": f"FOPID_SERVOIO_STATE_SIZE({n})"},
                      {"name": "traj", "size": f"((Py_ssize_t)n_samples + 1) * {len(ROW_GROUPS) * n}"}, {"name": "status", "size": "FOPID_LOOP_STATUS_SIZE"}],
                     [scalar("io_cfg_len", "int", 1, "INT_MAX"), scalar("ref_cfg_len", "int", 1, "INT_MAX"), scalar("period", "double"),
                      scalar("substeps", "int", 1, "FOPID_MAX_SUBSTEPS"), scalar("n_samples", "long long", 0, "FOPID_MAX_SAMPLES")],
                     doc=f"One whole closed-loop run ({nx} states).", release_gil=True)
             for nx, sfx, npar, _, _ in variants]
    runs = "(Py_ssize_t)n_runs"
    loops += [Binding("closed_loop_batch" + sfx,
                      [{"name": "p", "size": f"{runs} * {npar}"},
                       {"name": "ctrl_cfg", "size": f"(Py_ssize_t)n_ctrl * {n} * (Py_ssize_t)FOPID_CTRL_CFG_SIZE",
                        "trusted": True},
                       {"name": "ctrl_of_run", "size": runs, "trusted": True},
                       {"name": "io_cfg", "size": f"{runs} * io_cfg_len", "trusted": True},
                       {"name": "io_state0", "size": f"{runs} * FOPID_SERVOIO_STATE_SIZE({n})", "trusted": True},
                       {"name": "x0", "size": f"{runs} * {nx}"}, {"name": "ref_cfg", "size": f"{runs} * ref_cfg_len", "trusted": True},
                       {"name": "lim_lo", "size": n, "trusted": True}, {"name": "lim_hi", "size": n, "trusted": True},
                       {"name": "t", "size": "(Py_ssize_t)n_samples + 1"}],
                      [{"name": "ctrl_state", "size": f"{n} * (Py_ssize_t)FOPID_CTRL_STATE_SIZE"},
                       {"name": "io_state", "size": f"FOPID_SERVOIO_STATE_SIZE({n})"},
                       {"name": "traj", "size": f"((Py_ssize_t)n_samples + 1) * {len(ROW_GROUPS) * n}"},
                       {"name": "status", "size": f"{runs} * FOPID_LOOP_STATUS_SIZE"},
                       {"name": "metrics", "size": f"{runs} * {n} * FOPID_METRICS_COUNT"}],
                      [scalar("n_runs", "int", 1, "FOPID_MAX_BATCH_RUNS"), scalar("n_ctrl", "int", 1, "FOPID_MAX_BATCH_RUNS"),
                       scalar("io_cfg_len", "int", 1, "INT_MAX"), scalar("ref_cfg_len", "int", 1, "INT_MAX"),
                       scalar("period", "double"), scalar("substeps", "int", 1, "FOPID_MAX_SUBSTEPS"),
                       scalar("n_samples", "long long", 0, "FOPID_MAX_SAMPLES")],
                      doc=f"n_runs whole closed-loop runs of n_ctrl controller configurations and their figures of merit "
                          f"({nx} states).", release_gil=True)
              for nx, sfx, npar, _, _ in variants]
    steps = [Binding("plant_step" + sfx, [{"name": "x", "size": nx}, {"name": "u", "size": n},
                                          {"name": "p", "size": npar_step}], [{"name": "x_next", "size": nx}],
                     [scalar("period", "double"), scalar("substeps", "int", 1, "FOPID_MAX_SUBSTEPS")],
                     doc=f"State after one period by RK4 substeps ({nx} states).")
             for nx, sfx, _, npar_step, _ in variants]
    steps += [Binding("plant_step_friction" + sfx, [{"name": "x", "size": nx}, {"name": "u", "size": n},
                                                    {"name": "p", "size": len(ck.params)}, {"name": "fr", "size": 4 * n}],
                      [{"name": "x_next", "size": nx}],
                      [scalar("period", "double"), scalar("substeps", "int", 1, "FOPID_MAX_SUBSTEPS")],
                      doc=f"State after one period with friction and exact stiction ({nx} states).")
              for nx, sfx in rigid]
    d = model.desc
    header = (f"{d.name}: serial chain of {n} joints ({', '.join(j.name for j in d.joints)}), "
              f"{'geared DC motors, input in volts' if d.has_motors else 'torque-driven, input in N m'}.\n"
              "M(q) qdd + P(q, qd) qd + d(q) = u; p = parameter vector (PARAMETER_NAMES of the Python API).")
    return MODULE.sources(module, ks, header, extra_c=plant_c, extra_h=plant_h, extra_bindings=steps + loops,
                          parameters=parameter_table(model),
                          joints=[{"name": j.name, "kind": j.kind} for j in d.joints], n_joints=n,
                          input_unit="V" if d.has_motors else "N m", has_inductance=d.has_inductance,
                          drive_fields=drive_kernels.DRIVE_FIELDS,
                          friction_defaults=friction_defaults(d), default_stribeck=DEFAULT_STRIBECK_RAD_S,
                          description=d.description, source=d.source, stop_codes=STOP_CODES)


#: The description of the module (:class:`~fopid.derive.generators.description.Module`).
MODULE = Module(name=MODEL,
                summary='A serial-chain model (a model file or a URDF): its dynamics kernels, RK4 plant step and closed-loop batch kernel.',
                templates={**MODULE_TEMPLATES, "module/plant_step.c.j2": "{module}_api.c",
                           "module/plant_step_drive.c.j2": "{module}_api.c", "chain/closed_loop.c.j2": "{module}_api.c", "chain/chain.py.j2": "{module}.py"},
                build=files,
                depends=("controller", "servoio", "reference", "metrics"))
