"""fopid.derive.generators: one generator per generated module of ``generated/``."""
