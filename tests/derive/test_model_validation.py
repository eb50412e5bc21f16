"""Issue 16, items 2-4: expression limits, physically invalid models, and the other derive
tracebacks. Every bad input is a ModelError that names the key (or the URDF element) and the
allowed range, raised quickly, never a traceback from deep inside."""
from __future__ import annotations

import contextlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fopid.derive.generators import RESERVED_NAMES
from fopid.derive.sources.model_file import ModelError
from fopid.derive.model_reader import load
from fopid.derive.sources.physical import MOTOR_RULES
from fopid.derive.pipeline import GENERATED_DIR, MODULES, derive_model, write

sys.path.insert(0, str(Path(__file__).parent))
from model_builders import joint_xml, link_xml, pendulum, two_link_urdf, write as write_model  # noqa: E402
from timeouts import time_limit  # noqa: E402

RANGE = r"allowed: 0 or a magnitude within \[1e-150, 1e\+150\]"




def refused(path: Path, pattern: str, seconds: float = 10.0) -> str:
    with time_limit(seconds), pytest.raises(ModelError, match=pattern) as info:
        load(path)
    message = str(info.value)
    assert len(message) < 500, message
    return message


def model_with(tmp_path: Path, edit) -> Path:
    data = pendulum()
    edit(data)
    return write_model(tmp_path / "m.toml", data)


# --- item 2: expressions --------------------------------------------------------------------------

@pytest.mark.parametrize("text, pattern", [
    ("9**9**9**9", r"exponent of magnitude 3\.87e\+08; allowed: \|exponent\| <= 100"),
    ("10**10**10", r"exponent of magnitude 1e\+10; allowed: \|exponent\| <= 100"),
    ("2**2**2**2**2**2", r"exponent of magnitude 6\.55e\+04; allowed: \|exponent\| <= 100"),
    ("pi**pi**pi**pi", r"exponent of magnitude 1\.34e\+18; allowed: \|exponent\| <= 100"),
    ("m/0", r"'m/0' divides by zero; allowed: a non-zero divisor"),
    ("0/0", r"'0/0' divides by zero; allowed: a non-zero divisor"),
    ("m/(l - 0.2)", r"divides by zero; allowed: a non-zero divisor"),  # zero at the parameters' values
    ("0**-1", r"raises 0 to a negative power"),
    ("sqrt(-1)", r"square root of a negative number .*; allowed: a non-negative argument"),
    ("sqrt(l - 1)", r"square root of a negative number"),
    ("(-8)**(1/3)", r"raises a negative number to a non-integer power .*; allowed: a non-negative base"),
    ("1e309", r"'1e309' is out of range; " + RANGE),
    ("1e-400", r"'1e-400' is out of range; " + RANGE),
    ("1e-100 * 1e-100", r"'1e-100 \* 1e-100' is out of range \(1e-200\); " + RANGE),
    ("1e100 * 1e100", r"is out of range \(1e\+200\); " + RANGE),
    ("1." + "0" * 200 + "1 - 1", r"is out of range \(1e-201\); " + RANGE),  # exact: cancels below the range
    ("exp(1000)", r"is out of range \(exp of 1e\+03\); " + RANGE),
    ("tan(pi/2)", r"'tan\(pi/2\)' is not a finite real number"),
    ("((((2*m)**99)**99)**99)", r"needs exact numbers of more than 8192 bits"),
    ("(1.23456789123456789/7.1)**(1/97)", r"is a root of exact numbers"),
    ("m.real", r"Attribute in 'm.real' is not allowed; allowed: numbers"),
    ("m\x00", r"is not an expression .*; allowed: numbers"),
    ("(" * 240 + "m" + ")" * 240, r"is not an expression \(too many nested parentheses"),
])
def test_expressions_out_of_bounds_are_refused_quickly_naming_the_key(text, pattern, tmp_path):
    f = model_with(tmp_path, lambda d: d["joints"][0]["link"].__setitem__("mass", text))
    refused(f, r"^joints\[0\]\.link\.mass: .*" + pattern)


