"""Prepare the documentation site's build (``make docs``; docs/site.md): link the source folders as the
packages they install as (build/docs-src, mkdocstrings' search path), and execute the notebooks.

Each notebook runs from top to bottom in a fresh kernel in a temporary folder (so nothing it writes
lands in the repository), and is written with its outputs to build/docs-artifacts/notebooks/, recording
the hash of the notebook it ran; a notebook whose executed copy records its current hash is not run
again. examples/ itself stays without outputs (tests/docs/test_notebooks.py).

Usage: ``python scripts/docs_artifacts.py [OUT]`` (default build/docs-artifacts/notebooks).
"""
from __future__ import annotations

import hashlib
import os
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "build" / "docs-src"
DOCUMENTED = ("fopid.runtime", "fopid.generated", "fopid.derive")  # the three stages, as a user meets them
TIMEOUT_S = 300  # per cell; each notebook runs in well under a minute


def package_dirs() -> dict[str, Path]:
    """The documented packages and their source folders, from pyproject.toml's package-dir table."""
    table = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-dir"]
    return {pkg: ROOT / table[pkg] for pkg in DOCUMENTED}


def link_sources(dirs: dict[str, Path]) -> None:
    """build/docs-src/fopid/<name> -> the package's folder (replaced when it points elsewhere)."""
    for pkg, folder in dirs.items():
        link = SRC.joinpath(*pkg.split("."))
        link.parent.mkdir(parents=True, exist_ok=True)
        if link.is_symlink() and Path(os.readlink(link)) == folder:
            continue
        if link.is_symlink() or link.exists():
            link.unlink()
        link.symlink_to(folder, target_is_directory=True)


def source_hash(path: Path) -> str:
    """The hash an executed copy records of the notebook it ran (sha256 of the file's bytes)."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def recorded_hash(executed: Path) -> str | None:
    import nbformat

    if not executed.exists():
        return None
    return nbformat.read(executed, as_version=4).metadata.get("fopid_docs", {}).get("source_sha256")


def execute(path: Path, out: Path) -> float:
    """Run ``path`` and write it with its outputs to ``out``; the seconds it took."""
    import nbclient
    import nbformat

    start = time.perf_counter()
    nb = nbformat.read(path, as_version=4)
    with tempfile.TemporaryDirectory(prefix="fopid-docs-") as work:
        nbclient.NotebookClient(nb, timeout=TIMEOUT_S, kernel_name="python3",
                                resources={"metadata": {"path": work}}).execute()
    nb.metadata["fopid_docs"] = {"source_sha256": source_hash(path)}
    tmp = out.with_suffix(".tmp")
    nbformat.write(nb, tmp)
    tmp.replace(out)
    return time.perf_counter() - start


def main(argv: list[str]) -> int:
    link_sources(package_dirs())
    out_dir = Path(argv[0]) if argv else ROOT / "build" / "docs-artifacts" / "notebooks"
    out_dir.mkdir(parents=True, exist_ok=True)
    for path in sorted((ROOT / "examples").glob("*.ipynb")):
        out = out_dir / path.name
        if recorded_hash(out) == source_hash(path):
            print(f"{path.name}: up to date")
            continue
        print(f"{path.name}: executed in {execute(path, out):.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
