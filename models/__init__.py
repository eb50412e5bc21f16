"""fopid.models: the shipped model files (TOML, URDF); ``make derive`` generates their code
into ``fopid.generated``. Format: ``docs/models.md``."""
