"""Model files: a serial chain of joints with links and optional geared DC motors.

A model is a TOML file (format in ``docs/models.md``) or a URDF (:mod:`fopid.derive.sources.urdf`)
plus a TOML motor table; :func:`fopid.derive.model_reader.load` reads either. Loading checks the structure with a strict schema (unknown keys,
wrong types and missing fields are errors naming their path), parses every numeric entry
with the restricted grammar of :mod:`fopid.derive.sources.expressions`, and returns a
:class:`ChainDescription` of SymPy expressions in the declared parameter symbols.

Kinematics (URDF conventions): joint j's frame is its parent's frame moved by the
origin (``xyz`` [m], then ``rpy`` [rad], R = Rz(yaw) Ry(pitch) Rx(roll)) and then by
the joint motion about/along ``axis`` (a unit vector in the joint frame). The link of
joint j moves with it: ``mass`` [kg], ``com`` [m] and ``inertia`` [kg m^2] about the
centre of mass, in the joint frame. Fixed joints merge their link into the parent's.

Names (model, joints, parameters) are identifiers: a letter, then up to 39 letters, digits
or ``_``, without ``__``; a model is not named like one of fopid's own generated modules
(:data:`fopid.derive.generators.RESERVED_NAMES`, checked by :mod:`fopid.derive.model_reader`) or a
Python keyword. Free text (units, descriptions, sources)
is bounded in length and escaped where it reaches generated code. Links, joints and motors
are checked for physical validity at the parameter values (:mod:`fopid.derive.sources.physical`).
"""
from __future__ import annotations

import keyword
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal, Union

import sympy as sp
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from fopid.runtime.sim.readfile import LIMITS as LIMITS_OF_FILES, read_text

from ..codegen.limits import LIMITS
from . import physical
from .expressions import CONSTANTS, FUNCTIONS, RANGE, ExpressionError, brief, cut, evaluate, exact_number, in_range, key_text
from .parameters import load_table

__all__ = ["ChainDescription", "FrictionTable", "FrictionValue", "IDEALIZED_HINT", "Inertia", "Joint", "JointEntry", "Link", "LinkEntry",
           "MAX_FILE_BYTES", "MAX_JOINTS", "MAX_PARAMETERS", "MAX_TEXT", "MAX_UNIT", "MOTOR_KEYS", "ModelError",
           "ModelFile", "ModelSection", "Motor", "MotorEntry", "NAME", "NAME_RULE", "Origin", "ModelParameter",
           "ParameterEntry", "ParametersSection", "RESERVED_PARAMETERS", "Text", "Unit", "Value", "Values",
           "check_absolute", "check_name", "describe", "finish", "friction_table", "merge_fixed", "parameters_of", "physical_check",
           "read_toml", "rpy_matrix", "schema_error"]

Value = Union[float, int, str]
NAME = r"^[A-Za-z][A-Za-z0-9_]{0,39}$"
NAME_RULE = "a letter, then up to 39 letters, digits or _ (no '__')"
#: Names a parameter may not take: the expression grammar's constant and functions.
RESERVED_PARAMETERS = (*CONSTANTS, *FUNCTIONS)
MOTOR_KEYS = ("n", "R_a", "K_m", "K_b", "K_A", "J_m", "B_m", "J_g", "B_g")
MAX_JOINTS = LIMITS["max_joints"]
MAX_PARAMETERS = 500
MAX_FILE_BYTES = LIMITS_OF_FILES["model"]  # bytes of a model file (TOML), the bounded reader's limit
MAX_UNIT, MAX_TEXT = 100, 2000  # characters of a unit; of a description or source


class ModelError(ValueError):
    """A model file is malformed; the message names the key (and the line where TOML says it)."""


