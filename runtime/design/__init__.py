"""Controller design: to a step-response specification on the realistic loop (``search``, its
report and ``compare``, FO against integer order), Lino & Maione's PI^nu loop-shaping rule
(``loop_shaping``), and in the frequency domain: Monje-Vinagre specifications (``frequency``, its
outputs ``freq_report``), iso-damping measured (``isodamping``) and relay auto-tuning (``relay``).

May import: ``sim``, ``fo``, ``sweep``, ``lti``.
"""

from .._lazy import lazy_names

#: What ``fopid tune spec`` can minimize among feasible gains (runtime/design/search.py).
OBJECTIVES = ("itae", "iae", "energy", "settling")


class DesignError(ValueError):
    """A design request is malformed or has no solution (a bound, a step, a family, an order of the
    PI^nu rule); the message names the option or the equation."""

__getattr__ = lazy_names(__name__, {'design': 'search', 'tune_spec': 'report', 'compare': 'compare', 'design_piv': 'loop_shaping'})
__all__ = ['design', 'tune_spec', 'compare', 'design_piv']
