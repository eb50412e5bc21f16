"""The generated C: compiles warning-free (C99, C11, the Python bindings), allocates nothing and
keeps no mutable global state."""
from __future__ import annotations

import os
import re
import subprocess

import pytest

from fopid.derive.pipeline import GENERATED_DIR


@pytest.mark.slow
@pytest.mark.parametrize("std", ["c99", "c11"])
def test_generated_c_compiles_with_all_warnings_as_errors(tmp_path, std):
    srcs = [p for p in GENERATED_DIR.glob("*.c") if not p.name.endswith("_pyext.c")]
    assert srcs
    for src in srcs:
        # C99 with the optimizer's analyses (maybe-uninitialized and the like need -O1 or more; -O1 takes half
        # the time of -O3 on the large CasADi files, and every module is also built at -O3 -Wall -Wextra -Werror
        # by _clib when the suite imports it); C11 for the language alone (-fsyntax-only)
        out = ["-O1", "-c", "-o", str(tmp_path / (src.stem + ".o"))] if std == "c99" else ["-fsyntax-only"]
        cmd = [os.environ.get("CC", "cc"), f"-std={std}", "-Wall", "-Wextra", "-Werror", "-pedantic",
               "-Wshadow", "-Wconversion", "-Wno-sign-conversion", *out, str(src)]
        r = subprocess.run(cmd, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr


@pytest.mark.slow
def test_python_binding_compiles_with_all_warnings_as_errors(tmp_path):
    import sysconfig

    for src in GENERATED_DIR.glob("*_pyext.c"):
        cmd = [os.environ.get("CC", "cc"), "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-fPIC",
               "-I", sysconfig.get_paths()["include"], "-I", str(GENERATED_DIR), "-c", str(src),
               "-o", str(tmp_path / "b.o")]
        r = subprocess.run(cmd, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr


@pytest.mark.slow
def test_generated_c_allocates_nothing_and_has_no_mutable_globals(tmp_path):
    # the export's law kernels and the standalone program compile with their configuration (tests/export,
    # tests/sim); they allocate nothing either (the program's buffers are static locals of its main)
    for src in [*GENERATED_DIR.glob("export/*.c"), *GENERATED_DIR.glob("sim/*.c")]:
        assert not re.search(r"\b(malloc|calloc|realloc|free)\s*\(", src.read_text()), src.name
    for src in GENERATED_DIR.glob("*.c"):
        if src.name.endswith("_pyext.c"):
            continue
        text = src.read_text()
        assert not re.search(r"\b(malloc|calloc|realloc|free)\s*\(", text), src.name
        obj = tmp_path / (src.stem + ".o")
        # -O0: every object the source defines is emitted (nothing optimized away), so none hides
        subprocess.run([os.environ.get("CC", "cc"), "-std=c99", "-O0", "-c", str(src), "-o", str(obj)], check=True)
        syms = subprocess.run(["nm", str(obj)], capture_output=True, text=True, check=True).stdout
        # writable data (.data 'D/d', .bss 'B/b', common 'C') would be mutable global state
        writable = [line for line in syms.splitlines() if re.match(r"^\S*\s+[DdBbC]\s", line)]
        assert writable == [], (src.name, writable)
        undefined = {line.split()[-1] for line in syms.splitlines() if re.match(r"^\s+U\s", line)}
        assert not undefined & {"malloc", "calloc", "realloc", "free"}, undefined
