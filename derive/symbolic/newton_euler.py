"""The recursive Newton-Euler passes (Luh, Walker & Paul 1980) in joint frames, in CasADi SX: written
once, shared by a chain model's dynamics (:mod:`fopid.derive.generators.chain`: the bias forces and
inverse dynamics) and its identification regressor (:mod:`fopid.derive.generators.regressor`: the
same passes in the links' standard parameters).

- :func:`link_frames`: per joint the rotation and origin of its frame in its parent's after the motion;
- :func:`joint_motions`: the forward pass, base to tip: angular velocity, angular acceleration and
  origin acceleration of each frame (gravity as the base's acceleration -g);
- :func:`backward_pass`: tip to base, each link's force and moment carried to its parent and
  projected on the joint's axis (or along it, for a prismatic joint).

The expressions are SX graphs built in a fixed order: the generated C depends on that order
(``make check``), so the passes are built exactly as they are written here.
"""
from __future__ import annotations

import casadi as ca
import sympy as sp

__all__ = ["backward_pass", "joint_motions", "link_frames", "rotation", "skew"]


def link_frames(desc, conv, th):
    """Per joint the rotation and origin of frame i in frame i-1 after the joint motion theta_i.

    URDF convention: the origin transform, then the motion about or along the axis.

    Parameters
    ----------
    desc : ChainDescription
        The chain (:class:`fopid.derive.sources.model_file.ChainDescription`).
    conv : callable
        SymPy -> CasADi SX of the description's exact numbers and symbols
        (a :class:`fopid.derive.codegen.SympyToCasadi`).
    th : casadi.SX
        The joint motions theta_i [rad or m], one per joint.

    Yields
    ------
    R : casadi.SX
        3x3 rotation of frame i in frame i-1.
    p : casadi.SX
        Origin of frame i in frame i-1 [m].
    axis : casadi.SX
        The joint's unit axis in frame i.
    """
    for i, jt in enumerate(desc.joints):
        ax, R0 = conv(jt.axis), conv(jt.rotation)
        R = ca.mtimes(R0, rotation(jt.axis, ax, th[i])) if jt.kind == "revolute" else R0
        p = conv(jt.xyz) + (ca.mtimes(R0, ax) * th[i] if jt.kind == "prismatic" else 0)
        yield R, p, ax


def joint_motions(desc, conv, th, thd, thdd, a0, frames=None):
    """The forward pass of Newton-Euler in joint frames, base to tip.

    Parameters
    ----------
    desc : ChainDescription
        The chain.
    conv : callable
        SymPy -> CasADi SX of the description's numbers and symbols.
    th : casadi.SX
        The joint motions theta [rad or m].
    thd : casadi.SX
        Their rates theta' [rad/s or m/s].
    thdd : casadi.SX
        Their accelerations theta'' [rad/s^2 or m/s^2].
    a0 : casadi.SX
        The base's acceleration [m/s^2] (-g carries gravity).
    frames : iterable, optional
        The :func:`link_frames` of ``th`` when already built.

    Yields
    ------
    tuple
        Per joint (joint, R, p, axis, w, dw, a): R and p the rotation and origin of frame i in frame
        i-1 after the motion, w, dw, a the angular velocity [rad/s], angular acceleration [rad/s^2]
        and origin acceleration [m/s^2] of frame i in its own coordinates.
    """
    w, dw, a = ca.SX.zeros(3), ca.SX.zeros(3), a0
    frames = frames if frames is not None else link_frames(desc, conv, th)
    for i, (jt, (R, p, ax)) in enumerate(zip(desc.joints, frames)):
        Rt = R.T
        a = ca.mtimes(Rt, a + ca.cross(dw, p) + ca.cross(w, ca.cross(w, p)))
        if jt.kind == "revolute":
            w_new = ca.mtimes(Rt, w) + ax * thd[i]
            dw = ca.mtimes(Rt, dw) + ax * thdd[i] + ca.cross(w_new, ax * thd[i])
            w = w_new
        else:
            w, dw = ca.mtimes(Rt, w), ca.mtimes(Rt, dw)
            a = a + ax * thdd[i] + 2 * ca.cross(w, ax * thd[i])
        yield jt, R, p, ax, w, dw, a


