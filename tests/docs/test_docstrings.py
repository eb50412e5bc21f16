"""The public API's docstrings (issue 32 item 3), in the manner of python-control's docstring test:
every name a runtime subpackage or a derive layer (:data:`DERIVE_PACKAGES`) exports (its ``__all__``)
that is a function or a class has a numpydoc docstring whose Parameters section lists exactly the
parameters of its signature, in order, each with a description, a unit in brackets where the quantity
has one, and a Returns (or Yields) section for a function; its Examples run; every runtime module
with public names declares ``__all__``, naming only what it defines.

numpydoc is not a dependency: the sections are read by the small parser below (numpydoc's rules for
"Name\\n----" headings and "name : type" entries).
"""
from __future__ import annotations

import ast
import importlib
import inspect
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ["fopid.runtime"] + [f"fopid.runtime.{p.name}" for p in sorted((ROOT / "runtime").iterdir())
                                if (p / "__init__.py").exists() and not p.name.startswith("_")]
#: derive's exported surface (issue 32 item 3): its code generation and generators as packages, its
#: symbolic and source layers module by module (their packages export nothing of their own).
DERIVE_PACKAGES = ["fopid.derive.codegen", "fopid.derive.generators"] + [
    f"fopid.derive.symbolic.{m}" for m in ("fractional", "approximations", "tuning", "manipulator", "chain",
                                           "regressor", "newton_euler", "printed")] + [
    f"fopid.derive.sources.{m}" for m in ("model_file", "urdf", "expressions", "parameters", "physical")]
#: Parameter names of physical quantities: their description states a unit in brackets ([s], [rad/s]).
UNIT_NAME = re.compile(r"(^|_)(period|duration|wc|wt|ws|w|t|tau|h|hz|s|rad|deg|db|v|cutoff|f0|band|center|noise)"
                       r"(_|$)|_std$")
_HEADING = re.compile(r"^(\w[\w ]*)\n-{3,}\s*$", re.M)


def sections(doc: str) -> dict[str, str]:
    """numpydoc sections of a docstring: {heading: body}."""
    doc = inspect.cleandoc(doc or "")
    marks = list(_HEADING.finditer(doc))
    return {m.group(1).strip(): doc[m.end():marks[i + 1].start() if i + 1 < len(marks) else len(doc)]
            for i, m in enumerate(marks)}


def documented_parameters(body: str) -> list[tuple[str, str]]:
    """(name, description) of each entry of a Parameters section; ``a, b : float`` documents both."""
    out = []
    lines = body.splitlines()
    for i, line in enumerate(lines):
        if line and not line[0].isspace():
            desc = []
            for nxt in lines[i + 1:]:
                if nxt and not nxt[0].isspace():
                    break
                desc.append(nxt.strip())
            names = line.split(" : ")[0] if " : " in line else line.rstrip(":")
            for n in names.split(","):
                out.append((n.strip(), " ".join(desc)))
    return out


def signature_parameters(obj) -> list[str]:
    if inspect.isclass(obj) and not any(("__init__" in c.__dict__ or "__new__" in c.__dict__)
                                        and c.__module__.startswith("fopid") for c in obj.__mro__):
        return []  # an exception class of fopid's with the constructor of ValueError
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return []
    out = []
    for p in sig.parameters.values():
        if p.name in ("self", "cls"):
            continue
        out.append({p.VAR_POSITIONAL: "*" + p.name, p.VAR_KEYWORD: "**" + p.name}.get(p.kind, p.name))
    return out


def problems(obj, name: str) -> list[str]:
    """What the docstring of ``obj`` lacks (an empty list: it is complete)."""
    doc = inspect.getdoc(obj)
    if not doc:
        return [f"{name}: no docstring"]
    sec = sections(doc)
    params = signature_parameters(obj)
    out = []
    if params:
        # a class of results (a NamedTuple, a dataclass) may document its fields as Attributes
        key = "Parameters" if "Parameters" in sec or not inspect.isclass(obj) else "Attributes"
        if key not in sec:
            return [f"{name}: no Parameters section (parameters: {', '.join(params)})"]
        documented = documented_parameters(sec[key])
        names = [n for n, _ in documented]
        if names != params:
            out.append(f"{name}: Parameters lists {names}, the signature has {params}")
        for n, desc in documented:
            if not desc:
                out.append(f"{name}: parameter {n} has no description")
            elif UNIT_NAME.search(n.lstrip("*")) and "[" not in desc:
                out.append(f"{name}: parameter {n} states no unit in brackets")
    if inspect.isfunction(obj) and not ({"Returns", "Yields"} & set(sec)):
        out.append(f"{name}: no Returns section")
    return out


