"""What a user hands ``fopid identify``: a log with a byte-order mark, CR LF line ends or a
header of absurd joint numbers, and ``--joint`` values out of the log's range."""
from __future__ import annotations

import time

import numpy as np
import pytest

from fopid.runtime.cli import main
from fopid.runtime.identify.data import DataError, read_csv, write_csv
from fopid.runtime.sim.readfile import MAX_LINE_CHARS


def _log(path, joints=1, n=300, h=1e-3):
    t = np.arange(n) * h
    u = np.sign(np.sin(2 * np.pi * 3 * t))[:, None] * np.arange(1, joints + 1)
    y = 0.5 * np.cumsum(u, axis=0) * h
    return write_csv(path, t, u, y), t, u, y


def test_a_log_with_a_byte_order_mark_reads_as_without(tmp_path):
    plain, t, u, y = _log(tmp_path / "plain.csv", joints=2)
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes())  # what Excel's "CSV UTF-8" writes
    d = read_csv(bom)
    assert d.n_joints == 2 and d.samples == t.size
    np.testing.assert_array_equal(d.t, t)
    np.testing.assert_array_equal(d.u, u)
    np.testing.assert_array_equal(d.y, y)
    assert d.ignored == []


def test_crlf_line_ends_and_a_last_line_without_one_read_the_same(tmp_path):
    plain, t, u, y = _log(tmp_path / "plain.csv")
    crlf = tmp_path / "crlf.csv"
    crlf.write_bytes(plain.read_bytes().replace(b"\r\n", b"\n").replace(b"\n", b"\r\n").rstrip(b"\r\n"))
    d = read_csv(crlf)
    np.testing.assert_array_equal(d.t, t)
    np.testing.assert_array_equal(d.y, y)


def test_a_header_of_huge_joint_numbers_is_refused_at_once(tmp_path):
    f = tmp_path / "wide.csv"
    f.write_text("t,u1,y99999999999\n0,0,0\n")  # once a walk over 10^11 missing columns
    start = time.perf_counter()
    with pytest.raises(DataError, match="column 'y99999999999': a joint number of 11 digits; allowed: joints 1 .. 12"):
        read_csv(f)
    assert time.perf_counter() - start < 1.0
    f.write_text("t,u1,y" + "9" * 5000 + "\n0,0,0\n")  # past Python's int-from-text limit
    with pytest.raises(DataError, match="a joint number of 5000 digits"):
        read_csv(f)
    f.write_text("t,u1,y13\n0,0,0\n")
    with pytest.raises(DataError, match="13 joints; allowed: at most 12"):
        read_csv(f)


def test_a_line_past_the_line_limit_is_refused_naming_it(tmp_path):
    f = tmp_path / "long.csv"
    f.write_text("t,u1,y1\n" + "1" * (MAX_LINE_CHARS + 1) + ",0,0\n")
    with pytest.raises(DataError, match=rf"line 2 is longer than {MAX_LINE_CHARS} characters"):
        read_csv(f)


@pytest.mark.parametrize("joints, joint, allowed", [(1, "0", "1 .. 1"), (2, "0", "1 .. 2"), (2, "3", "1 .. 2"),
                                                    (2, "-1", "1 .. 2")])
def test_joint_out_of_the_logs_range_is_refused(joints, joint, allowed, tmp_path, capsys):
    data, *_ = _log(tmp_path / "log.csv", joints=joints)
    assert main(["identify", "servo", str(data), "--joint", joint, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"--joint: {joint} is out of range; allowed: {allowed}" in err and "Traceback" not in err
    assert not (tmp_path / "out" / "identified.json").exists()


@pytest.mark.parametrize("joint, gain", [("1", 0.5), ("2", 1.5)])
def test_the_joint_asked_for_is_the_one_fitted(joint, gain, tmp_path):
    """Two integrators of gains 0.5 and 1.5 rad/(V s) on one square wave: --joint picks its gain."""
    import json

    n, h = 300, 1e-3
    t = np.arange(n) * h
    u = np.sign(np.sin(2 * np.pi * 3 * t))[:, None] * np.ones((1, 2))
    y = np.cumsum(u, axis=0) * h * np.array([0.5, 1.5])
    data = write_csv(tmp_path / "log.csv", t, u, y)
    assert main(["identify", "servo", str(data), "--joint", joint, "--out", str(tmp_path / "out")]) == 0
    fit = json.loads((tmp_path / "out" / "identified.json").read_text())
    assert fit["parameters"]["K"] == pytest.approx(gain, rel=0.03)  # the sampled integral: within 3 %