def check_name(value, where: str) -> str:
    """An identifier (model, joint and parameter names): NAME without ``__``.

    Parameters
    ----------
    value : object
        The candidate name.
    where : str
        Where it was read (``"joints[0].name"``), for the message.

    Returns
    -------
    str
        ``value`` itself.

    Raises
    ------
    ModelError
        If ``value`` is not a string matching :data:`NAME` or contains ``__``.

    Examples
    --------
    >>> from fopid.derive.sources.model_file import check_name
    >>> check_name("shoulder", "joints[0].name")
    'shoulder'
    """
    if not isinstance(value, str) or not re.match(NAME, value) or "__" in value:
        raise ModelError(f"{where}: {brief(value)} is not a valid name; allowed: {NAME_RULE}")
    return value


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


Unit = Annotated[str, Field(max_length=MAX_UNIT)]
Text = Annotated[str, Field(max_length=MAX_TEXT)]


class ParameterEntry(_Strict):
    value: Value | None = None
    unit: Unit = "1"
    description: Text = ""
    lower: float | None = None       # bound checked by the generated API
    strict: bool = False             # lower bound excluded


class ParametersSection(_Strict):
    model_config = ConfigDict(extra="allow", strict=True, frozen=True)
    include: Annotated[str, Field(max_length=100)] | None = None  # a table of parameters.toml, e.g. "rojas_table1"
    include_only: Annotated[list[Annotated[str, Field(max_length=100)]], Field(max_length=MAX_PARAMETERS)] | None = None


class Origin(_Strict):
    xyz: Annotated[list[Value], Field(min_length=3, max_length=3)] = [0, 0, 0]
    rpy: Annotated[list[Value], Field(min_length=3, max_length=3)] = [0, 0, 0]


class Inertia(_Strict):
    ixx: Value = 0
    iyy: Value = 0
    izz: Value = 0
    ixy: Value = 0
    ixz: Value = 0
    iyz: Value = 0
    idealized: bool = False          # only positive semi-definite: a paper's moments about the joint axes


class LinkEntry(_Strict):
    mass: Value = 0
    com: Annotated[list[Value], Field(min_length=3, max_length=3)] = [0, 0, 0]
    inertia: Inertia = Inertia()


class MotorEntry(_Strict):
    n: Value
    R_a: Value
    K_m: Value
    K_b: Value
    K_A: Value = 1
    J_m: Value = 0
    B_m: Value = 0
    J_g: Value = 0
    B_g: Value = 0
    L_arm: Value | None = None       # armature inductance [H]; all motors or none


class JointEntry(_Strict):
    name: Annotated[str, Field(max_length=100)]
    type: Literal["revolute", "continuous", "prismatic", "fixed"] = "revolute"
    axis: Annotated[list[float | int], Field(min_length=3, max_length=3)] = [0, 0, 1]
    origin: Origin = Origin()
    absolute: bool = False           # q measured from the previous joint's reference (parallel axes)
    damping: Value = 0               # viscous friction at the joint [N m s/rad]
    link: LinkEntry = LinkEntry()
    motor: MotorEntry | None = None


class ModelSection(_Strict):
    name: Annotated[str, Field(max_length=100)]
    description: Text = ""
    source: Text = ""
    gravity: Annotated[list[Value], Field(min_length=3, max_length=3)] = [0, 0, -9.81]
    urdf: Annotated[str, Field(max_length=1000)] | None = None  # a URDF file, relative to the model file


Number = Union[float, int]
FrictionValue = Union[Number, Annotated[list[Number], Field(max_length=4 * MAX_JOINTS)]] | None


class FrictionTable(_Strict):
    """[friction] of a model file: the joints' default friction (docs/friction.md), per joint a list or one
    number for every joint, in the model's input units; a config's [friction] overrides it."""
    coulomb_v: FrictionValue = None
    static_v: FrictionValue = None
    stribeck_rad_s: FrictionValue = None
    viscous_v_s_per_rad: FrictionValue = None


class ModelFile(_Strict):
    model: ModelSection
    friction: FrictionTable = FrictionTable()
    parameters: ParametersSection = ParametersSection()
    joints: Annotated[list[JointEntry], Field(max_length=4 * MAX_JOINTS)] = []
    motors: Annotated[dict[str, MotorEntry], Field(max_length=4 * MAX_JOINTS)] = {}  # URDF models: per joint name


