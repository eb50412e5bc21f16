"""The one bounded reader (fopid.runtime.sim.readfile) behind every file fopid reads.

Each reader (config, sweep file, model file, URDF, CSV log, excitation file) gets the same
hostile files: a missing path, a folder, ``/dev/zero``, a FIFO without a writer (must not
hang), a file past its kind's limit (a sparse file: refused from its size, nothing read),
bytes that are not UTF-8. Each must end in the reader's own error type with one line that
names the file. ``/dev/zero`` is also given to the command line under a 2 GiB address-space
cap (once a MemoryError traceback). Then an empty config (once the default experiment, run
silently), a config with a byte-order mark (accepted, as a CSV's is), the C-reserved export
prefixes, and the numeric options that had no range check.
"""
from __future__ import annotations

import os
import re
import resource
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

import pytest

from fopid.runtime.cli import main
from fopid.runtime.sim.config import ConfigError, load_experiment
from fopid.runtime.sim.readfile import LIMITS, MAX_LINE_CHARS
from timeouts import time_limit as deadline  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "rojas_fopd.toml"




@contextmanager
def memory_cap(extra: int = 1 << 30):
    """A soft address-space cap ``extra`` bytes above what this process maps now: an unbounded
    read of /dev/zero ends in a MemoryError here instead of taking the machine's memory."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    with open("/proc/self/statm") as fh:
        mapped = int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    resource.setrlimit(resource.RLIMIT_AS, (mapped + extra, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def _config(p):
    return load_experiment(p)


def _sweep(p):
    from fopid.runtime.sweep.runner import Sweep

    return Sweep(p)


def _model(p):
    from fopid.derive.sources.model_file import read_toml

    return read_toml(Path(p))


def _urdf(p):
    from fopid.derive.sources.urdf import prevalidate

    return prevalidate(Path(p))


def _csv(p):
    from fopid.runtime.identify.data import read_csv

    return read_csv(p)


def _excitation(p):
    from fopid.runtime.identify.excite import read_excitation

    return read_excitation(Path(p))


def _error(kind):
    from fopid.derive.sources.model_file import ModelError
    from fopid.runtime.identify.data import DataError
    from fopid.runtime.sweep.runner import SweepError

    return {"config": ConfigError, "sweep": SweepError, "model": ModelError, "urdf": ModelError, "csv": DataError,
            "excitation": ValueError}[kind]


READERS = {"config": (_config, ".toml"), "sweep": (_sweep, ".toml"), "model": (_model, ".toml"),
           "urdf": (_urdf, ".urdf"), "csv": (_csv, ".csv"), "excitation": (_excitation, ".toml")}


def refused(kind: str, path, *words: str) -> str:
    read = READERS[kind][0]
    with deadline(5.0), pytest.raises(_error(kind)) as info:
        read(path)
    msg = str(info.value)
    assert "\n" not in msg and "Traceback" not in msg, msg
    assert str(path) in msg, msg  # names the file
    for w in words:
        assert w in msg, msg
    return msg


@pytest.mark.parametrize("kind", sorted(READERS))
def test_every_reader_refuses_what_is_not_a_readable_file(kind, tmp_path):
    suffix = READERS[kind][1]
    refused(kind, tmp_path / f"missing{suffix}", "does not exist")
    folder = tmp_path / f"folder{suffix}"
    folder.mkdir()
    refused(kind, folder, "is a directory")
    with memory_cap():
        refused(kind, "/dev/zero", "not a regular file")
    fifo = tmp_path / f"fifo{suffix}"
    os.mkfifo(fifo)
    refused(kind, fifo, "not a regular file")


@pytest.mark.parametrize("kind", sorted(READERS))
def test_every_reader_has_its_documented_size_limit(kind, tmp_path):
    limit = LIMITS[{"sweep": "sweep", "model": "model", "urdf": "urdf", "csv": "csv", "excitation": "excitation",
                    "config": "config"}[kind]]
    big = tmp_path / f"big{READERS[kind][1]}"
    with open(big, "wb") as fh:  # sparse: no disk written, the size alone is refused
        fh.truncate(limit + 1)
    refused(kind, big, f"larger than {limit} bytes", "MiB")
    # the documented values (docs/configs.md, "Limits")
    assert LIMITS == {"config": 1 << 20, "sweep": 1 << 20, "model": 1 << 20, "excitation": 1 << 20,
                      "manifest": 1 << 20, "urdf": 16 << 20, "csv": 1 << 30, "reference": 4 << 20}


@pytest.mark.parametrize("kind", ["config", "sweep", "model", "csv", "excitation"])
def test_text_that_is_not_utf8_names_the_byte(kind, tmp_path):
    bad = tmp_path / f"bad{READERS[kind][1]}"
    bad.write_bytes(b"# fine so far\nx = 1\n\xc3\x28 = 2\n")  # an invalid continuation byte at byte 20
    refused(kind, bad, "not valid UTF-8", "byte 20")


def test_a_config_at_its_limit_is_read_and_one_byte_more_is_not(tmp_path):
    text = CONFIG.read_bytes()
    pad = LIMITS["config"] - len(text) - 1
    at = tmp_path / "at.toml"
    at.write_bytes(text + b"\n" + b"#" * (pad - 1) + b"\n")
    assert at.stat().st_size == LIMITS["config"]
    assert load_experiment(at).joints == load_experiment(CONFIG).joints
    over = tmp_path / "over.toml"
    over.write_bytes(at.read_bytes() + b"\n")
    refused("config", over, f"larger than {LIMITS['config']} bytes")


def test_a_file_that_grows_past_its_limit_while_read_is_refused(tmp_path, monkeypatch):
    """The size from fstat is only a first check: what is read is counted (a growing log)."""
    from fopid.runtime.sim import readfile

    f = tmp_path / "grows.toml"
    f.write_bytes(b"a = 1\n" * 100)
    real = os.fstat

    def stale(fd):  # what fstat said before the file grew
        st = real(fd)
        return os.stat_result((st.st_mode, *st[1:6], 10, *st[7:]))

    monkeypatch.setattr(readfile.os, "fstat", stale)
    monkeypatch.setitem(readfile.LIMITS, "config", 100)
    with pytest.raises(readfile.FileError, match="larger than 100 bytes"):
        readfile.read_bytes(f, "config")
    with pytest.raises(readfile.FileError, match="larger than 100 bytes"):
        list(readfile.text_lines(f, "config"))


CAP = 2 << 30


def _cap():
    resource.setrlimit(resource.RLIMIT_AS, (CAP, CAP))


@pytest.mark.parametrize("argv", [["simulate", "/dev/zero"], ["identify", "servo", "/dev/zero"]])
def test_dev_zero_under_a_2_GiB_cap_is_one_clean_error(argv, tmp_path):
    p = subprocess.run([sys.executable, "-m", "fopid.runtime.cli", *argv, "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, preexec_fn=_cap, timeout=120, cwd=tmp_path)
    assert p.returncode == 2, p.stderr[-2000:]
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr and "MemoryError" not in p.stderr, p.stderr[-2000:]
    assert lines[0].startswith("fopid: error: ") and "'/dev/zero' is not a regular file" in lines[0]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("text", ["", "\n  \n\t\n", "# a comment only\n\n# and another\n", "\ufeff"])
def test_an_empty_config_is_refused_not_run_as_the_default(text, tmp_path, capsys):
    f = tmp_path / "empty.toml"
    f.write_text(text)
    with pytest.raises(ConfigError, match=r"^config: .*empty\.toml' has no keys \(empty, or only comments"):
        load_experiment(f)
    assert main(["simulate", str(f), "--out", str(tmp_path / "out")]) == 2
    assert "has no keys" in capsys.readouterr().err
    assert not (tmp_path / "out" / "trajectory.csv").exists()


def test_an_empty_sweep_base_is_refused(tmp_path):
    from fopid.runtime.sweep.runner import Sweep, SweepError

    (tmp_path / "base.toml").write_text("# nothing\n")
    sw = tmp_path / "s.toml"
    sw.write_text('[sweep]\nbase = "base.toml"\nmethod = "grid"\n[[sweep.vary]]\npath = "controller.Kp[0]"\n'
                  'values = [1.0, 2.0]\n')
    with pytest.raises(SweepError, match="sweep.base: .*base.toml' has no keys"):
        Sweep(sw)


def test_a_config_with_a_byte_order_mark_reads_as_without(tmp_path):
    f = tmp_path / "bom.toml"
    f.write_bytes(b"\xef\xbb\xbf" + CONFIG.read_bytes())
    assert load_experiment(f).joints == load_experiment(CONFIG).joints


@pytest.mark.parametrize("prefix", ["_Fo_", "__x", "_x_", "_"])
def test_c_reserved_prefixes_are_refused_saying_why(prefix, tmp_path, capsys):
    from fopid.runtime.export.controller import ExportError, check_request

    with pytest.raises(ExportError, match=r"^--prefix: .* begins with an underscore, and C reserves such names"):
        check_request("double", prefix)
    for what in ("controller", "plant"):
        assert main(["export", what, str(CONFIG), "--out", str(tmp_path / what), "--prefix", prefix]) == 2
        err = capsys.readouterr().err
        assert "C reserves" in err and "allowed: a letter" in err
        assert not (tmp_path / what).exists()


def test_prefixes_c_leaves_to_programs_are_accepted():
    from fopid.runtime.export.controller import check_request

    for prefix in ("arm_", "Drive2_", "a", "x" * 31, "fopid__", "int_", "to_", "mem_", "e_"):
        check_request("double", prefix)  # int_: a keyword's spelling, but int_step is an identifier


@pytest.mark.parametrize("prefix, name, header", [
    ("e", "EOK", "errno.h"), ("E2", "E2OK", "errno.h"), ("is", "isstep", "ctype.h"), ("to", "tostep", "ctype.h"),
    ("str", "strstep", "string.h"), ("st", "streal", "string.h"), ("mem", "memstep", "string.h"),
    ("wcsx_", "wcsx_step", "string.h"), ("SIG", "SIGOK", "signal.h"), ("LC_", "LC_OK", "locale.h"),
    ("PRIx", "PRIxstep", "inttypes.h"), ("atomic_", "atomic_step", "stdatomic.h"), ("thrd_", "thrd_step", "threads.h")])
def test_prefixes_whose_exported_names_the_c_library_reserves_are_refused(prefix, name, header):
    # the trial: --prefix e made EOK and EEBADSAMPLE (<errno.h>'s E + capital), is made isstep (<ctype.h>);
    # the name and the header come from C11 7.31, not from the check's table
    from fopid.runtime.export.controller import ExportError, check_request, exported_names

    assert name in exported_names(prefix)  # the export really declares it
    with pytest.raises(ExportError, match=rf"^--prefix: '{prefix}' makes the exported name \w+, which C reserves "
                                          rf"\(.*{re.escape(header)}"):
        check_request("double", prefix)


@pytest.mark.parametrize("argv, message", [
    (["excite", "rojas3dof", "--no-run", "--seed", "-1"], "argument --seed: -1 is out of range; allowed: integer 0 .. "
                                                          "4294967295"),
    (["tune", "spec", str(CONFIG), "--seed", "4294967296"], "argument --seed: 4294967296 is out of range"),
    (["tune", "compare", str(CONFIG), "--noise", "-1"], "argument --noise: -1.0 is out of range; allowed: 0 <= value "
                                                        "<= 1 rad"),
    (["excite", "rojas3dof", "--no-run", "--periods", "0"], "argument --periods: 0 is out of range; allowed: "
                                                            "integer >= 1"),
    (["tune", "spec", str(CONFIG), "--connect-timeout", "0"], "argument --connect-timeout: 0.0 is out of range; "
                                                               "allowed: 0 < value <= 600 s"),
    (["simulate", "--open-loop", "--q0", "nan"], "argument --q0: nan is out of range; allowed: a finite number"),
    (["simulate", "--open-loop", "--voltage", "1", "inf"], "argument --voltage: inf is out of range"),
    (["excite", "rojas3dof", "--no-run", "--seed", "1.5"], "argument --seed: '1.5' is not an integer"),
])
def test_numeric_options_out_of_range_are_refused_by_the_parser(argv, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv + ["--out", str(tmp_path / "out")])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_the_documented_limits_are_the_readers():
    """docs/configs.md's table states each kind's limit; it is the reader's, not a copy that drifts."""
    text = (ROOT / "docs" / "configs.md").read_text()
    rows = dict(re.findall(r"^\| (config|sweep file|model file|excitation file|derived folder's `manifest.json`|URDF|"
                           r"CSV log|csv reference) \(?.*?\| .*? \| (\d+) MiB", text, re.M))
    names = {"config": "config", "sweep file": "sweep", "model file": "model", "excitation file": "excitation",
             "derived folder's `manifest.json`": "manifest", "URDF": "urdf", "CSV log": "csv", "csv reference": "reference"}
    assert {names[k]: int(v) << 20 for k, v in rows.items()} == LIMITS
    assert f"lines of at most {MAX_LINE_CHARS:,} characters" in text


def test_a_log_at_the_row_limit_fits_the_csv_limit_whatever_its_digits():
    """The byte limit never refuses a log the row limit accepts: 12 joints (t, u1..u12, y1..y12),
    every cell the longest repr of a double, CR LF ends, at MAX_ROWS rows."""
    from fopid.runtime.identify.data import MAX_JOINTS, MAX_ROWS

    widest = max((repr(v) for v in (-2.2250738585072014e-308, -1.7976931348623157e308, -4.9406564584124654e-324,
                                    -0.00012345678901234567)), key=len)
    cells = 1 + 2 * MAX_JOINTS
    row = len(",".join([widest] * cells)) + 2
    header = len(",".join(["t"] + [f"u{j}" for j in range(1, 13)] + [f"y{j}" for j in range(1, 13)])) + 2
    assert len(widest) == 24 and header + MAX_ROWS * row <= LIMITS["csv"]
    assert row <= MAX_LINE_CHARS