@pytest.mark.parametrize("value, pattern", [
    ("1e-400", r"'1e-400' is out of range; " + RANGE),
    ("1e309", r"'1e309' is out of range; " + RANGE),
    ("1e9999999999", r"'1e9999999999' is out of range; " + RANGE),
    (float("inf"), r"inf is not a finite number; " + RANGE),
    (float("nan"), r"nan is not a finite number; " + RANGE),
    (10**200, r"an integer above 1e\+150 is out of range; " + RANGE),
    ("2**3", r"'2\*\*3' is not a number; allowed: a decimal number or a fraction p/q"),
    ("1/0", r"'1/0' divides by zero"),
])
def test_parameter_values_out_of_range_are_refused(value, pattern, tmp_path):
    f = model_with(tmp_path, lambda d: d["parameters"]["m"].__setitem__("value", value))
    refused(f, r"^parameters\.m\.value: " + pattern)


@pytest.mark.parametrize("lower", [float("nan"), float("inf"), 1e300])
def test_a_non_finite_or_huge_lower_bound_is_refused(lower, tmp_path):
    f = model_with(tmp_path, lambda d: d["parameters"]["m"].__setitem__("lower", lower))
    refused(f, r"^parameters\.m\.lower: .* is not an allowed bound; " + RANGE)


@pytest.mark.slow
def test_the_range_limits_derive_and_load(tmp_path, monkeypatch):
    """The edges of the range are not refused, and what derives also loads (1e-400 used to
    derive into a folder whose defaults could never load)."""
    monkeypatch.setenv("FOPID_CACHE_DIR", str(tmp_path / "cache"))
    f = model_with(tmp_path, lambda d: (d["parameters"]["J_m"].__setitem__("value", "1e-150"),
                                        d["parameters"].__setitem__("big", {"value": "1e150", "lower": 0}),
                                        d["parameters"].__setitem__("neg", {"value": "-1e150", "lower": -1e150})))
    write(derive_model(f), tmp_path / "out", "probe")
    from fopid.runtime import load_model

    m = load_model(tmp_path / "out")
    p = m.parameters()
    assert p.as_dict()["J_m"] == 1e-150 and p.as_dict()["big"] == 1e150 and p.as_dict()["neg"] == -1e150
    assert np.isfinite(m.forward_dynamics([0.1], [0.0], [1.0])).all()


# --- item 3: physically invalid models -------------------------------------------------------------

def point_mass_inertia(rng, count=6):
    """The inertia about the centre of mass of a cloud of point masses, from its definition
    I = sum m (|r|^2 E - r r^T): a physical body, whatever the masses and positions."""
    m = rng.uniform(0.1, 2.0, count)
    r = rng.normal(size=(count, 3)) * rng.uniform(0.01, 1.0, 3)
    r -= (m[:, None] * r).sum(0) / m.sum()
    return m.sum(), sum(mi * (ri @ ri * np.eye(3) - np.outer(ri, ri)) for mi, ri in zip(m, r))


def set_inertia(d, I, mass=None, idealized=None):
    keys = {"ixx": I[0][0], "iyy": I[1][1], "izz": I[2][2], "ixy": I[0][1], "ixz": I[0][2], "iyz": I[1][2]}
    d["joints"][0]["link"]["inertia"] = {k: repr(float(v)) for k, v in keys.items()}
    if idealized is not None:
        d["joints"][0]["link"]["inertia"]["idealized"] = idealized
    if mass is not None:
        d["joints"][0]["link"]["mass"] = repr(float(mass))


def test_inertias_of_real_bodies_are_accepted(tmp_path):
    rng = np.random.default_rng(16)
    for k in range(20):
        mass, I = point_mass_inertia(rng)
        f = model_with(tmp_path, lambda d: set_inertia(d, I, mass))
        load(f)
    # a thin disc sits on the triangle inequality's boundary: I_zz = I_xx + I_yy
    f = model_with(tmp_path, lambda d: set_inertia(d, np.diag([0.25, 0.25, 0.5]), 1.0))
    load(f)


