"""What ``generated/reference*`` contains: the reference r(t) of every joint, one C implementation
that the Python loop, the batch kernel (``closed_loop.c.j2``, once per sample) and the standalone
C runtime call, configured by one array (:mod:`fopid.runtime.sim.reference` builds it).

Per joint j, with tau = t - t0 [s], D = |r - q0| and s = sign(r - q0) (rest to rest, q0 -> r):

- ``step``: q0 for tau < 0, r from tau >= 0 (t0 = 0: r at every sample, today's step);
- ``trapezoid`` (v = v_max, a = a_max): t_a = v/a, t_c = (D - v^2/a)/v when D >= v^2/a;
  triangular otherwise (t_a = sqrt(D/a), peak velocity a t_a < v, t_c = 0); T = 2 t_a + t_c;
  q0 + s a tau^2/2 (tau < t_a), q0 + s (a t_a^2/2 + a t_a (tau - t_a)) (tau < t_a + t_c),
  r - s a (T - tau)^2/2 (tau < T), r from T on;
- ``quintic`` (T = duration_s): x = tau/T, q0 + (r - q0)(10 x^3 - 15 x^4 + 6 x^5) for 0 <= x < 1,
  r from T on (zero velocity and acceleration at both ends);
- ``csv``: linear interpolation of a table (t_i, r_ij), numpy.interp's formula
  slope (t - t_i) + r_ij; the first row's value before t_0, held at the last row's after t_last.

Layout: per joint :data:`JOINT_FIELDS` (:data:`KINDS` index as ``kind``), then the table's row
count, then its rows (t, r_1 .. r_n). A table has at most :data:`MAX_ROWS` rows, so that the
standalone C runtime's ``sim_config.h`` stays bounded (about 1 MB of C for three joints).
"""
from __future__ import annotations

from ..codegen import MODULE_TEMPLATES, LIMITS, Binding, scalar
from .description import Module

__all__ = ["HEADER_DOC", "JOINT_FIELDS", "KINDS", "MAX_ROWS", "MODULE", "files"]

#: Reference kinds; the index is the code stored in the configuration.
KINDS = ("step", "trapezoid", "quintic", "csv")
#: Doubles per joint at the head of the configuration, in this order.
JOINT_FIELDS = ("kind", "q0", "r", "t0_s", "v_max", "a_max", "duration_s")
#: Rows of a csv reference's table, at most.
MAX_ROWS = 10_000

HEADER_DOC = """Reference trajectories r(t) per joint: step, trapezoid, quintic, table (csv).
cfg is caller-owned (layout below); nothing is allocated or kept."""


def files() -> dict[str, bytes]:
    ctx = dict(kinds=KINDS, fields=JOINT_FIELDS, max_rows=MAX_ROWS, max_joints=LIMITS["max_joints"])
    bindings = [
        Binding("evaluate", [{"name": "cfg", "size": "cfg_len", "trusted": True}], [{"name": "r", "size": "nj"}],
                [scalar("cfg_len", "int", 1, "INT_MAX"), scalar("nj", "int", 1, "FOPID_REF_MAX_JOINTS"),
                 scalar("t", "double")], "The reference r(t) of every joint at time t [s]."),
        Binding("final", [{"name": "cfg", "size": "cfg_len", "trusted": True}],
                [{"name": "r_final", "size": "nj"}, {"name": "t_end", "size": "nj"}],
                [scalar("cfg_len", "int", 1, "INT_MAX"), scalar("nj", "int", 1, "FOPID_REF_MAX_JOINTS")],
                "Each joint's final value and the time [s] from which it holds it."),
    ]
    return MODULE.sources("reference", [], HEADER_DOC, extra_c=MODULE.render("reference/reference.c.j2", **ctx).decode(),
                          extra_h=MODULE.render("reference/reference.h.j2", **ctx).decode(), extra_bindings=bindings,
                          **ctx)


#: The description of the module (:class:`~fopid.derive.generators.description.Module`).
MODULE = Module(name="reference",
                summary="The reference trajectories r(t) (step, trapezoid, quintic, csv table), one C implementation for every loop.",
                templates={**MODULE_TEMPLATES, "reference/reference.c.j2": "{module}_api.c",
                           "reference/reference.h.j2": "{module}_api.h", "reference/reference.py.j2": "{module}.py"},
                build=files,
                casadi=False)
