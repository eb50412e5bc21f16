"""`fopid fo approx` and bad input to the approximation API."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from fopid.runtime.fo import approx as fa


def run(*args):
    return subprocess.run([sys.executable, "-m", "fopid.runtime.cli", "fo", "approx", *args],
                          capture_output=True, text=True)


def run_here(*args) -> tuple[int, str]:
    """(exit code, stderr) of the command in this process (the JSON test above runs it as a program)."""
    import contextlib
    import io

    from fopid.runtime.cli import main

    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        try:
            rc = main(["fo", "approx", *args])
        except SystemExit as exc:
            rc = exc.code
    return rc, err.getvalue()


def test_json_output_has_the_documented_fields():
    r = run("--method", "maione", "--nu", "0.5", "--order", "5", "--band", "0.1", "1000", "--period", "0.001",
            "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["center_rad_s"] == pytest.approx(10.0)  # geometric mean of the band
    num, den = np.array(out["num"]), np.array(out["den"])
    assert num.size == den.size == 6
    w = 10.0  # at the centre |num/den| = w0^nu exactly
    h = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    assert abs(abs(h) - w**0.5) < 1e-9
    a = fa.approximate("maione", 0.5, 5, (0.1, 1000))
    assert out["max_phase_error_deg"] == pytest.approx(a.errors()["max_phase_error_deg"])
    assert out["discrete"]["max_pole_abs"] < 1
    assert {"b", "a", "sos", "max_phase_error_deg", "max_mag_error_db"} <= set(out["discrete"])


@pytest.mark.parametrize("args, field", [
    (["--nu", "1.2"], "nu"), (["--nu", "-1"], "nu"), (["--nu", "0"], "nu"),
    (["--nu", "0.5", "--order", "0"], "order"),
    (["--nu", "0.5", "--band", "10", "1"], "band"), (["--nu", "0.5", "--band", "1", "1"], "band"),
    (["--nu", "0.5", "--band", "-1", "1"], "band"),
    (["--nu", "0.5", "--period", "0"], "period"), (["--nu", "0.5", "--period", "-0.001"], "period"),
    (["--nu", "0.5", "--center", "-2"], "center"),
    (["--method", "oustaloup", "--nu", "0.5", "--center", "2"], "center"),
])
def test_bad_input_names_the_argument(args, field):
    rc, err = run_here(*args)
    assert rc == 2
    assert f"error: {field}" in err and "Traceback" not in err


def test_prewarp_at_or_above_nyquist_is_rejected():
    with pytest.raises(ValueError, match="prewarp"):
        fa.maione(0.5, 3).discretize(1e-3, prewarp=4000.0)
