"""The one writer of configs (runtime/sim/config_writer.py): its layout is the hand-written configs',
what it writes reads back as written, and what TOML cannot hold is refused naming the key."""
from __future__ import annotations

import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from fopid.runtime.sim.config_writer import toml_text, write_config

ROOT = Path(__file__).resolve().parents[2]
# the configs written by hand (the *_tuned ones were written by `fopid tune`)
HAND_WRITTEN = sorted(p for p in (ROOT / "configs").glob("*.toml") if not p.stem.endswith("_tuned"))


def _lines(text: str) -> list[str]:
    """The lines that carry data: comments and blank lines dropped, a trailing comment cut."""
    return [ln.split(" #")[0].rstrip() for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]


@pytest.mark.parametrize("path", HAND_WRITTEN, ids=lambda p: p.stem)
def test_the_writer_reproduces_every_hand_written_config_line_for_line(path):
    # the reference is the files people wrote, not the writer: arrays on one line, [controller.operator]
    # as a section, keys in the order read. Until issue 32, tuned.toml was tomli_w's layout instead (one
    # array element per line), unlike every config it was tuned from.
    text = path.read_text()
    assert _lines(toml_text(tomllib.loads(text))) == _lines(text)


def test_a_tuned_config_keeps_its_arrays_on_one_line_and_its_header(tmp_path):
    doc = {"experiment": {"name": "t", "period": 0.001}, "controller": {"family": "PD", "Kp": [80.0, 60.5],
                                                                         "operator": {"band": [0.01, 100.0]}}}
    path = write_config(tmp_path / "tuned.toml", doc, "line one\nline two")
    text = path.read_text()
    assert text.startswith("# line one\n# line two\n")
    assert "Kp = [80.0, 60.5]\n" in text and "[controller.operator]\nband = [0.01, 100.0]\n" in text
    assert tomllib.loads(text) == doc


def test_strings_with_control_characters_and_keys_beyond_ascii_read_back():
    # a fix: identify's writer wrote such strings raw and such keys bare, which TOML refuses
    doc = {"model": {"description": "a\tb\rc\x01d\x7fe \"q\" \\ f\ng", "é": 1.5, "two words": True,
                     "parameters": {"m": {"value": "0.5"}}}}
    assert tomllib.loads(toml_text(doc)) == doc


def test_numpy_numbers_are_written_as_plain_numbers():
    text = toml_text({"plant": {"k": np.float64(0.25), "n": np.int64(3)}})
    assert text == "[plant]\nk = 0.25\nn = 3\n"


@pytest.mark.parametrize("value, key", [(float("nan"), "controller.Kp[1]"), (object(), "controller.Kp[1]")])
def test_what_toml_cannot_hold_is_refused_naming_the_key(value, key):
    with pytest.raises(ValueError, match="^" + re.escape(key) + ": "):
        toml_text({"controller": {"Kp": [1.0, value]}})
