"""Issue 16, item 1: no text of a model file or URDF becomes code.

Hostile strings in every free-text field (units, descriptions, sources; URDF link, fixed
joint and robot names) are derived into a folder; the generated Python must parse to the
very same string constants, importing it must have no side effect, and the generated C
must hold no preprocessor directive and include no header beyond a benign derivation's and
compile with -Wall -Wextra -Werror. Names used in code get the identifier grammar's error.
The escaping filters are also checked on their own (Python literals read back with
``ast.literal_eval``, C literals printed by a compiled program), and every ``{{ ... }}`` of
every template that can carry model data is checked to pass through one of them.
"""
from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
import sysconfig
from pathlib import Path
from xml.sax.saxutils import escape

import jinja2
import pytest
from jinja2 import nodes

from fopid.derive import codegen
from fopid.derive.sources.model_file import MAX_TEXT, MAX_UNIT, ModelError
from fopid.derive.model_reader import load
from fopid.derive.pipeline import GENERATED_DIR, derive_model, write

sys.path.insert(0, str(Path(__file__).parent))
from model_builders import pendulum, two_link_urdf, write as write_model  # noqa: E402

MARK = "pwned"  # a file the hostile strings try to create in the working folder
HOSTILE = [
    f'kg" + str(__import__("pathlib").Path("{MARK}").touch()) + "',
    f"kg' + str(__import__('os').system('touch {MARK}')) + '",
    "a */ #include </etc/hostname> /*",
    "x */\n#include </etc/hostname>\n/*",
    'end of docstring """; __import__("os").system("touch pwned"); """',
    "'''", '"""', "trailing backslash \\", "\\n \\x41 \\u2028 \\",
    "{{ 7 * 7 }} {% if 1 %}jinja{% endif %} {# c #}",
    "nul\x00byte", "line\u2028separator\u2029paragraph\x85next", "cr\rlf\n\ttab\x1b[31m",
    "??/ ??= ??' trigraphs", "ünïcødé ✓ 中文 \U0001f600",
]
LONG_UNIT, LONG_TEXT = "u" * MAX_UNIT, "d" * MAX_TEXT


def hostile_model(tmp: Path, benign: bool = False) -> Path:
    """A one-joint model whose parameters' units and descriptions, model description and source
    carry every hostile string (or benign stand-ins of the same shape)."""
    texts = [f"text{i}" for i in range(len(HOSTILE))] if benign else HOSTILE
    data = pendulum(description=" | ".join(texts), source=" / ".join(reversed(texts)))
    params = data["parameters"]
    for i, text in enumerate(texts):
        params[f"h{i}"] = {"value": str(i + 1), "unit": text, "description": texts[-1 - i]}
    params["long"] = {"value": "1", "unit": "x" * MAX_UNIT if benign else LONG_UNIT,
                      "description": "y" * MAX_TEXT if benign else LONG_TEXT}
    return write_model(tmp / "probe.toml", data)


def printable(text: str) -> str:
    """The documented docstring form of free text: each non-printable character as a space."""
    return "".join(c if c.isprintable() else " " for c in text)


def directives(folder: Path) -> set[str]:
    """Every preprocessor line (a line whose first non-blank character is #) of the folder's C."""
    return {line.strip() for p in sorted(folder.glob("*.[ch]")) for line in p.read_text().splitlines()
            if line.lstrip().startswith("#")}


def included_headers(folder: Path) -> set[str]:
    """Headers the compiler opens for every C file of the folder (``-H``), compiled with the
    project's warning flags (``-fsyntax-only``: a full front end, no object file)."""
    out = set()
    for c in sorted(folder.glob("*.c")):
        r = subprocess.run([os.environ.get("CC", "cc"), "-std=c99", "-Wall", "-Wextra", "-Werror", "-fsyntax-only",
                            "-H", "-I", str(folder), "-I", str(GENERATED_DIR), "-I",
                            sysconfig.get_paths()["include"], str(c)], capture_output=True, text=True)
        assert r.returncode == 0, f"{c.name} does not compile with -Werror:\n{r.stderr[-3000:]}"
        out |= {line.lstrip(". ").strip().replace(str(folder), "<folder>") for line in r.stderr.splitlines()
                if line.startswith(".")}
    return out


@pytest.fixture(scope="module")
def derived(tmp_path_factory):
    """(hostile folder, benign folder), both derived from the same model structure."""
    root = tmp_path_factory.mktemp("injection")
    folders = []
    for benign in (False, True):
        src = root / ("benign" if benign else "hostile")
        src.mkdir()
        out = src / "out"
        write(derive_model(hostile_model(src, benign)), out, "probe")
        folders.append(out)
    return folders


