"""What ``generated/servoio*`` contains: the simulated servo I/O of the rig (Rojas-Moreno &
Jara-Sandoval [R] Section VI) as one C implementation that both runtimes call: the Python
loop through its binding, the standalone C program directly. Each rule lives here once.

Per sample and joint (order fixed; rounding explicit so that results are reproducible):
- encoder: q -> floor(q n c / 2 pi) counts -> y = counts 2 pi / (n c) (c counts per motor
  revolution, n the gear ratio); plus seeded Gaussian noise (splitmix64 + Box-Muller);
  faults ``encoder_stuck`` (hold the last reading), ``encoder_dropout`` (read 0) and
  ``encoder_glitch`` (read NaN: a lost frame, which the controller's bad-sample rule meets);
- DAC: clip to +-range, quantize to ``dac_bits`` bits; fault ``dac_saturated`` forces its value;
- optional one-sample delay (the command of sample k is applied at k + 1);
- amplifier: its output K_A u through the symmetric dead zone of ``amplifier_dead_zone_v`` dz
  (0 for |K_A u| <= dz, K_A u - dz sign(K_A u) outside; 0: none), then limited to
  +-``amplifier_limit_v``, and divided back (K_A is in the plant);
- fault ``load_torque``: an external torque tau [N m] enters as -tau x (torque -> input factor).
``ideal`` turns quantization, noise, delay, clipping and the amplifier limit off.

Configuration (doubles; :data:`CONFIG_FIELDS`, then per joint count scale, K_A and the
torque factor, then 5 doubles per fault) and state (RNG as two 32-bit halves, last
readings, pending commands) are caller-owned arrays: no globals, no allocation.
"""
from __future__ import annotations

from ..codegen import MODULE_TEMPLATES, LIMITS, Binding, scalar
from .description import Module

__all__ = ["CONFIG_FIELDS", "FAULT_KINDS", "HEADER_DOC", "MAX_FAULTS", "MODULE", "files"]

#: Scalar settings at the head of the configuration array, in this order.
CONFIG_FIELDS = ("quantize", "noisy", "delayed", "encoder", "clips", "limited", "noise_std", "dac_range",
                 "dac_levels", "amp_limit", "dead_zone", "n_faults")
FAULT_KINDS = ("encoder_dropout", "encoder_stuck", "load_torque", "dac_saturated", "encoder_glitch")
MAX_FAULTS = 64

HEADER_DOC = """Simulated servo I/O: encoders, DAC, delay, amplifier, faults, seeded noise.
cfg and state are caller-owned (layout in servoio_api.h); nothing is global."""


def files() -> dict[str, bytes]:
    ctx = dict(fields=CONFIG_FIELDS, fault_kinds=FAULT_KINDS, max_faults=MAX_FAULTS, max_channels=LIMITS["max_joints"])
    bindings = [
        Binding("measure", [{"name": "cfg", "size": "cfg_len", "trusted": True}, {"name": "q", "size": "n"}],
                [{"name": "state", "size": "2 + 2 * (Py_ssize_t)n"}, {"name": "y", "size": "n"}],
                [scalar("cfg_len", "int", 1, "INT_MAX"), scalar("n", "int", 1, "FOPID_SERVOIO_MAX_CHANNELS"),
                 scalar("t", "double")], "Encoders: joint positions q [rad] -> readings y [rad]."),
        Binding("actuate", [{"name": "cfg", "size": "cfg_len", "trusted": True}, {"name": "u", "size": "n"}],
                [{"name": "state", "size": "2 + 2 * (Py_ssize_t)n"}, {"name": "ua", "size": "n"}],
                [scalar("cfg_len", "int", 1, "INT_MAX"), scalar("n", "int", 1, "FOPID_SERVOIO_MAX_CHANNELS"),
                 scalar("t", "double")], "Controller output u -> DAC -> delay -> amplifier -> plant input ua."),
        Binding("first_outside", [{"name": "lo", "size": "n", "trusted": True}, {"name": "hi", "size": "n", "trusted": True},
                                  {"name": "x", "size": "n", "trusted": True}],
                [{"name": "joint", "size": 1}], [scalar("n", "int", 1, "FOPID_SERVOIO_MAX_CHANNELS")],
                "The loop's joint-limit stop rule: first joint outside its limits, or -1."),
    ]
    return MODULE.sources("servoio", [], HEADER_DOC, extra_c=MODULE.render("servoio/servoio.c.j2", **ctx).decode(),
                          extra_h=MODULE.render("servoio/servoio.h.j2", **ctx).decode(), extra_bindings=bindings, **ctx)


#: The description of the module (:class:`~fopid.derive.generators.description.Module`).
MODULE = Module(name="servoio",
                summary='The simulated servo I/O of the rig (encoders, DAC, delay, amplifier, faults, noise), one C implementation for both runtimes.',
                templates={**MODULE_TEMPLATES, "servoio/servoio.c.j2": "{module}_api.c", "servoio/servoio.h.j2": "{module}_api.h", "servoio/servoio.py.j2": "{module}.py"},
                build=files,
                casadi=False)
