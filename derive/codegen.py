"""CasADi code generation and the template-rendered wrappers around it.

A *module* (one concept: the manipulator, the FO operators, ...) is a list of
:class:`Kernel` objects: CasADi functions of dense vector inputs and outputs.
For each module this writes into ``generated/``:

- ``<module>_casadi.c/.h``: CasADi's C, with ``(void)`` casts added to the
  parameters so that it compiles under ``-Wall -Wextra -Werror``;
- ``<module>_api.c/.h``: plain C entry points ``fopid_<module>_<kernel>(in..., out...)``
  whose work arrays live on the stack (no allocation, no global state), rendered
  from ``templates/`` together with any hand-derived C (e.g. the RK4 plant step);
- ``<module>.py``: the Python API, rendered from its template.

Everything is returned as a ``{relative path: bytes}`` map so that ``--check``
can compare a fresh derivation with the checked-in files without touching them.
"""
from __future__ import annotations

import math
import re
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path

import casadi as ca
import jinja2

TEMPLATES = Path(__file__).with_name("templates")
CFLAGS = ("-O3", "-std=c99", "-Wall", "-Wextra", "-Werror", "-fPIC")
#: Work limits of one generated call, rendered into fopid_status.h and _clib.py (one place).
LIMITS = {"max_substeps": 100_000,  # RK4 substeps per plant step: 4e5 dynamics calls, ~25 ms
          "max_joints": 12,         # joints of a model, controllers of one step_n call, I/O channels
          "max_samples": 1_000_000,  # samples of one run: the Python runtime's arrays stay ~120 MB
          "max_batch_runs": 10_000}  # runs of one batch-kernel call (a sweep's largest chunk)
#: Status codes of every generated C function (fopid_status.h, fopid.generated.controller.STATUS and the
#: exported controller's header): (name, meaning); the code is the index.
STATUS_CODES = (
    ("OK", "done"),
    ("EINVAL", "an argument is out of range"),
    ("ENONFINITE", "a result is NaN or infinite"),
    ("ECAPACITY", "a fixed capacity is exhausted (full-memory GL history)"),
    ("EBADSAMPLE", "a bad sample: an input (t, r or y) non-finite or out of range; no state touched, u safe"),
)


@dataclass
class Kernel:
    """One generated function: ``name(inputs...) -> outputs...``, all dense column vectors.

    Matrices are passed flattened row-major (the caller reshapes); ``doc`` goes
    into the C header.
    """

    name: str
    inputs: list[tuple[str, ca.SX]]
    outputs: list[tuple[str, ca.SX]]
    doc: str = ""
    module: str = ""
    function: ca.Function = field(init=False)

    def __post_init__(self):
        outs = [ca.reshape(ca.densify(e).T, -1, 1) for _, e in self.outputs]
        self.function = ca.Function(
            self.casadi_name, [x for _, x in self.inputs], outs,
            [n for n, _ in self.inputs], [n for n, _ in self.outputs],
        )

    @property
    def casadi_name(self) -> str:
        # the module's name in every exported symbol: several models link into one program
        return f"fopid_{self.module}_cs_{self.name}" if self.module else f"fopid_cs_{self.name}"

    @property
    def in_sizes(self) -> list[int]:
        return [int(x.numel()) for _, x in self.inputs]

    @property
    def out_sizes(self) -> list[int]:
        return [int(e.numel()) for _, e in self.outputs]

    @property
    def work(self) -> dict[str, int]:
        f = self.function
        return {"arg": max(1, f.sz_arg()), "res": max(1, f.sz_res()),
                "iw": max(1, f.sz_iw()), "w": max(1, f.sz_w())}


_DEF = re.compile(r"^(?P<head>(?:static|CASADI_SYMBOL_EXPORT)\s[^(]*\s\**\w+)\((?P<params>[^)]*)\)\s*\{$")


def _silence_unused(src: str) -> str:
    """Add ``(void)param;`` to every function CasADi defines: it leaves iw/w/mem unused."""
    out = []
    for line in src.splitlines():
        out.append(line)
        m = _DEF.match(line)
        if not m or m.group("params").strip() in ("", "void"):
            continue
        names = [re.split(r"[\s*]+", p.strip())[-1] for p in m.group("params").split(",")]
        out.append("  " + " ".join(f"(void){n};" for n in names))
    return "\n".join(out) + "\n"


