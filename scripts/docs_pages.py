"""The site's generated pages (run by mkdocs-gen-files at every build; docs/site.md):

- ``reference/``: one page per module of fopid.derive, fopid.runtime and fopid.generated, found by walking
  the folders that pyproject.toml maps to those packages, so that a module moved, added or removed is
  documented as it is on disk, with no list of module paths to keep up to date;
- ``main-job.md``: the figures and figures of merit of ``make run``'s experiment, from the folder that
  ``make docs`` simulated into (build/docs-artifacts/main);
- ``examples/*.ipynb``: the notebooks of examples/ as ``make docs`` executed them
  (build/docs-artifacts/notebooks, scripts/docs_artifacts.py), rendered by mkdocs-jupyter.

mkdocstrings reads the source statically (griffe): nothing is imported or compiled. Its search path is
build/docs-src, a folder of links fopid/derive -> derive/ and so on (scripts/docs_artifacts.py makes it
before the build, since mkdocstrings takes only a search path that exists when the build starts).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import mkdocs_gen_files

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
from docs_artifacts import SRC, package_dirs, recorded_hash, source_hash  # noqa: E402 - one rule each

ARTIFACTS = ROOT / "build" / "docs-artifacts"


class MissingArtifact(SystemExit):
    """An input that ``make docs`` makes is missing (the build stops with this line)."""


def modules(pkg: str, folder: Path):
    """(dotted name, is_package) of every public module under ``folder``, packages first, sorted.

    A folder is a package when it has ``__init__.py`` (templates/ and the like are not); private
    modules (``_clib``) and ``__main__`` are left out.
    """
    for init in sorted(folder.rglob("__init__.py")):
        rel = init.parent.relative_to(folder).parts
        if any(p.startswith("_") for p in rel) or not all(
                folder.joinpath(*rel[:i], "__init__.py").exists() for i in range(len(rel))):
            continue
        yield ".".join((pkg, *rel)), True
        for f in sorted(init.parent.glob("*.py")):
            if not f.stem.startswith("_"):
                yield ".".join((pkg, *rel, f.stem)), False


def write_reference(dirs: dict[str, Path]) -> None:
    summary = []
    for pkg, folder in dirs.items():
        for name, is_package in modules(pkg, folder):
            parts = name.split(".")
            page = Path("reference", *parts, "index.md") if is_package else Path("reference", *parts).with_suffix(".md")
            with mkdocs_gen_files.open(page, "w") as fd:
                fd.write(f"::: {name}\n")
            mkdocs_gen_files.set_edit_path(page, (folder.joinpath(*parts[2:], "__init__.py") if is_package
                                                  else folder.joinpath(*parts[2:]).with_suffix(".py")).relative_to(ROOT))
            depth = len(parts) - 2  # fopid.runtime at the top, its modules and subpackages under it
            summary.append("    " * depth + f"* [{name}]({page.relative_to('reference').as_posix()})")
    with mkdocs_gen_files.open("reference/SUMMARY.md", "w") as fd:
        fd.write("\n".join(summary) + "\n")


def need(path: Path) -> Path:
    if not path.exists():
        raise MissingArtifact(f"scripts/docs_pages.py: {path.relative_to(ROOT)} is missing; build the site with "
                              "`make docs`, which makes it first")
    return path


def fmt(value, unit: str = "", digits: int = 3) -> str:
    return "–" if value is None else f"{value:.{digits}g}{unit}"


def write_main_job() -> None:
    """main-job.md: ``make run``'s experiment, simulated by ``make docs`` into build/docs-artifacts/main."""
    folder = ARTIFACTS / "main"
    metrics = json.loads(need(folder / "metrics.json").read_text())
    pngs = sorted(p.name for p in folder.glob("*.png"))
    lines = ["# The main job", "",
             "What `make run` computes: `fopid simulate configs/rojas_fopd.toml` (paper 000's FOPD experiment, "
             "the Section VIII gains and the paper's law on the simulated rig). `make docs` runs it again for "
             "this page, so the figures below are those of the code the site was built from.", "",
             "| joint | overshoot | 10–90 % rise | 2 % settling | steady-state error | peak command | meets the spec |",
             "|---|---|---|---|---|---|---|"]
    for i, j in enumerate(metrics["joints"], 1):
        lines.append(f"| {i} | {fmt(j['overshoot_pct'], ' %')} | {fmt(j['rise_time_s'], ' s')} | "
                     f"{fmt(j['settling_time_s'], ' s')} | {fmt(j['steady_state_error_rad'], ' rad')} | "
                     f"{fmt(j['peak_command_v'], ' V')} | {'yes' if j['specification']['meets_specification'] else 'no'} |")
    failing = [i for i, j in enumerate(metrics["joints"], 1) if not j["specification"]["meets_specification"]]
    verdict = (f"do not meet the paper's specification on joint(s) {', '.join(map(str, failing))}" if failing
               else "meet the paper's specification on every joint")
    lines += ["", f"On this rig (16-bit DAC, ±10 V saturation, encoders) the paper's gains {verdict}; "
              "`configs/rojas_fopd_tuned.toml` has gains tuned for it "
              "([Design to a specification](tuning.md#design-to-a-specification-fopid-tune-spec)).", ""]
    for png in pngs:
        with mkdocs_gen_files.open(f"main-job/{png}", "wb") as fd:
            fd.write((folder / png).read_bytes())
        lines += [f"![{png}](main-job/{png})", ""]
    with mkdocs_gen_files.open("main-job.md", "w") as fd:
        fd.write("\n".join(lines))


def write_notebooks() -> None:
    for nb in sorted((ROOT / "examples").glob("*.ipynb")):
        executed = need(ARTIFACTS / "notebooks" / nb.name)
        if recorded_hash(executed) != source_hash(nb):
            raise MissingArtifact(f"scripts/docs_pages.py: {executed.relative_to(ROOT)} was not executed from "
                                  f"the current examples/{nb.name}; run `make docs`")
        with mkdocs_gen_files.open(f"examples/{nb.name}", "wb") as fd:
            fd.write(executed.read_bytes())


dirs = package_dirs()
for _pkg in dirs:  # mkdocstrings' search path, made before the build (see the docstring)
    need(SRC.joinpath(*_pkg.split(".")))
write_reference(dirs)
write_main_job()
write_notebooks()
