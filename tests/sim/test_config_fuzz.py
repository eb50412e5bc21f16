"""Bounded fuzzing of the configuration: a seeded mutator over the shipped configs.

Each mutant replaces, adds or deletes one key somewhere in a shipped config. The test fails on
any exception other than ConfigError (a traceback), on an error that does not start with
the mutated key's section and name it, on a value of a kind that no key allows (NaN,
infinity, a number as a string, a bool where a number belongs, an integer past 2^63)
being accepted, and on a run of an accepted mutant that raises or does not stop the same
way in both runtimes. Every run is bounded by a signal alarm (a hang fails the test).
"""
from __future__ import annotations

import copy
import math
import random
import tomllib
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from fopid.runtime.sim.c_runtime import run_c
from fopid.runtime.sim.config import ConfigError, parse_experiment
from fopid.runtime.sim.loop import run_python
from timeouts import time_limit as deadline  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = {p.stem: tomllib.loads(p.read_text()) for p in sorted((ROOT / "configs").glob("*.toml"))}
BOOL_KEYS = {"ideal", "delay", "inductance"}
STR_KEYS = {"name", "description", "family", "mode", "method", "kind"}
POOL = [True, False, "65.5", "x", [1.0], [[1.0, 2.0]], [], {}, math.inf, -math.inf, math.nan, 0, -1, 1, 2,
        0.5, -0.5, 1e300, -1e300, 2**64, 3, 10.0, 1e-9, [0.1, 1000.0], [0.5, 0.5, 0.5], "gl", "PID", "feedback"]
#: Values no key accepts, whatever the key.
NEVER = [math.inf, -math.inf, math.nan, "65.5", 2**64, [[1.0, 2.0]]]


def leaves(d, path=()):
    """Every key path of a config (tables and array-of-tables entries included)."""
    for k, v in d.items():
        yield path + (k,)
        if isinstance(v, dict):
            yield from leaves(v, path + (k,))
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for i, f in enumerate(v):
                yield from leaves(f, path + (k, i))


def mutants(n: int, seed: int = 20261214):
    rng = random.Random(seed)
    names = sorted(CONFIGS)
    out = []
    for _ in range(n):
        name = rng.choice(names)
        data = copy.deepcopy(CONFIGS[name])
        if rng.random() < 0.15:  # make room for faults in some mutants
            kind = rng.choice(["encoder_dropout", "encoder_stuck", "load_torque", "dac_saturated"])
            data["faults"] = [{"kind": kind, "joint": rng.randint(1, 3), "t_start": 0.01}]
            if kind in ("load_torque", "dac_saturated"):
                data["faults"][0]["value"] = 1.0
        paths = list(leaves(data))
        path = rng.choice(paths)
        action = rng.random()
        cur = data
        for p in path[:-1]:
            cur = cur[p]
        key = path[-1]
        if action < 0.08 and isinstance(cur, dict):
            del cur[key]
            value = None  # deleted: the default applies
        elif action < 0.14 and isinstance(cur, dict):
            key = "unknown_" + str(key)
            cur[key] = 1.0
            path = path[:-1] + (key,)
            value = 1.0
        else:
            value = rng.choice(POOL)
            cur[key] = copy.deepcopy(value)
        out.append((name, path, value, data))
    return out


CASES = mutants(400)




def dotted(path) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else ("." if out else "") + str(p)
    return out


def test_parsing_mutants_raises_only_config_errors_that_name_the_key():
    accepted = 0
    for name, path, value, data in CASES:
        where = f"{name}: {dotted(path)} = {value!r}"
        with deadline(20):
            try:
                parse_experiment(data)
            except ConfigError as exc:
                msg = str(exc)
                head = msg.split(":")[0]
                if path == ("experiment", "model") and value is None:
                    continue  # no model: the default one (rojas3dof), which another key may not fit (its joints)
                # the message starts with the key's section, and names the key itself
                assert head.split(".")[0].split("[")[0] == str(path[0]), (where, msg)
                leaf = next(str(p) for p in reversed(path) if not isinstance(p, int))
                assert leaf in msg, (where, msg)
                continue
            except Exception as exc:  # noqa: BLE001 - a traceback is the failure being tested
                pytest.fail(f"{where}: {type(exc).__name__}: {exc}")
        accepted += 1
        leaf = path[-1]
        if value is not None and not isinstance(leaf, int):
            assert not any(value is v or value == v for v in NEVER if not (isinstance(v, float) and math.isnan(v))) \
                and not (isinstance(value, float) and math.isnan(value)), f"{where}: accepted"
            if isinstance(value, bool) and leaf not in BOOL_KEYS and not (leaf == "saturation_v" and value is False):
                pytest.fail(f"{where}: a bool accepted as a number")
            if isinstance(value, str) and leaf not in STR_KEYS:
                pytest.fail(f"{where}: a string accepted")
    assert 20 < accepted < len(CASES) - 100  # the mutator exercises both outcomes


def _short(data):
    data = copy.deepcopy(data)
    if isinstance(data.get("experiment", {}), dict):
        data.setdefault("experiment", {})["duration"] = 0.05
    return data


def accepted_mutants():
    out = []
    for name, path, value, data in CASES:
        try:
            out.append((name, path, value, parse_experiment(_short(data))))
        except ConfigError:
            pass
    return out


def test_accepted_mutants_run_in_the_python_runtime_and_stop_cleanly():
    runs = accepted_mutants()[:40]
    assert len(runs) >= 20
    for name, path, value, ex in runs:
        with deadline(60):
            run = run_python(ex)
        assert run.t.size >= 1 and np.all(np.isfinite(run.q)), f"{name}: {dotted(path)} = {value!r}"
        # a complete run has every sample; a stopped one fewer, and says why in words
        if run.stopped is None:
            assert run.t.size == ex.samples + 1, f"{name}: {dotted(path)} = {value!r}"
        else:
            assert run.t.size < ex.samples + 1 and len(run.stopped) > 10, f"{name}: {run.stopped!r}"


@pytest.mark.slow
def test_accepted_mutants_stop_the_same_way_in_both_runtimes():
    runs = accepted_mutants()[:6]
    for name, path, value, ex in runs:
        with deadline(300):
            a, b = run_python(ex), run_c(ex)
        where = f"{name}: {dotted(path)} = {value!r}"
        assert a.stopped == b.stopped and a.t.size == b.t.size, where
        assert np.abs(a.q - b.q).max() <= 1e-9, where
