"""Help texts (issue 16, item 13): every option of every command has help that shows its default,
no reST markup or internal options reach --help, and the synopsis of docs/cli.md (the site's command
line page; the README links it) names exactly the options that --help lists."""
from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

import pytest

from fopid.runtime.cli import parser

ROOT = Path(__file__).resolve().parents[2]
RST = re.compile(r"``|:func:|:class:|:mod:|:data:|:meth:")


def commands(p=None, name="fopid"):
    """(command, parser) of every leaf command."""
    p = p or parser()
    subs = [a for a in p._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield name, p
        return
    for key, sp in subs[0].choices.items():
        if key != "derive":  # its own parser (python -m fopid.derive), checked below
            yield from commands(sp, f"{name} {key}")


def options(p) -> set[str]:
    return {a.option_strings[-1] for a in p._actions if a.option_strings and a.help != argparse.SUPPRESS
            and a.option_strings[-1] != "--help"}


def derive_help() -> str:
    return subprocess.run([sys.executable, "-m", "fopid.derive", "--help"], capture_output=True, text=True,
                          check=True).stdout


@pytest.mark.slow
def test_every_option_has_help_showing_its_default():
    missing = []
    for name, p in commands():
        text = p.format_help()
        assert not RST.search(text), (name, RST.search(text).group(0))
        for a in p._actions:
            if not a.option_strings or a.option_strings[0] in ("-h", "--help"):
                continue
            if not a.help:
                missing.append(f"{name} {a.option_strings[-1]}: no help")
                continue
            takes_value = a.nargs != 0
            if takes_value and not a.required and "default" not in p._get_formatter()._get_help_string(a) % \
                    {**vars(a), "prog": p.prog}:
                missing.append(f"{name} {a.option_strings[-1]}: no default shown")
    assert not missing, missing
    text = derive_help()
    assert not RST.search(text) and "--export-plant" not in text and "--bake" not in text  # internal options


def synopsis_of_docs() -> dict[str, set[str]]:
    page = (ROOT / "docs" / "cli.md").read_text()
    block = page.split("# Command line", 1)[1].split("```sh\n", 1)[1].split("```", 1)[0]
    out: dict[str, set[str]] = {}
    current = None
    for line in block.splitlines():
        if line.startswith("fopid "):
            words = line.split()
            depth = 3 if words[1] in ("tune", "export", "fo", "identify") else 2
            current = " ".join(words[:depth])
            if words[1] == "reproduce":
                current = "fopid reproduce"
        out.setdefault(current, set()).update(re.findall(r"--[a-z][a-z0-9-]*", line))
    return out


@pytest.mark.slow
def test_the_synopsis_matches_help():
    synopsis = synopsis_of_docs()
    for name, p in commands():
        assert name in synopsis, f"{name} is not in docs/cli.md's synopsis"
        assert synopsis[name] == options(p), (name, synopsis[name] ^ options(p))
    derive = set(re.findall(r"--[a-z][a-z0-9-]*", derive_help())) - {"--help"}
    assert synopsis["fopid derive"] == derive, synopsis["fopid derive"] ^ derive
