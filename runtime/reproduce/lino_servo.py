"""The PI^nu controller of Lino & Maione in the simulated servo loop of their rig
([L] Section IV: 1 ms sampling, 16-bit D/A, 1024-pulse encoder, DC servo of eq. 10).

The controller is the generated PI^lambda law (``fopid.generated.controller``, family
``PIl`` in feedback mode) with K_p = K_P, T_i = T_C (so K_i = K_I) and lambda = nu,
its s^-nu realised by Maione's approximation discretized by Tustin at the period.
"""
from __future__ import annotations



from ..sim.config import parse_experiment
from ..sim.controllers import JointController, OperatorSpec
from ..sim.loop import Run, run_python
from ..sim.servo_io import IOSettings
from ..design.loop_shaping import PIvDesign

__all__ = ["LINO_IO", "controller_for", "run_servo"]

LINO_IO = IOSettings(dac_bits=16, dac_range_v=10.0, encoder_counts_per_rev=4096, delay=False)


def controller_for(d: PIvDesign, period: float = 1e-3, order: int = 5, center: float = 1.0,
                   gain: float = 1.0, saturation_v: float = 10.0) -> JointController:
    band = (center / 100.0, center * 100.0)
    return JointController("PIl", "feedback", kp=gain * d.K_P, ti=d.T_C, lam=d.nu, u_min=-saturation_v,
                           u_max=saturation_v, operator=OperatorSpec("maione", order=order, band=band))


def run_servo(d: PIvDesign, r: float = 1.0, duration: float = 10.0, period: float = 1e-3, substeps: int = 10,
              order: int = 5, center: float = 1.0, gain: float = 1.0, io: IOSettings = LINO_IO) -> Run:
    """Step response of the PI^nu servo loop: reference r [rad] from rest, as the :class:`Run` of
    one joint that every experiment gives (``run_metrics(run)["joints"][0]`` its figures).

    Runs through the same runtime as every experiment (:func:`fopid.runtime.sim.loop.run_python`)
    on the one-joint model ``lino_servo`` (eq. 10 with this design's K_E, T_E)."""
    c = controller_for(d, period, order, center, gain, io.dac_range_v)
    data = {
        "experiment": {"name": "lino_servo", "model": "lino_servo", "duration": float(duration),
                       "period": float(period), "substeps": int(substeps)},
        "plant": {"K_E": float(d.K_E), "T_E": float(d.T_E)},
        "reference": {"r": float(r), "q0": 0.0},
        "controller": {"family": c.family, "mode": c.mode, "Kp": c.kp, "Ti": c.ti, "lam": c.lam,
                       "saturation_v": c.u_max,
                       "operator": {"method": c.operator.method, "order": c.operator.order,
                                    "band": list(c.operator.band)}},
        "io": {"ideal": io.ideal, "dac_bits": io.dac_bits, "dac_range_v": io.dac_range_v,
               "encoder_counts_per_rev": io.encoder_counts_per_rev, "delay": io.delay,
               "noise_std_rad": io.noise_std_rad, "seed": io.seed, "joint_limits_rad": [[-1e3, 1e3]]},
    }
    return run_python(parse_experiment(data))
