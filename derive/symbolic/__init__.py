"""fopid.derive.symbolic: the derivations, in SymPy -- the paper's manipulator (:mod:`.manipulator`)
and its printed equations (:mod:`.printed`), any serial chain (:mod:`.chain`) and its identification
regressor (:mod:`.regressor`), the exact fractional operators (:mod:`.fractional`), their
approximations (:mod:`.approximations`) and the tuning rules (:mod:`.tuning`); and the recursive
Newton-Euler passes in CasADi SX (:mod:`.newton_euler`), shared by a chain's dynamics and regressor.

May import: :mod:`fopid.derive.sources` (a model's description and parameter tables); see the
table ``DERIVE_LAYERS`` quoted in :mod:`fopid.derive`.
"""
__all__ = ["approximations", "chain", "fractional", "manipulator", "newton_euler", "printed", "regressor", "tuning"]