def casadi_sources(module: str, kernels: list[Kernel]) -> dict[str, bytes]:
    """CasADi C and header for the module's kernels."""
    opts = {"with_header": True, "casadi_real": "double", "casadi_int": "long long int",
            "prefix": f"fopid_{module}_"}
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{module}_casadi", opts)
        for k in kernels:
            cg.add(k.function)
        cg.generate(tmp + "/")
        c_src = (Path(tmp) / f"{module}_casadi.c").read_text()
        h_src = (Path(tmp) / f"{module}_casadi.h").read_text()
    return {
        f"{module}_casadi.c": _silence_unused(c_src).encode(),
        f"{module}_casadi.h": h_src.encode(),
    }


# --- escaping: every value a template emits from a model passes through one of these ------------
#
# Names used in code are identifiers (``ident``, ``cprefix``); text goes into a Python
# string literal (``pyrepr``), a Python docstring or comment (``pydoc``, ``oneline``), a
# C comment (``ccomment``) or a C string literal (``cstr``); numbers through ``cfloat``.
# tests/derive/test_model_injection.py checks that no template emits model data otherwise.

IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
C_PREFIX = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z|\Z")
_LITERAL_TYPES = (str, int, float, bool, type(None))


def ident(value) -> str:
    """A name used in code: ``[A-Za-z][A-Za-z0-9_]*`` without ``__`` (else a ValueError)."""
    if not isinstance(value, str) or not IDENTIFIER.match(value) or "__" in value:
        raise ValueError(f"generated code: {value!r:.80} is not an identifier")
    return value


def cprefix(value) -> str:
    """The prefix of C names (``fopid_``; may be empty or start with _)."""
    if not isinstance(value, str) or not C_PREFIX.match(value):
        raise ValueError(f"generated code: {value!r:.80} is not a C identifier prefix")
    return value


def _literal(x) -> bool:
    if isinstance(x, float):
        return math.isfinite(x)
    if isinstance(x, _LITERAL_TYPES):
        return True
    if isinstance(x, (list, tuple)):
        return all(_literal(v) for v in x)
    if isinstance(x, dict):
        return all(_literal(k) and _literal(v) for k, v in x.items())
    return False


def pyrepr(x) -> str:
    """A Python literal of a string, number, bool, None or a list/tuple/dict of them."""
    if not _literal(x):
        raise ValueError(f"generated code: {type(x).__name__} is not a Python literal")
    return repr(x)


def oneline(text) -> str:
    """One line of printable text (each other character, newlines and U+2028 included, becomes a space)."""
    return "".join(ch if ch.isprintable() else " " for ch in str(text))


def pydoc(text) -> str:
    """Text inside a ``\"\"\"`` docstring: one printable line, backslashes and quotes escaped
    (the docstring's value is the text)."""
    return oneline(text).replace("\\", "\\\\").replace('"', '\\"')


def ccomment(text) -> str:
    """Text inside a C ``/* */`` comment: printable ASCII only (others become ``?``), no ``/*``,
    ``*/`` or trigraph ``??``."""
    out = "".join(ch if " " <= ch <= "~" else "?" for ch in str(text))
    while "*/" in out or "/*" in out or "??" in out:
        out = out.replace("*/", "* /").replace("/*", "/ *").replace("??", "? ?")
    return out


def cstr(text) -> str:
    """A C string literal of the text (quotes included): printable ASCII as itself except ``\\``,
    ``"`` and ``?`` (escaped), everything else as octal escapes of its UTF-8 bytes."""
    out = []
    for byte in str(text).encode("utf-8"):
        ch = chr(byte)
        if ch in '\\"?':
            out.append("\\" + ch)
        elif " " <= ch <= "~":
            out.append(ch)
        else:
            out.append(f"\\{byte:03o}")
    return '"' + "".join(out) + '"'