# --- the description the derivation works on --------------------------------------------------

@dataclass(frozen=True)
class ModelParameter:
    """A parameter of a model file: its exact value, the lower bound a generated function checks, and
    whether the bound is strict (a table entry of the papers is a ``TableEntry``).

    Parameters
    ----------
    name : str
        Its name (the symbol's).
    value : sympy.Rational
        Its exact value [its ``unit``].
    unit : str
        Its unit as written (``"1"``: dimensionless).
    description : str
        One line on what it is.
    lower : float
        The least value the generated functions accept [its ``unit``] (-inf: no bound).
    strict : bool
        Whether ``lower`` itself is refused.
    """

    name: str
    value: sp.Rational
    unit: str
    description: str
    lower: float
    strict: bool

    @property
    def symbol(self) -> sp.Symbol:
        return sp.Symbol(self.name, positive=self.strict and self.lower >= 0)


@dataclass
class Link:
    """A link's inertial properties in its joint's frame.

    Parameters
    ----------
    mass : sympy.Expr
        Its mass [kg].
    com : sympy.Matrix
        Its centre of mass, 3x1, in the joint frame [m].
    inertia : sympy.Matrix
        Its 3x3 inertia about the centre of mass, in the joint frame [kg m^2].
    """
    mass: sp.Expr
    com: sp.Matrix        # 3x1, joint frame [m]
    inertia: sp.Matrix    # 3x3 about the COM, joint frame [kg m^2]


@dataclass
class Motor:
    """The geared DC motor of a joint ([R] eqs. 37-47), each an expression in the model's parameters.

    Parameters
    ----------
    n : sympy.Expr
        The gear ratio [-].
    R_a : sympy.Expr
        Armature resistance [ohm].
    K_m : sympy.Expr
        Torque constant [N m/A].
    K_b : sympy.Expr
        Back-EMF constant [V s/rad].
    K_A : sympy.Expr
        Amplifier gain [V/V].
    J_m : sympy.Expr
        Rotor inertia [kg m^2].
    B_m : sympy.Expr
        Rotor viscous friction [N m s/rad].
    J_g : sympy.Expr
        Gear inertia on the link side [kg m^2].
    B_g : sympy.Expr
        Gear viscous friction on the link side [N m s/rad].
    L_arm : sympy.Expr or None
        Armature inductance [H]; None neglects it (the paper's model).
    """
    n: sp.Expr
    R_a: sp.Expr
    K_m: sp.Expr
    K_b: sp.Expr
    K_A: sp.Expr
    J_m: sp.Expr
    B_m: sp.Expr
    J_g: sp.Expr
    B_g: sp.Expr
    L_arm: sp.Expr | None = None


@dataclass
class Joint:
    """One moving joint of a chain and the link it carries.

    Parameters
    ----------
    name : str
        The joint's name.
    kind : {"revolute", "prismatic"}
        Its motion.
    axis : sympy.Matrix
        Its unit axis, 3x1, in the joint frame.
    rotation : sympy.Matrix
        The origin's 3x3 rotation from the parent frame.
    xyz : sympy.Matrix
        The origin's translation, 3x1, in the parent frame [m].
    absolute : bool
        Whether its coordinate is measured from the previous joint's reference (its link turns by
        q_j - q_(j-1)).
    damping : sympy.Expr
        The joint's own viscous damping [N m s/rad or N s/m].
    link : Link
        The link it moves (fixed children merged in).
    motor : Motor or None
        Its motor; None for a torque-driven chain.
    """
    name: str
    kind: str                 # "revolute" or "prismatic"
    axis: sp.Matrix           # unit 3x1 in the joint frame
    rotation: sp.Matrix       # origin rotation (3x3) from the parent frame
    xyz: sp.Matrix            # origin translation (3x1) [m]
    absolute: bool
    damping: sp.Expr
    link: Link
    motor: Motor | None


