"""Friction with exact stiction in the plant (docs/friction.md): analytic references for the servo
(steady velocity, coasting stop, breakaway of a ramp, the friction's dissipated energy), exact
sticking, a P loop that stops within its dead band, the coupled holding force of the manipulator
against numpy, the three loops bit for bit, and the config's errors."""
from __future__ import annotations

import math
import re

import numpy as np
import pytest

from fopid.runtime import load_model
from fopid.runtime.sim.config import ConfigError, parse_experiment
from fopid.runtime.sim.kernel import run_kernel
from fopid.runtime.sim.loop import run_python

SERVO = load_model("lino_servo")
ARM = load_model("rojas3dof")
K_E, T_E = SERVO.DEFAULTS["K_E"], SERVO.DEFAULTS["T_E"]  # eq. 10: (T_E/K_E) w' + w/K_E = u - f [V]
H = 1e-3


def servo_config(**over):
    data = {"experiment": {"name": "fr", "model": "lino_servo", "duration": 2.0, "period": H, "substeps": 2},
            "reference": {"r": 1.0},
            "controller": {"family": "P", "Kp": 2.0, "saturation_v": 10.0},
            "io": {"ideal": True}}
    for k, v in over.items():
        data.setdefault(k, {}).update(v)
    return data


def test_steady_velocity_under_constant_input_is_k_times_the_input_above_coulomb():
    # omega = K_E (u - F_c) without viscous friction of its own; with b_v: (1/K_E + b_v) omega = u - F_c
    for b_v in (0.0, 0.3):
        fr = SERVO.friction_vector(coulomb_v=0.5, static_v=0.8, stribeck_rad_s=0.05, viscous_v_s_per_rad=b_v)
        x = np.zeros(2)
        for _ in range(3000):  # 3 s = 38 T_E
            x = SERVO.plant_step(x, [2.0], H, 2, friction=fr)
        assert x[1] == pytest.approx((2.0 - 0.5) / (1 / K_E + b_v), rel=1e-9)


def test_a_joint_below_breakaway_stays_exactly_at_rest():
    fr = SERVO.friction_vector(coulomb_v=0.5, static_v=0.8)
    x = np.array([0.3, 0.0])
    for u in np.linspace(-0.8, 0.8, 401):  # |u| <= F_s: held
        x = SERVO.plant_step(x, [u], H, 2, friction=fr)
        assert x[1] == 0.0 and x[0] == 0.3
    # the arm under gravity, every joint held by its static friction: nothing moves, to the bit
    q0 = np.array([0.2, 0.6, -0.4])
    fr = ARM.friction_vector(coulomb_v=0.05, static_v=0.2)
    x = np.r_[q0, 0.0, 0.0, 0.0]
    for _ in range(200):
        x = ARM.plant_step(x, [0.1, -0.1, 0.1], H, 2, friction=fr)
    assert (x == np.r_[q0, 0.0, 0.0, 0.0]).all()


def test_breakaway_of_a_ramp_is_the_first_period_whose_input_exceeds_static_friction():
    F_s = F_c = 0.8
    fr = SERVO.friction_vector(coulomb_v=F_c, static_v=F_s)
    x, rate = np.zeros(2), 1.3  # u_k = 1.3 V/s * k T (zero-order hold)
    k_star = math.floor(F_s / (rate * H)) + 1  # the first k with u_k > F_s: 616
    for k in range(k_star + 1):
        u = rate * k * H
        x_new = SERVO.plant_step(x, [u], H, 2, friction=fr)
        if k < k_star:
            assert x_new[1] == 0.0 and x_new[0] == 0.0, k
        x = x_new
    # the first moving period from rest: w(T) = K_E (u - F_c) (1 - exp(-T/T_E)), F_s = F_c
    assert x[1] == pytest.approx(K_E * (rate * k_star * H - F_c) * (1 - math.exp(-H / T_E)), rel=1e-8)


def test_coasting_stops_at_the_analytic_instant_and_position_and_then_stays():
    # J w' = -B w - F_c (J = T_E/K_E, B = 1/K_E): w = (w0 + F_c/B) e^{-t/T_E} - F_c/B until it is 0
    F_c, w0 = 0.6, 5.0
    B = 1 / K_E
    t_stop = T_E * math.log(1 + B * w0 / F_c)
    q_stop = (w0 + F_c / B) * T_E * (1 - math.exp(-t_stop / T_E)) - F_c / B * t_stop
    fr = SERVO.friction_vector(coulomb_v=F_c)
    x, t = np.array([0.0, w0]), 0.0
    while x[1] != 0.0:
        x = SERVO.plant_step(x, [0.0], H, 2, friction=fr)
        t += H
    assert t - H < t_stop <= t + 1e-12  # it stopped within the period that holds t_stop
    assert x[0] == pytest.approx(q_stop, abs=1e-10)  # the zero crossing located, not stepped over
    for _ in range(100):
        x = SERVO.plant_step(x, [0.0], H, 2, friction=fr)
    assert x[1] == 0.0 and x[0] == pytest.approx(q_stop, abs=1e-10)


