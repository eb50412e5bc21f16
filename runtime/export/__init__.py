"""Export: a config's controllers as self-contained C99 for a servo drive, and its plant as C for
hardware-in-the-loop rigs, with test harnesses.

May import: ``sim``, ``fo``, ``fopid.generated``.
"""

from .._lazy import lazy_names

__getattr__ = lazy_names(__name__, {'export_controller': 'build', 'export_plant': 'plant'})
__all__ = ['export_controller', 'export_plant']
