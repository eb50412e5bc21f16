"""Reproduction of the papers' experiments and claims, with computed verdicts: Rojas-Moreno &
Jara-Sandoval (``rojas``) and Lino & Maione (``lino``, with its servo loop and time-domain comparison).

May import: ``design``, ``sweep``, ``lti``, ``sim``, ``fo``, ``fopid.generated``.
"""
#: The papers ``fopid reproduce`` runs: Rojas-Moreno & Jara-Sandoval (paper 000), Lino & Maione (paper 002).
PAPERS = ("rojas", "lino")

__all__ = ["PAPERS"]