@pytest.mark.parametrize("I, idealized, pattern", [
    (np.diag([0.1, 0.1, 0.25]), None, r"\.inertia: principal moments 0\.1, 0\.1, 0\.25 kg m\^2 break the triangle "
                                      r"inequality .*allowed: each principal moment at most the sum of the other two"),
    (np.diag([0.0, 0.0, 0.01]), None, r"break the triangle inequality .*or inertia\.idealized = true"),
    ([[1, 2, 0], [2, 1, 0], [0, 0, 1]], None, r"\.inertia: not positive semi-definite \(principal moments -1, 1, 3 "
                                              r"kg m\^2\); allowed: principal moments >= 0"),
    ([[1, 2, 0], [2, 1, 0], [0, 0, 1]], True, r"not positive semi-definite"),
    (np.diag([-0.01, 0.02, 0.02]), None, r"not positive semi-definite"),
])
def test_invalid_inertias_are_refused_naming_the_joint(I, idealized, pattern, tmp_path):
    f = model_with(tmp_path, lambda d: set_inertia(d, I, idealized=idealized))
    refused(f, r"^joints\[0\]\.link \(joint 'shaft'\).*" + pattern)


def test_an_idealized_inertia_skips_only_the_triangle_inequality(tmp_path):
    f = model_with(tmp_path, lambda d: set_inertia(d, np.diag([0.0, 0.0, 0.01]), idealized=True))
    assert float(load(f).joints[0].link.inertia[2, 2]) == 0.01


@pytest.mark.parametrize("mass, inertia, pattern", [
    ("-0.5", None, r"\.mass: -0\.5 is negative; allowed: >= 0 kg"),
    ("m - 1", None, r"\.mass: -0\.5 is negative"),  # negative at the parameters' values
    ("0", "I", r": mass 0 with a non-zero inertia .*allowed: a mass > 0 with it, or no inertia"),
])
def test_negative_and_massless_links_with_inertia_are_refused(mass, inertia, pattern, tmp_path):
    def edit(d):
        d["joints"][0]["link"]["mass"] = mass
        d["joints"].append({"name": "tip", "type": "fixed", "link": {"mass": "0.1"}})  # keeps M(q) > 0
        d["joints"][0]["motor"]["J_m"] = "1e-3"
    refused(model_with(tmp_path, edit), r"^joints\[0\]\.link \(joint 'shaft'\)" + pattern)


def test_a_massless_link_without_inertia_is_a_frame(tmp_path):
    def edit(d):
        d["joints"].insert(0, {"name": "frame", "type": "fixed", "origin": {"xyz": [0, 0, 0.1]}})
    load(model_with(tmp_path, edit))


@pytest.mark.parametrize("key", sorted(MOTOR_RULES))
def test_motor_constants_out_of_range_are_refused(key, tmp_path):
    _, positive = MOTOR_RULES[key]
    for bad in (["-1", "0"] if positive else ["-1"]):
        f = model_with(tmp_path, lambda d: d["joints"][0]["motor"].__setitem__(key, bad))
        refused(f, rf"^joints\[0\]\.motor\.{key} \(joint 'shaft'\): {float(bad):g} \(.*\); "
                   rf"allowed: {'> 0' if positive else '>= 0'}$")
    if not positive:  # zero is a valid value
        load(model_with(tmp_path, lambda d: d["joints"][0]["motor"].__setitem__(key, 0)))


def test_negative_joint_damping_is_refused(tmp_path):
    f = model_with(tmp_path, lambda d: d["joints"][0].__setitem__("damping", "-0.1"))
    refused(f, r"^joints\[0\]\.damping \(joint 'shaft'\): -0\.1 \(viscous damping \[N m s/rad\]\); allowed: >= 0$")


# --- URDFs: items 3 and 4 -------------------------------------------------------------------------

def urdf(tmp_path: Path, text: str, name: str = "r.urdf") -> Path:
    f = tmp_path / name
    f.write_text(text)
    return f


GOOD_URDF = two_link_urdf()