def test_friction_dissipates_what_the_energy_balance_leaves_over():
    # E(0) - E(t) = int B w^2 dt + W_f with W_f = int f w dt >= 0; pure Coulomb: W_f = F_c * distance
    F_c, w0, h = 0.6, 5.0, 1e-4
    fr = SERVO.friction_vector(coulomb_v=F_c)
    x = np.array([0.0, w0])
    ws = [w0]
    for _ in range(5000):
        x = SERVO.plant_step(x, [0.0], h, 4, friction=fr)
        ws.append(x[1])
    ws = np.array(ws)
    E = lambda w: SERVO.energy([0.0], [w])[0]  # noqa: E731
    viscous = np.sum((ws[:-1] ** 2 + 4 * ((ws[:-1] + ws[1:]) / 2) ** 2 + ws[1:] ** 2) / 6) * h / K_E  # ~Simpson
    W_f = E(w0) - E(x[1]) - viscous
    assert W_f > 0
    assert W_f == pytest.approx(F_c * x[0], rel=2e-4)


def _hold_numpy(m, x, u, stuck, f_sliding):
    """The holding forces of the stuck joints, independently: M qdd = u - P qd - d - f with qdd = 0 on the
    stuck joints (the generated M, P, d in input units, numpy's solve for the free joints)."""
    n = m.n_joints
    q, qd = x[:n], x[n:2 * n]
    rhs = np.asarray(u) - m.coriolis_matrix(q, qd) @ qd - m.gravity_vector(q) - f_sliding
    M = m.mass_matrix(q)
    free = [i for i in range(n) if i not in stuck]
    qdd = np.zeros(n)
    qdd[free] = np.linalg.solve(M[np.ix_(free, free)], rhs[free])
    return (rhs - M @ qdd)[stuck]


def test_a_stuck_joint_is_held_while_the_others_move_and_breaks_away_when_the_hold_exceeds_static():
    # joint 2 (arm) stuck while joint 3 (forearm) swings: its holding force changes with the forearm's
    # pose and acceleration; computed again in numpy from the generated M, P, d
    q0 = np.array([0.0, 0.3, 0.5])
    u = np.array([0.0, 0.02, 0.5])
    big = ARM.friction_vector(coulomb_v=[0.0, 0.9, 0.0], static_v=[0.0, 1.0, 0.0])
    xs = [np.r_[q0, 0.0, 0.0, 0.0]]
    for _ in range(300):
        xs.append(ARM.plant_step(xs[-1], u, H, 2, friction=big))
    xs = np.array(xs)
    assert (xs[:, 4] == 0.0).all() and (xs[:, 1] == 0.3).all() and abs(xs[-1, 5]) > 0.5
    holds = np.array([_hold_numpy(ARM, x, u, [1], 0.0)[0] for x in xs])
    for x, h in zip(xs[::30], holds[::30]):
        _, hk = ARM.friction_dynamics(x, u, np.zeros(3), [1.0, 0.0, 1.0])  # joints 1 and 3 frictionless
        assert hk[1] == pytest.approx(h, rel=1e-9, abs=1e-12)
    a = np.abs(holds)
    assert a.max() > 1.5 * a[0]
    F_s = 0.5 * (a[0] + a.max())
    k = int(np.flatnonzero(a > F_s)[0])  # the hold exceeds F_s between samples k - 1 and k
    fr = ARM.friction_vector(coulomb_v=[0.0, 0.5 * F_s, 0.0], static_v=[0.0, F_s, 0.0])
    x = xs[0]
    for i in range(k):
        x = ARM.plant_step(x, u, H, 2, friction=fr)
        if i < k - 1:
            assert (x == xs[i + 1]).all(), i
    assert x[4] != 0.0 and np.sign(x[4]) == np.sign(holds[k])


