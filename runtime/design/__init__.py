"""Controller design: to a step-response specification on the realistic loop (``search``, its
report and ``compare``, FO against integer order), Lino & Maione's PI^nu loop-shaping rule
(``loop_shaping``), and in the frequency domain: Monje-Vinagre specifications (``frequency``, its
outputs ``freq_report``), iso-damping measured (``isodamping``) and relay auto-tuning (``relay``).

May import: ``sweep``, ``lti``, ``sim``, ``fo``, ``fopid.generated``.
"""

from .._lazy import lazy_names

#: The families ``fopid tune compare`` tunes without ``--families`` (two FO/IO pairs).
DEFAULT_FAMILIES = ("PD", "PDa", "PID", "PIlDa")
#: Candidates ``fopid tune spec`` evaluates at most, and its wall time at most [s].
DEFAULT_BUDGET, DEFAULT_TIME_LIMIT_S = 1500, 600.0
#: Candidates per family of ``fopid tune compare``.
DEFAULT_COMPARE_BUDGET = 3000
#: Encoder noise std of ``fopid tune compare``'s noise sensitivity [rad].
NOISE_STD_RAD = 1e-4

#: What ``fopid tune spec`` can minimize among feasible gains (runtime/design/search.py).
OBJECTIVES = ("itae", "iae", "energy", "settling")


class DesignError(ValueError):
    """A design request is malformed or has no solution (a bound, a step, a family, an order of the
    PI^nu rule); the message names the option or the equation."""

__getattr__ = lazy_names(__name__, {'design_spec': 'search', 'tune_spec': 'report', 'compare_families': 'compare',
                                    'design_piv': 'loop_shaping', 'design_freq': 'frequency'})
__all__ = ['DesignError', 'OBJECTIVES', 'DEFAULT_FAMILIES', 'NOISE_STD_RAD', 'DEFAULT_BUDGET', 'DEFAULT_TIME_LIMIT_S',
           'DEFAULT_COMPARE_BUDGET', 'design_spec', 'tune_spec',
           'compare_families', 'design_piv', 'design_freq']
