"""Config inputs at the edges (issue 16, item 5): a zero saturation, deep nesting, huge integers,
over-long paths, huge values in error messages. Each is one clear error naming the key, and no
message repeats more than about 100 characters of the bad value."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fopid.runtime.cli import main
from fopid.runtime.sim.config import ConfigError, load_experiment, parse_experiment
from fopid.runtime.sim.loop import run_python

# the longest message: the key, the cut value (<= 100 characters + the length) and the allowed range
MAX_MESSAGE = 400


@pytest.mark.parametrize("value", [0, 0.0, -0.0, -1.0])
def test_zero_or_negative_saturation_is_refused_not_taken_as_none(value):
    with pytest.raises(ConfigError, match=r"^controller\.saturation_v: -?0(\.0)? is out of range|^controller\.satur"
                                          r"ation_v: -1\.0 is out of range") as e:
        parse_experiment({"controller": {"saturation_v": value}})
    assert "false (no saturation)" in str(e.value)


def test_a_small_saturation_limits_the_command_and_false_means_none():
    base = {"experiment": {"duration": 0.05}, "io": {"ideal": True}}
    run = run_python(parse_experiment({**base, "controller": {"saturation_v": 0.25}}))
    assert np.max(np.abs(run.u)) == pytest.approx(0.25, abs=1e-12)  # the 0.5 rad step asks for ~20 V
    run = run_python(parse_experiment({**base, "controller": {"saturation_v": False}}))
    assert np.max(np.abs(run.u)) > 10.0


def test_deeply_nested_toml_names_the_key_and_line(tmp_path):
    f = tmp_path / "deep.toml"
    f.write_text("[experiment]\nduration = 0.1\n\n[controller]\nKp = " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(ConfigError, match=r"^controller\.Kp \(line 5\): nested deeper than 16 levels") as e:
        load_experiment(f)
    assert len(str(e.value)) < MAX_MESSAGE
    deep: list = []
    cur = deep
    for _ in range(3000):
        cur.append([])
        cur = cur[0]
    with pytest.raises(ConfigError, match=r"^controller\.Td(\[0\])+: nested deeper than 16"):
        parse_experiment({"controller": {"Td": deep}})


def test_integers_past_pythons_digit_limit_name_the_key(tmp_path):
    f = tmp_path / "big.toml"
    f.write_text("[experiment]\nduration = 0.1\n[io]\nseed = " + "9" * 5000 + "\n")
    with pytest.raises(ConfigError, match=r"^io\.seed \(line 4\): an integer of more than 4300 digits") as e:
        load_experiment(f)
    assert len(str(e.value)) < MAX_MESSAGE
    # within the digit limit but past a double: named, not an OverflowError
    with pytest.raises(ConfigError, match=r"^io\.seed: an integer of about 4001 digits is out of range"):
        parse_experiment({"io": {"seed": 10 ** 4000}})
    with pytest.raises(ConfigError, match=r"^controller\.Kp\[0\]: input should be a valid number, got an integer"):
        parse_experiment({"controller": {"Kp": [10 ** 400] * 3}})


def test_over_long_paths_name_the_key(tmp_path):
    f = tmp_path / "long.toml"
    f.write_text('[experiment]\nmodel = "' + "a/" * 3000 + 'm.toml"\n')
    with pytest.raises(ConfigError, match=r"^experiment\.model: 'a/a/.*… \(6008 characters\) is too long a path") as e:
        load_experiment(f)
    assert len(str(e.value)) < MAX_MESSAGE
    with pytest.raises(ConfigError, match=r"^experiment\.model: .* per folder or file name"):
        parse_experiment({"experiment": {"model": "x" * 300 + ".toml"}})


def test_huge_bad_values_are_echoed_cut(capsys, tmp_path):
    band = [0.1] * 1_000_000
    with pytest.raises(ConfigError) as e:
        parse_experiment({"controller": {"operator": {"band": band}}})
    assert str(e.value).startswith("controller.operator.band") and len(str(e.value)) < MAX_MESSAGE
    with pytest.raises(ConfigError, match=r"got 'xxxx.*… \(100002 characters\)$") as e:
        parse_experiment({"controller": {"Kp": "x" * 100_000}})
    assert len(str(e.value)) < MAX_MESSAGE
    with pytest.raises(ConfigError, match=r"a list of 3 \(one per joint\) or a single number, got a list of 1000000"):
        parse_experiment({"controller": {"Kp": band}})
    # the command line: one line, cut too
    cfg = tmp_path / "c.toml"
    cfg.write_text('[experiment]\nname = "' + "n" * 50_000 + '"\n')
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("fopid: error: experiment.name: ") and len(err) < MAX_MESSAGE


def test_an_over_long_out_folder_is_a_clear_error(tmp_path, capsys):
    assert main(["simulate", "--out", str(tmp_path / ("x" * 300))]) == 2
    err = capsys.readouterr().err
    assert err.startswith("fopid: error: --out: ") and "File name too long" in err and len(err) < MAX_MESSAGE


def test_a_scalar_for_every_joint_is_named_as_written_and_a_list_entry_by_its_index():
    with pytest.raises(ConfigError, match=r"^controller\.alpha: 3\.5 is out of range; allowed: 0 < value < 1$"):
        parse_experiment({"controller": {"family": "PDa", "alpha": 3.5}})
    with pytest.raises(ConfigError, match=r"^controller\.alpha\[1\]: 3\.5 is out of range"):
        parse_experiment({"controller": {"family": "PDa", "alpha": [0.5, 3.5, 0.5]}})
    with pytest.raises(ConfigError, match=r"^reference\.r: 4\.0 is out of range"):
        parse_experiment({"reference": {"r": 4.0}})


@pytest.mark.parametrize("limits, message", [
    ([[-1.0, 1.0]] * 13, "io.joint_limits_rad: 13 entries; allowed: at most 12"),
    ([], "io.joint_limits_rad: 0 entries; allowed: at least 1"),
    ([[-1.0, 1.0, 2.0]], "io.joint_limits_rad[0]: 3 entries; allowed: at most 2")])
def test_a_list_of_the_wrong_length_is_said_in_the_configs_words(limits, message):
    # the trial: pydantic's "List should have at most 48 items after validation, not 202, got [{..." reached
    # the user; the bound is the schema's (MAX_JOINTS = 12 joints; a limit is a [low, high] pair)
    with pytest.raises(ConfigError) as e:
        parse_experiment({"io": {"joint_limits_rad": limits}})
    assert str(e.value) == message
