"""An exported controller survives one bad sample (issue 31, item 2).

For every family the export supports (and both realizations of a fractional term), in double and
float, one C program links two exports of the same config, ``--on-bad-sample zero`` and ``hold``,
and runs every case: NaN, +inf, -inf, 1e308 and 1e7 (finite, beyond the 1e6 input limit) in y[j] for
the first, middle and last joint, a NaN r[j] and a NaN or infinite t, at one sample of a run. The
same run without that sample (the sample skipped) is the reference: the state bytes after the bad
sample must equal the reference's after the sample before it, and every later output must be the
reference's, bit for bit. The bad sample's status and outputs are checked here against the
documented contract: EBADSAMPLE, every joint 0 V (zero) or the previous sample's outputs as the
program printed them (hold). One compile per family and precision.
"""
from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from fopid.generated import controller as gc
from fopid.runtime.cli import main
from fopid.runtime.export.controller import WARN_FLAGS, describe, render_sources
from fopid.runtime.sim.config import load_experiment

from test_export import family_config  # tests/export on sys.path (rootdir-relative, as tests/sim's helpers)

#: (name, the case's C: set one input of the bad sample). ``big`` is a volatile double 1e308 (float:
#: it rounds to inf), ``huge`` 1e7: finite in both precisions, beyond the documented bound.
CASES = [(f"{kind}_y{j}", f"y[{j}] = {value};") for j in (0, 1, 2)
         for kind, value in (("nan", "(R)NAN"), ("inf", "(R)INFINITY"), ("-inf", "-(R)INFINITY"), ("1e308", "(R)big"),
                             ("1e7", "(R)huge"))]
CASES += [("nan_r1", "r[1] = (R)NAN;"), ("nan_t", "t = (R)NAN;"), ("inf_t", "t = (R)INFINITY;")]
SAMPLES, BAD = 80, 40
PROGRAM = r"""
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "z_controller.h"
#include "h_controller.h"
typedef z_real R;
#define N Z_N_JOINTS

static volatile double big = 1e308, huge = 1e7;

/* the good inputs of sample k: a slow approach to the reference, with a wobble */
static void inputs(int k, R *t, R r[N], R y[N])
{
    int j;
    *t = (R)((double)k * 0.001);
    for (j = 0; j < N; ++j) {
        r[j] = (R)(0.5 - 0.3 * (double)j);
        y[j] = (R)((0.5 - 0.3 * (double)j) * (1.0 - exp(-(double)k / 25.0)) + 0.01 * sin(0.7 * (double)k + (double)j));
    }
}

static void print_u(const R u[N])
{
    int j;
    printf("[");
    for (j = 0; j < N; ++j) {
        if (isfinite(u[j])) printf("%s%.17g", j ? ", " : "", (double)u[j]);
        else printf("%snull", j ? ", " : "");
    }
    printf("]");
}

/* one rule's run of one case: the poisoned run against the run that skips the bad sample */
#define RUN(P, PU, ST, STEP, NAME, CASE_NAME, POISON) do { \
    ST a, b; R t, r[N], y[N], ua[N], ub[N], before[N]; int k, rc = 0, same_after = 1, state_same; \
    memset(&a, 0, sizeof a); memset(&b, 0, sizeof b); P##init(&a); P##init(&b); \
    for (k = 0; k < @BAD@; ++k) { \
        inputs(k, &t, r, y); (void)STEP(&a, t, r, y, ua); (void)STEP(&b, t, r, y, ub); \
    } \
    memcpy(before, ua, sizeof before); \
    inputs(@BAD@, &t, r, y); POISON \
    rc = STEP(&a, t, r, y, ua); \
    state_same = memcmp(&a, &b, sizeof a) == 0; \
    printf("{\"rule\": \"%s\", \"case\": \"%s\", \"rc\": %d, \"state_same\": %d, \"u_before\": ", NAME, CASE_NAME, rc, \
           state_same); \
    print_u(before); printf(", \"u_bad\": "); print_u(ua); \
    for (k = @BAD@ + 1; k < @SAMPLES@; ++k) { \
        int j, rca, rcb; \
        inputs(k, &t, r, y); rca = STEP(&a, t, r, y, ua); rcb = STEP(&b, t, r, y, ub); \
        if (rca != PU##OK || rcb != PU##OK || memcmp(ua, ub, sizeof ua) != 0) same_after = 0; \
        for (j = 0; j < N; ++j) if (!isfinite(ua[j])) same_after = 0; \
        if (k == @BAD@ + 1) { printf(", \"u_next\": "); print_u(ua); } \
    } \
    printf(", \"same_after\": %d, \"state_same_end\": %d},\n", same_after, memcmp(&a, &b, sizeof a) == 0); \
} while (0)

@STEPS@

int main(void)
{
    printf("{\"ebadsample\": [%d, %d], \"ok\": %d, \"limit\": %.17g, \"cases\": [\n", Z_EBADSAMPLE, H_EBADSAMPLE, Z_OK,
           (double)Z_INPUT_LIMIT);
@BODY@
    printf("{}]}\n");
    return 0;
}
"""


