"""Gear backlash (docs/backlash.md): the two-inertia joint's dead band and lost motion measured on the
generated plant against the definition (total dead band ``gear.backlash_rad`` = 2b between the motor and
the link side), the steady deflection against its analytic value, the three loops equal to the bit, and
the refused settings. The joint: tests/sim/data/geared_joint.toml (no gravity torque; the link's own
damping b_l = 0.5 N m s/rad; motor side n^2 J_m = 0.025 kg m^2, link 0.05 kg m^2)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fopid.runtime.sim.batch import run_batch
from fopid.runtime.sim.config import ConfigError, parse_experiment
from fopid.runtime.sim.drive import initial_state, plant_vector, resolve, rk4_stable, variant
from fopid.runtime.sim.kernel import run_kernel
from fopid.runtime.sim.loop import run_python
from fopid.runtime.sim.metrics import run_metrics

JOINT = str(Path(__file__).parent / "data" / "geared_joint.toml")
BACKLASH = 0.02  # rad: b = 0.01
# the joint's constants (geared_joint.toml), for the analytic references
GAIN = 50 * 0.05 * 1 / 2           # n K_m K_A / R_a [N m/V]
D_MOTOR = 50**2 * (1e-6 + 0.05 * 0.05 / 2)  # n^2 (B_m + K_m K_b / R_a) [N m s/rad]
B_LINK = 0.5


def experiment(**tables):
    data = {"experiment": {"model": JOINT, "duration": 0.2}, "gear": {"backlash_rad": BACKLASH},
            "io": {"ideal": True}}
    for k, v in tables.items():
        data[k] = {**data.get(k, {}), **v}
    return parse_experiment(data)


def simulate(ex, x0, u, periods, period=1e-4):
    """Open-loop states after each period of the generated drive plant (input u [V] held)."""
    _, sfx = variant(ex)
    step = getattr(ex.model._ext(), "plant_step" + sfx)
    p = plant_vector(ex)
    x, out = np.array(x0, dtype=float), np.empty((periods + 1, len(x0)))
    out[0] = x
    for k in range(periods):
        xn = np.empty_like(x)
        step(x, np.array([u]), p, period, 2, xn)
        x = out[k + 1] = xn
    return out


def test_the_dead_band_is_the_motor_travel_with_the_link_exactly_still():
    """A slow reversal from rest on the forward flank (theta - q = +b): the link stays exactly still
    (q and qd are 0.0 to the bit) while the motor crosses the gap, and starts only after 2b of motor travel."""
    ex = experiment()
    assert variant(ex) == (4, "_drive")
    b = BACKLASH / 2
    x0 = [0.0, 0.0, b, 0.0]  # q, qd, theta, omega
    xs = simulate(ex, x0, -0.5, 3000)
    moving = np.flatnonzero((xs[:, 0] != 0.0) | (xs[:, 1] != 0.0))
    assert moving.size, "the link never moved"
    first = moving[0]
    # still to the bit while the motor was inside the gap
    assert np.all(xs[:first, 0] == 0.0) and np.all(xs[:first, 1] == 0.0)
    travel = b - xs[first - 1, 2]  # motor travel [rad] with the link still
    travel_per_period = abs(xs[first, 2] - xs[first - 1, 2])
    assert BACKLASH - travel_per_period <= travel <= BACKLASH + 1e-12
    assert xs[first, 2] - xs[first, 0] < -b  # the link moves once the motor is past the far flank
    assert travel > 10 * travel_per_period  # slow: the gap takes many periods


def test_from_the_middle_of_the_gap_the_first_engagement_takes_b():
    ex = experiment()
    xs = simulate(ex, initial_state(ex), 0.5, 3000)
    first = np.flatnonzero(xs[:, 0] != 0.0)[0]
    assert np.all(xs[:first, 1] == 0.0)
    assert BACKLASH / 2 - abs(xs[first, 2] - xs[first - 1, 2]) <= xs[first - 1, 2] <= BACKLASH / 2


def test_lost_motion_on_reversal_is_the_dead_band_plus_the_contact_deflection():
    """Driven steadily forward, then backward: at steady speed v the contact carries the link's damping
    torque b_l v, so theta - q = +-(b + b_l v / k); v = K u / (D_motor + b_l). Lost motion between the two
    directions: 2 (b + b_l v / k)."""
    ex = experiment()
    k = resolve(ex).stiffness[0]
    u = 2.0
    v = GAIN * u / (D_MOTOR + B_LINK)
    fwd = simulate(ex, initial_state(ex), u, 6000)  # 0.6 s: 30 mechanical time constants (0.075/3.6 s)
    bwd = simulate(ex, fwd[-1], -u, 6000)
    b = BACKLASH / 2
    assert fwd[-1, 1] == pytest.approx(v, rel=1e-6)
    assert bwd[-1, 1] == pytest.approx(-v, rel=1e-6)
    d_fwd, d_bwd = fwd[-1, 2] - fwd[-1, 0], bwd[-1, 2] - bwd[-1, 0]
    assert d_fwd == pytest.approx(b + B_LINK * v / k, rel=1e-6)
    assert d_bwd == pytest.approx(-(b + B_LINK * v / k), rel=1e-6)
    assert d_fwd - d_bwd == pytest.approx(BACKLASH + 2 * B_LINK * v / k, rel=1e-6)


def test_a_rigid_joint_of_the_drive_variant_keeps_its_motor_side_on_the_link():
    """backlash 0 on a joint of a drive-variant run: theta = q and omega = qd to the bit."""
    data = {"experiment": {"model": "rojas3dof", "duration": 0.05}, "gear": {"backlash_rad": [0.01, 0.0, 0.0]}}
    ex = parse_experiment(data)
    run = run_python(ex)
    assert resolve(ex).geared == (1.0, 0.0, 0.0)
    _, sfx = variant(ex)
    x = initial_state(ex)
    x[:3] = [0.1, 0.2, -0.3]
    x[6:9] = x[:3]
    xs = np.empty(12)
    ex.model._ext().plant_step_drive(x, np.array([1.0, -2.0, 3.0]), plant_vector(ex), 1e-3, 2, xs)
    assert np.array_equal(xs[7:9], xs[1:3]) and np.array_equal(xs[10:12], xs[4:6])
    assert run.stopped is None


@pytest.mark.parametrize("extra", [
    {},
    {"io": {"ideal": False, "encoder_side": "link", "noise_std_rad": 1e-4, "delay": True},
     "experiment": {"inductance": True}},
    {"io": {"ideal": False, "amplifier_dead_zone_v": 0.05, "amplifier_current_limit_a": 0.5},
     "experiment": {"inductance": True}},
])
def test_the_three_loops_are_equal_to_the_bit_with_backlash(extra):
    from fopid.runtime.sim.c_runtime import run_c

    ex = experiment(controller={"family": "PID", "Kp": 20.0, "Ti": 0.5, "Td": 0.02},
                    reference={"r": 0.3}, **{k: v for k, v in extra.items()})
    a, b, c = run_python(ex), run_kernel(ex), run_c(ex)
    assert a.stopped is None and len(a.t) == ex.samples + 1
    for name in ("q", "qd", "y", "u", "ua"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
        assert np.array_equal(getattr(a, name), getattr(c, name)), name
    assert run_batch([ex]).run_metrics(0) == run_metrics(b)
    rigid = experiment(gear={"backlash_rad": 0.0}, controller={"family": "PID", "Kp": 20.0, "Ti": 0.5, "Td": 0.02},
                       reference={"r": 0.3}, **{k: v for k, v in extra.items()})
    assert not np.array_equal(run_python(rigid).q, a.q)  # the backlash changes the run


def test_motor_side_encoders_read_the_motor():
    """With encoders on the motor side a P loop puts the motor at r; the link ends within the dead band."""
    ex = experiment(controller={"family": "PD", "Kp": 30.0, "Td": 0.02}, reference={"r": 0.3},
                    experiment={"duration": 1.0})
    run = run_python(ex)
    assert abs(run.y[-1, 0] - 0.3) < 2e-3  # the measured (motor) position reached r
    assert abs(run.q[-1, 0] - run.y[-1, 0]) <= BACKLASH / 2 + 1e-3
    assert not np.array_equal(run.y[:, 0], run.q[:, 0])  # it read the motor, not the link


def test_backlash_zero_is_todays_plant():
    ex = experiment(gear={"backlash_rad": 0.0})
    assert ex.drive is None and variant(ex) == (2, "")


def test_the_default_contact_is_inside_rk4s_region_with_margin():
    ex = experiment()
    h = ex.period / ex.substeps
    jm, jl = 0.025, 0.05
    j_red = jm * jl / (jm + jl)
    k, c = resolve(ex).stiffness[0], resolve(ex).damping[0]
    assert k == pytest.approx(j_red * (0.5 / h) ** 2)
    lam = np.roots([j_red, c, k])
    assert all(rk4_stable(2.5 * h * lm) for lm in lam)  # 2.5x the default frequency is still stable


@pytest.mark.parametrize("tables, key", [
    ({"gear": {"backlash_rad": -0.01}}, "gear.backlash_rad"),
    ({"gear": {"backlash_rad": [-0.01]}}, "gear.backlash_rad[0]"),
    ({"gear": {"contact_stiffness": 1e9}}, "gear.contact_stiffness[0]"),
    ({"gear": {"contact_damping": 1e5}}, "gear.contact_damping[0]"),
    ({"gear": {"motor_inertia": 0.2}}, "gear.motor_inertia[0]"),
    ({"gear": {"backlash_rad": 0.0, "contact_stiffness": 1e4}}, "gear.contact_stiffness"),
    ({"io": {"encoder_side": "shaft"}}, "io.encoder_side"),
    ({"gear": {"backlash_rad": 0.7}}, "gear.backlash_rad"),
])
def test_bad_gear_settings_are_refused_naming_the_key(tables, key):
    with pytest.raises(ConfigError) as exc:
        experiment(**tables)
    msg = str(exc.value)
    assert msg.startswith(key + ":") and "\n" not in msg, msg
    assert any(w in msg for w in ("allowed", "remove it", "should be 'motor' or 'link'")), msg


@pytest.mark.parametrize("damping", [None, 1.0])
def test_a_stiffness_rk4_cannot_integrate_names_the_substeps_and_the_largest_that_works(damping):
    gear = {} if damping is None else {"contact_damping": damping}
    with pytest.raises(ConfigError) as exc:
        experiment(gear={"contact_stiffness": 1e9, **gear})
    msg = str(exc.value)
    assert "experiment.substeps" in msg and "cannot integrate" in msg
    k_max = float(msg.split("contact_stiffness <= ")[1].split(" ")[0])
    if damping is not None:  # nearly undamped: RK4's limit on the imaginary axis, |lambda| h = 2 sqrt(2)
        j_red = 0.025 * 0.05 / 0.075
        assert k_max == pytest.approx(j_red * (2 * np.sqrt(2) / 5e-4) ** 2, rel=0.02)
    experiment(gear={"contact_stiffness": 0.999 * k_max, **gear})  # the bound it names is accepted
    with pytest.raises(ConfigError):
        experiment(gear={"contact_stiffness": 1.01 * k_max, **gear})
    experiment(gear={"contact_stiffness": 1e9, **gear}, experiment={"substeps": 200})  # more substeps: accepted


def test_a_model_whose_inertia_is_all_rotor_needs_the_motor_inertia():
    data = {"experiment": {"model": "lino_servo"}, "gear": {"backlash_rad": 0.01}}
    with pytest.raises(ConfigError, match=r"^gear\.motor_inertia\[0\]: .*allowed: 0 < value <"):
        parse_experiment(data)
    from fopid.runtime import load_model

    m = load_model("lino_servo")
    total = float(m.motor_inertia()[0])
    ex = parse_experiment({**data, "gear": {"backlash_rad": 0.01, "motor_inertia": total / 2}})
    assert resolve(ex).motor_inertia == (total / 2,)


def test_the_defaults_follow_a_runs_own_parameters():
    """A sweep or a fit changes the parameters of a validated experiment: the motor-side inertia and the
    default contact follow them (n^2 J_m with J_m doubled; k from the new reduced inertia)."""
    from dataclasses import replace

    ex = experiment()
    ex2 = replace(ex, params={**ex.params, "J_m": 2e-5})
    jm, jl = 50**2 * 2e-5, 0.05
    assert resolve(ex2).motor_inertia == pytest.approx((jm,))
    h = ex.period / ex.substeps
    assert resolve(ex2).stiffness[0] == pytest.approx(jm * jl / (jm + jl) * (0.5 / h) ** 2)
    m = ex.model
    at = len(m.PARAMETER_NAMES) + m.DRIVE_FIELDS.index("motor_inertia") * m.n_joints
    assert plant_vector(ex2)[at] == pytest.approx(jm) and plant_vector(ex)[at] == pytest.approx(50**2 * 1e-5)


def test_the_plant_export_refuses_backlash(tmp_path):
    from fopid.runtime.export.controller import ExportError
    from fopid.runtime.export.plant import export_plant

    cfg = tmp_path / "geared.toml"
    cfg.write_text(f'[experiment]\nmodel = "{JOINT}"\n[gear]\nbacklash_rad = 0.01\n')
    with pytest.raises(ExportError, match=r"^gear\.backlash_rad: the plant export covers the rigid model"):
        export_plant(cfg, tmp_path / "out")


def test_a_drive_with_friction_is_refused_for_now():
    """The drive variant has no friction model: with friction on, backlash is refused naming the key
    (config.py passes whether [friction] is on)."""
    from types import SimpleNamespace

    from fopid.runtime import load_model
    from fopid.runtime.sim.drive import drive_spec

    gear = SimpleNamespace(backlash_rad=[0.01], motor_inertia=None, contact_stiffness=None, contact_damping=None)
    io = SimpleNamespace(amplifier_current_limit_a=None, ideal=False, encoder_side="motor")
    m = load_model(JOINT)
    assert drive_spec(m, gear, io, False) is not None
    with pytest.raises(ValueError, match=r"^gear\.backlash_rad: .*friction\.coulomb_v.*\[friction\].*"
                                         r"stiction is solved on the rigid plant only"):
        drive_spec(m, gear, io, False, friction=True)
    assert drive_spec(m, SimpleNamespace(**{**vars(gear), "backlash_rad": [0.0]}), io, False, friction=True) is None


@pytest.mark.parametrize("tables, key", [
    ({}, "gear.backlash_rad"),
    ({"gear": {"backlash_rad": 0.0}, "experiment": {"inductance": True},
      "io": {"ideal": False, "amplifier_current_limit_a": 2.0}}, "io.amplifier_current_limit_a"),
])
def test_a_config_with_a_drive_and_friction_is_one_line_naming_both(tables, key):
    """Through the config: the drive key that selects the drive variant, and the friction's keys."""
    with pytest.raises(ConfigError) as err:
        experiment(friction={"coulomb_v": 0.1}, **tables)
    msg = str(err.value)
    assert msg.startswith(key + ": ") and "friction.coulomb_v" in msg and "\n" not in msg, msg
    experiment(**tables)  # without friction: the drive runs


@pytest.mark.parametrize("side, ratio", [("motor", 50.0), ("link", 1.0)])
def test_the_encoders_count_per_motor_or_per_link_revolution(side, ratio):
    """Rigid joint: y = floor(q n c / 2 pi) 2 pi / (n c) on the motor shaft, n = 1 on the link (c = 4096)."""
    ex = experiment(gear={"backlash_rad": 0.0}, io={"ideal": False, "encoder_side": side},
                    controller={"family": "PD", "Kp": 20.0, "Td": 0.02}, reference={"r": 0.3})
    run = run_python(ex)
    scale = ratio * 4096 / (2 * np.pi)
    np.testing.assert_array_equal(run.y[:, 0], np.floor(run.q[:, 0] * scale) / scale)