def test_the_test_urdf_is_valid(tmp_path):
    d = load(urdf(tmp_path, GOOD_URDF))
    assert [j.name for j in d.joints] == ["shoulder", "elbow"] and d.name == "r"


@pytest.mark.parametrize("old, new, pattern", [
    ('damping="0.01"', 'damping="abc"', r"joint 'shoulder' <dynamics damping>: 'abc' is not a number; " + RANGE),
    ('damping="0.01"', 'damping="-1"', r"joint 'shoulder' <dynamics damping>: -1 \(viscous damping .*allowed: >= 0"),
    ('<axis xyz="0 1 0"/>', '<axis xyz="0 1"/>', r"joint 'shoulder' <axis xyz>: '0 1' has 2 components; "
                                                 r"allowed: 3 numbers"),
    ('<origin xyz="0 0 0" rpy', '<origin xyz="1e308 0 0" rpy', r"joint 'shoulder' <origin xyz>: '1e308' is out of "
                                                               r"range; " + RANGE),
    ('<mass value="1.0"/>', '<mass value="nan"/>', r"link 'upper' <mass value>: 'nan' is not a finite number"),
    ('<mass value="1.0"/>', '<mass value="-inf"/>', r"link 'upper' <mass value>: '-inf' is not a finite number"),
    ('ixx="0.01"', 'ixx="inf"', r"link 'upper' <inertia ixx>: 'inf' is not a finite number"),
    ('<limit lower="-3"', '<limit lower="x"', r"joint 'shoulder' <limit lower>: 'x' is not a number"),
    ('<mass value="1.0"/>', '<mass value="-1.0"/>', r"link 'upper'\.mass: -1 is negative; allowed: >= 0 kg"),
    ('ixx="0.01" iyy="0.01" izz="0.01"', 'ixx="0.01" iyy="0.01" izz="0.03"',
     r"link 'upper'\.inertia: principal moments 0\.01, 0\.01, 0\.03 kg m\^2 break the triangle inequality"),
    ('ixy="0"', 'ixy="0.05"', r"link 'upper'\.inertia: not positive semi-definite"),
    ('<?xml version="1.0"?>', '<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY e SYSTEM "/etc/hostname">]>',
     r"a DOCTYPE is not allowed in a URDF"),
    ("</robot>", "<link", r"not well-formed XML"),
    ('name="elbow"', 'name="el__bow"', r"joint 'el__bow': name \(rename the joint\): 'el__bow' is not a valid name"),
])
def test_bad_urdf_elements_are_refused_naming_them(old, new, pattern, tmp_path):
    assert old in GOOD_URDF
    refused(urdf(tmp_path, GOOD_URDF.replace(old, new, 1)), r"^r\.urdf: .*" + pattern)


