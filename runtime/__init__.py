"""fopid.runtime: simulation, servo I/O and experiments on the generated code.

Imports ``fopid.generated`` only, never ``fopid.derive``: simulating, tuning and
analysing need no SymPy.
"""

def load_model(spec):
    """The generated API of a model by name, derived folder or model file (see :mod:`fopid.runtime.models`)."""
    from .models import load_model as _load

    return _load(spec)
