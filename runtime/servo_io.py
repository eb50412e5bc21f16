"""Simulated servo I/O of the paper's rig ([R] Section VI): DAC, PWM amplifier, encoders.

The same model is rendered into the C runtime (``templates/sim_main.c.j2``); the two
must agree sample for sample, so every operation here is written once, in a fixed
order, with explicit rounding (floor(x + 1/2)) and a portable random generator.

Per sample and joint:
- encoder: q -> floor(q n c / 2 pi) counts -> y = counts 2 pi / (n c), c counts per
  motor revolution (quadrature-decoded), seen through the gear ratio n; plus seeded
  Gaussian noise of std ``noise_std_rad``; faults ``encoder_stuck`` (hold the last
  reading) and ``encoder_dropout`` (read 0) override it;
- DAC: clip to +-range, quantize to ``dac_bits`` bits; fault ``dac_saturated`` forces
  its value (default +range);
- optional one-sample computational delay (the command computed at sample k is
  applied from sample k + 1);
- amplifier: its output K_A u is limited to +-``amplifier_limit_v`` (K_A is inside the
  plant model of eq. 48, so it is counted once: the limit is applied to K_A u and
  divided back);
- fault ``load_torque``: an external torque tau [N m] on a joint, entering eq. 48 as
  -tau R_a/(n K_m K_A) volts.

``ideal`` makes the I/O chain transparent: no encoder or DAC quantization, no
noise, no delay, no DAC clipping and no amplifier limit (the plant receives the
controller's output; only the configured faults still act).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

MASK64 = (1 << 64) - 1
FAULT_KINDS = ("encoder_dropout", "encoder_stuck", "load_torque", "dac_saturated")


class SplitMix64:
    """splitmix64 uniform generator and Box-Muller normals (identical in the C runtime)."""

    def __init__(self, seed: int):
        self.s = seed & MASK64

    def next_u64(self) -> int:
        self.s = (self.s + 0x9E3779B97F4A7C15) & MASK64
        z = self.s
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
        return z ^ (z >> 31)

    def uniform(self) -> float:
        """In (0, 1): 53 random bits, offset by half a unit so that log() is finite."""
        return ((self.next_u64() >> 11) + 0.5) * (1.0 / 9007199254740992.0)

    def normal(self) -> float:
        """One standard normal from two uniforms (the cosine branch of Box-Muller)."""
        u1, u2 = self.uniform(), self.uniform()
        return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@dataclass(frozen=True)
class Fault:
    kind: str
    joint: int          # 0-based
    t_start: float
    t_end: float = math.inf
    value: float = math.nan  # N m (load_torque) or V (dac_saturated; nan = +range)

    def active(self, t: float) -> bool:
        return self.t_start <= t < self.t_end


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
    def limited(self) -> bool:
        """The amplifier limits K_A u to +-amplifier_limit_v (not on ideal I/O)."""
        return not self.ideal and math.isfinite(self.amplifier_limit_v)


class ServoIO:
    """State of the I/O chain during one run (held readings, delayed command, RNG)."""

    def __init__(self, s: IOSettings, gear_ratio, K_A, torque_to_volt, channels: int = 3):
        """Per channel (joint): ``gear_ratio`` n, amplifier gain ``K_A`` and ``torque_to_volt``
        [V/(N m)]; each a sequence of ``channels`` values, or one value for all."""
        per = lambda v: [float(x) for x in v] if hasattr(v, "__len__") else [float(v)] * channels  # noqa: E731
        self.s = s
        self.rng = SplitMix64(s.seed)
        self.count_scale = [g * s.encoder_counts_per_rev / (2 * math.pi) for g in per(gear_ratio)]
        self.K_A = per(K_A)
        self.torque_to_volt = per(torque_to_volt)
        if not len(self.count_scale) == len(self.K_A) == len(self.torque_to_volt) == channels:
            raise ValueError(f"servo I/O: expected {channels} values per joint")
        self.levels = float((1 << s.dac_bits) - 1) if s.dac_bits > 0 else 0.0
        self.channels = channels
        self.y_last = [0.0] * channels
        self.u_pending = [0.0] * channels
        self.faults = tuple(s.faults)
        # settings resolved once: the loop runs these every sample
        self._quant_enc = s.quantize and s.encoder_counts_per_rev > 0
        self._noisy, self._noise = s.noisy, s.noise_std_rad
        self._range = s.dac_range_v
        self._clips = s.clips
        self._quant_dac = s.quantize and self.levels > 0
        self._delayed = s.delayed
        self._lim = s.amplifier_limit_v
        self._limited = s.limited
        self._enc_faults = tuple(f for f in self.faults if f.kind in ("encoder_stuck", "encoder_dropout"))
        self._act_faults = tuple(f for f in self.faults if f.kind in ("dac_saturated", "load_torque"))

    def measure(self, q, t: float, y) -> None:
        faults = [f for f in self._enc_faults if f.active(t)] if self._enc_faults else ()
        for j in range(self.channels):
            v = q[j]
            if self._quant_enc:
                scale = self.count_scale[j]
                v = math.floor(v * scale) / scale
            if self._noisy:
                v += self._noise * self.rng.normal()
            for f in faults:
                if f.joint == j:
                    v = self.y_last[j] if f.kind == "encoder_stuck" else 0.0
            y[j] = v
            self.y_last[j] = v

    def actuate(self, u_cmd, t: float, u_plant) -> None:
        """Controller output [V] -> DAC -> (delay) -> amplifier -> plant input [V] (+ load torque)."""
        R, levels, lim = self._range, self.levels, self._lim
        active = [f for f in self._act_faults if f.active(t)] if self._act_faults else ()
        for j in range(self.channels):
            v = u_cmd[j]
            sat = None
            for f in active:
                if f.joint == j and f.kind == "dac_saturated":
                    sat = R if math.isnan(f.value) else f.value
            if sat is not None:
                v = sat
            elif self._clips:
                v = min(max(v, -R), R)
                if self._quant_dac:
                    v = math.floor((v + R) / (2 * R) * levels + 0.5) * (2 * R) / levels - R
            if self._delayed:
                v, self.u_pending[j] = self.u_pending[j], v
            if self._limited:
                K_A = self.K_A[j]
                v = min(max(K_A * v, -lim), lim) / K_A
            for f in active:
                if f.joint == j and f.kind == "load_torque":
                    v -= f.value * self.torque_to_volt[j]
            u_plant[j] = v
