"""URDF import for serial chains, through ``yourdfpy`` (the ``urdf`` extra).

Revolute, continuous (as revolute), prismatic and fixed joints; ``<dynamics damping>``
is viscous damping at the joint. A link may carry fixed subtrees (tool frames, sensors):
their inertials are merged into it. Refused, naming the element: floating and planar
joints, mimic joints, a link that is the child of two joints (a closed chain), several
roots, and a link whose subtrees hold moving joints in more than one branch (a tree, not
a chain). Motors come from the model file's ``[motors.<joint name>]`` table.

Before ``yourdfpy`` sees it, the file is read strictly (:func:`prevalidate`): at most
:data:`MAX_URDF_BYTES` bytes and :data:`MAX_URDF_JOINTS` joints, well-formed XML without a
DOCTYPE (no entities: nothing outside the file is read), moving joints named by identifiers
(they name the coordinates in the generated code; fixed joints are merged and may be named
anyhow), and every numeric attribute with its number of
components, finite and within the range of :mod:`fopid.derive.sources.expressions`. Each error
names the element (joint or link, tag and attribute) and the allowed range.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import sympy as sp

from fopid.runtime.sim.readfile import LIMITS, read_bytes

from . import physical
from .expressions import MIN_MAGNITUDE, RANGE, ExpressionError, brief, cut, exact_number, in_range, key_text
from .model_file import (MAX_JOINTS, ChainDescription, Joint, Link, ModelError, ModelFile, Values, check_name,
                         finish, merge_fixed, parameters_of, physical_check)

__all__ = ["MAX_URDF_BYTES", "MAX_URDF_JOINTS", "NUMERIC", "ROTATION_SNAP", "SUPPORTED", "chain_from_urdf",
           "prevalidate"]

SUPPORTED = ("revolute", "continuous", "prismatic", "fixed")
MAX_URDF_BYTES = LIMITS["urdf"]  # the bounded reader's limit
#: Joints of a URDF, at most (fixed ones included; links at most one more).
MAX_URDF_JOINTS = 256
_INERTIA = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
#: Numeric attributes of the URDF elements of kinematics and dynamics, and their number of components.
NUMERIC = {
    ("origin", "xyz"): 3, ("origin", "rpy"): 3, ("axis", "xyz"): 3, ("mass", "value"): 1,
    **{("inertia", k): 1 for k in _INERTIA},
    ("dynamics", "damping"): 1, ("dynamics", "friction"): 1,
    **{("limit", k): 1 for k in ("lower", "upper", "effort", "velocity")},
    **{("safety_controller", k): 1 for k in ("soft_lower_limit", "soft_upper_limit", "k_position", "k_velocity")},
    ("calibration", "rising"): 1, ("calibration", "falling"): 1,
    ("mimic", "multiplier"): 1, ("mimic", "offset"): 1,
}  # geometry and colours do not enter the dynamics: the parser's own errors for them


def _owner(el, name: str) -> str:
    """``file: joint 'x'`` or ``file: link 'y'``: the joint or link an element belongs to."""
    for a in [el, *el.iterancestors()]:
        if a.tag in ("joint", "link"):
            return f"{name}: {a.tag} {brief(a.get('name'), 60)}"
    return name


def prevalidate(path: Path) -> None:
    """Read the URDF strictly before the parser does.

    At most :data:`MAX_URDF_BYTES`, no entities, DTD or network, at most :data:`MAX_URDF_JOINTS`
    joints, moving joints named as identifiers, and each numeric attribute of :data:`NUMERIC` with
    its number of components, each in range.

    Parameters
    ----------
    path : pathlib.Path
        The URDF file.

    Returns
    -------
    None

    Raises
    ------
    ModelError
        Naming the file and the element (joint or link) of the first problem.
    """
    from lxml import etree

    data = read_bytes(path, "urdf", ModelError, "model.urdf")
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False,
                             remove_comments=True, remove_pis=True)
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as exc:
        raise ModelError(f"{path.name}: not well-formed XML: {cut(' '.join(str(exc).split()), 200)}") from None
    info = root.getroottree().docinfo
    if info.doctype or info.internalDTD is not None or info.externalDTD is not None:
        raise ModelError(f"{path.name}: a DOCTYPE is not allowed in a URDF (entities could read other files)")
    if root.tag != "robot":
        raise ModelError(f"{path.name}: the root element is <{brief(root.tag, 40)}>; allowed: <robot>")
    joints, links = root.findall("joint"), root.findall("link")
    if len(joints) > MAX_URDF_JOINTS or len(links) > MAX_URDF_JOINTS + 1:
        raise ModelError(f"{path.name}: {len(joints)} joints and {len(links)} links; allowed: at most "
                         f"{MAX_URDF_JOINTS} joints and {MAX_URDF_JOINTS + 1} links")
    for j in joints:  # a moving joint's name names a coordinate in the generated code; fixed ones are merged
        if j.get("type") != "fixed":
            check_name(j.get("name"), f"{path.name}: joint {brief(j.get('name'), 60)}: name (rename the joint)")
    for el in root.iter():
        if not isinstance(el.tag, str):
            continue
        for attr, text in el.attrib.items():
            count = NUMERIC.get((el.tag, attr))
            if count is None:
                continue
            where = f"{_owner(el, path.name)} <{el.tag} {attr}>"
            parts = text.split()
            if len(parts) != count:
                raise ModelError(f"{where}: {brief(text)} has {len(parts)} components; allowed: {count} numbers")
            for part in parts:
                try:
                    v = float(part)
                except ValueError:
                    raise ModelError(f"{where}: {brief(part)} is not a number; allowed: {RANGE}") from None
                if not in_range(v):
                    what = "is out of range" if math.isfinite(v) else "is not a finite number"
                    raise ModelError(f"{where}: {brief(part)} {what}; allowed: {RANGE}")


def _num(x) -> sp.Rational:
    """An exact rational of a double the parser computed (a transform entry): magnitudes below the
    range (products of sines of tiny angles) are 0."""
    x = float(x)
    if not math.isfinite(x):
        raise ModelError(f"a transform of the URDF is not finite ({x!r})")
    if abs(x) < MIN_MAGNITUDE:
        return sp.Integer(0)
    try:
        return exact_number(repr(x))
    except ExpressionError as exc:
        raise ModelError(f"a transform of the URDF is out of range: {exc}") from None


#: A rotation entry within this of 0, 1 or -1 is that number: the parser's cos(pi/2) is 6.1e-17, not
#: the 0 of the rotation the file means, and would make each such rotation dense (operations on
#: 1e-17 in every generated function); the change, below 1e-14 rad, is under any file's precision.
ROTATION_SNAP = 1e-14


def _rot_xyz(T) -> tuple[sp.Matrix, sp.Matrix]:
    T = np.array(T, dtype=float)
    rot = T[:3, :3]  # a view: snapped in T
    for v in (0.0, 1.0, -1.0):
        rot[np.abs(rot - v) < ROTATION_SNAP] = v
    R = sp.Matrix(3, 3, lambda i, j: _num(T[i, j]))
    return R, sp.Matrix([_num(v) for v in T[:3, 3]])


def _link(urdf_link, where: str) -> Link:
    ine = urdf_link.inertial
    if ine is None or ine.mass is None:
        return Link(sp.Integer(0), sp.zeros(3, 1), sp.zeros(3, 3))
    I = np.zeros((3, 3)) if ine.inertia is None else np.asarray(ine.inertia, dtype=float)
    physical_check(physical.check_link, float(ine.mass), I, where)
    R, x = _rot_xyz(ine.origin if ine.origin is not None else np.eye(4))
    Ic = sp.Matrix(3, 3, lambda i, j: _num(I[i, j]))
    return Link(_num(ine.mass), x, R * Ic * R.T)


def chain_from_urdf(path: Path, mf: ModelFile, model_path: Path) -> ChainDescription:
    """The chain description of a model file that names a URDF.

    Kinematics and inertias come from the URDF (exact rationals of the parser's doubles; rotation
    entries within :data:`ROTATION_SNAP` of 0 or +-1 snapped), the motors and parameters from the
    model file.

    Parameters
    ----------
    path : pathlib.Path
        The URDF file.
    mf : ModelFile
        The schema-validated model file (its ``[motors]`` per joint name, its parameters).
    model_path : pathlib.Path
        The model file's path (recorded as the origin).

    Returns
    -------
    ChainDescription
        The chain, base to tip.

    Raises
    ------
    ModelError
        If the ``urdf`` extra is missing, the URDF cannot be parsed, or its tree is not a supported
        serial chain with one fixed base.
    """
    try:
        import yourdfpy
    except ImportError:
        raise ModelError("urdf: reading URDF needs the 'urdf' extra: pip install 'fopid[urdf]'") from None
    path = Path(path)
    prevalidate(path)
    try:
        robot = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False,
                                   build_collision_scene_graph=False, load_collision_meshes=False).robot
    except Exception as exc:  # noqa: BLE001 - the parser's own errors, reported with the file
        raise ModelError(f"model.urdf: {path.name} could not be parsed: {cut(' '.join(str(exc).split()), 200)}") from None
    links = {ln.name: ln for ln in robot.links}
    by_child: dict[str, list] = {}
    children: dict[str, list] = {name: [] for name in links}
    for j in robot.joints:
        where = f"{path.name}: joint {j.name!r}"
        if j.type not in SUPPORTED:
            raise ModelError(f"{where}: type {brief(j.type, 40)} is not supported; allowed: {', '.join(SUPPORTED)} "
                             "(a serial chain on a fixed base)")
        if j.mimic is not None:
            raise ModelError(f"{where}: mimic joints are not supported (each joint is a coordinate of its own)")
        if j.parent not in links or j.child not in links:
            raise ModelError(f"{where}: parent {brief(j.parent, 60)} or child {brief(j.child, 60)} is not a link of "
                             "the file")
        by_child.setdefault(j.child, []).append(j)
        children[j.parent].append(j)
    for child, js in by_child.items():
        if len(js) > 1:
            raise ModelError(f"{path.name}: link {brief(child, 60)} is the child of joints "
                             f"{', '.join(repr(j.name) for j in js)} (a closed chain)")
    roots = [name for name in links if name not in by_child]
    if len(roots) != 1:
        raise ModelError(f"{path.name}: {len(roots)} root links ({brief(', '.join(roots), 200)}); allowed: one fixed base")
    # which links have a moving joint below them: tip to base over the links reached from the root
    order, seen = [roots[0]], {roots[0]}
    for name in order:
        for j in children[name]:
            if j.child not in seen:
                seen.add(j.child)
                order.append(j.child)
    moving_below: dict[str, bool] = {}
    for name in reversed(order):
        moving_below[name] = any(j.type != "fixed" or moving_below.get(j.child, False) for j in children[name])

    params = parameters_of(mf)
    vals = Values(params)

    def link_of(name: str) -> Link:
        return _link(links[name], f"{path.name}: link {brief(name, 60)}")

    def merge_subtree(parent: Joint, j0, R0, x0) -> None:
        """Merge a fixed subtree hanging from the parent's link (transform R0, x0 so far)."""
        stack = [(j0, R0, x0)]
        while stack:
            j, Ra, xa = stack.pop()
            R, x = _rot_xyz(j.origin if j.origin is not None else np.eye(4))
            R, x = Ra * R, xa + Ra * x
            _merge_link(parent, R, x, link_of(j.child))
            stack.extend((k, R, x) for k in children[j.child])

    joints: list[Joint] = []
    pending_R, pending_x = sp.eye(3), sp.zeros(3, 1)
    link = roots[0]
    while True:
        moving = [j for j in children[link] if j.type != "fixed" or moving_below[j.child]]
        if len(moving) > 1:
            raise ModelError(f"{path.name}: link {brief(link, 60)} branches into "
                             f"{', '.join(repr(j.name) for j in moving)} (a tree, not a serial chain)")
        for j in children[link]:
            if j not in moving and joints:
                merge_subtree(joints[-1], j, pending_R, pending_x)
        if not moving:
            break
        j = moving[0]
        R, x = _rot_xyz(j.origin if j.origin is not None else np.eye(4))
        if j.type == "fixed":
            if joints:  # the link rides on the previous moving joint: merge it, carry the transform
                _merge_link(joints[-1], pending_R * R, pending_x + pending_R * x, link_of(j.child))
            pending_x, pending_R = pending_x + pending_R * x, pending_R * R
            link = j.child
            continue
        if len(joints) >= MAX_JOINTS:
            raise ModelError(f"{path.name}: more than {MAX_JOINTS} moving joints; allowed: at most {MAX_JOINTS}")
        axis = np.asarray(j.axis if j.axis is not None else [1.0, 0.0, 0.0], dtype=float).ravel()
        if axis.shape != (3,):
            raise ModelError(f"{path.name}: joint {j.name!r} <axis xyz>: {axis.size} components; allowed: 3 numbers")
        norm = float(np.linalg.norm(axis))
        if norm == 0:
            raise ModelError(f"{path.name}: joint {j.name!r} has a zero axis; allowed: a non-zero direction")
        axis_s = sp.Matrix([_num(v) for v in axis]) / _num(norm) if norm != 1.0 else sp.Matrix([_num(v) for v in axis])
        damping = 0.0
        if j.dynamics is not None and j.dynamics.damping is not None:
            damping = float(j.dynamics.damping)
        physical_check(physical.check_damping, damping, f"{path.name}: joint {j.name!r} <dynamics damping>")
        motor = vals.motor(mf.motors[j.name], f"motors.{j.name}") if j.name in mf.motors else None
        jt = Joint(j.name, "prismatic" if j.type == "prismatic" else "revolute", axis_s, pending_R * R,
                   pending_x + pending_R * x, False, _num(damping), link_of(j.child), motor)
        joints.append(jt)
        pending_R, pending_x = sp.eye(3), sp.zeros(3, 1)
        link = j.child
    unknown = sorted(set(mf.motors) - {j.name for j in joints})
    if unknown:
        raise ModelError(f"motors.{key_text(unknown[0])}: no moving joint of that name in {path.name}; joints: "
                         f"{', '.join(j.name for j in joints)}")
    gravity = sp.Matrix([vals.expr(v, f"model.gravity[{i}]") for i, v in enumerate(mf.model.gravity)])
    return finish(ChainDescription(mf.model.name, mf.model.description or f"from {path.name}", mf.model.source,
                                   gravity, params, joints, str(model_path)))


def _merge_link(parent: Joint, R: sp.Matrix, x: sp.Matrix, link: Link) -> None:
    if link.mass != 0:
        merge_fixed(parent, R, x, link)
