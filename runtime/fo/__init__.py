"""Fractional operators: rational approximations of s^nu (Maione's continued fraction, Oustaloup,
refined Oustaloup), their Tustin discretization, and the discrete operators (rational, Grunwald-Letnikov)
stepped by the generated C kernels.

May import: ``fopid.generated``.
"""

from .._lazy import lazy_names

__getattr__ = lazy_names(__name__, {'approximate': 'approx', 'GrunwaldLetnikov': 'operators', 'RationalOperator': 'operators'})
__all__ = ['approximate', 'GrunwaldLetnikov', 'RationalOperator']
