"""Codes, keys and limits have one home: a derive table rendered into the generated C and Python.

Each test reads the C as text (the defines, the messages, the CSV writer) and compares it with
the generated Python tables and with what the runtime builds, so a code retyped on either side,
or a table edited on one side only, fails here. A scan of the runtime's sources fails when one of
these tables is written there again as a literal.
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

import numpy as np
import pytest

from fopid.generated import _clib, loop
from fopid.generated import controller as gc
from fopid.runtime import load_model
from fopid.runtime.sim import config, controllers, kernel
from fopid.runtime.sim import loop as py_loop
from fopid.runtime.sim import trajectory
from fopid.runtime.sim.controllers import JointController, OperatorSpec, config_vector

ROOT = Path(__file__).resolve().parents[2]
GEN = ROOT / "generated"


def defines(header: str, prefix: str) -> dict[str, int]:
    text = (GEN / header).read_text()
    return {m.group(1): int(m.group(2)) for m in re.finditer(rf"^#define {prefix}(\w+) (\d+)\b", text, re.M)}


def c_name(s: str) -> str:
    return s.upper().replace("-", "_")


def test_operator_kinds_modes_and_families_are_the_tables_of_the_c_step():
    kinds = defines("controller_api.h", "FOPID_CTRL_OP_")
    assert kinds == {c_name(k): i for i, k in enumerate(gc.OPERATOR_KINDS)}
    assert defines("controller_api.h", "FOPID_CTRL_MODE_") == {c_name(m): i for i, m in enumerate(gc.MODES)}
    fams = {k: v for k, v in defines("controller_api.h", "FOPID_CTRL_").items()
            if k.upper() in {c_name(f) for f in gc.FAMILIES}}
    assert fams == {c_name(f): i for i, f in enumerate(gc.FAMILIES)}
    h = (GEN / "controller_api.h").read_text()
    for table, name in ((gc.HAS_I, "HAS_I"), (gc.HAS_D, "HAS_D"), (gc.FRACTIONAL, "FRACTIONAL")):
        line = re.search(rf"^#define FOPID_CTRL_{name}\(f\) (.*)$", h, re.M).group(1)
        assert set(re.findall(r"FOPID_CTRL_(\w+)", line)) == {c_name(f) for f in table}
    # the step compares with the names, never with a literal code
    c = (GEN / "controller_api.c").read_text()
    assert not re.search(r"\b(kind|family)\s*[=!]=\s*\d", c)
    assert not re.search(r"\bfamily\s*[<>]=?\s*FOPID_CTRL_(?!N_FAMILIES)", c)  # no order of the families assumed
    assert not re.search(r"CFG_MODE\]\s*==\s*\d", c)
    for k in ("GL_SHORT", "GL_FULL", "SOS"):
        assert f"kind == FOPID_CTRL_OP_{k})" in c


@pytest.mark.parametrize("method, kind", [("gl", "GL_FULL"), ("gl-short", "GL_SHORT"), ("maione", "SOS"),
                                          ("oustaloup", "SOS")])
def test_the_runtime_writes_the_kind_codes_the_c_step_reads(method, kind):
    """The config vector the runtime builds holds the code of the C header (parsed), for both terms."""
    codes = defines("controller_api.h", "FOPID_CTRL_OP_")
    modes = defines("controller_api.h", "FOPID_CTRL_MODE_")
    fams = defines("controller_api.h", "FOPID_CTRL_")
    j = JointController(family="PIlDa", mode="feedback", ti=1.0, td=0.01, operator=OperatorSpec(method=method))
    cfg = config_vector(j, 1e-3)
    o = gc.CONFIG
    assert cfg[o["d_kind"]] == cfg[o["i_kind"]] == codes[kind]
    assert cfg[o["mode"]] == modes["FEEDBACK"] and cfg[o["family"]] == fams["PILDA"]
    assert config_vector(JointController(family="PD", td=0.01), 1e-3)[o["d_kind"]] == codes["NONE"]


def test_stop_codes_and_messages_are_one_table_in_every_rendering():
    assert defines("fopid_status.h", "FOPID_STOP_") == {c_name(s): i for i, s in enumerate(loop.STOP_CODES)}
    for name in ("rojas3dof", "planar2", "arm6", "lino_servo"):
        assert load_model(name).STOP_CODES == loop.STOP_CODES
    # the standalone program prints exactly the generated formats, one case per early stop
    prog = (GEN / "sim" / "sim_main.c").read_text()
    cases = dict(re.findall(r"case FOPID_STOP_(\w+):\s*fprintf\(stderr, \"(.*?)\\n\"", prog))
    assert cases == {c_name(k): v for k, v in loop.STOP_MESSAGES.items()}
    assert set(loop.STOP_MESSAGES) == set(loop.STOP_CODES) - {"complete"} == set(loop.STOP_VALUES)
    # the runtime reads them, it does not hold its own
    assert py_loop.STOP_MESSAGES is loop.STOP_MESSAGES
    assert loop.stop_message("joint_limit", joint=2, lo=-1.0, hi=1.0, t=0.5, q=1.25, unit="rad") == (
        "joint 2 beyond its limit [-1, 1] rad at t = 0.5000 s (q = 1.25 rad)")
    assert loop.stop_message("joint_limit", joint=1, lo=0.0, hi=0.3, t=2.0, q=0.31, unit="m") == (
        "joint 1 beyond its limit [0, 0.3] m at t = 2.0000 s (q = 0.31 m)")


def test_csv_columns_and_the_kernel_row_are_one_table_for_any_number_of_joints():
    prog = (GEN / "sim" / "sim_main.c").read_text()
    header = re.findall(r'fprintf\(out, ",(\w+)%d", j\)', prog)
    assert ["t"] + header == ["t"] + [g for g, _, _ in loop.CSV_GROUPS]
    # the row writer: each group (the reference r(t) too) at its offset in the kernel's row
    writer = prog[prog.index("static void sim_write_rows"):prog.index("static void sim_report_stop")]
    groups = re.findall(r"row\[(\d) \* SIM_NJ \+ j\]", writer)
    got = [loop.ROW_GROUPS[int(i)] for i in groups]
    assert got == [g for g, _, _ in loop.CSV_GROUPS]
    assert trajectory.csv_columns is loop.csv_columns
    for n in (1, 2, 6):
        cols = loop.csv_columns(n)
        assert len(cols) == 1 + n * len(loop.CSV_GROUPS) and cols[1:n + 1] == [f"r{j}" for j in range(1, n + 1)]
    api = (GEN / "planar2_api.c").read_text()
    assert f"traj + (k - k_first) * {len(loop.ROW_GROUPS) * 2};" in api


def test_the_sample_limit_is_one_number():
    assert defines("fopid_status.h", "FOPID_")["MAX_SAMPLES"] == _clib.MAX_SAMPLES == loop.MAX_SAMPLES
    assert config.MAX_SAMPLES == _clib.MAX_SAMPLES
    # the binding enforces the same limit before any buffer is read
    ext = load_model("planar2")._ext()
    z = np.zeros(1)
    with pytest.raises((ValueError, OverflowError), match="n_samples"):
        ext.closed_loop(z, z, z, z, z, z, z, 1, 1, 1e-3, 1, _clib.MAX_SAMPLES + 1, z, z, z, z)


#: Tables that live in fopid.generated: a runtime module must import them, never spell them out.
GENERATED_TABLES = {"STOP_MESSAGES", "STOP_CODES", "STOP_VALUES", "MAX_SAMPLES", "OPERATOR_KINDS", "MODES",
                    "CSV_GROUPS", "CSV_COLUMNS", "GROUPS", "ROW_GROUPS", "HAS_I", "HAS_D", "FRACTIONAL",
                    "PRECISIONS", "EXPORT_SWITCHES"}


def _literal(node: ast.AST) -> bool:
    if isinstance(node, ast.Constant):
        return True
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return all(_literal(e) for e in node.elts)
    if isinstance(node, ast.Dict):
        return all(_literal(e) for e in [*node.keys, *node.values] if e is not None)
    return False


@pytest.mark.slow
def test_no_runtime_module_retypes_a_generated_table():
    bad = []
    for path in sorted((ROOT / "runtime").rglob("*.py")):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, (ast.Assign, ast.AnnAssign)) and node.value is not None:
                targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                names = {t.id for t in targets if isinstance(t, ast.Name)}
                if names & GENERATED_TABLES and _literal(node.value):
                    bad.append(f"{path.relative_to(ROOT)}:{node.lineno} {sorted(names)}")
            if isinstance(node, ast.Compare) and "sample" in ast.unparse(node) and any(
                    isinstance(x, ast.Constant) and x.value == _clib.MAX_SAMPLES for x in [node.left, *node.comparators]):
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno} the sample limit as a literal")
    assert bad == []
    # in the derive stage the limit is written once, in LIMITS
    hits = [p.relative_to(ROOT).as_posix() for p in (ROOT / "derive").rglob("*.py")
            if re.search(r"\b1_?000_?000\b.*sample|sample.*\b1_?000_?000\b", p.read_text(), re.I)]
    assert hits == ["derive/codegen/limits.py"]
    assert kernel.ROW_GROUPS is loop.ROW_GROUPS and controllers.HAS_I is gc.HAS_I
