"""URDF import for serial chains, through ``yourdfpy`` (the ``urdf`` extra).

Revolute, continuous (as revolute), prismatic and fixed joints; ``<dynamics damping>``
is viscous damping at the joint. A link may carry fixed subtrees (tool frames, sensors):
their inertials are merged into it. Refused, naming the element: floating and planar
joints, mimic joints, a link that is the child of two joints (a closed chain), several
roots, and a link whose subtrees hold moving joints in more than one branch (a tree, not
a chain). Motors come from the model file's ``[motors.<joint name>]`` table.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import sympy as sp

from .expressions import ExpressionError, exact_number, parse
from .model_file import (MAX_JOINTS, MOTOR_KEYS, ChainDescription, Joint, Link, ModelError, ModelFile, Motor,
                         finish, merge_fixed, parameters_of)

SUPPORTED = ("revolute", "continuous", "prismatic", "fixed")


def _num(x) -> sp.Rational:
    return exact_number(repr(float(x)))


def _rot_xyz(T) -> tuple[sp.Matrix, sp.Matrix]:
    T = np.asarray(T, dtype=float)
    R = sp.Matrix(3, 3, lambda i, j: _num(T[i, j]))
    return R, sp.Matrix([_num(v) for v in T[:3, 3]])


def _link(urdf_link) -> Link:
    ine = urdf_link.inertial
    if ine is None or ine.mass is None:
        return Link(sp.Integer(0), sp.zeros(3, 1), sp.zeros(3, 3))
    R, x = _rot_xyz(ine.origin if ine.origin is not None else np.eye(4))
    I = np.zeros((3, 3)) if ine.inertia is None else np.asarray(ine.inertia, dtype=float)
    Ic = sp.Matrix(3, 3, lambda i, j: _num(I[i, j]))
    return Link(_num(ine.mass), x, R * Ic * R.T)


def chain_from_urdf(path: Path, mf: ModelFile, model_path: Path) -> ChainDescription:
    try:
        import yourdfpy
    except ImportError:
        raise ModelError("urdf: reading URDF needs the 'urdf' extra: pip install 'fopid[urdf]'") from None
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"model.urdf: {path} does not exist")
    try:
        robot = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False,
                                   build_collision_scene_graph=False, load_collision_meshes=False).robot
    except Exception as exc:  # noqa: BLE001 - the parser's own errors, reported with the file
        raise ModelError(f"model.urdf: {path.name} could not be parsed: {exc}") from None
    links = {ln.name: ln for ln in robot.links}
    by_child: dict[str, list] = {}
    children: dict[str, list] = {name: [] for name in links}
    for j in robot.joints:
        where = f"{path.name}: joint {j.name!r}"
        if j.type not in SUPPORTED:
            raise ModelError(f"{where}: type {j.type!r} is not supported; allowed: {', '.join(SUPPORTED)} "
                             "(a serial chain on a fixed base)")
        if j.mimic is not None:
            raise ModelError(f"{where}: mimic joints are not supported (each joint is a coordinate of its own)")
        if j.parent not in links or j.child not in links:
            raise ModelError(f"{where}: parent {j.parent!r} or child {j.child!r} is not a link of the file")
        by_child.setdefault(j.child, []).append(j)
        children[j.parent].append(j)
    for child, js in by_child.items():
        if len(js) > 1:
            raise ModelError(f"{path.name}: link {child!r} is the child of joints "
                             f"{', '.join(repr(j.name) for j in js)} (a closed chain)")
    roots = [name for name in links if name not in by_child]
    if len(roots) != 1:
        raise ModelError(f"{path.name}: {len(roots)} root links ({', '.join(roots)}); allowed: one fixed base")

    def moving_below(link: str) -> bool:
        return any(j.type != "fixed" or moving_below(j.child) for j in children[link])

    params = parameters_of(mf)
    syms = {p.name: p.symbol for p in params}

    def ex(v, where):
        try:
            return parse(v, syms, where)
        except ExpressionError as exc:
            raise ModelError(str(exc)) from None

    joints: list[Joint] = []
    pending_R, pending_x = sp.eye(3), sp.zeros(3, 1)
    link = roots[0]
    while True:
        moving = [j for j in children[link] if j.type != "fixed" or moving_below(j.child)]
        if len(moving) > 1:
            raise ModelError(f"{path.name}: link {link!r} branches into {', '.join(repr(j.name) for j in moving)} "
                             "(a tree, not a serial chain)")
        for j in children[link]:
            if j not in moving and joints:
                _merge_subtree(joints[-1], j, pending_R, pending_x, links, children)
        if not moving:
            break
        j = moving[0]
        R, x = _rot_xyz(j.origin if j.origin is not None else np.eye(4))
        if j.type == "fixed":
            if joints:  # the link rides on the previous moving joint: merge it, carry the transform
                _merge_link(joints[-1], pending_R * R, pending_x + pending_R * x, _link(links[j.child]))
            pending_x, pending_R = pending_x + pending_R * x, pending_R * R
            link = j.child
            continue
        if len(joints) >= MAX_JOINTS:
            raise ModelError(f"{path.name}: more than {MAX_JOINTS} moving joints")
        axis = np.asarray(j.axis if j.axis is not None else [1.0, 0.0, 0.0], dtype=float)
        norm = float(np.linalg.norm(axis))
        if norm == 0:
            raise ModelError(f"{path.name}: joint {j.name!r} has a zero axis")
        axis_s = sp.Matrix([_num(v) for v in axis]) / _num(norm) if norm != 1.0 else sp.Matrix([_num(v) for v in axis])
        damping = 0.0
        if j.dynamics is not None and j.dynamics.damping is not None:
            damping = float(j.dynamics.damping)
        motor = None
        if j.name in mf.motors:
            me = mf.motors[j.name]
            where = f"motors.{j.name}"
            motor = Motor(*[ex(getattr(me, k), f"{where}.{k}") for k in MOTOR_KEYS],
                          None if me.L_arm is None else ex(me.L_arm, f"{where}.L_arm"))
        jt = Joint(j.name, "prismatic" if j.type == "prismatic" else "revolute", axis_s, pending_R * R,
                   pending_x + pending_R * x, False, _num(damping), _link(links[j.child]), motor)
        joints.append(jt)
        pending_R, pending_x = sp.eye(3), sp.zeros(3, 1)
        link = j.child
    unknown = sorted(set(mf.motors) - {j.name for j in joints})
    if unknown:
        raise ModelError(f"motors.{unknown[0]}: no moving joint of that name in {path.name}; joints: "
                         f"{', '.join(j.name for j in joints)}")
    gravity = sp.Matrix([ex(v, f"model.gravity[{i}]") for i, v in enumerate(mf.model.gravity)])
    return finish(ChainDescription(mf.model.name, mf.model.description or f"from {path.name}", mf.model.source,
                                   gravity, params, joints, str(model_path)))


def _merge_link(parent: Joint, R: sp.Matrix, x: sp.Matrix, link: Link) -> None:
    if link.mass != 0:
        merge_fixed(parent, R, x, link)


def _merge_subtree(parent: Joint, j, R0, x0, links, children) -> None:
    """Merge a fixed subtree hanging from the parent's link (transform R0, x0 so far)."""
    R, x = _rot_xyz(j.origin if j.origin is not None else np.eye(4))
    R, x = R0 * R, x0 + R0 * x
    _merge_link(parent, R, x, _link(links[j.child]))
    for k in children[j.child]:
        _merge_subtree(parent, k, R, x, links, children)