def test_a_p_loop_stops_within_its_dead_band_and_then_stays_exactly_still():
    F_c, F_s, Kp = 0.4, 0.5, 20.0  # underdamped: it overshoots, its velocity reaches zero, it sticks
    ex = parse_experiment(servo_config(controller={"Kp": Kp}, friction={"coulomb_v": F_c, "static_v": F_s}))
    run = run_python(ex)
    qd = run.qd[:, 0]
    moving = np.flatnonzero(qd != 0.0)
    assert moving.size > 100  # it broke away and moved
    last = moving[-1] + 1
    assert last < run.t.size - 200  # stopped well before the end, and then:
    assert (qd[last:] == 0.0).all() and (run.q[last:, 0] == run.q[last, 0]).all()
    e = 1.0 - run.q[last, 0]
    assert abs(Kp * e) <= F_s and abs(e) > 1e-3  # held by static friction off the reference


@pytest.mark.parametrize("inductance", [False, True])
def test_the_three_loops_agree_bit_for_bit_with_friction(inductance):
    from fopid.runtime.sim.c_runtime import run_c

    data = {"experiment": {"name": "frarm", "duration": 0.4, "period": H, "substeps": 2, "inductance": inductance},
            "reference": {"r": [0.3, 0.4, -0.2], "q0": [0.0, 0.1, 0.0]},
            "controller": {"family": "PID", "Kp": [20.0, 25.0, 30.0], "Ti": 0.5, "Td": 0.01},
            "io": {"ideal": False},
            "friction": {"coulomb_v": [0.3, 0.5, 0.4], "static_v": [0.5, 0.7, 0.6], "stribeck_rad_s": 0.05,
                         "viscous_v_s_per_rad": [0.01, 0.0, 0.02]}}
    ex = parse_experiment(data)
    a, b, c = run_python(ex), run_kernel(ex), run_c(ex)
    assert (a.qd == 0.0).sum() > 10  # sticking happened
    for x, y in ((a, b), (a, c)):
        for k in ("q", "qd", "y", "u", "ua"):
            np.testing.assert_array_equal(getattr(x, k), getattr(y, k), err_msg=k)
    from fopid.runtime.sim.batch import run_batch
    from fopid.runtime.sim.metrics import HUNTING_KEYS, run_metrics

    m = run_metrics(b)  # the batch keeps no samples: its figures are all but the hunting ones (of the samples)
    for j in m["joints"]:
        for k in HUNTING_KEYS:
            j.pop(k)
    assert run_batch([ex]).run_metrics(0) == m


def test_zero_friction_is_the_frictionless_step_bit_for_bit():
    x, u = np.array([0.1, -0.2, 0.3, 1.0, -2.0, 0.5]), np.array([1.0, -2.0, 3.0])
    zero = ARM.friction_vector(stribeck_rad_s=0.3)
    np.testing.assert_array_equal(ARM.plant_step(x, u, H, 2, friction=zero), ARM.plant_step(x, u, H, 2))
    ex = parse_experiment(servo_config())
    assert not ex.friction.active and ex.friction.coulomb_v == (0.0,)


@pytest.mark.parametrize("friction, message", [
    ({"coulomb_v": -0.1}, "friction.coulomb_v: -0.1 is out of range"),
    ({"coulomb_v": [0.2, 0.1, -0.1]}, "friction.coulomb_v[2]: -0.1 is out of range"),
    ({"coulomb_v": 0.5, "static_v": [0.5, 0.6, 0.4]}, "friction.static_v[2]: 0.4 V is below coulomb_v[2] = 0.5"),
    ({"stribeck_rad_s": 0.0}, "friction.stribeck_rad_s: 0.0 is out of range; allowed: 0 < value"),
    ({"coulomb_v": [0.1, 0.2]}, "friction.coulomb_v: expected a list of 3"),
    ({"coulomb": 0.1}, "friction.coulomb: unknown key"),
])
def test_bad_friction_names_the_key(friction, message):
    with pytest.raises(ConfigError) as err:
        parse_experiment({"experiment": {"name": "bad"}, "friction": friction})
    assert str(err.value).startswith(message), str(err.value)


