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

import re
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path

import casadi as ca

from .escaping import ident
from .render import render

__all__ = ["Binding", "Kernel", "MODULE_TEMPLATES", "binding", "casadi_sources", "module_sources", "scalar",
           "silence_unused"]

#: The templates :func:`module_sources` renders for every module: its C API and its Python binding
#: (``{module}`` stands for the module's name); each generator's description lists them.
MODULE_TEMPLATES = {"module/api.h.j2": "{module}_api.h", "module/api.c.j2": "{module}_api.c",
                    "module/pyext.c.j2": "{module}_pyext.c"}


@dataclass
class Kernel:
    """One generated function: ``name(inputs...) -> outputs...``, all dense column vectors.

    Matrices are passed flattened row-major (the caller reshapes). ``function`` (the CasADi
    function, built on construction), ``casadi_name``, ``in_sizes``, ``out_sizes`` and ``work`` (the
    sizes of its work arrays) are derived from the fields.

    Parameters
    ----------
    name : str
        The kernel's name (an identifier; the C function is ``fopid_<module>_<name>``).
    inputs : list of (str, casadi.SX)
        Each input's name and symbolic vector, in the call's order.
    outputs : list of (str, casadi.SX)
        Each output's name and expression, in the call's order.
    doc : str
        One line for the C header and the Python binding.
    module : str
        The generated module's name ("" until :func:`module_sources` sets it).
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


def silence_unused(src: str) -> str:
    """Add ``(void)param;`` to every function CasADi defines: it leaves iw/w/mem unused.

    Parameters
    ----------
    src : str
        C source written by CasADi's code generator.

    Returns
    -------
    str
        The same source, which compiles under ``-Wall -Wextra -Werror``.
    """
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
    """CasADi C and header for the module's kernels.

    Parameters
    ----------
    module : str
        The module's name (the files' stem and the C symbols' prefix ``fopid_<module>_``).
    kernels : list of Kernel
        The module's kernels.

    Returns
    -------
    dict of str to bytes
        ``{"<module>_casadi.c": ..., "<module>_casadi.h": ...}``.
    """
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
        f"{module}_casadi.c": silence_unused(c_src).encode(),
        f"{module}_casadi.h": h_src.encode(),
    }


@dataclass
class Binding:
    """Signature of one C API function as the Python binding sees it.

    Parameters
    ----------
    name : str
        The function's name in the module.
    inputs : list of dict
        Its vector inputs, ``{"name", "size"}`` each.
    outputs : list of dict
        Its vector outputs, ``{"name", "size"}`` each.
    scalars : list of dict
        Its scalar arguments, as :func:`scalar` returns them.
    doc : str
        One line of documentation.
    release_gil : bool
        Whether the call runs without the GIL (a whole run; short calls keep it).
    returns : tuple of str
        Status codes (C names) returned as an int instead of raised (None stands for ``FOPID_OK``).
    """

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

    Integers are read as a Python int (a float is refused, not truncated) and checked against
    [lo, hi] before the C call, so that a value that does not fit the C type is an error, not a
    silently wrapped number.

    Parameters
    ----------
    name : str
        The argument's name.
    ctype : {"double", "int", "long long"}
        Its C type.
    lo : int or str, optional
        The least integer allowed (a number or a C constant); default the type's minimum.
    hi : int or str, optional
        The greatest integer allowed (a number or a C constant such as ``"INT_MAX"``); default the
        type's maximum.

    Returns
    -------
    dict
        ``{"name", "ctype", "integer", "lo", "hi"}``, bounds as C text (None for a double).

    Raises
    ------
    ValueError
        If ``ctype`` is none of the three.

    Examples
    --------
    >>> from fopid.derive.codegen import scalar
    >>> scalar("steps", "int", lo=1)["hi"]
    'INT_MAX'
    """
    if ctype not in ("double", "int", "long long"):
        raise ValueError(f"scalar ctype {ctype!r}")
    if ctype != "double" and hi is None:
        hi = "INT_MAX" if ctype == "int" else "LLONG_MAX"
    if ctype != "double" and lo is None:
        lo = "LLONG_MIN" if ctype == "long long" else "INT_MIN"
    return {"name": name, "ctype": ctype, "integer": ctype != "double",
            "lo": None if lo is None else str(lo), "hi": None if hi is None else str(hi)}


def binding(k: Kernel) -> Binding:
    """The binding of a kernel: its inputs and outputs with their sizes.

    Parameters
    ----------
    k : Kernel
        The kernel.

    Returns
    -------
    Binding
        Its signature, without scalars.
    """
    return Binding(k.name, [{"name": n, "size": s} for (n, _), s in zip(k.inputs, k.in_sizes)],
                   [{"name": n, "size": s} for (n, _), s in zip(k.outputs, k.out_sizes)], doc=k.doc)


def module_sources(module: str, kernels: list[Kernel], header_doc: str,
                   extra_c: str = "", extra_h: str = "", extra_bindings=(), py_template: str = "",
                   **py_ctx) -> dict[str, bytes]:
    """All files of one module: CasADi C, the C API, its Python binding and the Python wrapper.

    Parameters
    ----------
    module : str
        The module's name (an identifier: it names files and C symbols).
    kernels : list of Kernel
        Its CasADi kernels (their ``module`` is set to ``module``).
    header_doc : str
        The text atop the C API header.
    extra_c : str
        Hand-derived C appended to the C API (e.g. the RK4 plant step).
    extra_h : str
        Their declarations, appended to the C API header [C text, no unit].
    extra_bindings : iterable of Binding
        The Python bindings of the functions of ``extra_c``.
    py_template : str
        The template of the Python wrapper ``<module>.py``.
    **py_ctx
        More variables of that template.

    Returns
    -------
    dict of str to bytes
        Each file's path relative to ``generated/`` and its content.

    Raises
    ------
    ValueError
        If ``module`` is not an identifier.
    """
    ident(module)  # names files and C symbols
    kernels = [k if k.module == module else replace(k, module=module) for k in kernels]
    files = casadi_sources(module, kernels) if kernels else {}
    ctx = dict(module=module, kernels=kernels, header_doc=header_doc,
               casadi_version=ca.__version__, extra_c=extra_c, extra_h=extra_h)
    functions = [binding(k) for k in kernels] + list(extra_bindings)
    for template, out in MODULE_TEMPLATES.items():
        extra = {"functions": functions} if template == "module/pyext.c.j2" else {}
        files[out.replace("{module}", module)] = render(template, **ctx, **extra)
    files[f"{module}.py"] = render(py_template, functions=functions, **ctx, **py_ctx)
    return files