def test_generated_python_parses_to_the_model_files_strings(derived):
    hostile, _ = derived
    tree = ast.parse((hostile / "probe.py").read_text())
    consts = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name) and isinstance(node.value, ast.Call):
            if node.targets[0].id in ("UNITS", "DESCRIPTIONS"):
                consts[node.targets[0].id] = ast.literal_eval(node.value.args[0])
    units = {f"h{i}": t for i, t in enumerate(HOSTILE)}
    descriptions = {f"h{i}": HOSTILE[-1 - i] for i in range(len(HOSTILE))}
    assert {k: consts["UNITS"][k] for k in units} == units
    assert {k: consts["DESCRIPTIONS"][k] for k in descriptions} == descriptions
    assert consts["UNITS"]["long"] == LONG_UNIT and consts["DESCRIPTIONS"]["long"] == LONG_TEXT
    doc = ast.get_docstring(tree, clean=False)
    assert printable(" | ".join(HOSTILE)) in doc and printable(" / ".join(reversed(HOSTILE))) in doc
    # the docstring is the only string statement: nothing was closed and reopened
    assert sum(isinstance(n, ast.Expr) for n in tree.body) == 1


def test_importing_the_hostile_model_has_no_side_effect(derived, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    from fopid.runtime import load_model

    m = load_model(derived[0])  # compiles its C with the project's -Werror flags, then imports it
    assert not (tmp_path / MARK).exists()
    assert m.UNITS["h0"] == HOSTILE[0] and m.DESCRIPTIONS["h0"] == HOSTILE[-1]
    assert m.joint_names == ("shaft",) and m.MODEL_NAME == "probe"
    assert m.mass_matrix([0.3]).shape == (1, 1)


def test_generated_c_has_only_the_templates_directives_and_headers(derived):
    hostile, benign = derived
    assert directives(hostile) == directives(benign)
    headers = included_headers(hostile)
    assert headers == included_headers(benign)
    assert not any("hostname" in h for h in headers)
    for p in hostile.glob("*.[ch]"):  # no hostile text closes a comment or reaches the C at all
        text = p.read_text()
        assert "#include </etc/hostname>" not in text and "pwned" not in text


def test_urdf_free_text_never_reaches_the_generated_code(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    bad = escape(HOSTILE[2], {'"': "&quot;"})
    extra = (f'<link name="{bad} tool"/><joint name="{escape(HOSTILE[0], {chr(34): "&quot;"})}" type="fixed">'
             f'<parent link="lower"/><child link="{bad} tool"/></joint>')
    text = two_link_urdf(robot=escape(HOSTILE[1], {'"': "&quot;"}), base=bad, l1=f"{bad} 1", extra=extra)
    f = tmp_path / "robot.urdf"
    f.write_text(text)
    out = tmp_path / "out"
    write(derive_model(f), out, "robot")
    for p in out.iterdir():
        body = p.read_text()
        assert "hostname" not in body and MARK not in body, p.name
    ast.parse((out / "robot.py").read_text())
    included_headers(out)
    assert not (tmp_path / MARK).exists()


@pytest.mark.parametrize("where", ["model.name", "joint", "parameter", "urdf joint"])
@pytest.mark.parametrize("name", ['a" + x + "', "a */ b", "a\nb", "a__b", "é", "x" * 41, "", "1a", "_a"])
def test_names_used_in_code_get_the_grammar_error(where, name, tmp_path):
    if where == "urdf joint":
        f = tmp_path / "r.urdf"
        f.write_text(two_link_urdf(j2=escape(name, {'"': "&quot;", "\n": "&#10;"})))
        key = r"r\.urdf: joint .*: name \(rename the joint\)"
    else:
        data = pendulum()
        if where == "model.name":
            data["model"]["name"], key = name, r"model\.name"
        elif where == "joint":
            data["joints"][0]["name"], key = name, r"joints\[0\]\.name"
        else:
            data["parameters"][name] = "1"
            key = r"parameters\."
        f = write_model(tmp_path / "m.toml", data)
    with pytest.raises(ModelError, match=key + r".* is not a valid name; allowed: a letter, then up to 39 letters, "
                                             r"digits or _ \(no '__'\)") as info:
        load(f)
    assert len(str(info.value)) < 400


# --- the filters on their own ----------------------------------------------------------------------

def test_python_filters_read_back_exactly():
    env = codegen.environment()
    for s in HOSTILE + [LONG_TEXT]:
        src = env.from_string('"""{{ s | pydoc }}"""\nX = {{ s | pyrepr }}\n# {{ s | oneline }}\nY = 1\n').render(s=s)
        tree = ast.parse(src)
        assert ast.get_docstring(tree, clean=False) == printable(s)
        assert ast.literal_eval(tree.body[1].value) == s
        assert [type(n).__name__ for n in tree.body] == ["Expr", "Assign", "Assign"]  # the comment stayed one


def test_c_filters_compile_and_print_the_text(tmp_path):
    env = codegen.environment()
    cases = HOSTILE + [LONG_TEXT]
    body = "".join(env.from_string("/* {{ s | ccomment }} */\nstatic const char s{{ i }}[] = {{ s | cstr }};\n")
                   .render(s=s, i=i) for i, s in enumerate(cases))
    prints = "".join(f"    fwrite(s{i}, 1, sizeof s{i} - 1, stdout); putchar(0); putchar(1);\n" for i in range(len(cases)))
    (tmp_path / "t.c").write_text(f"#include <stdio.h>\n{body}int main(void)\n{{\n{prints}    return 0;\n}}\n")
    r = subprocess.run([os.environ.get("CC", "cc"), "-std=c99", "-Wall", "-Wextra", "-Werror", "-Wtrigraphs",
                        "-o", str(tmp_path / "t"), str(tmp_path / "t.c")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = subprocess.run([str(tmp_path / "t")], capture_output=True).stdout
    assert out.split(b"\x00\x01")[:-1] == [s.encode() for s in cases]
    assert directives(tmp_path) == {"#include <stdio.h>"}


@pytest.mark.parametrize("value", ['a"b', "a b", "a\nb", "a__b", "", "1a", None, 3])
def test_identifier_filter_refuses_what_is_not_a_name(value):
    with pytest.raises(ValueError, match="is not an identifier"):
        codegen.ident(value)


def test_float_filter_refuses_non_finite_numbers():
    for v in (float("nan"), float("inf"), -float("inf")):
        with pytest.raises(ValueError, match="not a finite number"):
            codegen.cfloat(v)


# --- every template site that can carry model data is filtered -------------------------------------

#: Context names that carry text from a model file, a URDF, parameters.toml or a command line:
#: read off the render() calls of the generators (fopid.derive.generators: chain, export_plant,
#: manipulator, servo, package) and codegen.module_sources.
MODEL_DATA = {"module", "description", "source", "joints", "parameters", "header_doc", "model", "names", "P", "PU",
              "params", "modules", "depends", "units", "defaults"}
SAFE = {"ident", "cprefix", "pyrepr", "pydoc", "oneline", "ccomment", "cstr", "cfloat", "cint"}


def _names(node) -> set[str]:
    return {n.name for n in node.find_all(nodes.Name)} | ({node.name} if isinstance(node, nodes.Name) else set())


def _tainted_outputs(tree) -> list:
    """Output expressions of a template that use model data (loop variables over it included)."""
    tainted = set(MODEL_DATA)
    for loop in tree.find_all(nodes.For):  # in source order: outer loops first
        if _names(loop.iter) & tainted:
            tainted |= _names(loop.target)
    out = []
    for o in tree.find_all(nodes.Output):
        for expr in o.nodes:
            if not isinstance(expr, nodes.TemplateData) and _names(expr) & tainted:
                out.append(expr)
    return out


def test_every_template_output_of_model_data_passes_an_escaping_filter():
    env = codegen.environment()
    unfiltered = []
    templates = sorted(codegen.TEMPLATES.rglob("*.j2"))
    assert len(templates) > 20
    for path in templates:
        tree = env.parse(path.read_text())
        for expr in _tainted_outputs(tree):
            if not (isinstance(expr, nodes.Filter) and expr.name in SAFE):
                unfiltered.append(f"{path.relative_to(codegen.TEMPLATES)}:{expr.lineno}: {type(expr).__name__} "
                                  f"{getattr(expr, 'name', '')}")
    assert not unfiltered, "\n".join(unfiltered)


def test_the_site_check_finds_an_unfiltered_site():
    """The check above is not vacuous: it flags a bare, a joined and a looped model string."""
    env = codegen.environment()
    tree = env.parse('X = "{{ description }}"\n{{ joints | join(", ") }}\n{% for p in parameters %}{{ p.unit }}'
                     '{{ p.unit | pyrepr }}{% endfor %}\n{{ casadi_version }}')
    flagged = [e for e in _tainted_outputs(tree) if not (isinstance(e, nodes.Filter) and e.name in SAFE)]
    assert len(flagged) == 3


def test_templates_render_no_model_string_from_a_template_string():
    """Jinja only ever renders fopid's own template files: no model text is compiled as a template."""
    src = "\n".join(p.read_text() for p in sorted(Path(codegen.__file__).parents[1].rglob("*.py")))
    assert not re.search(r"from_string|jinja2\.Template\(", src)
    with pytest.raises(jinja2.TemplateNotFound):
        codegen.environment().get_template("../sources/model_file.py")
