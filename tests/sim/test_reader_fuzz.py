"""Seeded fuzzing of every reader of a user's file: configs, sweep files (also --robust files),
model files, URDFs and CSV logs.

Hostile files are made from the shipped ones (truncated, bytes flipped, NUL, invalid UTF-8,
byte-order marks, CR line ends, duplicated) and from nothing (random bytes, nesting thousands
deep, lines past every limit, sizes past the kind's limit). Each must parse or end in the
reader's own error (ConfigError, SweepError, ModelError, DataError) with a one-line message,
within a second (a signal alarm ends a hang), and reading writes nothing: a sentinel folder
and the working folder are compared before and after.
"""
from __future__ import annotations

import hashlib
import os
import random
import signal
import time
from pathlib import Path

import pytest

from fopid.derive.sources.model_file import ModelError
from fopid.runtime.identify.data import DataError, read_csv, write_csv
from fopid.runtime.sim.config import ConfigError, load_experiment
from fopid.runtime.sim.readfile import LIMITS, MAX_LINE_CHARS
from fopid.runtime.sweep.runner import Sweep, SweepError

ROOT = Path(__file__).resolve().parents[2]
PER_KIND = 200  # x 5 kinds: 1000 files
SEED = 20261223


def _model(p: Path):
    from fopid.derive.model_reader import load

    return load(p)


def _urdf(p: Path):
    from fopid.derive.sources.urdf import prevalidate

    return prevalidate(p)


READERS = {  # kind: (read, its error, suffix)
    "config": (load_experiment, ConfigError, ".toml"),
    "sweep": (Sweep, SweepError, ".toml"),
    "model": (_model, ModelError, ".toml"),
    "urdf": (_urdf, ModelError, ".urdf"),
    "csv": (read_csv, DataError, ".csv"),
}


def _seeds(kind: str, folder: Path) -> list[bytes]:
    if kind == "config":
        return [p.read_bytes() for p in sorted((ROOT / "configs").glob("*.toml"))]
    if kind == "sweep":  # base configs beside the fuzzed sweep file, so that mutants reach the vary table
        for p in (ROOT / "configs").glob("*.toml"):
            (folder / p.name).write_bytes(p.read_bytes())
        return [p.read_bytes().replace(b"../configs/", b"") for p in sorted((ROOT / "sweeps").glob("*.toml"))]
    if kind == "model":
        return [(ROOT / "models" / f"{m}.toml").read_bytes() for m in ("planar2", "lino_servo")]
    if kind == "urdf":
        return [(ROOT / "models" / "arm6.urdf").read_bytes()]
    import numpy as np

    t = np.arange(150) * 1e-3
    u = np.sin(7 * t)[:, None] * [1.0, 2.0]
    return [write_csv(folder / "seed.csv", t, u, 0.1 * np.cumsum(u, axis=0)).read_bytes()]


def _hostile(kind: str, seeds: list[bytes], rng: random.Random, n: int) -> list[bytes]:
    open_, close = {"urdf": (b"<a>", b"</a>"), "csv": (b'"', b'"')}.get(kind, (b"[", b"]"))
    made = []
    for k in range(n):
        s = rng.choice(seeds)
        how = k % 16
        if how == 0:
            b = s[:rng.randrange(len(s) + 1)]  # truncated anywhere
        elif how == 1:
            b = bytearray(s)
            for _ in range(rng.randint(1, 8)):
                b[rng.randrange(len(b))] = rng.randrange(256)
            b = bytes(b)
        elif how == 2:
            i = rng.randrange(len(s) + 1)
            b = s[:i] + rng.choice([b"\x00", b"\xff", b"\xc3", b"\xed\xa0\x80", b"\xef\xbb\xbf", b"\r", b"\x1a"]) + s[i:]
        elif how == 3:
            b = b"\xef\xbb\xbf" + s  # a byte-order mark: read as without
        elif how == 4:
            b = bytes(rng.randrange(256) for _ in range(rng.randrange(4096)))
        elif how == 5:
            d = rng.choice([50, 5000, 100_000])
            b = (b"x = " if kind in ("config", "sweep", "model") else b"") + open_ * d + close * d
        elif how == 6:
            b = s.replace(b"\n", b"\r")
        elif how == 7:
            b = s * rng.randint(2, 20)
        elif how == 8:
            b = rng.choice([b"", b"\n", b" \t\n", b"# only a comment\n", b"\xef\xbb\xbf", b"\x00" * 64])
        elif how == 9:
            b = s + b"\n" + b"9" * rng.choice([100, MAX_LINE_CHARS + 10, 300_000]) + b"\n"
        elif how == 10:
            i = rng.randrange(len(s) + 1)
            b = s[:i] + "".join(chr(rng.randrange(1, 0x2FFFF)) for _ in range(20)).encode("utf-8", "replace") + s[i:]
        elif how == 11:
            lines = s.splitlines(keepends=True)
            rng.shuffle(lines)
            b = b"".join(lines)
        elif how == 12:
            lines = s.splitlines(keepends=True)
            b = b"".join(x for x in lines if rng.random() < 0.8)
        elif how == 13:
            b = s.replace(b"1", b"1" * rng.choice([2, 400, 5000]))  # numbers past every range (and int limits)
        elif how == 14:
            b = s.replace(b"0.", b"nan") if rng.random() < 0.5 else s.replace(b"=", b"= inf #")
        else:
            b = s.decode("utf-8", "replace").encode("utf-16")  # another encoding
        made.append(b)
    return made