def backward_pass(desc, T, Rs, ps, Fs, Ns, axes, coms=None) -> ca.SX:
    """The backward pass of Newton-Euler: generalized forces from each link's force and moment.

    The moment of link i about its joint origin is ``Ns[i]`` plus, with ``coms``, the moment
    com_i x F_i of its force applied at its centre of mass ``coms[i]`` (``Ns`` then about the centre
    of mass); the child's force and moment are carried in by R_(i+1) and p_(i+1). Joint torques are
    the moments' components on the axes (forces', for prismatic joints), mapped back to the
    coordinates q by T^T.

    Parameters
    ----------
    desc : ChainDescription
        The chain (its joints' kinds).
    T : sympy.Matrix or casadi.SX
        The coordinate map, theta = T q.
    Rs : list of casadi.SX
        Each frame's rotation in its parent's (the forward pass's).
    ps : list of casadi.SX
        Each frame's origin in its parent's [m].
    Fs : list of casadi.SX
        Each link's force in its joint frame [N].
    Ns : list of casadi.SX
        Each link's moment in its joint frame [N m].
    axes : list of casadi.SX
        Each joint's unit axis in its frame.
    coms : list of casadi.SX, optional
        Each link's centre of mass in its frame [m].

    Returns
    -------
    casadi.SX
        The n generalized forces [N m or N], in the coordinates q.
    """
    n = len(Fs)
    tau = [None] * n
    f, nn = ca.SX.zeros(3), ca.SX.zeros(3)
    for i in reversed(range(n)):
        if i + 1 < n:
            fc = ca.mtimes(Rs[i + 1], f)
            nn = Ns[i] + ca.mtimes(Rs[i + 1], nn)
            if coms is not None:
                nn = nn + ca.cross(coms[i], Fs[i])
            nn = nn + ca.cross(ps[i + 1], fc)
            f = fc + Fs[i]
        else:
            f, nn = Fs[i], (Ns[i] + ca.cross(coms[i], Fs[i]) if coms is not None else Ns[i])
        tau[i] = ca.dot(axes[i], nn if desc.joints[i].kind == "revolute" else f)
    return ca.mtimes(T.T, ca.vertcat(*tau))


def skew(v: ca.SX) -> ca.SX:
    """The cross-product matrix [v]x of a 3-vector (skew(v) w = v x w).

    Parameters
    ----------
    v : casadi.SX
        A 3-vector [any unit; the matrix has the same].

    Returns
    -------
    casadi.SX
        3x3, skew-symmetric.
    """
    return ca.vertcat(ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]), ca.horzcat(-v[1], v[0], 0))


def rotation(axis_exact: sp.Matrix, axis: ca.SX, th: ca.SX) -> ca.SX:
    """Rotation by th about a unit axis, as SX (Rodrigues: c I + s [a]x + (1 - c) a a^T).

    About a coordinate axis +-e_k it is written entry by entry (c, +-s, 1), which the general form's
    constant folding would not reach (1 - (1 - c) stays two operations).

    Parameters
    ----------
    axis_exact : sympy.Matrix
        The unit axis, exact (decides whether it is a coordinate axis).
    axis : casadi.SX
        The same axis as SX.
    th : casadi.SX
        The angle [rad].

    Returns
    -------
    casadi.SX
        3x3 rotation matrix.
    """
    c, s = ca.cos(th), ca.sin(th)
    a = list(axis_exact)
    if all(v.is_Integer for v in a) and sorted(abs(int(v)) for v in a) == [0, 0, 1]:
        k = next(i for i, v in enumerate(a) if v != 0)
        sign = int(a[k])
        i, j = (k + 1) % 3, (k + 2) % 3
        R = ca.SX(3, 3)
        R[k, k] = 1
        R[i, i] = c
        R[j, j] = c
        R[j, i] = sign * s
        R[i, j] = -sign * s
        return R
    K = skew(axis)
    return c * ca.SX.eye(3) + s * K + (1 - c) * ca.mtimes(axis, axis.T)