def cfloat(x) -> str:
    """A finite number as a Python/C double literal."""
    v = float(x)
    if not math.isfinite(v):
        raise ValueError(f"generated code: {v!r} is not a finite number")
    return repr(v)


FILTERS = {"ident": ident, "cprefix": cprefix, "pyrepr": pyrepr, "oneline": oneline, "pydoc": pydoc,
           "ccomment": ccomment, "cstr": cstr, "cfloat": cfloat}


def _cindent(text: str, width: int) -> str:
    """Jinja's ``indent`` (all lines but the first) that leaves preprocessor lines at column 0."""
    first, *rest = str(text).split("\n")
    return "\n".join([first] + [ln if not ln or ln.startswith("#") else " " * width + ln for ln in rest])


def environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATES)),
        keep_trailing_newline=True, trim_blocks=True, lstrip_blocks=True,
        undefined=jinja2.StrictUndefined, autoescape=False,
    )
    env.filters.update(FILTERS)
    env.filters["cindent"] = _cindent
    env.globals["zip"] = zip
    return env


def render(template: str, **ctx) -> bytes:
    return environment().get_template(template).render(**ctx).encode()


@dataclass
class Binding:
    """Signature of one C API function as the Python binding sees it."""

    name: str
    inputs: list[dict]   # {"name", "size"}
    outputs: list[dict]  # {"name", "size"}
    scalars: list[dict] = field(default_factory=list)  # {"name", "ctype", "convert"}
    doc: str = ""
    #: The call runs without the GIL (a whole run: other threads go on); short calls keep it, since
    #: releasing costs more than they take.
    release_gil: bool = False
    #: Status codes (C names) the binding returns as an int instead of raising: the C function did its
    #: documented work (a bad sample's safe output), the caller decides (None is FOPID_OK).
    returns: tuple = ()


def scalar(name: str, ctype: str, lo: int | None = None, hi: str | int | None = None) -> dict:
    """A scalar argument of a binding: ``double``, ``int`` or ``long long``.

    Integers are read as a Python int (a float is refused, not truncated) and checked
    against [lo, hi] (hi may name a C constant) before the C call, so that a value
    that does not fit the C type is an error, not a silently wrapped number."""
    if ctype not in ("double", "int", "long long"):
        raise ValueError(f"scalar ctype {ctype!r}")
    if ctype != "double" and hi is None:
        hi = "INT_MAX" if ctype == "int" else "LLONG_MAX"
    if ctype != "double" and lo is None:
        lo = "LLONG_MIN" if ctype == "long long" else "INT_MIN"
    return {"name": name, "ctype": ctype, "integer": ctype != "double",
            "lo": None if lo is None else str(lo), "hi": None if hi is None else str(hi)}


def binding(k: Kernel) -> Binding:
    return Binding(k.name, [{"name": n, "size": s} for (n, _), s in zip(k.inputs, k.in_sizes)],
                   [{"name": n, "size": s} for (n, _), s in zip(k.outputs, k.out_sizes)], doc=k.doc)


def module_sources(module: str, kernels: list[Kernel], header_doc: str,
                   extra_c: str = "", extra_h: str = "", extra_bindings=(), py_template: str | None = None,
                   **py_ctx) -> dict[str, bytes]:
    """All files of one module: CasADi C, the C API, its Python binding and the Python wrapper."""
    ident(module)  # names files and C symbols
    kernels = [k if k.module == module else replace(k, module=module) for k in kernels]
    files = casadi_sources(module, kernels) if kernels else {}
    ctx = dict(module=module, kernels=kernels, header_doc=header_doc,
               casadi_version=ca.__version__, extra_c=extra_c, extra_h=extra_h)
    files[f"{module}_api.h"] = render("api.h.j2", **ctx)
    files[f"{module}_api.c"] = render("api.c.j2", **ctx)
    functions = [binding(k) for k in kernels] + list(extra_bindings)
    files[f"{module}_pyext.c"] = render("pyext.c.j2", functions=functions, **ctx)
    files[f"{module}.py"] = render(py_template or f"{module}.py.j2", functions=functions, **ctx, **py_ctx)
    return files
