"""fopid.derive: the symbolic stage.

SymPy derives the models and fractional-operator forms from the two papers; CasADi turns them
into the C and the Python wrappers under ``generated/``. Nothing else imports this stage at run
time (``runtime`` never imports ``derive``).

One subpackage per capability; the top level holds the pipeline and the entry points:

- :mod:`.generators`: one generator per generated module, each with one description
  (:class:`~fopid.derive.generators.description.Module`: name, dependencies, templates -> outputs,
  reserved names) -- what the pipeline derives, the manifest records and a model may not be named;
- :mod:`.symbolic`: the derivations (manipulator, printed equations, chain, regressor, the
  Newton-Euler passes, fractional operators, approximations, tuning rules);
- :mod:`.sources`: what a derivation reads (model files, URDF, parameter tables, expressions,
  physical checks);
- :mod:`.codegen`: Kernel, limits and status codes, SymPy -> CasADi, escaping, rendering;
- ``templates/<group>/``: the Jinja2 templates, one group per generator (``module/``: the C API
  every module shares; ``control_law.j2``: the control law's macros, shared by fo and controller);
- top level: :mod:`.pipeline` (reads the descriptions; ``make derive``), :mod:`.model_reader`
  (a model file or URDF -> its description), ``__main__`` (``fopid derive``).

Imports go one way, top to bottom (``DERIVE_LAYERS`` of ``tests/docs/test_layout.py``, which
checks this table and each subpackage's "May import" line against the code)::

    ============  ==========================================
    package       may import (of fopid.derive)
    ============  ==========================================
    (top level)   generators, symbolic, sources, codegen
    generators    codegen, symbolic, sources
    symbolic      sources
    sources       codegen.limits
    codegen       (nothing)
    ============  ==========================================
"""
__all__ = ["codegen", "generators", "sources", "symbolic"]