def program(runtime_params: bool) -> str:
    steps = "\n".join(
        f"static int {p}go({p}state *s, R t, const R r[N], const R y[N], R u[N])\n{{\n"
        + (f"    {p}params q;\n    {p}default_params(&q);\n    return {p}step(&q, s, t, r, y, u);\n"
           if runtime_params else f"    return {p}step(s, t, r, y, u);\n")
        + "}" for p in ("z_", "h_"))
    body = "\n".join(f'    RUN({p}, {p.upper()}, {p}state, {p}go, "{rule}", "{name}", {poison});'
                     for name, poison in CASES for p, rule in (("z_", "zero"), ("h_", "hold")))
    return (PROGRAM.replace("@STEPS@", steps).replace("@BODY@", body)
            .replace("@SAMPLES@", str(SAMPLES)).replace("@BAD@", str(BAD)))


VARIANTS = [(f, "maione") for f in ("P", "PD", "PID", "PDa", "PIl", "PIlDa")] + [("PIlDa", "gl-short")]


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("family,method", VARIANTS, ids=[f"{f}-{m}" for f, m in VARIANTS])
@pytest.mark.slow
def test_one_bad_sample_leaves_the_state_as_if_it_was_skipped(tmp_path, family, method, precision):
    op = {"method": "gl-short", "memory": 50} if method == "gl-short" else {"method": "maione", "order": 5}
    cfg = family_config(tmp_path, "rojas3dof", family, Kp=[80.0, 60.0, 90.0], operator=op)
    ex = load_experiment(cfg)
    runtime_params = family == "PID"  # the params-struct signature runs the same rule
    for prefix, rule in (("z_", "zero"), ("h_", "hold")):
        for name, text in render_sources(describe(ex, precision, prefix, runtime_params, cfg, rule)).items():
            (tmp_path / name).write_text(text)
    (tmp_path / "bad.c").write_text(program(runtime_params))
    exe = tmp_path / "bad"
    proc = subprocess.run(["cc", *WARN_FLAGS, "-O0", "-I", str(tmp_path), "-o", str(exe),
                           str(tmp_path / "bad.c"), str(tmp_path / "z_controller.c"), str(tmp_path / "h_controller.c"),
                           "-lm"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout)
    assert out["ebadsample"] == [gc.STATUS["EBADSAMPLE"]] * 2 == [4, 4] and out["ok"] == 0
    assert out["limit"] == 1e6
    cases = out["cases"][:-1]
    assert len(cases) == 2 * len(CASES)
    for c in cases:
        where = (family, method, precision, c["rule"], c["case"])
        assert c["rc"] == 4, where
        # the documented safe value on every joint: 0 V, or the last good sample's command
        assert 0.0 not in c["u_before"] and None not in c["u_before"], where  # so hold and zero differ
        expected = [0.0] * 3 if c["rule"] == "zero" else c["u_before"]
        assert c["u_bad"] == expected, where
        assert c["state_same"] == 1, where  # the state's bytes: as if the sample had not been taken
        assert c["same_after"] == 1 and c["state_same_end"] == 1, where  # the next good samples: the same u
        assert c["u_next"] is not None and None not in c["u_next"], where


def test_the_option_is_checked_and_recorded(tmp_path, capsys):
    cfg = family_config(tmp_path, "rojas3dof", "PD")
    assert main(["export", "controller", str(cfg), "--out", str(tmp_path / "x"), "--on-bad-sample", "last"]) == 2
    err = capsys.readouterr().err
    assert "--on-bad-sample: 'last' is not one of zero, hold" in err and "Traceback" not in err
    assert not (tmp_path / "x").exists()
    ex = load_experiment(cfg)
    for rule, switch in (("zero", "0"), ("hold", "1")):
        files = render_sources(describe(ex, "double", "k_", False, cfg, rule))
        assert f"#define FX_HOLD_ON_BAD_SAMPLE {switch}\n" in files["k_controller_config.h"]
        header = files["k_controller.h"]
        assert "#define K_EBADSAMPLE 4 " in header and "#define K_INPUT_LIMIT 1000000.0\n" in header
    assert describe(ex, "double", "k_", False, cfg)["on_bad_sample"] == "zero"  # the default: 0 V


LIMITS_PROGRAM = r"""
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "q_controller.h"
#define N Q_N_JOINTS

int main(void)
{
    q_params good, bad;
    q_state s, copy;
    q_real r[N], y[N], u[N];
    int j, k, rc_nan, rc_order, rc_next, zero = 1, same;
    q_default_params(&good);
    q_init(&s);
    for (j = 0; j < N; ++j) { r[j] = (q_real)0.5; y[j] = (q_real)0.1; }
    for (k = 0; k < 5; ++k) (void)q_step(&good, &s, (q_real)(0.001 * k), r, y, u);
    memcpy(&copy, &s, sizeof s);
    bad = good; bad.u_max[0] = (q_real)NAN;          /* a NaN limit: u past it before */
    rc_nan = q_step(&bad, &s, (q_real)0.005, r, y, u);
    for (j = 0; j < N; ++j) if (u[j] != (q_real)0) zero = 0;
    bad = good; bad.u_min[1] = (q_real)5; bad.u_max[1] = (q_real)-5;   /* crossed limits */
    rc_order = q_step(&bad, &s, (q_real)0.005, r, y, u);
    for (j = 0; j < N; ++j) if (u[j] != (q_real)0) zero = 0;
    same = memcmp(&s, &copy, sizeof s) == 0;
    rc_next = q_step(&good, &s, (q_real)0.005, r, y, u);
    printf("{\"einval\": %d, \"rc_nan\": %d, \"rc_order\": %d, \"zero\": %d, \"same\": %d, \"rc_next\": %d, "
           "\"u_next\": %.17g, \"u_max\": %.17g}\n", Q_EINVAL, rc_nan, rc_order, zero, same, rc_next, (double)u[0],
           (double)good.u_max[0]);
    return 0;
}
"""


@pytest.mark.parametrize("precision", ["double", "float"])
def test_runtime_limits_that_are_nan_or_crossed_are_refused_before_any_state(tmp_path, precision):
    # the trial: with --runtime-params, u_max[0] = NAN gave rc 0 and u = 20.07 V past the +-10 V limit;
    # u_min > u_max gave -5 V with rc 0
    cfg = family_config(tmp_path, "rojas3dof", "PID", Kp=[80.0, 60.0, 90.0])
    ex = load_experiment(cfg)
    for name, text in render_sources(describe(ex, precision, "q_", True, cfg, "zero")).items():
        (tmp_path / name).write_text(text)
    (tmp_path / "limits.c").write_text(LIMITS_PROGRAM)
    exe = tmp_path / "limits"
    proc = subprocess.run(["cc", *WARN_FLAGS, "-O0", "-I", str(tmp_path), "-o", str(exe), str(tmp_path / "limits.c"),
                           str(tmp_path / "q_controller.c"), "-lm"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout)
    assert out["einval"] == gc.STATUS["EINVAL"] == 1
    assert out["rc_nan"] == out["rc_order"] == 1 and out["zero"] == 1 and out["same"] == 1
    # back to good limits: a normal sample, its command within them (e = 0.4 rad x K_p = 80 saturates)
    assert out["rc_next"] == 0 and out["u_next"] == out["u_max"] == 10.0
