"""The control law, the SOS step, the GL ring and the bad-sample rule have one home (derive/templates/control_law.j2).

fopid's controller and the export's law kernels (generated/export/controller_<precision>.c) are
both rendered from it by the derive stage; `fopid export controller` copies the kernel and writes
only configuration data, so runtime/export/templates/ holds no law. These tests fail when the law
is written a second time anywhere, or when the export stops copying the generated kernel.
"""
from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest
import tomli_w

from fopid.generated import controller as gc
from fopid.runtime.export.controller import describe, render_sources, switches
from fopid.runtime.sim.config import load_experiment

ROOT = Path(__file__).resolve().parents[2]
RUNTIME_TEMPLATES = ROOT / "runtime" / "export" / "templates"
#: Each statement of the law: (as control_law.j2 writes it, as it reads once rendered with any names).
LAW = {
    "anti-windup": (r"> \{\{ sat_zero \}\} && \{\{ e \}\} > \{\{ zero \}\}", r"&& \S+ > 0\.0f?\) \|\|"),
    "difference": (r"\(\{\{ e \}\} - \{\{ e_prev \}\}\) / \{\{ h \}\}", r"\(\S+ - \S+\) / \S+ :"),
    "backward Euler": (r"\{\{ integ \}\} \+= \{\{ h \}\} \* \{\{ e_int \}\}", r"\+= \S+ \* e_int;"),
    "sum": (r"\{\{ v \}\} = \{\{ kp \}\} \* \{\{ e \}\};", r"\+= \S+ \* [ID];"),
    "saturation": (r"\{\{ v \}\} = \{\{ u_max \}\};", r"= \S*(u_max|U_MAX)\S*;"),
    "TDF-II": (r"zi\[0\] = c\[1\] \* \{\{ x \}\} - c\[4\] \* out \+ zi\[1\];", r"c\[4\] \* out"),
    "state space": (r"zi\[1\] = c\[2\] \* \{\{ x \}\} - c\[5\] \* zi\[0\];", r"c\[5\] \* zi\[0\]"),
    "GL ring": (r"\{\{ acc \}\} \+= \{\{ w \}\}\[j\] \* \{\{ hist \}\}\[\{\{ idx \}\}\];",
                r"\+= w\[j\] \* hist\[idx\];"),
    "bad-sample check": (r"\{\{ y_j \}\} >= -\{\{ limit \}\}", r"y\[j\] >= -\S*INPUT_LIMIT\S* &&"),
    "safe output": (r"\? \{\{ u_prev_j \}\} : \{\{ zero \}\};", r"\? [^;?]*(u_prev|U_PREV)[^;?]* : 0\.0f?;"),
}
#: The same statements in any C or template: arithmetic on the law's quantities.
LAW_IN_C = [r"\be_int\b", r"\bsat_prev\b[^;\n]*(?<![=!<>])=(?!=)", r"\+=", r"\bisfinite\b", r"\bzi\b", r"\bacc\b",
            r"c\[[0-5]\] \*", r"\be_prev\b[^;\n]*(?<![=!<>])=(?!=)"]


def test_the_law_is_written_once_in_control_law_j2():
    """Each statement: once in control_law.j2; in fopid's generated C and the export's kernel (so the
    pattern does find it once rendered); in no other template of the derive stage or the runtime."""
    home = (ROOT / "derive" / "templates" / "control_law.j2").read_text()
    gen = ROOT / "generated"
    fopid_c = (gen / "controller_api.c").read_text() + (gen / "fo_api.c").read_text()
    export_c = (gen / "export" / "controller_double.c").read_text()
    others = [p for p in (ROOT / "derive" / "templates").rglob("*.j2") if p.name != "control_law.j2"]
    others += list((ROOT / "runtime").rglob("*.j2"))
    for what, (written, rendered) in LAW.items():
        assert len(re.findall(written, home)) == 1, what
        assert re.search(rendered, export_c), what
        assert what == "state space" or re.search(rendered, fopid_c), what  # float's realization: export only
        for p in others:
            assert not re.search(rendered, p.read_text()), (what, p.name)
    for name in ("controller/controller.c.j2", "fo/fo_kernels.c.j2", "controller/export_controller.c.j2"):
        assert '{% import "control_law.j2" as law %}' in (ROOT / "derive" / "templates" / name).read_text()


def test_runtime_export_templates_hold_no_control_law():
    """Configuration data, the harness, Makefile and README only: no law, and no C function outside
    the harness (test_controller.c.j2 compares outputs; it computes errors, not commands)."""
    for p in sorted(RUNTIME_TEMPLATES.glob("*.j2")):
        if p.name == "test_controller.c.j2":
            continue
        text = p.read_text()
        for pattern in LAW_IN_C:
            assert not re.search(pattern, text), (p.name, pattern)
        if p.name.endswith((".c.j2", ".h.j2")):
            assert not re.search(r"\)\s*\n\{", text), f"{p.name} defines a C function"
    config = (RUNTIME_TEMPLATES / "controller_config.h.j2").read_text()
    code = [ln for ln in config.splitlines() if ln and not ln.startswith(("/*", " *", "#", "{%", "static const"))]
    assert all(re.match(r"^\s*(\{|\}|\{%)", ln) for ln in code), code  # initializer rows only


def _cfg(tmp: Path, family: str, method: str = "maione", **over) -> Path:
    data = tomllib.loads((ROOT / "configs" / "rojas_fopd_feedback.toml").read_text())
    data["experiment"]["duration"] = 1.0
    c = data["controller"]
    c.update(family=family, mode="feedback", Ti=0.8, lam=0.5, alpha=0.5, Td=0.001, **over)
    c["operator"] = {"method": method, "memory": 300} if method == "gl-short" else {"method": method, "order": 5}
    path = tmp / f"{family}_{method}.toml"
    path.write_text(tomli_w.dumps(data))
    return path


@pytest.mark.parametrize("precision", gc.EXPORT_PRECISIONS)
def test_the_exported_c_is_the_generated_kernel_verbatim(tmp_path, precision):
    cfg = _cfg(tmp_path, "PIlDa")
    d = describe(load_experiment(cfg), precision, "k_", False, cfg)
    files = render_sources(d)
    prologue, law = files["k_controller.c"].split('#include "k_controller_config.h"\n', 1)
    assert law == gc.export_law(precision) == (ROOT / "generated" / "export" / f"controller_{precision}.c").read_text()
    assert "\n{" not in prologue  # a comment and the include: nothing rendered around the law
    config = files["k_controller_config.h"]
    for name in gc.EXPORT_SWITCHES:  # every switch the kernel reads, defined once
        assert len(re.findall(rf"^#define FX_{name} [01]$", config, re.M)) == 1, name
    assert switches(d)["SOS_STATE_SPACE"] == (precision == "float")
