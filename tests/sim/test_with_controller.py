"""A candidate's controller validated into an already-validated experiment (``with_controller``, the
search's path) against the whole config validated by ``parse_experiment``: the same experiment for
a good table, the same error for a bad one. The second method is parse_experiment itself, run on
the config with that controller table written in."""
from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import pytest

from fopid.runtime.sim.config import ConfigError, parse_experiment, with_controller

ROOT = Path(__file__).resolve().parents[2]


def _config(name: str) -> dict:
    return tomllib.loads((ROOT / "configs" / f"{name}.toml").read_text())


def _both(data: dict, controller):
    """(with_controller's result or error text, parse_experiment's result or error text)."""
    base = parse_experiment(data, "candidate", ROOT / "configs")
    whole = copy.deepcopy(data)
    whole["controller"] = controller
    out = []
    for fn in (lambda: with_controller(base, controller), lambda: parse_experiment(whole, "candidate", ROOT / "configs")):
        try:
            out.append(fn())
        except ConfigError as exc:
            out.append(f"ConfigError: {exc}")
    return out


GOOD = [
    ("rojas_fopd", {"family": "PDa", "mode": "feedback", "Kp": [6.5, 190.0, 71.0], "Td": [0.035, 0.18, 0.19],
                    "alpha": [0.72, 0.55, 0.55], "operator": {"method": "maione", "order": 5, "band": [0.1, 1000.0]}}),
    ("rojas_fopd", {"family": "PDa", "mode": "paper", "Kp": 40.0, "Td": 0.05, "alpha": 0.6}),
    ("rojas_fopd", {"family": "PID", "Kp": 30.0, "Ti": 2.0, "Td": 0.02, "saturation_v": False}),
    ("rojas_fopd", {"family": "PIlDa", "mode": "feedback", "Kp": 30.0, "Ti": 1.0, "Td": 0.05, "alpha": 0.5,
                    "lam": 0.7, "operator": {"method": "oustaloup", "order": 3}}),
    ("rojas_fopd", {"family": "PDa", "mode": "feedback", "Kp": 30.0, "Td": 0.05, "alpha": 0.5,
                    "operator": {"method": "gl-short", "memory": 200}}),
]


@pytest.mark.parametrize("name,controller", GOOD)
def test_a_good_controller_gives_the_experiment_parse_experiment_gives(name, controller):
    fast, whole = _both(_config(name), controller)
    assert not isinstance(fast, str), fast
    assert fast == whole
    assert fast.joints != parse_experiment(_config(name), "candidate", ROOT / "configs").joints


def _nested(depth: int):
    v = 1.0
    for _ in range(depth):
        v = {"k": v}
    return v


BAD = [
    {"family": "PDa", "Kp": -1.0},                                   # a gain out of range
    {"family": "PDa", "Kp": [1.0, 2.0]},                             # a list of the wrong length
    {"family": "PDa", "Kp": [1.0, 2.0, -3.0]},                       # one joint's entry
    {"family": "PDa", "Kp": 10.0, "speed": 1},                       # an unknown key
    {"family": "PDX"},                                               # an unknown family
    {"family": "PDa", "alpha": 1.5},                                 # an order out of range
    {"family": "PDa", "saturation_v": True},                         # a bool where V or false goes
    {"family": "PDa", "operator": {"band": [100.0, 1.0]}},           # an inverted band
    {"family": "PDa", "operator": {"method": "maione", "order": 99}},
    {"family": "PDa", "mode": "feedback", "operator": {"method": "gl"}},  # full memory vs a 30 s run (below)
    {"family": "PDa", "Kp": _nested(40)},                           # nested past MAX_DEPTH
    [1, 2, 3],                                                       # not a table
]


@pytest.mark.parametrize("controller", BAD)
def test_a_bad_controller_gives_the_error_parse_experiment_gives(controller):
    data = _config("rojas_fopd")
    data["experiment"]["duration"] = 30.0  # past the full-memory GL history at 1 ms
    fast, whole = _both(data, controller)
    assert isinstance(whole, str) and whole.startswith("ConfigError: ")
    assert fast == whole
