"""fopid.derive.sources: what a derivation reads -- model files (TOML, :mod:`.model_file`), URDF
(:mod:`.urdf`), the papers' parameter tables (:mod:`.parameters`, ``parameters.toml``), the
expression grammar of parameter values (:mod:`.expressions`) and the physical checks of motor and
link data (:mod:`.physical`).

May import: :mod:`fopid.derive.codegen.limits` only (a model has at most ``max_joints`` joints, the
generated C's limit), and ``fopid.runtime.sim.readfile`` (the bounded file readers); see the
table ``DERIVE_LAYERS`` quoted in :mod:`fopid.derive`.
"""
__all__ = ["expressions", "model_file", "parameters", "physical", "urdf"]
