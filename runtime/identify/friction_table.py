"""The ``[friction]`` table an identification writes into its config.toml (``identify servo --friction``,
``identify model --params coulomb_v<j>,...``; docs/friction.md, docs/identify.md).

Every key an identification touches is written as the full per-joint list: the identified joints' values,
and for every other joint the value the run had before, the base config's ``[friction]`` over the model
file's defaults -- so a joint that was not identified keeps its friction instead of being set to 0. The
config must stay valid: a joint's identified ``coulomb_v`` above the ``static_v`` it had is a breakaway
below the kinetic friction, refused by the schema; there ``static_v`` is raised to the identified
``coulomb_v`` (the least breakaway the data allow; identify servo ``--stiction`` fits it) and a note says so.
"""
from __future__ import annotations

__all__ = ["identified_friction"]


def _per_joint(v, n: int) -> list:
    return [v] * n if v is None or isinstance(v, (int, float)) else list(v)


def identified_friction(model, base: dict, identified: dict) -> tuple[dict, list[str]]:
    """([friction] keys to write over ``base``, notes).

    Parameters
    ----------
    model : module
        The generated model the config runs (its ``FRICTION_DEFAULTS``, ``n_joints``).
    base : dict
        The base config's ``[friction]`` table (scalars or per-joint lists; may be empty).
    identified : dict
        ``{key: {joint (0-based): value}}`` of the identified values, in the model's input units.

    Returns
    -------
    (dict, list of str)
        Per-joint lists for every identified key (and ``static_v`` where it had to be raised); notes.
    """
    n = model.n_joints
    before = {k: _per_joint(base[k] if base.get(k) is not None else model.FRICTION_DEFAULTS[k], n)
              for k in model.FRICTION_NAMES}
    out = {}
    for key, values in identified.items():
        row = [0.0 if v is None else float(v) for v in before[key]]
        for j, v in values.items():
            row[j] = float(v)
        out[key] = row
    notes = []
    if "coulomb_v" in out and "static_v" not in out:
        # None: static_v follows coulomb_v (its default); an explicit one must stay >= it
        raised = [j for j, s in enumerate(before["static_v"]) if s is not None and float(s) < out["coulomb_v"][j]]
        if raised:
            out["static_v"] = [out["coulomb_v"][j] if s is None or j in raised else float(s)
                               for j, s in enumerate(before["static_v"])]
            notes.append("friction.static_v of joint(s) " + ", ".join(str(j + 1) for j in raised) + " raised to the "
                         "identified coulomb_v (the breakaway is at least the kinetic friction; it was "
                         + ", ".join(f"{float(before['static_v'][j]):g}" for j in raised) + "); identify servo "
                         "--friction --stiction fits it")
    return out, notes