def test_a_sweep_varies_one_joints_friction(tmp_path):
    import tomli_w

    from fopid.runtime.sim.batch import run_batch
    from fopid.runtime.sweep.runner import Sweep

    (tmp_path / "base.toml").write_bytes(tomli_w.dumps(servo_config(controller={"Kp": 20.0})).encode())
    (tmp_path / "sweep.toml").write_text('[sweep]\nbase = "base.toml"\n[[sweep.vary]]\npath = "friction.coulomb_v[0]"\n'
                                         'values = [0.0, 0.3, 0.6]\n')
    sw = Sweep(tmp_path / "sweep.toml")
    exs = [sw.experiment(i) for i in range(sw.n_runs)]
    assert [e.friction.coulomb_v for e in exs] == [(0.0,), (0.3,), (0.6,)]
    assert [e.friction.static_v for e in exs] == [(0.0,), (0.3,), (0.6,)]  # static_v defaults to coulomb_v
    res = run_batch(exs)
    # more friction, more steady-state error of the P loop (it sticks further from r), within F_s/Kp
    sse = [abs(res.run_metrics(i)["joints"][0]["steady_state_error_rad"]) for i in range(3)]
    assert sse[0] < 1e-5 < sse[1] <= 0.3 / 20.0 + 1e-12 and sse[2] <= 0.6 / 20.0 + 1e-12


def test_a_model_file_gives_friction_defaults_and_refuses_bad_ones(tmp_path):
    from fopid.derive.generators.chain import friction_defaults
    from fopid.derive.model_reader import load
    from fopid.derive.sources.model_file import ModelError

    src = (load.__globals__["Path"](__file__).resolve().parents[2] / "models" / "lino_servo.toml").read_text()
    src = src.replace('name = "lino_servo"', 'name = "servo_fr"')
    path = tmp_path / "servo_fr.toml"
    path.write_text(src + "\n[friction]\ncoulomb_v = 0.2\nstatic_v = [0.3]\n")
    assert friction_defaults(load(path)) == {"coulomb_v": [0.2], "static_v": [0.3], "stribeck_rad_s": [None],
                                             "viscous_v_s_per_rad": [0.0]}
    for table, message in (("static_v = 0.1\ncoulomb_v = 0.2", "friction.static_v[0]: 0.1 is below coulomb_v[0] = 0.2"),
                           ("coulomb_v = [0.1, 0.2]", "friction.coulomb_v: expected 1 values"),
                           ("stribeck_rad_s = -1", "friction.stribeck_rad_s[0]: -1 is out of range")):
        path.write_text(src + "\n[friction]\n" + table + "\n")
        with pytest.raises(ModelError, match=re.escape(message)):
            load(path)


@pytest.mark.parametrize("bake", [False, True])
@pytest.mark.slow
def test_the_exported_plant_steps_with_friction_as_fopid_does(tmp_path, bake):
    import tomli_w

    from fopid.runtime.export.plant import export_plant

    cfg = servo_config(friction={"coulomb_v": 0.5, "static_v": 0.8, "stribeck_rad_s": 0.1,
                                 "viscous_v_s_per_rad": 0.05})
    (tmp_path / "fr.toml").write_bytes(tomli_w.dumps(cfg).encode())
    r = export_plant(tmp_path / "fr.toml", tmp_path / "plant", prefix="hil_", bake_params=bake)
    assert "PASS" in r["test"]  # 20 steps replayed against fopid's plant_step_friction
    c = (tmp_path / "plant" / "hil_plant.c").read_text()
    assert "HIL_PLANT_FRICTION" in c and "hil_plant_k_plant_step_friction" in c
    assert "static_v = [0.8]" in (tmp_path / "plant" / "README.md").read_text()


def test_with_inductance_the_held_joint_balances_the_input_in_volts():
    # x = (q, qd, i_a): once the current settles (L/R of ms), a held joint's holding force is the
    # voltage that balances it, u - d(q), as without inductance; below F_s nothing moves, above it does
    assert ARM.HAS_INDUCTANCE
    q0 = np.array([0.2, 0.6, -0.4])
    u = np.array([0.3, 0.2, -0.25])
    fr = ARM.friction_vector(coulomb_v=0.3, static_v=0.5)
    x = np.r_[q0, np.zeros(6)]
    for _ in range(300):
        x = ARM.plant_step(x, u, H, 2, friction=fr, inductance=True)
    assert (x[:6] == np.r_[q0, 0.0, 0.0, 0.0]).all()
    _, hold = ARM.friction_dynamics(x, u, np.zeros(3), np.zeros(3), inductance=True)
    np.testing.assert_allclose(hold, u - ARM.gravity_vector(q0), rtol=1e-9)
    x = ARM.plant_step(x, [0.6, 0.0, 0.0], H, 2, friction=fr, inductance=True)  # joint 1 past F_s = 0.5 V ...
    for _ in range(20):
        x = ARM.plant_step(x, [0.6, 0.0, 0.0], H, 2, friction=fr, inductance=True)
    assert x[3] > 0.0  # ... breaks away once its current has risen