@dataclass
class ChainDescription:
    """The validated description of a serial chain the derivation works on.

    Parameters
    ----------
    name : str
        The model's name (an identifier: it names the generated module).
    description : str
        One line on the model.
    source : str
        Where its numbers come from (a paper, a data sheet).
    gravity : sympy.Matrix
        The gravity vector in the base frame, 3x1 [m/s^2].
    parameters : list of ModelParameter
        The model's parameters, in the generated parameter vector's order.
    joints : list of Joint
        The moving joints, base to tip.
    origin_file : str
        The file it was read from ("" if none).
    notes : list of str
        Remarks of the reader (e.g. a URDF's rounded rotations).
    friction : dict
        The model file's [friction] per key, one value per joint (None: not given; :func:`friction_table`).
    """
    name: str
    description: str
    source: str
    gravity: sp.Matrix
    parameters: list[ModelParameter]
    joints: list[Joint]
    origin_file: str = ""
    notes: list[str] = field(default_factory=list)
    friction: dict = field(default_factory=dict)

    @property
    def symbols(self) -> dict[str, sp.Symbol]:
        return {p.name: p.symbol for p in self.parameters}

    @property
    def has_motors(self) -> bool:
        return bool(self.joints) and self.joints[0].motor is not None

    @property
    def has_inductance(self) -> bool:
        return self.has_motors and all(j.motor.L_arm is not None for j in self.joints)


def rpy_matrix(r, p, y) -> sp.Matrix:
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(y) Ry(p) Rx(r).

    Parameters
    ----------
    r, p, y : sympy.Expr or float
        Roll, pitch and yaw [rad].

    Returns
    -------
    sympy.Matrix
        The 3x3 rotation.

    Examples
    --------
    >>> from fopid.derive.sources.model_file import rpy_matrix
    >>> import sympy as sp
    >>> rpy_matrix(0, 0, sp.pi / 2) * sp.Matrix([1, 0, 0])
    Matrix([
    [0],
    [1],
    [0]])
    """
    cr, sr, cp, spp, cy, sy = sp.cos(r), sp.sin(r), sp.cos(p), sp.sin(p), sp.cos(y), sp.sin(y)
    Rx = sp.Matrix([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = sp.Matrix([[cp, 0, spp], [0, 1, 0], [-spp, 0, cp]])
    Rz = sp.Matrix([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz * Ry * Rx


def _unit_axis(axis, where) -> sp.Matrix:
    try:
        a = [exact_number(v) for v in axis]
    except ExpressionError as exc:
        raise ModelError(f"{where}.axis: {exc}") from None
    norm2 = sum(v * v for v in a)
    if norm2 == 0:
        raise ModelError(f"{where}.axis: {list(axis)} is the zero vector; allowed: a non-zero direction")
    return sp.Matrix(a) / sp.sqrt(norm2)


def _error_path(loc) -> str:
    out = ""
    for p in loc:
        out += f"[{p}]" if isinstance(p, int) else ("." if out else "") + (str(p) if len(str(p)) <= 40 else brief(p, 40))
    return out


def _tables(tp):
    """The schema classes a field's annotation holds (through Optional, list, dict, Annotated)."""
    import typing

    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [tp]
    return [c for a in typing.get_args(tp) for c in _tables(a)]


def _allowed(root: str, loc) -> str | None:
    """The keys allowed beside an unknown key at ``loc``, walking the schema from class ``root``."""
    cls = next((c for c in globals().values() if isinstance(c, type) and issubclass(c, BaseModel)
                and c.__name__ == root), None)
    for part in loc[:-1]:
        if cls is None:
            return None
        if isinstance(part, int) or part not in cls.model_fields:
            continue  # a list index or a dict key (a joint name): the same class
        found = _tables(cls.model_fields[part].annotation)
        cls = found[0] if found else None
    return ", ".join(cls.model_fields) if cls is not None else None