def _snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): (p.stat().st_size, hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file()
                                         else None) for p in sorted(folder.rglob("*"))}


def _ring(*_):
    raise TimeoutError("a reader took more than 5 s")


def test_hostile_files_parse_or_end_in_the_readers_own_error(tmp_path, monkeypatch):
    sentinel = tmp_path / "sentinel"
    sentinel.mkdir()
    (sentinel / "keep.txt").write_text("keep me\n")
    (sentinel / "metrics.json").write_text("{}\n")
    os.symlink(sentinel / "keep.txt", sentinel / "link.csv")
    before = _snapshot(sentinel)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    monkeypatch.setenv("FOPID_CACHE_DIR", str(tmp_path / "cache"))  # a model a mutant names is derived here
    rng = random.Random(SEED)
    counts, slowest = {}, (0.0, "")
    old = signal.signal(signal.SIGALRM, _ring)
    try:
        for kind, (read, error, suffix) in READERS.items():
            folder = tmp_path / kind
            folder.mkdir()
            seeds = _seeds(kind, folder)
            warm = folder / f"warm{suffix}"
            warm.write_bytes(seeds[-1])
            read(warm)  # the first call's imports and caches are not what is timed
            warm.unlink()
            cases = _hostile(kind, seeds, rng, PER_KIND)
            # past the limit by one byte (sparse: refused from the size)
            cases.append(None)
            seen = set(_snapshot(folder))
            for i, data in enumerate(cases):
                f = folder / f"case{i}{suffix}"
                if data is None:
                    with open(f, "wb") as fh:
                        fh.truncate(LIMITS[kind] + 1)
                else:
                    f.write_bytes(data)
                signal.setitimer(signal.ITIMER_REAL, 5.0)
                start = time.perf_counter()
                try:
                    read(f)
                    outcome = "parsed"
                except error as exc:
                    msg = str(exc)
                    assert msg and "\n" not in msg and "Traceback" not in msg, (kind, i, msg)
                    outcome = "refused"
                except Exception as exc:  # noqa: BLE001 - the failure this test is for
                    pytest.fail(f"{kind} case {i} ({data[:80] if data else data!r}): {type(exc).__name__}: {exc}")
                finally:
                    signal.setitimer(signal.ITIMER_REAL, 0)
                took = time.perf_counter() - start
                slowest = max(slowest, (took, f"{kind} case {i}"))
                assert took < 1.0, (kind, i, took)
                counts[(kind, outcome)] = counts.get((kind, outcome), 0) + 1
                if data is None:
                    assert outcome == "refused"
                f.unlink()
            assert set(_snapshot(folder)) == seen, kind  # nothing written beside the input
    finally:
        signal.signal(signal.SIGALRM, old)
    assert sum(counts.values()) >= 500
    for kind in READERS:  # the mutator reaches both ends of every reader
        assert counts.get((kind, "refused"), 0) > 20, counts
        assert counts.get((kind, "parsed"), 0) >= 1, counts
    assert _snapshot(sentinel) == before
    assert list(work.iterdir()) == []
