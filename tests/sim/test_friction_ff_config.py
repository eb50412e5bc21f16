"""``controller.friction_compensation = true`` (or a table without ``coulomb_v``): the feedforward's F_c is
the plant's ``[friction].coulomb_v``, the model file's defaults included (docs/controllers.md,
docs/friction.md). It must equal the explicit table with the same numbers bit for bit, follow a sweep of
the friction, and be refused, naming both keys, where there is no friction to compensate."""
from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import numpy as np
import pytest

from fopid.runtime.sim.config import ConfigError, parse_experiment, with_controller
from fopid.runtime.sim.controllers import FrictionCompensation
from fopid.runtime.sim.kernel import run_kernel
from fopid.runtime.sim.loop import run_python

ROOT = Path(__file__).resolve().parents[2]


def friction_config(duration: float = 0.3) -> dict:
    data = tomllib.loads((ROOT / "configs" / "rojas_fopd_friction.toml").read_text())
    data["experiment"]["duration"] = duration
    return data


def with_ff(data: dict, table) -> dict:
    out = copy.deepcopy(data)
    out["controller"]["friction_compensation"] = table
    return out


def test_true_is_the_explicit_table_of_the_configs_coulomb_friction_bit_for_bit():
    data = friction_config()
    fc = [data["friction"]["coulomb_v"]] * 3  # the file's one number for every joint, read here, not by fopid
    auto, table = parse_experiment(with_ff(data, True)), parse_experiment(with_ff(data, {"coulomb_v": fc}))
    # the documented defaults: v_eps = 0.01 rad/s, no error term
    assert [jc.friction for jc in auto.joints] == [FrictionCompensation(v, 0.01, None) for v in fc]
    assert auto.joints == table.joints
    a, b = run_python(auto), run_python(table)
    for k in ("u", "q", "y"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
    np.testing.assert_array_equal(run_kernel(auto).u, a.u)


def test_a_table_without_coulomb_v_takes_the_friction_and_keeps_its_other_keys():
    data = friction_config()
    data["friction"]["coulomb_v"] = [0.31, 0.0, 0.27]  # joint 2 without Coulomb friction: u_ff = 0 there
    data["friction"]["static_v"] = [0.4, 0.1, 0.3]
    keys = {"velocity_rad_s": [0.02, 0.03, 0.04], "error_time_s": 0.01}
    auto = parse_experiment(with_ff(data, keys))
    table = parse_experiment(with_ff(data, {"coulomb_v": [0.31, 0.0, 0.27], **keys}))
    assert auto.joints == table.joints
    assert [jc.friction.coulomb_v for jc in auto.joints] == [0.31, 0.0, 0.27]  # static_v is not used
    a, b = run_python(auto), run_python(table)
    np.testing.assert_array_equal(a.u, b.u)
    assert not np.array_equal(a.u, run_python(parse_experiment(data)).u)  # the feedforward acts


def test_a_candidate_of_a_search_takes_the_experiments_friction():
    data = friction_config()
    ex = parse_experiment(data)
    ctl = copy.deepcopy(data["controller"])
    ctl["friction_compensation"] = {"error_time_s": 0.02}
    cand = with_controller(ex, ctl)
    assert [jc.friction for jc in cand.joints] == [FrictionCompensation(data["friction"]["coulomb_v"], 0.01, 0.02)] * 3


def test_a_sweep_of_the_friction_moves_the_feedforward_with_it(tmp_path):
    import tomli_w

    from fopid.runtime.sweep.runner import Sweep

    data = friction_config()
    data["experiment"]["model"] = "rojas3dof"
    (tmp_path / "base.toml").write_bytes(tomli_w.dumps(with_ff(data, True)).encode())
    (tmp_path / "sweep.toml").write_text('[sweep]\nbase = "base.toml"\n[[sweep.vary]]\npath = "friction.coulomb_v[1]"\n'
                                         'values = [0.05, 0.09]\n')
    sw = Sweep(tmp_path / "sweep.toml")
    got = [[jc.friction.coulomb_v for jc in sw.experiment(i).joints] for i in range(sw.n_runs)]
    c = [data["friction"]["coulomb_v"]] * 3
    assert got == [[c[0], 0.05, c[2]], [c[0], 0.09, c[2]]]


def test_the_model_files_friction_defaults_are_used_and_a_config_overrides_them(tmp_path):
    src = (ROOT / "models" / "lino_servo.toml").read_text().replace('name = "lino_servo"', 'name = "servo_ffd"')
    (tmp_path / "servo_ffd.toml").write_text(src + "\n[friction]\ncoulomb_v = 0.2\nstatic_v = 0.3\n")
    data = {"experiment": {"name": "ffd", "model": "servo_ffd.toml", "duration": 0.2, "period": 1e-3},
            "reference": {"r": 1.0}, "controller": {"family": "P", "Kp": 2.0, "friction_compensation": True}}
    ex = parse_experiment(data, base=tmp_path)
    assert ex.joints[0].friction == FrictionCompensation(0.2, 0.01, None)
    data["friction"] = {"coulomb_v": 0.25}
    assert parse_experiment(data, base=tmp_path).joints[0].friction.coulomb_v == 0.25


@pytest.mark.parametrize("table", [True, {"velocity_rad_s": 0.1}])
def test_without_any_coulomb_friction_it_is_refused_naming_both_keys(table):
    data = {"experiment": {"name": "nofr", "model": "lino_servo", "duration": 0.2},
            "controller": {"family": "P", "Kp": 2.0, "friction_compensation": table},
            "friction": {"viscous_v_s_per_rad": 0.1}}  # friction, but no Coulomb friction
    with pytest.raises(ConfigError) as err:
        parse_experiment(data)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith("controller.friction_compensation: ")
    for key in ("friction.coulomb_v", "controller.friction_compensation.coulomb_v", "'lino_servo'"):
        assert key in msg, msg


def test_a_friction_beyond_the_feedforwards_range_names_both_keys():
    data = {"experiment": {"name": "big", "model": "lino_servo", "duration": 0.2},
            "controller": {"family": "P", "Kp": 2.0, "friction_compensation": True},
            "friction": {"coulomb_v": 2000.0}}
    with pytest.raises(ConfigError, match=r"^friction\.coulomb_v\[0\]: 2000 is out of range for the friction "
                                          r"feedforward; allowed: 0 <= value <= 1000 V "
                                          r"\(controller\.friction_compensation\.coulomb_v\)$"):
        parse_experiment(data)
