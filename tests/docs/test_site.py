"""The documentation site's structure, checked without building it (issue 32, item 4; docs/site.md):
the navigation of mkdocs.yml lists every docs/*.md page and only pages that exist or that the build
generates, and every relative link of README.md and docs/*.md points to an existing file and, with a
``#fragment``, to an existing heading of that file (anchors made as GitHub and the site make them:
lower case, punctuation dropped, unicode letters kept, spaces to hyphens)."""
from __future__ import annotations

import re
import unicodedata
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
PAGES = sorted(DOCS.glob("*.md"))
GENERATOR = ROOT / "scripts" / "docs_pages.py"  # writes the generated pages the nav names


class _Loader(yaml.SafeLoader):
    """mkdocs.yml with its ``!!python/...`` tags read as None (the test needs only the nav)."""


_Loader.add_multi_constructor("tag:yaml.org,2002:python/", lambda loader, suffix, node: None)


def nav_entries() -> list[str]:
    config = yaml.load((ROOT / "mkdocs.yml").read_text(), Loader=_Loader)
    out: list[str] = []

    def walk(item):
        if isinstance(item, str):
            out.append(item)
        elif isinstance(item, list):
            for x in item:
                walk(x)
        elif isinstance(item, dict):
            for x in item.values():
                walk(x)

    walk(config["nav"])
    return out


def generated_pages() -> set[str]:
    """The pages scripts/docs_pages.py writes (the nav may name them; they are not under docs/)."""
    text = GENERATOR.read_text()
    pages = {p for p in ("main-job.md", "reference/") if f'"{p.rstrip("/")}' in text}
    pages |= {f"examples/{p.name}" for p in (ROOT / "examples").glob("*.ipynb")}
    return pages


def test_the_nav_lists_every_page_and_only_pages_that_exist():
    entries = nav_entries()
    listed = set(entries)
    missing = sorted(p.name for p in PAGES if p.name not in listed)
    assert not missing, f"mkdocs.yml's nav leaves out {missing}"
    generated = generated_pages()
    unknown = sorted(e for e in listed if not (DOCS / e).is_file() and e not in generated)
    assert not unknown, f"mkdocs.yml's nav names pages that neither exist nor are generated: {unknown}"
    assert len(entries) == len(listed), "a page is listed twice"
    assert {"main-job.md", "reference/"} <= listed and any(e.endswith(".ipynb") for e in entries)


FENCE = re.compile(r"^(```|~~~).*?^\1", re.M | re.S)
CODE = re.compile(r"`[^`\n]*`")
LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(([^()\s]+)(?:\s+\"[^\"]*\")?\)")
HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$", re.M)


def prose(text: str) -> str:
    """The text outside fenced blocks and code spans (a link-like string in code is not a link)."""
    return CODE.sub("", FENCE.sub("", text))


def slug(heading: str) -> str:
    """The anchor of a heading as GitHub and the site (pymdownx.slugs, case 'lower') make it."""
    text = re.sub(r"<[^>]+>", "", heading)
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)  # a link's text only
    text = unicodedata.normalize("NFC", text).replace("`", "").lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for _, title in HEADING.findall(FENCE.sub("", path.read_text())):
        s = slug(title)
        n = seen.get(s, 0)
        seen[s] = n + 1
        out.add(s if n == 0 else f"{s}_{n}")
    return out


def resolve(source: Path, target: str) -> Path | None:
    """The file a relative link of ``source`` names: on disk, or a page the site build generates."""
    path = (source.parent / target).resolve()
    if path.exists():
        return path
    rel = path.relative_to(DOCS) if path.is_relative_to(DOCS) else None
    if rel is not None:
        if rel.parts[0] == "examples" and (ROOT / rel).exists():
            return ROOT / rel  # the executed copy of examples/NAME.ipynb
        if rel.as_posix() in generated_pages():
            return path
    return None


def broken_links(source: Path) -> list[str]:
    out = []
    for target in LINK.findall(prose(source.read_text())):
        if re.match(r"[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
            continue
        file_part, _, fragment = target.partition("#")
        path = source if not file_part else resolve(source, file_part)
        if path is None:
            out.append(f"{target}: no such file")
        elif fragment and path.suffix == ".md" and path.exists() and fragment not in anchors(path):
            out.append(f"{target}: no heading #{fragment} in {path.relative_to(ROOT)}")
    return out


@pytest.mark.parametrize("source", [ROOT / "README.md", *PAGES], ids=lambda p: p.name)
def test_every_relative_link_points_to_an_existing_file_and_heading(source):
    bad = broken_links(source)
    assert not bad, f"{source.relative_to(ROOT)}: {bad}"


def test_the_link_checker_tells_a_broken_link_from_a_good_one(tmp_path, monkeypatch):
    # a page with a good link, a link to a missing file and a link to a missing heading
    page = DOCS / "lti.md"
    good = f"[ok](lti.md#{slug('A worked example: paper 002’s DC servo under a PI^λD^α')})"
    assert "#a-worked-example-paper-002s-dc-servo-under-a-piλdα" in good
    probe = tmp_path / "probe.md"
    probe.write_text(f"# T\n\n{good.replace('lti.md', str(page))}\n[a](nowhere.md) [b]({page}#no-such-heading)"
                     "\n`[c](in-code.md)`\n")
    assert broken_links(probe) == ["nowhere.md: no such file",
                                   f"{page}#no-such-heading: no heading #no-such-heading in docs/lti.md"]


def test_slugs_are_githubs():
    assert slug("Files fopid reads: limits") == "files-fopid-reads-limits"
    assert slug("What (u/T_E) means in eqs. 14–22") == "what-ut_e-means-in-eqs-1422"
    assert slug("Fractional-order LTI analysis (`fopid.runtime.lti`)") == "fractional-order-lti-analysis-fopidruntimelti"


def test_the_readme_stays_short_and_says_how_to_build_the_docs():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 250
    assert "make docs" in text and "make run" in text and "make test" in text


def test_api_pages_show_numpydoc_roles_as_code_not_as_raw_rest():
    import importlib.util

    pytest.importorskip("griffe", reason="griffe comes with the docs extra (make docs installs it)")

    spec = importlib.util.spec_from_file_location("griffe_roles", ROOT / "scripts" / "griffe_roles.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    text = ("Calls :func:`~fopid.runtime.sim.loop.run_python` on :class:`fopid.runtime.sim.config.Experiment`, "
            "see :mod:`the loop <fopid.runtime.sim.loop>` and :py:data:`~x.METRICS`; ``:func:`` stays.")
    assert mod.markdown_roles(text) == ("Calls `run_python` on `fopid.runtime.sim.config.Experiment`, "
                                        "see `the loop` and `METRICS`; ``:func:`` stays.")
    cfg = (ROOT / "mkdocs.yml").read_text()
    assert "scripts/griffe_roles.py:RolesToMarkdown" in cfg  # the handler loads it