def test_an_entity_cannot_pull_another_file_into_a_name(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("topsecret")
    text = GOOD_URDF.replace('<?xml version="1.0"?>', f'<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY s SYSTEM '
                                                      f'"file://{secret}">]>').replace('name="upper"', 'name="&s;"')
    message = refused(urdf(tmp_path, text), r"DOCTYPE is not allowed|not well-formed XML")
    assert "topsecret" not in message


def test_five_thousand_fixed_joints_are_refused_at_once(tmp_path):
    parent, parts = "lower", []
    for k in range(5000):
        parts += [f'<link name="t{k}"/>', joint_xml(f"f{k}", parent, f"t{k}", kind="fixed")]
        parent = f"t{k}"
    f = urdf(tmp_path, two_link_urdf(extra="\n".join(parts)))
    refused(f, r"^r\.urdf: 5002 joints and 5003 links; allowed: at most 256 joints and 257 links$", seconds=5)


def test_a_deep_fixed_subtree_is_merged_without_recursion(tmp_path):
    """120 fixed links hanging from the upper arm, one below the other: all their mass is merged
    into the upper arm (the total mass is the independent reference)."""
    parent, parts = "upper", []
    for k in range(120):
        parts += [link_xml(f"t{k}", mass="0.01", xyz="0 0.001 0.002"), joint_xml(f"f{k}", parent, f"t{k}", kind="fixed")]
        parent = f"t{k}"
    d = load(urdf(tmp_path, two_link_urdf(extra="\n".join(parts))))
    assert float(d.joints[0].link.mass) == pytest.approx(1.0 + 120 * 0.01, rel=1e-15)


# --- item 4: names, reserved models, the CLI --------------------------------------------------------

def test_every_generated_module_name_is_reserved():
    assert set(MODULES) <= set(RESERVED_NAMES)


@pytest.mark.parametrize("name", ["controller", "servoio", "fo", "manipulator", "tuning", "servo", "fopid"])
def test_model_names_of_fopids_own_modules_are_refused(name, tmp_path):
    refused(model_with(tmp_path, lambda d: d["model"].__setitem__("name", name)),
            rf"^model\.name: '{name}' is the name of one of fopid's own generated modules; allowed: any other name")


@pytest.mark.parametrize("name", ["if", "class", "None", "match"])
def test_python_keywords_are_refused_as_model_names(name, tmp_path):
    refused(model_with(tmp_path, lambda d: d["model"].__setitem__("name", name)), r"^model\.name: .* is a Python keyword")


@pytest.mark.parametrize("name", ["model_config", "model_dump", "sqrt", "lambda", "q7"])
def test_reserved_parameter_names_are_refused(name, tmp_path):
    refused(model_with(tmp_path, lambda d: d["parameters"].__setitem__(name, "1")),
            rf"^parameters\.{name}: invalid parameter name; allowed: ")


@pytest.mark.parametrize("stem, name", [("controller", "model_controller"), ("my-arm v2", "my_arm_v2"),
                                        ("2dof", "model_2dof"), ("a__b", "a_b"), ("if", "model_if")])
def test_a_bare_urdf_takes_a_valid_name_from_its_file(stem, name, tmp_path):
    assert load(urdf(tmp_path, GOOD_URDF, f"{stem}.urdf")).name == name


@pytest.mark.parametrize("edit, pattern", [
    (lambda d: d["parameters"]["m"].__setitem__("unit", "u" * 200_000), r"^parameters\.m\.unit: string should have "
                                                                          r"at most 100 characters, got 'uuu"),
    (lambda d: d["model"].__setitem__("description", "d" * 100_000), r"^model\.description: string should have at most "
                                                                     r"2000 characters"),
    (lambda d: d["parameters"].__setitem__("p" * 100_000, "1"), r"^parameters\.'ppp.*is not a valid name"),
    (lambda d: d["model"].__setitem__("gravity", list(range(50_000))), r"^model\.gravity: 50000 entries; allowed: at "
                                                                        r"most 3$"),
    (lambda d: d["joints"][0]["link"].__setitem__("mass", "m+" * 1000 + "m"), r"expression longer than 500 characters"),
])
def test_errors_never_echo_a_whole_bad_value(edit, pattern, tmp_path):
    refused(model_with(tmp_path, edit), pattern)


@pytest.mark.parametrize("text, pattern", [
    ("x = " + "9" * 5000, r"is not valid TOML: Exceeds the limit"),
    ("x = " + "[" * 3000 + "]" * 3000, r"is not valid TOML: arrays or tables nested too deeply"),
    ("x = 1\n" * 200_000, r"is larger than 1048576 bytes"),
    ("x = '\x00'", r"is not valid TOML"),
    ("\xff\xfe", r"is not valid UTF-8"),
])
def test_unreadable_model_files_are_model_errors(text, pattern, tmp_path):
    f = tmp_path / "m.toml"
    f.write_bytes(text.encode("latin-1") if text.startswith("\xff") else text.encode())
    refused(f, r"^model: .*" + pattern)


def derive_main(capsys, *args) -> tuple[int, str]:
    """``fopid derive ARGS`` in this process: its exit code and its stderr."""
    from fopid.derive.__main__ import main

    rc = main([str(a) for a in args])
    return rc, capsys.readouterr().err


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["joints"][0]["link"].__setitem__("mass", "9**9**9**9"), "joints[0].link.mass: "),
    (lambda d: d["model"].__setitem__("name", "controller"), "model.name: 'controller' is the name of one of fopid"),
    (lambda d: d["parameters"]["R_a"].__setitem__("value", "1e-400"), "parameters.R_a.value: '1e-400' is out of range"),
])
def test_derive_prints_the_error_and_exits_2(edit, message, tmp_path, capsys):
    rc, err = derive_main(capsys, "--model", model_with(tmp_path, edit), "--out", tmp_path / "out")
    assert rc == 2 and err.startswith("fopid derive: error: " + message) and err.count("\n") == 1, err
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_the_fopid_cli_prints_a_bad_urdf_element_without_a_traceback(tmp_path):
    f = urdf(tmp_path, GOOD_URDF.replace('damping="0.01"', 'damping="abc"', 1))
    r = subprocess.run([sys.executable, "-m", "fopid.runtime.cli", "derive", "--model", str(f), "--out",
                        str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert r.stderr.startswith("fopid derive: error: r.urdf: joint 'shoulder' <dynamics damping>: 'abc' is not a number")


def test_a_model_is_not_derived_into_fopids_own_generated_folder(tmp_path, capsys):
    before = sorted(p.name for p in GENERATED_DIR.iterdir())
    rc, err = derive_main(capsys, "--model", write_model(tmp_path / "m.toml", pendulum()), "--out", GENERATED_DIR)
    assert rc == 2 and "--out: " in err and "holds fopid's own generated modules" in err
    assert sorted(p.name for p in GENERATED_DIR.iterdir()) == before


def test_a_urdf_models_motor_table_is_checked_naming_the_joint(tmp_path):
    urdf(tmp_path, GOOD_URDF, "arm.urdf")
    motor = {"n": 50, "R_a": 2, "K_m": 0.05, "K_b": 0.05, "K_A": 1, "J_m": 1e-5}
    data = {"model": {"name": "arm", "urdf": "arm.urdf"}, "motors": {"shoulder": dict(motor), "elbow": dict(motor)}}
    assert load(write_model(tmp_path / "arm.toml", data)).has_motors
    data["motors"]["elbow"]["R_a"] = -2
    refused(write_model(tmp_path / "arm.toml", data),
            r"^motors\.elbow\.R_a: -2 \(armature resistance \[ohm\]\); allowed: > 0$")


def test_docs_list_the_reserved_model_names():
    """docs/models.md names every reserved model name, and no other."""
    import re

    text = (Path(__file__).resolve().parents[2] / "docs" / "models.md").read_text()
    passage = text[text.index("A model may not be named like"):text.index("or a Python keyword")]
    assert set(re.findall(r"`(\w+)`", passage)) == set(RESERVED_NAMES)


@pytest.mark.parametrize("text", ["", "\n\n", "# only a comment\n", "\ufeff"])
def test_an_empty_model_file_is_refused_in_words(tmp_path, text):
    # the trial: `derive --model empty.toml` said only "model: missing"; an empty config is refused likewise
    from fopid.derive.sources.model_file import ModelError, read_toml

    f = tmp_path / "empty.toml"
    f.write_text(text, encoding="utf-8")
    with pytest.raises(ModelError, match=r"^model: .*empty\.toml holds no keys \(empty, or comments only\); a model "
                                         r"file has a \[model\] table"):
        read_toml(f)


def test_too_many_joints_are_refused_in_the_model_files_words(tmp_path):
    # the trial: 202 joints gave pydantic's "list should have at most 48 items after validation, not 202, got
    # [{..."; the bound is the schema's, 4 x MAX_JOINTS entries (fixed joints included)
    from fopid.derive.codegen.limits import LIMITS

    data = pendulum()
    data["joints"] = [dict(data["joints"][0], name=f"j{i}") for i in range(202)]
    with pytest.raises(ModelError) as e:
        load(write_model(tmp_path / "many.toml", data))
    assert str(e.value) == f"joints: 202 entries; allowed: at most {4 * LIMITS['max_joints']}"