def schema_error(exc: ValidationError) -> ModelError:
    """The first error of a model file's schema validation, in fopid's words.

    Parameters
    ----------
    exc : pydantic.ValidationError
        The error pydantic raised validating a model file's table.

    Returns
    -------
    ModelError
        One line naming the key's path and, for an unknown key, the keys allowed there.
    """
    e = exc.errors(include_url=False)[0]
    path = _error_path(e["loc"]) or "model file"
    if e["type"] == "extra_forbidden":
        allowed = _allowed(exc.title, e["loc"])
        # the same words as a config's unknown key
        return ModelError(f"{path}: unknown key" + (f"; allowed: {allowed}" if allowed else ""))
    if e["type"] == "missing":
        return ModelError(f"{path}: missing; a required key or table (docs/models.md lists what a model file holds)")
    if e["type"] in ("too_long", "too_short"):  # pydantic's "List should have at most 48 items after validation"
        ctx = e.get("ctx", {})
        bound = f"at most {ctx.get('max_length')}" if e["type"] == "too_long" else f"at least {ctx.get('min_length')}"
        return ModelError(f"{path}: {ctx.get('actual_length', '?')} entries; allowed: {bound}")
    return ModelError(f"{path}: {e['msg'][0].lower() + e['msg'][1:]}, got {brief(e.get('input'))}")


def read_toml(path: Path) -> dict:
    """The TOML document of a model file, read by fopid's bounded reader.

    At most :data:`MAX_FILE_BYTES`; no device, FIFO or folder.

    Parameters
    ----------
    path : pathlib.Path
        The model file.

    Returns
    -------
    dict
        The parsed document (not empty).

    Raises
    ------
    ModelError
        If the file cannot be read, is not valid TOML, or holds no keys.
    """
    text = read_text(path, "model", ModelError, "model")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"model: {path} is not valid TOML: {exc}") from None
    except ValueError as exc:  # an integer of more than 4300 digits
        raise ModelError(f"model: {path} is not valid TOML: {cut(str(exc))}") from None
    except RecursionError:
        raise ModelError(f"model: {path} is not valid TOML: arrays or tables nested too deeply") from None
    if not doc:  # as an empty config is refused: an empty file describes no model
        raise ModelError(f"model: {path} holds no keys (empty, or comments only); a model file has a [model] table "
                         "and its joints (docs/models.md)")
    return doc


def parameters_of(mf: ModelFile) -> list[ModelParameter]:
    """The parameters of a model file: its ``[parameters]`` entries over an included paper table.

    Parameters
    ----------
    mf : ModelFile
        The schema-validated model file.

    Returns
    -------
    list of ModelParameter
        Included table entries first (unless restricted by ``include_only``), then the file's own.

    Raises
    ------
    ModelError
        An unknown table, a reserved or invalid name, a value that is not an exact number, or a
        value below its bound.
    """
    entries: dict[str, dict] = {}
    if mf.parameters.include is not None:
        try:
            table = load_table(mf.parameters.include)
        except KeyError:
            raise ModelError(f"parameters.include: {brief(mf.parameters.include)} is not a table of fopid's "
                             "parameters.toml; allowed: rojas_table1, lino_servo") from None
        only = mf.parameters.include_only
        missing = sorted(set(only or ()) - set(table))
        if missing:
            raise ModelError(f"parameters.include_only: {brief(missing[0])} is not in table "
                             f"{mf.parameters.include!r}")
        for k, p in table.items():
            if only is not None and k not in only:
                continue
            entries[k] = {"value": p.value, "unit": p.unit, "description": p.description, "lower": 0.0,
                          "strict": False}
    extra = mf.parameters.model_extra or {}
    if len(extra) > MAX_PARAMETERS:
        raise ModelError(f"parameters: {len(extra)} entries; allowed: at most {MAX_PARAMETERS}")
    for k, raw in extra.items():
        where = f"parameters.{key_text(k)}"
        check_name(k, where)
        if k in RESERVED_PARAMETERS or k.startswith("q") or k.startswith("model_") or keyword.iskeyword(k):
            raise ModelError(f"{where}: invalid parameter name; allowed: {NAME_RULE}, not "
                             f"{', '.join(RESERVED_PARAMETERS)}, not a Python keyword, not starting with q (q1.. "
                             "are the joint coordinates) or model_ (the config schema's namespace)")
        if isinstance(raw, (int, float, str)) and not isinstance(raw, bool):
            raw = {"value": raw}
        try:
            e = ParameterEntry.model_validate(raw)
        except ValidationError as exc:
            err = schema_error(exc)
            raise ModelError(f"{where}.{err}" if not str(err).startswith("model file") else f"{where}: {err}") from None
        base = entries.get(k, {"unit": "1", "description": "", "lower": 0.0, "strict": False})
        merged = {**base, **{f: getattr(e, f) for f in e.model_fields_set}}
        if merged.get("value") is None:
            raise ModelError(f"{where}.value: missing")
        try:
            merged["value"] = exact_number(merged["value"])
        except ExpressionError as exc:
            raise ModelError(f"{where}.value: {exc}") from None
        if merged["lower"] is not None and not in_range(float(merged["lower"])):
            raise ModelError(f"{where}.lower: {brief(merged['lower'])} is not an allowed bound; allowed: {RANGE}")
        entries[k] = merged
    out = []
    for k, e in entries.items():
        lower = float(e["lower"]) if e["lower"] is not None else -math.inf
        v = e["value"]
        fv = float(v)  # as the generated API checks it
        if fv < lower or (e["strict"] and fv == lower):
            unit = "" if e["unit"] in ("1", "") else f" {cut(str(e['unit']))}"
            raise ModelError(f"parameters.{k}: {fv:.6g}{unit} is out of range; allowed: "
                             f"{'>' if e['strict'] else '>='} {lower:g}{unit}")
        out.append(ModelParameter(k, v, e["unit"], e["description"], lower, bool(e["strict"])))
    return out


