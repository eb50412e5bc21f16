"""Simulated servo I/O of the paper's rig ([R] Section VI): DAC, PWM amplifier, encoders.

The model itself is generated C (``fopid.generated.servoio``, rules and their order in
``fopid.derive.generators.servoio``): the Python runtime calls it through its binding and
the standalone C program calls the same functions, so each rule lives in one place.
This module holds the settings (:class:`IOSettings`, :class:`Fault`) and renders them
into the C configuration array (:meth:`ServoIO.config`).

``ideal`` makes the I/O chain transparent: no encoder or DAC quantization, no noise, no
delay, no DAC clipping and no amplifier limit (the plant receives the controller's
output; only the configured faults still act).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fopid.generated import servoio

__all__ = ["FAULT_KINDS", "Fault", "IOSettings", "ServoIO"]

FAULT_KINDS = servoio.FAULT_KINDS

@dataclass(frozen=True)
class Fault:
    kind: str
    joint: int          # 0-based
    t_start: float
    t_end: float = math.inf
    value: float = math.nan  # N m (load_torque) or V (dac_saturated; nan = +range); active t_start <= t < t_end


@dataclass(frozen=True)
class IOSettings:
    ideal: bool = False
    dac_bits: int = 16
    dac_range_v: float = 10.0
    amplifier_limit_v: float = math.inf
    encoder_counts_per_rev: int = 4096  # 1024 lines, quadrature
    delay: bool = False
    noise_std_rad: float = 0.0
    seed: int = 1
    faults: tuple = field(default_factory=tuple)
    encoder_side: str = "motor"  # "motor": on the motor shaft (n counts_per_rev per joint turn); "link": on the link
    amplifier_dead_zone_v: float = 0.0  # symmetric dead zone of the amplifier's output K_A u [V]; 0: none

    @property
    def quantize(self) -> bool:
        return not self.ideal

    @property
    def noisy(self) -> bool:
        return not self.ideal and self.noise_std_rad > 0

    @property
    def delayed(self) -> bool:
        return not self.ideal and self.delay

    @property
    def clips(self) -> bool:
        """The DAC clips to +-dac_range_v (not on ideal I/O)."""
        return not self.ideal and math.isfinite(self.dac_range_v)

    @property
    def dead_zone(self) -> float:
        """The amplifier's dead zone [V] (0: none; none on ideal I/O)."""
        return 0.0 if self.ideal else float(self.amplifier_dead_zone_v)

    @property
    def limited(self) -> bool:
        """The amplifier limits K_A u to +-amplifier_limit_v (not on ideal I/O)."""
        return not self.ideal and math.isfinite(self.amplifier_limit_v)


class ServoIO:
    """State of the I/O chain during one run (held readings, delayed commands, RNG), stepped by the
    generated C. Per channel (joint): ``gear_ratio`` n, amplifier gain ``K_A`` and ``torque_to_volt``
    [input/(N m)]; each a sequence of ``channels`` values, or one value for all. ``encoder_offset``: where
    the encoders' positions start in the plant state that :meth:`measure` is given (the motor side's
    of a two-inertia joint, runtime/sim/drive.py)."""

    def __init__(self, s: IOSettings, gear_ratio, K_A, torque_to_volt, channels: int = 3, encoder_offset: int = 0):
        per = lambda v: [float(x) for x in v] if hasattr(v, "__len__") else [float(v)] * channels  # noqa: E731
        self.s = s
        self.channels = channels
        self.encoder_offset = encoder_offset
        if s.encoder_side == "link":  # the encoder turns with the link: no gear ratio in its counts
            gear_ratio = 1.0
        self.count_scale = [g * s.encoder_counts_per_rev / (2 * math.pi) for g in per(gear_ratio)]
        self.K_A = per(K_A)
        self.torque_to_volt = per(torque_to_volt)
        if not len(self.count_scale) == len(self.K_A) == len(self.torque_to_volt) == channels:
            raise ValueError(f"servo I/O: expected {channels} values per joint")
        if len(s.faults) > servoio.MAX_FAULTS:
            raise ValueError(f"faults: {len(s.faults)} faults; allowed: at most {servoio.MAX_FAULTS}")
        self.levels = float((1 << s.dac_bits) - 1) if s.dac_bits > 0 else 0.0
        self.cfg = self.config()
        self.reset()

    def config(self) -> np.ndarray:
        """The configuration array of the generated C (layout: servoio_api.h)."""
        s = self.s
        head = {"quantize": s.quantize, "noisy": s.noisy, "delayed": s.delayed,
                "encoder": s.encoder_counts_per_rev > 0, "clips": s.clips, "limited": s.limited,
                "noise_std": s.noise_std_rad, "dac_range": s.dac_range_v, "dac_levels": self.levels,
                "amp_limit": s.amplifier_limit_v, "dead_zone": s.dead_zone, "n_faults": len(s.faults)}
        faults = [[FAULT_KINDS.index(f.kind), f.joint, f.t_start, f.t_end, f.value] for f in s.faults]
        return np.array([float(head[k]) for k in servoio.CONFIG_FIELDS] + self.count_scale + self.K_A
                        + self.torque_to_volt + [v for f in faults for v in f], dtype=float)

    def initial_state(self) -> np.ndarray:
        """RNG seed as two exact 32-bit halves, then zero readings and zero pending commands."""
        st = np.zeros(2 + 2 * self.channels)
        st[0], st[1] = float(self.s.seed >> 32), float(self.s.seed & 0xFFFFFFFF)
        return st

    def reset(self) -> None:
        self.state = self.initial_state()

    def measure(self, q, t: float, y) -> None:
        """Encoder readings y [rad] of joint positions q [rad] at time t [s]."""
        o = self.encoder_offset
        servoio.measure(self.cfg, q[o:o + self.channels] if len(q) != self.channels else q, t, self.state, y)

    def actuate(self, u_cmd, t: float, u_plant) -> None:
        """Controller output [V] -> DAC -> (delay) -> amplifier -> plant input (+ load torque)."""
        servoio.actuate(self.cfg, u_cmd, t, self.state, u_plant)