def exported():
    for pkg in PACKAGES + DERIVE_PACKAGES:
        mod = importlib.import_module(pkg)
        for n in getattr(mod, "__all__", ()):
            obj = getattr(mod, n)
            if inspect.isfunction(obj) or inspect.isclass(obj):
                yield f"{pkg}.{n}", obj


def test_the_parser_reads_numpydoc_sections():
    def f(a, b, *rest, c=1.0, **kw):
        """Summary.

        Parameters
        ----------
        a, b : float
            Two numbers [s].
        *rest
            More.
        c : float
        **kw
            Options.

        Returns
        -------
        float
        """
    assert problems(f, "f") == ["f: parameter c has no description"]
    f.__doc__ = f.__doc__.replace("a, b : float", "a : float")
    assert problems(f, "f")[0] == "f: Parameters lists ['a', '*rest', 'c', '**kw'], the signature has " \
                                  "['a', 'b', '*rest', 'c', '**kw']"

    def g(period):
        """Summary.

        Parameters
        ----------
        period : float
            The sampling period.
        """
    assert problems(g, "g") == ["g: parameter period states no unit in brackets", "g: no Returns section"]


def test_every_subpackage_declares_what_it_exports():
    for pkg in PACKAGES + DERIVE_PACKAGES:
        mod = importlib.import_module(pkg)
        assert isinstance(getattr(mod, "__all__", None), (list, tuple)), f"{pkg}: no __all__"
        for n in mod.__all__:
            assert hasattr(mod, n), f"{pkg}.__all__ names {n}, which it does not have"


@pytest.mark.parametrize("name, obj", list(exported()), ids=lambda x: x if isinstance(x, str) else "")
def test_every_exported_callable_has_a_numpydoc_docstring(name, obj):
    assert problems(obj, name) == []


def _defined_public_names(tree: ast.Module) -> set[str]:
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            for t in (node.targets if isinstance(node, ast.Assign) else [node.target]):
                names.update(e.id for e in ([t] if isinstance(t, ast.Name) else getattr(t, "elts", []))
                             if isinstance(e, ast.Name))
    return {n for n in names if not n.startswith("_")}


def _declared_all(tree: ast.Module):
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets):
            return ast.literal_eval(node.value)
    return None


def test_every_module_with_public_names_declares_all():
    missing, unknown = [], []
    for f in sorted((ROOT / "runtime").rglob("*.py")):
        if f.name == "__init__.py" or f.name.startswith("_"):
            continue
        tree = ast.parse(f.read_text())
        public = _defined_public_names(tree)
        declared = _declared_all(tree)
        if public and declared is None:
            missing.append(str(f.relative_to(ROOT)))
        elif declared is not None:
            unknown += [f"{f.relative_to(ROOT)}: {n}" for n in declared if n not in public and not _imported(tree, n)]
    assert missing == [], "modules without __all__"
    assert unknown == [], "__all__ names what the module does not define"


def _imported(tree: ast.Module, name: str) -> bool:
    return any(isinstance(node, (ast.Import, ast.ImportFrom)) and any((a.asname or a.name) == name for a in node.names)
               for node in tree.body)


def _examples():
    import doctest

    finder = doctest.DocTestFinder(recurse=False)
    for name, obj in exported():
        for t in finder.find(obj, name, globs={}):
            if t.examples:
                yield name, t


@pytest.mark.parametrize("name, test", list(_examples()), ids=lambda x: x if isinstance(x, str) else "")
def test_the_examples_of_the_exported_api_run(name, test):
    import doctest

    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    runner.run(test)
    assert runner.summarize(verbose=False).failed == 0, name


def test_docs_api_lists_every_exported_name():
    # docs/api.md is where users read the exported surface: it names every entry of every __all__
    text = (ROOT / "docs" / "api.md").read_text()
    missing = [f"{pkg}.{n}" for pkg in PACKAGES + DERIVE_PACKAGES for n in importlib.import_module(pkg).__all__ if f"`{n}`" not in text]
    assert missing == []
