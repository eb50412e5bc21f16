"""The wheel, installed as a user installs it (issue 16, item 14): built from the source tree,
installed with --no-deps into a fresh venv that reuses this environment's dependencies through a
.pth file (offline, fast), and run from a folder outside the repository: the shipped configs,
sweeps and models come from the wheel's data packages. Without the `urdf` extra (yourdfpy hidden
in that venv), `fopid derive --check` ends in one message, not a traceback."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def wheel_env(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wheel")
    # built from a copy: setuptools writes build/ beside the sources it builds, and the tree stays clean
    src = tmp / "src"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(".git", ".venv", "build", ".cache", "*.egg-info",
                                                             "__pycache__", ".pytest_cache", ".hypothesis"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", str(src), "-w", str(tmp / "dist")],
                   check=True, capture_output=True, text=True, timeout=600)
    (whl,) = (tmp / "dist").glob("fopid-*.whl")
    env_dir = tmp / "venv"
    venv.EnvBuilder(system_site_packages=False, with_pip=False).create(env_dir)
    site = Path(sysconfig.get_path("purelib", vars={"base": str(env_dir), "platbase": str(env_dir)}))
    # this environment's packages (not its editable fopid: a path entry's own .pth files are not run)
    (site / "deps.pth").write_text(sysconfig.get_path("purelib") + "\n")
    (site / "yourdfpy.py").write_text("raise ImportError('No module named yourdfpy (hidden by the test)')\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(env_dir / "bin" / "python"), "install", "-q",
                    "--no-deps", "--no-index", str(whl)], check=True, capture_output=True, text=True, timeout=600)
    work = tmp / "elsewhere"  # not the repository: no configs/ or sweeps/ to fall back on
    work.mkdir()
    return whl, env_dir, work


def run(env_dir: Path, work: Path, *args, timeout=600):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return subprocess.run([str(env_dir / "bin" / "fopid"), *args], cwd=work, capture_output=True, text=True,
                          timeout=timeout, env=env)


@pytest.mark.slow
def test_the_wheel_holds_the_data_files(wheel_env):
    whl, _, _ = wheel_env
    names = set(zipfile.ZipFile(whl).namelist())
    for f in ("fopid/configs/rojas_fopd.toml", "fopid/configs/rojas_fopd_tuned.toml", "fopid/sweeps/rojas_robustness.toml",
              "fopid/models/rojas3dof.toml", "fopid/models/arm6.toml", "fopid/models/arm6.urdf",
              "fopid/generated/rojas3dof_casadi.c", "fopid/generated/manifest.json", "fopid/derive/sources/parameters.toml",
              "fopid/derive/templates/control_law.j2", "fopid/derive/templates/module/api.c.j2",
              "fopid/runtime/sim/sim_config.h.j2", "fopid/generated/sim/sim_main.c", "fopid/runtime/export/templates/cm4/startup.c"):
        assert f in names, f
    # every package of the source tree (a capability left out of pyproject's list would be missing)
    for folder in ("derive", "generated", "runtime"):
        for init in sorted((ROOT / folder).rglob("__init__.py")):
            assert f"fopid/{init.relative_to(ROOT).as_posix()}" in names, init
    # every template of the derive stage, in whichever group folder (``fopid derive --model`` renders them)
    for template in sorted((ROOT / "derive" / "templates").rglob("*.j2")):
        assert f"fopid/{template.relative_to(ROOT).as_posix()}" in names, template
    shipped = {p.name for p in (ROOT / "configs").glob("*.toml")}
    assert shipped == {Path(n).name for n in names if n.startswith("fopid/configs/") and n.endswith(".toml")}


@pytest.mark.slow
def test_the_installed_wheel_runs_the_default_commands_from_elsewhere(wheel_env):
    _, env_dir, work = wheel_env
    probe = subprocess.run([str(env_dir / "bin" / "python"), "-c", "import fopid.runtime; print(fopid.runtime.__file__)"],
                           cwd=work, capture_output=True, text=True, timeout=120)
    assert str(env_dir) in probe.stdout, probe.stdout + probe.stderr  # the wheel's copy, not the source tree
    r = run(env_dir, work, "simulate", "--out", "out")
    assert r.returncode == 0, r.stderr
    assert (work / "out" / "metrics.json").is_file() and "rojas_fopd (python runtime, PDa paper law)" in r.stdout
    r = run(env_dir, work, "reproduce", "rojas", "--help")
    assert r.returncode == 0 and "--out" in r.stdout, r.stderr
    r = run(env_dir, work, "identify", "servo", "--help")  # a capability the wheel once left out
    assert r.returncode == 0 and "--fractional" in r.stdout, r.stderr
    r = run(env_dir, work, "derive", "--check", timeout=1200)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "pip install 'fopid[urdf]'" in r.stderr
