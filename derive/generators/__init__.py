"""fopid.derive.generators: one generator per generated module, each with ONE description.

Each module here holds a :class:`~.description.Module` (``MODULE``: the generated module's name,
the modules its C calls, its templates -> outputs, the names it reserves) and the ``files()`` that
renders it. The pipeline (:mod:`fopid.derive.pipeline`) derives :data:`MODULES` in order, then
:data:`CHAIN` and :data:`REGRESSOR` per model, then :data:`PACKAGE`; the manifest's and ``_clib.py``'s
dependencies are :data:`DEPENDS`; a model may not be named like :data:`RESERVED_NAMES`.

======================  ==========================================================================
generator               generated module
======================  ==========================================================================
:mod:`.manipulator`     ``manipulator``: the paper's arm, eq. 48 (behind the errata)
:mod:`.fo`              ``fo``: fractional-operator formulas and C kernels
:mod:`.controller`      ``controller`` (calls ``fo``) and ``export/controller_{double,float}.c``
:mod:`.servo`           ``servo``: the DC servo of [L] eq. 10
:mod:`.servoio`         ``servoio``: the simulated servo I/O
:mod:`.metrics`         ``metrics``: the figures of merit of a run
:mod:`.tuning`          ``tuning``: the tuning formulas (Python only)
:mod:`.loop`            ``loop``: the closed loop's tables, and ``sim/sim_main.c``
:mod:`.chain`           ``<model>`` per model (calls ``controller``, ``servoio``, ``metrics``)
:mod:`.regressor`       ``regressor_<model>`` per model
:mod:`.package`         ``fopid_status.h``, ``fopid_pybind.h``, ``_clib.py``, ``__init__.py``
:mod:`.export_plant`    ``<prefix>plant*`` of ``fopid export plant`` (not in ``generated/``)
======================  ==========================================================================

May import: :mod:`fopid.derive.codegen`, :mod:`fopid.derive.symbolic`, :mod:`fopid.derive.sources`
(and each other); see the table ``DERIVE_LAYERS`` quoted in :mod:`fopid.derive`.
"""
from __future__ import annotations

from . import chain, controller, export_plant, fo, loop, manipulator, metrics, package, reference, regressor, servo, servoio, tuning
from .description import Module

__all__ = ["CHAIN", "DEPENDS", "DESCRIPTIONS", "EXPORT_PLANT", "MODULES", "Module", "PACKAGE", "REGRESSOR",
           "RESERVED_NAMES"]

#: The fixed modules of ``generated/``, in derivation order (the order of the package's docstring).
MODULES: tuple[Module, ...] = tuple(g.MODULE for g in (manipulator, fo, controller, servo, servoio, reference, metrics,
                                                          tuning, loop))
#: Per model: its module (named after the model) and its identification regressor.
CHAIN: Module = chain.MODULE
REGRESSOR: Module = regressor.MODULE
#: The package files of ``generated/``.
PACKAGE: Module = package.MODULE
#: The plant of ``fopid export plant``.
EXPORT_PLANT: Module = export_plant.MODULE
#: Every description (a template belongs to exactly one of them, or is the shared ``control_law.j2``).
DESCRIPTIONS: tuple[Module, ...] = MODULES + (CHAIN, REGRESSOR, PACKAGE, EXPORT_PLANT)
#: The fixed modules whose C calls other modules' C: module -> those modules.
DEPENDS: dict[str, list[str]] = {m.name: list(m.depends) for m in MODULES if m.depends}
#: Names of ``generated/`` that no model may take: the fixed modules, the folders they write into,
#: the package's ``fopid``.
RESERVED_NAMES: tuple[str, ...] = tuple(dict.fromkeys(
    [m.name for m in MODULES] + [c for m in MODULES + (PACKAGE,) for c in m.claims]))
