"""fopid.derive.symbolic: the derivations, in SymPy (and the CasADi Newton-Euler passes) -- the
paper's manipulator (:mod:`.manipulator`) and its printed equations (:mod:`.printed`), any serial
chain (:mod:`.chain`) and its identification regressor (:mod:`.regressor`), the exact fractional
operators (:mod:`.fractional`), their approximations (:mod:`.approximations`) and the tuning rules
(:mod:`.tuning`).

May import: :mod:`fopid.derive.sources` (a model's description and parameter tables); see
``DERIVE_LAYERS`` in :mod:`fopid.derive`.
"""
