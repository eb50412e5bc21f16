"""Issue 16: random mutations of valid model files and URDFs (values replaced by hostile
numbers, expressions, text and wrong types; keys added and removed; elements dropped) either
load or raise ModelError: never another exception type. Loading stops before the symbolic
derivation; a handful of examples are derived all the way."""
from __future__ import annotations

import copy
import math
import signal
import tempfile
import tomllib
from pathlib import Path

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from lxml import etree

from fopid.derive.sources.model_file import ChainDescription, ModelError
from fopid.derive.model_reader import load
from fopid.derive.pipeline import MODELS_DIR, derive_model

BASE_TOML = tomllib.loads((MODELS_DIR / "planar2.toml").read_text())
BASE_URDF = (MODELS_DIR / "arm6.urdf").read_bytes()
SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)

NUMBERS = st.one_of(
    st.sampled_from([0, -0.0, -1, 1e309, -1e309, math.nan, 1e-400, 1e-320, 1e-150, 1e150, 1e151, 10**200, 2**63,
                     -(10**20), 10**4000]),
    st.floats(allow_nan=True, allow_infinity=True), st.integers(min_value=-(10**30), max_value=10**30))
EXPRESSIONS = st.sampled_from([
    "9**9**9**9", "10**10**10", "2**2**2**2**2**2", "m1/0", "0/0", "sqrt(-1)", "1e309", "pi**pi**pi**pi", "1e-400",
    "tan(pi/2)", "exp(1000)", "(-8)**(1/3)", "__import__('os')", "m1.real", "m1[0]", "lambda: 1", "l1 - 0.30",
    "1/(l1 - 0.30)", "-m1", "sqrt(l1 - 1)", "m1**-200", "(" * 150 + "1" + ")" * 150, "1_0.5", "0x1F", "1j", "True",
    "'a'", "nan", "inf", "--1", "m1 if l1 else 0", "\x00", "2**0.5", "c1*c2/l1"])
TEXT = st.one_of(st.sampled_from(['kg" + __import__("os").system("id") + "', "a */ #include </etc/hostname> /*",
                                  "x\ny", "'''", '"""', "{{ 1 }}", "{% if %}", "\u2028", "a__b", "", " ", "é",
                                  "controller", "servoio", "if", "q1", "pi", "model_config"]),
                 st.text(max_size=30))
VALUES = st.one_of(NUMBERS, EXPRESSIONS, TEXT, st.booleans(), st.lists(NUMBERS, max_size=4),
                   st.dictionaries(st.sampled_from(["value", "unit", "lower", "x"]), NUMBERS, max_size=2))


def leaves(data, path=()):
    """Paths to every value (dict entries and list items) of a TOML document."""
    out = []
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, list) else ()
    for k, v in items:
        out.append(path + (k,))
        out += leaves(v, path + (k,))
    return out


def _get(data, path):
    for k in path:
        data = data[k]
    return data


PATHS = leaves(BASE_TOML)


def apply(data, path, op, value):
    *head, last = path
    parent = data
    for k in head:
        parent = parent[k]
    if op == "delete":
        del parent[last]
    elif op == "add" and isinstance(parent, dict):
        parent[str(value)[:20] or "k"] = value
    else:
        parent[last] = value


#: Where the base file holds a number or an expression (geometry, masses, motors, parameter values).
NUMERIC_PATHS = [p for p in PATHS if p[0] != "parameters" and isinstance(_get(BASE_TOML, p), (int, float, str))
                 and p[-1] not in ("name", "description", "source", "unit", "include")] + [
    p for p in PATHS if p[0] == "parameters" and p[-1] == "value"]
MUTATIONS = st.lists(st.one_of(
    st.tuples(st.sampled_from(PATHS), st.sampled_from(["set", "set", "set", "delete", "add"]), VALUES),
    st.tuples(st.sampled_from(NUMERIC_PATHS), st.just("set"), st.one_of(EXPRESSIONS, NUMBERS))), min_size=1, max_size=3)


def mutated(mutations) -> dict:
    data = copy.deepcopy(BASE_TOML)
    for path, op, value in mutations:
        try:
            apply(data, path, op, value)
        except (KeyError, IndexError, TypeError):
            pass  # an earlier mutation removed or replaced the container
    return data


def load_or_model_error(path: Path):
    """load(path), or the ModelError it raised (its message bounded), within 10 s."""
    def expired(*_):
        raise TimeoutError("load took longer than 10 s")

    old = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, 10.0)
    try:
        return load(path)
    except ModelError as exc:
        assert len(str(exc)) < 1000, str(exc)[:300]
        return exc
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@settings(max_examples=50, **SETTINGS)
@given(MUTATIONS)
@pytest.mark.slow
def test_mutated_model_files_load_or_raise_model_error(mutations):
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "m.toml"
        f.write_text(tomli_w.dumps(mutated(mutations)))
        out = load_or_model_error(f)
        assert isinstance(out, (ChainDescription, ModelError))


# --- URDFs ---------------------------------------------------------------------------------------

_TREE = etree.fromstring(BASE_URDF)
SITES = [(i, attr) for i, el in enumerate(_TREE.iter()) if isinstance(el.tag, str) for attr in el.attrib]
URDF_VALUES = st.one_of(
    st.sampled_from(["abc", "nan", "inf", "-1", "0", "1e308 0 0", "0 1", "0 0 0", "1 2 3 4", "", "1e-400",
                     "a */ #include </etc/hostname> /*", 'x" y', "a__b", "floating", "planar", "fixed", "continuous",
                     "base_link", "wrist3", "pan", "1e150 1e150 1e150"]),
    st.text(max_size=20).filter(lambda s: all(c.isprintable() for c in s)),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=4).map(lambda v: " ".join(map(repr, v))))
URDF_MUTATIONS = st.lists(st.tuples(st.sampled_from(SITES), st.sampled_from(["set", "set", "delete", "drop"]), URDF_VALUES),
                          min_size=1, max_size=3)


def mutated_urdf(mutations) -> bytes:
    root = etree.fromstring(BASE_URDF)
    elements = [el for el in root.iter()]
    for (i, attr), op, value in mutations:
        el = elements[i]
        if op == "set":
            el.set(attr, value)
        elif op == "delete" and attr in el.attrib:
            del el.attrib[attr]
        elif op == "drop" and el.getparent() is not None:
            el.getparent().remove(el)
    return etree.tostring(root)


@settings(max_examples=50, **SETTINGS)
@given(URDF_MUTATIONS)
def test_mutated_urdfs_load_or_raise_model_error(mutations):
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "arm.urdf"
        f.write_bytes(mutated_urdf(mutations))
        out = load_or_model_error(f)
        assert isinstance(out, (ChainDescription, ModelError))


# --- a handful of whole derivations ----------------------------------------------------------------

PARAMETER_PATHS = [p for p in PATHS if p[0] == "parameters" and p[-1] in ("value", "unit", "description")]


@pytest.mark.slow
@settings(max_examples=6, **SETTINGS)
@given(st.lists(st.tuples(st.sampled_from(PARAMETER_PATHS), st.just("set"),
                          st.one_of(st.sampled_from(["1e-150", "1e150", "0", "-1", "1e-12", "3.5"]), TEXT)),
                min_size=1, max_size=4))
def test_mutated_model_files_derive_or_raise_model_error(mutations):
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "m.toml"
        f.write_text(tomli_w.dumps(mutated(mutations)))
        try:
            files = derive_model(f)
        except ModelError:
            return
        assert "planar2.py" in files and "manifest.json" in files