class Values:
    """Expressions of a model file in its parameters, with their double values at the parameters'
    values (the bounds of :mod:`fopid.derive.sources.expressions` and the physical checks use them).

    Parameters
    ----------
    params : list of ModelParameter
        The model's parameters.
    """

    def __init__(self, params: list[ModelParameter]):
        self.symbols = {p.name: p.symbol for p in params}
        self.values = {p.name: float(p.value) for p in params}

    def expr(self, v, where) -> sp.Expr:
        return self.pair(v, where)[0]

    def pair(self, v, where) -> tuple[sp.Expr, float]:
        try:
            return evaluate(v, self.symbols, where, self.values)
        except ExpressionError as exc:
            raise ModelError(str(exc)) from None

    def motor(self, me: MotorEntry, where: str, joint: str = "") -> Motor:
        pairs = {k: self.pair(getattr(me, k), f"{where}.{k}") for k in MOTOR_KEYS}
        if me.L_arm is not None:
            pairs["L_arm"] = self.pair(me.L_arm, f"{where}.L_arm")
        physical_check(physical.check_motor, {k: v for k, (_, v) in pairs.items()}, where, joint)
        return Motor(*[pairs[k][0] for k in MOTOR_KEYS], pairs["L_arm"][0] if "L_arm" in pairs else None)


def physical_check(check, *args, **kw) -> None:
    """Run a check of :mod:`fopid.derive.sources.physical`, its ValueError as a ModelError.

    Parameters
    ----------
    check : callable
        The check (e.g. :func:`fopid.derive.sources.physical.check_link`).
    *args
        Its positional arguments.
    **kw
        Its keyword arguments.

    Returns
    -------
    None

    Raises
    ------
    ModelError
        With the check's message.
    """
    try:
        check(*args, **kw)
    except ValueError as exc:
        raise ModelError(str(exc)) from None


IDEALIZED_HINT = (", or inertia.idealized = true for a model that gives only the moments that matter (a paper's "
                  "moment about the joint axis)")


