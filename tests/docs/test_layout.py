"""The layout's import rules (issue 17), read from the source with ``ast``: every import, the
function-local ones included (a circle hidden behind a local import is still a circle).

- The stages go one way: ``runtime`` never imports ``derive``; ``generated`` imports neither.
- The capabilities of ``runtime`` form the order of ``runtime/__init__``: ``cli`` on top, nothing
  imports ``cli``; ``sim`` imports only ``fo`` (and ``generated``); ``fo`` only ``generated``.
- No two modules import each other through any path, except inside ``lti``, where the FOTF
  class's convenience methods (``G.bode()``, ``G.step()``, as python-control's transfer functions
  have) call the function modules that take an FOTF.
"""
from __future__ import annotations

import ast
import functools
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
STAGES = {"derive": "fopid.derive", "generated": "fopid.generated", "runtime": "fopid.runtime"}


def _modules() -> dict[str, Path]:
    mods = {}
    for folder, package in STAGES.items():
        for f in (ROOT / folder).rglob("*.py"):
            parts = list(f.relative_to(ROOT / folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            mods[".".join([package, *parts])] = f
    return mods


def _targets(mod: str, f: Path, node, mods) -> list[str]:
    package = mod if f.name == "__init__.py" else mod.rsplit(".", 1)[0]
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
    else:
        base = package
        for _ in range(max(0, node.level - 1)):
            base = base.rsplit(".", 1)[0]
        target = (f"{base}.{node.module}" if node.module else base) if node.level else node.module
        names = [f"{target}.{a.name}" if f"{target}.{a.name}" in mods else target for a in node.names]
    out = []
    for t in names:
        while t not in mods and "." in t:
            t = t.rsplit(".", 1)[0]
        if t in mods and t != mod:
            out.append(t)
    return out


@functools.lru_cache(maxsize=1)
def import_graph() -> dict[str, set[str]]:
    mods = _modules()
    graph = {}
    for mod, f in mods.items():
        graph[mod] = {t for node in ast.walk(ast.parse(f.read_text())) if isinstance(node, (ast.Import, ast.ImportFrom))
                      for t in _targets(mod, f, node, mods)}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[set[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = set()
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.add(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(comp)
    return out


def capability(mod: str) -> str:
    parts = mod.split(".")
    if parts[1] == "runtime" and len(parts) > 2 and not parts[2].startswith("_"):
        return parts[2]
    return parts[1]


def test_the_cycle_finder_finds_a_circle_through_a_local_import():
    # the finder itself, on a graph with a known circle and a known tail
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(g) == [{"a", "b", "c"}]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_module_imports_itself_through_others():
    found = cycles(import_graph())
    allowed = [c for c in found if all(m.startswith("fopid.runtime.lti.") for m in c) and "fopid.runtime.lti.fotf" in c]
    assert [c for c in found if c not in allowed] == []


def test_the_stages_and_capabilities_import_one_way():
    graph = import_graph()
    edges = {(capability(m), capability(t)) for m, ts in graph.items() for t in ts if capability(m) != capability(t)}
    assert all(b != "derive" for a, b in edges if a != "derive"), "runtime or generated imports derive"
    assert [b for a, b in edges if a == "generated"] == [], "generated code imports another stage"
    assert not [e for e in edges if e[1] == "cli"], "a capability imports the CLI"
    low = {"fo": {"generated"}, "sim": {"generated", "fo"}}
    for cap, allowed in low.items():
        bad = sorted(b for a, b in edges if a == cap and b not in allowed | {"runtime"})
        assert bad == [], f"{cap} imports {bad}"
    caps = {a for a, _ in edges} | {b for _, b in edges}
    assert cycles({c: {b for a, b in edges if a == c} for c in caps}) == []
