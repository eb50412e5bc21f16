"""The description of one generated module: its name, what its C calls, the templates it renders
into which of its files, and the names of ``generated/`` it claims.

Every generator (:mod:`fopid.derive.generators`) holds one :class:`Module`; the pipeline derives
the modules in the order of the descriptions, the manifest's and ``_clib.py``'s dependencies are
their ``depends``, and a model may not be named like a name they reserve
(:data:`fopid.derive.generators.RESERVED_NAMES`). A generator renders only the templates its
description lists (:meth:`Module.render`), and its files are checked against the outputs the
description declares (:meth:`Module.files`): the description cannot drift from what is written.
"""
from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from ..codegen import module_sources, render as _render_template

__all__ = ["MODEL", "Module"]

#: The placeholder of a model's name in the name of a per-model module (``{model}``, ``regressor_{model}``).
MODEL = "{model}"
_PLACEHOLDER = re.compile(r"\{\w+\}")
#: The placeholder of the module's name in its outputs.
_MODULE = "{module}"


@dataclass(frozen=True)
class Module:
    """One generated module, described once.

    Parameters
    ----------
    name : str
        Its name in ``generated/`` (``"fo"``); a per-model module's name holds ``{model}``
        (``"regressor_{model}"``) and is the model's at derivation time.
    summary : str
        One line: what the module is (quoted in its generator's docstring and the docs).
    templates : mapping of str to str or tuple of str
        Template (relative to ``derive/templates/``) -> the output file(s) it renders into, ``{module}``
        standing for the module's name; several templates may render into one file.
    build : callable
        The generator's ``files(...)``: the module's files as ``{relative path: bytes}``.
    depends : tuple of str
        Modules whose C this module's C calls (compiled and linked with it).
    casadi : bool
        Whether it has CasADi C (``{module}_casadi.c/.h``, written by CasADi, not from a template).
    reserved : tuple of str
        Names it claims besides its own and its outputs' folders (e.g. the package's ``fopid``).
    """

    name: str
    summary: str
    templates: Mapping[str, str | tuple[str, ...]]
    build: Callable[..., dict[str, bytes]] = field(compare=False, repr=False)
    depends: tuple[str, ...] = ()
    casadi: bool = True
    reserved: tuple[str, ...] = ()

    @property
    def per_model(self) -> bool:
        """Whether the module is derived once per model (or prefix): its name holds a placeholder."""
        return bool(_PLACEHOLDER.search(self.name))

    def module_name(self, model: str | None = None) -> str:
        """The module's name; of a per-model module, for the model (or prefix) ``model``."""
        if self.per_model:
            if model is None:
                raise ValueError(f"module {self.name}: a per-model module needs the model's name")
            return _PLACEHOLDER.sub(lambda _: model, self.name)
        return self.name

    def _outs(self):
        for out in self.templates.values():
            yield from ((out,) if isinstance(out, str) else out)

    def outputs(self, model: str | None = None) -> list[str]:
        """The files the module writes (relative to its generated folder), sorted."""
        module = self.module_name(model)
        names = {out.replace(_MODULE, module) for out in self._outs()}
        if self.casadi:
            names |= {f"{module}_casadi.c", f"{module}_casadi.h"}
        return sorted(names)

    @property
    def python_template(self) -> str | None:
        """The template of the module's Python API (the one rendered into ``{module}.py``), if any."""
        found = [t for t, out in self.templates.items() if out == _MODULE + ".py"]
        return found[0] if found else None

    @property
    def claims(self) -> tuple[str, ...]:
        """Names of ``generated/`` no model may take: the module's own (a fixed one's), the folders
        of its outputs, its ``reserved``."""
        own = () if self.per_model else (self.name,)
        folders = tuple(dict.fromkeys(out.split("/", 1)[0] for out in self._outs() if "/" in out))
        return own + folders + self.reserved

    def render(self, template: str, **ctx) -> bytes:
        """Render one of the description's templates (a template it does not list is an error)."""
        if template not in self.templates:
            raise KeyError(f"module {self.name}: template {template} is not in its description")
        return _render_template(template, **ctx)

    def sources(self, module: str, kernels, header_doc: str, **kwargs) -> dict[str, bytes]:
        """The files of a module with a C API (:func:`fopid.derive.codegen.module_sources`), its Python
        API rendered from the description's Python template."""
        return module_sources(module, kernels, header_doc, py_template=self.python_template, **kwargs)

    def files(self, *args, model: str | None = None, **kwargs) -> dict[str, bytes]:
        """The module's files, by its generator; exactly the outputs the description declares."""
        files = self.build(*args, **kwargs)
        if sorted(files) != self.outputs(model):
            raise RuntimeError(f"module {self.name}: its generator wrote {sorted(files)}, its description declares "
                               f"{self.outputs(model)}")
        return files