def describe(mf: ModelFile, origin_file: str = "") -> ChainDescription:
    """The validated description of a TOML model with ``[[joints]]``.

    Fixed joints are merged into their parent's link (or, before the first moving joint, into the
    next joint's origin).

    Parameters
    ----------
    mf : ModelFile
        The schema-validated model file.
    origin_file : str
        The file it was read from, recorded in the description.

    Returns
    -------
    ChainDescription
        The chain, every number exact.

    Raises
    ------
    ModelError
        Naming the key of a bad name, expression, axis, joint or a physically impossible link or motor.
    """
    params = parameters_of(mf)
    vals = Values(params)
    ex = vals.expr

    gravity = sp.Matrix([ex(v, f"model.gravity[{i}]") for i, v in enumerate(mf.model.gravity)])
    joints: list[Joint] = []
    pending_R, pending_x = sp.eye(3), sp.zeros(3, 1)   # fixed joints before the first moving one
    names = set()
    for i, je in enumerate(mf.joints):
        where = f"joints[{i}]"
        check_name(je.name, f"{where}.name")
        if je.name in names:
            raise ModelError(f"{where}.name: {je.name!r} is used twice")
        names.add(je.name)
        R = rpy_matrix(*[ex(v, f"{where}.origin.rpy[{k}]") for k, v in enumerate(je.origin.rpy)])
        x = sp.Matrix([ex(v, f"{where}.origin.xyz[{k}]") for k, v in enumerate(je.origin.xyz)])
        I = je.link.inertia
        keys = [["ixx", "ixy", "ixz"], ["ixy", "iyy", "iyz"], ["ixz", "iyz", "izz"]]
        pairs = {k: vals.pair(getattr(I, k), f"{where}.link.inertia.{k}") for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
        inertia = sp.Matrix([[pairs[k][0] for k in row] for row in keys])
        mass, mass_value = vals.pair(je.link.mass, f"{where}.link.mass")
        physical_check(physical.check_link, mass_value, [[pairs[k][1] for k in row] for row in keys],
                       f"{where}.link (joint {je.name!r})", I.idealized, IDEALIZED_HINT)
        link = Link(mass, sp.Matrix([ex(v, f"{where}.link.com[{k}]") for k, v in enumerate(je.link.com)]), inertia)
        if je.type == "fixed":
            if je.motor is not None or je.absolute:
                raise ModelError(f"{where}: a fixed joint has no motor and no coordinate")
            if joints:
                merge_fixed(joints[-1], R, x, link)
            else:  # in front of the first moving joint: only its transform matters (a static base)
                pending_x, pending_R = pending_x + pending_R * x, pending_R * R
            continue
        if len(joints) >= MAX_JOINTS:
            raise ModelError(f"{where}: more than {MAX_JOINTS} moving joints; allowed: at most {MAX_JOINTS}")
        motor = None if je.motor is None else vals.motor(je.motor, f"{where}.motor", je.name)
        damping, damping_value = vals.pair(je.damping, f"{where}.damping")
        physical_check(physical.check_damping, damping_value, f"{where}.damping (joint {je.name!r})")
        j = Joint(je.name, "prismatic" if je.type == "prismatic" else "revolute", _unit_axis(je.axis, where),
                  pending_R * R, pending_x + pending_R * x, je.absolute, damping, link, motor)
        pending_R, pending_x = sp.eye(3), sp.zeros(3, 1)
        if je.absolute:
            check_absolute(joints, j, where)
        joints.append(j)
    return finish(ChainDescription(mf.model.name, mf.model.description, mf.model.source, gravity, params, joints,
                                   origin_file))


def check_absolute(previous: list[Joint], j: Joint, where: str) -> None:
    """Check that a joint may be ``absolute``: a revolute joint after a revolute one, on a parallel axis.

    Parameters
    ----------
    previous : list of Joint
        The moving joints before it.
    j : Joint
        The joint.
    where : str
        Its place in the file (``"joints[2]"``), for the message.

    Returns
    -------
    None

    Raises
    ------
    ModelError
        If it is the first joint, either joint is prismatic, or the axes differ or the origin rotates.
    """
    if not previous:
        raise ModelError(f"{where}.absolute: the first joint has no previous joint to be measured against")
    p = previous[-1]
    if j.kind != "revolute" or p.kind != "revolute":
        raise ModelError(f"{where}.absolute: only for a revolute joint after a revolute joint")
    if j.rotation != sp.eye(3) or (j.axis - p.axis).applyfunc(sp.simplify) != sp.zeros(3, 1):
        raise ModelError(f"{where}.absolute: needs the previous joint's axis and no origin rotation "
                         "(the angles of parallel axes add)")


def merge_fixed(parent: Joint, R: sp.Matrix, x: sp.Matrix, link: Link) -> None:
    """Merge a link attached by a fixed joint into the parent's link (in place).

    Mass adds; the centre of mass is the weighted mean; both inertias are moved to it (parallel axes).

    Parameters
    ----------
    parent : Joint
        The joint whose link absorbs the fixed one.
    R : sympy.Matrix
        The fixed joint's origin rotation in the parent's frame.
    x : sympy.Matrix
        The fixed joint's origin in the parent's frame [m].
    link : Link
        The fixed link, in its own frame.

    Returns
    -------
    None
    """
    a, m2 = parent.link, link.mass
    c2 = x + R * link.com
    I2 = R * link.inertia * R.T
    m = a.mass + m2
    if m == 0:
        return
    c = (a.mass * a.com + m2 * c2) / m

    def shifted(I, mass, d):
        return I + mass * ((d.T * d)[0] * sp.eye(3) - d * d.T)

    parent.link = Link(m, c, shifted(a.inertia, a.mass, a.com - c) + shifted(I2, m2, c2 - c))


def friction_table(table: FrictionTable, n: int) -> dict[str, list]:
    """The [friction] of a model file checked and expanded to one value per joint.

    Parameters
    ----------
    table : FrictionTable
        The model file's [friction] table (values in the model's input units; stribeck_rad_s [rad/s]).
    n : int
        The model's moving joints.

    Returns
    -------
    dict
        Per key (coulomb_v, static_v, stribeck_rad_s, viscous_v_s_per_rad) a list of n values, None
        where the file gives none.

    Raises
    ------
    ModelError
        Naming the key (``friction.static_v[1]``, 0-based) of a list of the wrong length, a negative
        value, a static_v below coulomb_v or a stribeck_rad_s <= 0.
    """
    out = {}
    for k in FrictionTable.model_fields:
        v = getattr(table, k)
        vals = [v] * n if v is None or not isinstance(v, list) else list(v)
        if len(vals) != n:
            raise ModelError(f"friction.{k}: expected {n} values (one per joint) or one number, got {len(vals)}")
        for i, x in enumerate(vals):
            if x is not None and (not math.isfinite(x) or (x <= 0 if k == "stribeck_rad_s" else x < 0)):
                raise ModelError(f"friction.{k}[{i}]: {x!r} is out of range; allowed: "
                                 f"{'> 0' if k == 'stribeck_rad_s' else '>= 0'}")
        out[k] = [None if x is None else float(x) for x in vals]
    for i, (c, s_) in enumerate(zip(out["coulomb_v"], out["static_v"])):
        if s_ is not None and s_ < (c or 0.0):
            raise ModelError(f"friction.static_v[{i}]: {s_!r} is below coulomb_v[{i}] = {c!r}; allowed: static_v >= "
                             "coulomb_v")
    return out


def finish(d: ChainDescription) -> ChainDescription:
    """The last checks of a chain description: a moving joint, motors on every joint or none.

    Parameters
    ----------
    d : ChainDescription
        The description built by :func:`describe` or the URDF reader.

    Returns
    -------
    ChainDescription
        ``d`` itself.

    Raises
    ------
    ModelError
        No moving joint; motors on some joints only; an armature inductance on some motors only.
    """
    if not d.joints:
        raise ModelError("joints: the model has no moving joint")
    motors = [j.motor is not None for j in d.joints]
    if any(motors) and not all(motors):
        missing = [j.name for j in d.joints if j.motor is None]
        raise ModelError(f"joints: {', '.join(missing)} without a motor; give every joint a motor or none "
                         "(the input is volts with motors, N m without)")
    if d.has_motors and any(j.motor.L_arm is not None for j in d.joints) and not d.has_inductance:
        raise ModelError("motor.L_arm: give every motor an armature inductance or none")
    return d
