"""``fopid tune relay``: model-free auto-tuning of a flat-phase PI^lambda (or PI^lambda D^alpha) per joint
from relay-feedback tests on the simulated rig.

**The experiment** (Astrom & Hagglund 1984; with a delay to move the oscillation, Chen, Dou, Vinagre &
Monje 2006). Joint j starts at its reference r_j (the config's pose, at rest); for ``HOLD_S`` seconds
the config's own controller holds it and the mean command over the last third of that time is taken
as the bias u_0 (the load that holds the pose: measured, not computed from a model). Then the joint's
controller is replaced by a relay with hysteresis eps [rad] and amplitude d [V] on its error,
optionally delayed by m samples:

    u_j = u_0 + d   if e_j(t - m h) > eps,   u_0 - d   if e_j(t - m h) < -eps,   else unchanged,

while the other joints stay under their configured controllers. Everything runs on the realistic
loop of ``fopid simulate`` (the Python runtime: DAC, encoder quantization, I/O delay, saturation,
gravity, coupling); the relay only replaces the controller's output of joint j.

**What is measured** over the last whole periods of the limit cycle (the switching instants give the
period T_u and w = 2 pi/T_u; the encoder's peak-to-peak the amplitude a):

- the describing function of the relay with hysteresis, N(a) = (4 d/(pi a)) e^{-j asin(eps/a)}, and the
  harmonic balance 1 + N(a) e^{-j w m h} P(j w) = 0: |P(j w)| = pi a/(4 d) and
  arg P(j w) = -pi + asin(eps/a) + w m h;
- the first Fourier coefficients of the command and of the encoder over those periods, P ~ Y_1/U_1
  (the fundamental's balance without the describing function's square-wave approximation; reported
  alongside, and used by ``estimate="fourier"``).

P is what the controller sees: the plant with the DAC, the hold and the I/O delay.

**The design point.** For a crossover w_c (``--wc``; by default a tenth of the plain relay's
oscillation frequency w_u, halved up to :data:`MAX_HALVINGS` times until a flat PI^lambda exists),
tests with delays m are iterated (secant on the phase against ln w; at most :data:`MAX_TESTS` tests)
until oscillations bracket w_c and lie within :data:`NEAR` of the targets w_c/1.3, w_c, 1.3 w_c; the
phase and log-magnitude are fitted as quadratics in ln w through the tests within a factor 2 of w_c,
giving P(j w_c) and the phase slope d arg P/d w at w_c from measurements alone (a second relay test,
not Bode's integral: that approximation needs the static gain of a stable type-0 plant, which a
position servo has not).

**The controller.** The three Monje-Vinagre equalities at w_c (crossover, phase margin, flat phase)
need only P(j w_c) and the slope (:mod:`.frequency`, linear in the gains for given orders): PI^lambda
has K_p, T_i, lambda for them (lambda from the flatness residual, Brent's method); PI^lambda D^alpha
with lambda and alpha given has K_p, T_i, T_d.

**Side by side**, per joint: the relay design and the model-based design (:func:`.frequency.design_freq` on
the linearized sampled plant) at the same w_c and phi_m: the gains, the conditions of each evaluated
on the model (how far the model-free estimate lands from the specification), margins, and the step
metrics of both on the rig (``tuned.toml``: relay; ``tuned_model.toml``: model-based).

References
----------
K.J. Astrom, T. Hagglund, Automatic tuning of simple regulators with specifications on phase and
    amplitude margins, Automatica 20(5), 645-651, 1984.
Y.Q. Chen, H. Dou, B.M. Vinagre, C.A. Monje, A robust tuning method for fractional order PI
    controllers, 2nd IFAC Workshop on Fractional Differentiation and its Applications, 2006.
C.A. Monje, B.M. Vinagre, V. Feliu, Y.Q. Chen, Tuning and auto-tuning of fractional order controllers
    for industry applications, Control Engineering Practice 16(7), 798-812, 2008.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from . import DesignError
from ..sim.tomlfile import load_toml
from .frequency import (DESIGN_FAMILIES, ORDER_RANGE, ROOT_SCAN, Gains, Spec, gain_violations, gains_of_solution,
                        solve_equalities)

__all__ = ["RELAY_FAMILIES", "HOLD_S", "PERIODS", "ANALYSED", "MAX_TESTS", "NEAR",
           "DEFAULT_FRACTION", "MAX_HALVINGS", "DEFAULT_PM", "ESTIMATES", "RelayTest", "relay_test",
           "point_estimate", "design_from_point", "relay_joint", "tune_relay"]

#: The design families relay auto-tuning supports (the flat-phase equations fix their gains).
RELAY_FAMILIES = ("PIl", "PIlDa")
#: Seconds the configured controller holds the joint before the relay starts (the bias is measured then).
HOLD_S = 0.6
#: Relay periods simulated after the hold, and the last ones analysed.
PERIODS, ANALYSED = 14, 6
#: Relay tests per joint, at most.
MAX_TESTS = 12
#: A test is on its target when its frequency is within this relative distance.
NEAR = 0.04
#: Default crossover: w_u / DEFAULT_FRACTION, halved at most MAX_HALVINGS times until a flat PI^lambda exists.
DEFAULT_FRACTION = 10.0
MAX_HALVINGS = 3
#: Default phase margin [deg].
DEFAULT_PM = 45.0
#: Estimates: "df" (the describing function) or "fourier" (the first harmonics).
ESTIMATES = ("df", "fourier")


class _RelayController:
    """The config's controllers on every joint, with joint j's output replaced by the relay after t_switch
    (the :class:`~fopid.runtime.sim.controllers.Controllers` ``step`` interface of ``run_python``)."""

    def __init__(self, ex, j: int, d: float, eps: float, delay: int, t_switch: float):
        from ..sim.controllers import Controllers

        self.base = Controllers(list(ex.joints), ex.period)
        self.j, self.d, self.eps, self.delay, self.t_switch = j, d, eps, delay, t_switch
        self.hold = []
        self.u0 = 0.0
        self.buf = [0.0] * (delay + 1)
        self.state = 1.0
        self.on = False

    def step(self, t, r, y, u):
        self.base.step(t, r, y, u)
        j = self.j
        e = float(r[j] - y[j])
        if t < self.t_switch:
            if t >= self.t_switch * 2 / 3:
                self.hold.append(float(u[j]))
            return
        if not self.on:
            self.on = True
            self.u0 = float(np.mean(self.hold)) if self.hold else 0.0
        self.buf.append(e)
        ed = self.buf.pop(0)
        if ed > self.eps:
            self.state = 1.0
        elif ed < -self.eps:
            self.state = -1.0
        u[j] = self.u0 + self.d * self.state


@dataclass
class RelayTest:
    """One relay test: delay m [samples], the limit cycle's w [rad/s], amplitude a [rad], and P(j w) by the
    describing function (``df``) and by the first harmonics (``fourier``)."""

    delay: int
    w: float
    a: float
    df: complex
    fourier: complex
    periods: int
    u0: float

    def value(self, estimate: str) -> complex:
        return self.df if estimate == "df" else self.fourier

    def to_dict(self) -> dict:
        out = {"delay_samples": self.delay, "w_rad_s": self.w, "amplitude_rad": self.a, "periods": self.periods,
               "bias_v": self.u0}
        for k in ("df", "fourier"):
            v = getattr(self, k)
            out[k] = {"mag": abs(v), "phase_deg": math.degrees(np.angle(v)) - (360.0 if np.angle(v) > 0 else 0.0)}
        return out


def relay_test(ex, j: int, d: float, eps: float, delay: int = 0, w_guess: float | None = None) -> RelayTest:
    """Run one relay test on joint j (module docstring) and estimate P(j w) at its oscillation."""
    from ..sim.loop import run_python
    from ..sim.reference import Reference

    h = ex.period
    t_relay = PERIODS * 2 * math.pi / w_guess if w_guess else 3.0
    t_relay = min(max(t_relay, 60 * h * (delay + 1)), 60.0)
    n = ex.n_joints
    # at rest at the config's final pose, held there (a step reference, whatever the config's trajectory)
    ex_r = replace(ex, q0=tuple(ex.r), qd0=(0.0,) * n, duration=round((HOLD_S + t_relay) / h) * h,
                   reference=Reference())
    ctrl = _RelayController(ex_r, j, d, eps, delay, HOLD_S)
    run = run_python(ex_r, controller=ctrl)
    if run.stopped:
        raise DesignError(f"relay test of joint {j + 1}: the run stopped ({run.stopped})")
    u, y, t = run.u[:, j], run.y[:, j], run.t
    on = t >= HOLD_S
    sw = np.nonzero(on[1:] & (np.diff(np.sign(u - ctrl.u0)) > 0))[0] + 1  # rising switches of the relay
    if sw.size < ANALYSED + 2:
        raise DesignError(f"relay test of joint {j + 1}: no sustained oscillation ({max(sw.size - 1, 0)} periods in "
                          f"{t_relay:.3g} s; raise --amplitude or lower --hysteresis)")
    k0, k1 = sw[-ANALYSED - 1], sw[-1]
    T = (t[k1] - t[k0]) / ANALYSED
    w = 2 * math.pi / T
    seg = slice(k0, k1)
    yy = y[seg] - np.mean(y[seg])
    a = 0.5 * (np.max(yy) - np.min(yy))
    if not a > eps:
        raise DesignError(f"relay test of joint {j + 1}: amplitude {a:.3g} rad not above the hysteresis {eps:.3g} rad")
    df = (math.pi * a / (4 * d)) * np.exp(1j * (-math.pi + math.asin(eps / a) + w * delay * h))
    ph = np.exp(-1j * w * t[seg])
    U1 = np.sum((u[seg] - np.mean(u[seg])) * ph)
    Y1 = np.sum(yy * ph)
    return RelayTest(delay, w, float(a), complex(df), complex(Y1 / U1), ANALYSED, ctrl.u0)


def _unwrapped(v: complex) -> float:
    """arg in (-2 pi, 0]: a plant with an integrator and lags."""
    p = float(np.angle(v))
    return p - 2 * math.pi if p > 0 else p


def point_estimate(tests: list[RelayTest], wc: float, estimate: str) -> dict:
    """P(j w_c) and d arg P/d w at w_c from the tests within a factor 2 of w_c: phase and ln|P| fitted as
    quadratics (two tests: lines) in ln w."""
    pts = sorted((t for t in tests if wc / 2 <= t.w <= 2 * wc), key=lambda t: t.w)
    if len(pts) < 2 or not (pts[0].w <= wc * (1 + NEAR) and pts[-1].w >= wc * (1 - NEAR)):
        raise DesignError(f"relay: the tests do not bracket w_c = {wc:.4g} rad/s (oscillations at "
                          + ", ".join(f"{t.w:.4g}" for t in sorted(tests, key=lambda t: t.w)) + " rad/s)")
    x = np.log([t.w for t in pts]) - math.log(wc)
    ph = np.array([_unwrapped(t.value(estimate)) for t in pts])
    lm = np.log([abs(t.value(estimate)) for t in pts])
    deg = 2 if len(pts) >= 3 else 1
    cp, cm = np.polyfit(x, ph, deg), np.polyfit(x, lm, deg)
    phase, slope_ln = float(np.polyval(cp, 0.0)), float(np.polyval(np.polyder(cp), 0.0))
    mag = float(math.exp(np.polyval(cm, 0.0)))
    return {"w_rad_s": wc, "mag": mag, "phase_deg": math.degrees(phase), "P": mag * np.exp(1j * phase),
            "sigma": slope_ln, "slope_rad_per_rad_s": slope_ln / wc, "tests_used": len(pts), "fit_degree": deg}


def design_from_point(P: complex, sigma: float, wc: float, pm_deg: float, family: str, lam: float = 0.5,
                      alpha: float = 0.5) -> Gains:
    """The flat-phase controller from P(j w_c) and sigma = w_c d arg P/d w alone (module docstring).
    Raises DesignError when no gains within the schema's ranges satisfy the three equalities."""
    theta = float(np.angle(np.exp(1j * (math.radians(pm_deg) - math.pi)) / P))
    fam, R = DESIGN_FAMILIES[family], 1.0 / abs(P)
    solve = lambda lm, al: solve_equalities(fam, theta, sigma, lm, al)  # noqa: E731
    cands = []
    if family == "PIl":
        from ..lti.freq import solve_bracket

        grid = np.linspace(*ORDER_RANGE, ROOT_SCAN)
        res = np.array([solve(v, 1.0)[3] for v in grid])
        ok = np.isfinite(res[:-1]) & np.isfinite(res[1:])  # a non-finite residual brackets nothing
        for i in np.nonzero(ok & (np.sign(res[:-1]) != np.sign(res[1:])))[0]:
            root = solve_bracket(lambda v: solve(v, 1.0)[3], grid[i], grid[i + 1], xtol=1e-14)
            cands.append(gains_of_solution(fam, wc, R, root, 1.0, solve(root, 1.0)))
    elif family == "PIlDa":
        sol = solve(lam, alpha)
        if sol is not None:
            cands.append(gains_of_solution(fam, wc, R, lam, alpha, sol))
    else:
        raise DesignError(f"--family: {family!r}; allowed for relay tuning: {', '.join(RELAY_FAMILIES)}")
    ok = [g for g in cands if not gain_violations(g)]
    if not ok:
        why = ("the flatness residual has no root for 0 < lambda < 1" if family == "PIl" and not cands else
               "; ".join(", ".join(gain_violations(g)) for g in cands) or "singular equations")
        raise DesignError(f"no flat-phase {DESIGN_FAMILIES[family].text} at w_c = {wc:.4g} rad/s, phi_m = {pm_deg:g} deg: "
                          f"{why} (the controller would need {math.degrees(theta):.1f} deg at a plant phase slope of "
                          f"{sigma:.3g} rad per unit ln w)")
    return max(ok, key=lambda g: g.lam)  # several roots: the largest order (the least integral lag per decade)


def _search_tests(ex, j, d, eps, targets, tests, estimate, budget) -> None:
    """Relay tests whose oscillations come within NEAR of each target frequency (secant on the phase)."""
    h = ex.period
    for target in targets:
        for _ in range(4):
            if len(tests) >= budget:
                return
            if any(abs(t.w / target - 1) <= NEAR for t in tests):
                break
            pts = sorted(tests, key=lambda t: abs(math.log(t.w / target)))[:2]
            if len(pts) == 1:  # one test: the phase taken linear in w from -90 deg at w = 0
                t0 = pts[0]
                ph = -math.pi / 2 + (_unwrapped(t0.value(estimate)) + math.pi / 2) * target / t0.w
            else:
                a, b = pts
                if abs(math.log(a.w / b.w)) < 1e-9:
                    ph = _unwrapped(a.value(estimate))
                else:
                    f = math.log(target / a.w) / math.log(b.w / a.w)
                    ph = _unwrapped(a.value(estimate)) + f * (_unwrapped(b.value(estimate)) - _unwrapped(a.value(estimate)))
            amp = min(pts, key=lambda t: abs(math.log(t.w / target))).a
            m = (ph + math.pi - math.asin(min(eps / amp, 1.0))) / (target * h)
            m = max(int(round(m)), 0)
            if any(t.delay == m for t in tests):
                # the nearest integer delay is done: the neighbour on the target's side
                near = min((t for t in tests if t.delay == m), key=lambda t: t.w)
                m = m + (1 if near.w > target else -1)
                if m < 0 or any(t.delay == m for t in tests):
                    break
            tests.append(relay_test(ex, j, d, eps, m, target))


def relay_joint(ex, j: int, wc: float | None, pm_deg: float, family: str, d: float, eps: float,
                estimate: str = "fourier", lam: float = 0.5, alpha: float = 0.5) -> dict:
    """Relay tests and the model-free design of joint j (module docstring)."""
    tests = [relay_test(ex, j, d, eps, 0, None)]
    wu = tests[0].w
    wcs = [wc] if wc is not None else [wu / DEFAULT_FRACTION / 2 ** k for k in range(MAX_HALVINGS + 1)]
    if wc is not None and wc >= wu * (1 - NEAR):
        raise DesignError(f"--wc: {wc:g} rad/s for joint {j + 1} is at or above the relay's own oscillation w_u = "
                          f"{wu:.4g} rad/s; an added delay only lowers the frequency (allowed: w_c < {wu:.4g} rad/s)")
    last_err = None
    for w_target in wcs:
        _search_tests(ex, j, d, eps, [w_target, w_target * 1.3, w_target / 1.3], tests, estimate, MAX_TESTS)
        try:
            pt = point_estimate(tests, w_target, estimate)
            g = design_from_point(pt["P"], pt["sigma"], w_target, pm_deg, family, lam, alpha)
            return {"wu_rad_s": wu, "wc_rad_s": w_target, "estimate": pt, "gains": g, "tests": tests, "error": None}
        except DesignError as exc:
            last_err = str(exc)
    return {"wu_rad_s": wu, "wc_rad_s": wcs[-1], "estimate": None, "gains": None, "tests": tests, "error": last_err}


def tune_relay(config: Path, out: Path, family: str = "PIl", wc=None, pm_deg=None, amplitude_v=None,
               hysteresis_rad=None, lam: float = 0.5, alpha: float = 0.5, estimate: str = "fourier",
               progress: bool = True, noise_limit_v: float | None = None,
               chatter_limit_pct: float | None = None) -> tuple[int, dict]:
    """``fopid tune relay``: (exit code, the content of design.json). ``noise_limit_v``,
    ``chatter_limit_pct``: the command limits replacing the design paths' defaults and the config's
    [spec] (:func:`.command_checks.command_limits`; exit 3 when the tuned rig run misses one)."""
    from . import command_checks as cc
    from tqdm import tqdm

    from ..sim.config import load_experiment, parse_experiment
    from ..lti.loops import implemented_tf
    from ..sim.loop import run_python
    from ..sim.metrics import run_metrics
    from ..sim.config_writer import write_config
    from ..sim.outfolder import claim, write_text
    from ..sim.outputs import finite_or_none, strict_json
    from ..sim.verdicts import Criterion, judge, table
    from ..fo.sampled import operator_entry
    from .freq_report import choose_operator, flag_per_joint, tuned_data
    from .frequency import Infeasible, config_plants, design_freq, evaluate

    if family not in ("PIl", "PIlDa"):
        raise DesignError(f"--family: {family!r}; allowed for relay tuning: {', '.join(RELAY_FAMILIES)}")
    if estimate not in ESTIMATES:
        raise DesignError(f"estimate: {estimate!r}; allowed: {', '.join(ESTIMATES)}")
    for name, v in (("--lam", lam), ("--alpha", alpha)):
        if not (math.isfinite(v) and 0 < v < 1):
            raise DesignError(f"{name}: {v!r} is out of range; allowed: 0 < value < 1")
    config = Path(config)
    ex = load_experiment(config)
    data = load_toml(config, "config", DesignError)
    limits = cc.command_limits(ex.spec, noise_limit_v, chatter_limit_pct)
    n = ex.n_joints
    sat = ex.joints[0].u_max
    d = amplitude_v if amplitude_v is not None else min(0.1 * sat if math.isfinite(sat) else 1.0, 1.0)
    if not (math.isfinite(d) and 0 < d <= (sat if math.isfinite(sat) else 1e4)):
        raise DesignError(f"--amplitude: {d!r} V is out of range; allowed: 0 < d <= {sat:g} V (the saturation)")
    p = ex.model.parameters(**ex.params)
    res_rad = [2 * math.pi / (g * ex.io.encoder_counts_per_rev) if ex.io.encoder_counts_per_rev else 0.0
               for g in ex.model.gear_ratio(p)]
    eps_list = [hysteresis_rad] * n if hysteresis_rad is not None else [max(20 * r, 1e-5) for r in res_rad]
    for e in eps_list:
        if not (math.isfinite(e) and 0 < e < 1):
            raise DesignError(f"--hysteresis: {e!r} rad is out of range; allowed: 0 < eps < 1 rad")
    wcs = flag_per_joint(wc, n, "--wc")
    pms = flag_per_joint(pm_deg if pm_deg is not None else [DEFAULT_PM], n, "--pm")
    for v in wcs:
        if v is not None and not (math.isfinite(v) and v > 0):
            raise DesignError(f"--wc: {v!r} rad/s is out of range; allowed: > 0")
    for v in pms:
        if not (math.isfinite(v) and 0 < v < 180):
            raise DesignError(f"--pm: {v!r} deg is out of range; allowed: 0 < phi_m < 180")
    out = claim(out)
    plants = config_plants(ex, True)
    joints, model_designs, relay_gains = [], [], []
    for j in tqdm(range(n), desc="relay tests", disable=not progress, leave=False):
        r = relay_joint(ex, j, wcs[j], pms[j], family, d, eps_list[j], estimate, lam, alpha)
        entry = {"joint": j + 1, "amplitude_v": d, "hysteresis_rad": eps_list[j], "wu_rad_s": r["wu_rad_s"],
                 "wc_rad_s": r["wc_rad_s"], "pm_deg": pms[j], "tests": [t.to_dict() for t in r["tests"]],
                 "error": r["error"]}
        # the exact response of the linear sampled plant at each test's frequency (the reference of the estimates)
        for t, td in zip(r["tests"], entry["tests"]):
            ref = complex(plants[j].response(np.array([t.w]))[0])
            td["model"] = {"mag": abs(ref), "phase_deg": math.degrees(np.angle(ref)) - (360.0 if np.angle(ref) > 0 else 0)}
        spec = Spec(r["wc_rad_s"], pms[j], flat=True)
        if r["estimate"] is not None:
            pt = r["estimate"]
            ref = complex(plants[j].response(np.array([pt["w_rad_s"]]))[0])
            ref_slope = float(np.imag(plants[j].log_derivative(np.array([pt["w_rad_s"]]))[0]))
            entry["estimate"] = {k: v for k, v in pt.items() if k != "P"}
            entry["model_at_wc"] = {"mag": abs(ref), "phase_deg": math.degrees(np.angle(ref)) - (360 if np.angle(ref) > 0 else 0),
                                    "slope_rad_per_rad_s": ref_slope}
            g = r["gains"]
            entry["controller"] = g.to_dict()
            ev = evaluate(g, plants[j], spec)
            entry["relay_design_on_model"] = {"conditions": ev["conditions"], "margins": ev["margins"],
                                              "peaks": ev["peaks"]}
        else:
            entry["estimate"] = {"w_rad_s": r["tests"][0].w, "mag": abs(r["tests"][0].df),
                                 "phase_deg": math.degrees(np.angle(r["tests"][0].df)), "slope_rad_per_rad_s": math.nan}
            g = None
        relay_gains.append(g)
        try:
            md = design_freq(plants[j], family, spec) if family == "PIl" else None
            if family == "PIlDa":  # the model-based design with the same fixed orders is the relay's equation set
                md = design_freq(plants[j], "PIlDa", spec)
        except Infeasible as exc:
            md = None
            entry["model_error"] = str(exc)
        model_designs.append(md)
        entry["model_design"] = None if md is None else {"controller": md.gains.to_dict(), "conditions": md.conditions,
                                                          "margins": md.evaluation["margins"]}
        joints.append(entry)
    ok = all(g is not None for g in relay_gains)
    result = {"config": str(config), "family": family, "estimate": estimate, "joints": joints, "tuned": ok}
    verdicts, configs = [], []
    if ok:
        ns = lambda gs, wcs_: [SimpleNamespace(gains=g, spec=SimpleNamespace(wc=w)) for g, w in zip(gs, wcs_)]  # noqa: E731
        wcs_used = [jj["wc_rad_s"] for jj in joints]
        op = choose_operator(ns(relay_gains, wcs_used), ex.joints[0].operator.method, ex.period,
                             ex.joints[0].operator.prewarp)
        tuned = tuned_data(data, relay_gains, op, f"{ex.name}_relay"[:64],
                            f"{DESIGN_FAMILIES[family].text} by relay auto-tuning (fopid tune relay) from {config.name}")
        tuned["spec"] = {**tuned.get("spec", {}), **limits}  # `fopid simulate tuned.toml` checks the command limits
        configs.append((out / "tuned.toml", tuned, "Relay auto-tuned (model-free) by `fopid tune relay`."))
        ex_t = parse_experiment(tuned, tuned["experiment"]["name"], config.parent)
        run_r = run_python(ex_t)
        met = run_metrics(run_r)
        result["operator"] = operator_entry(op, ex.period)
        met_m = run_m = None
        if all(m is not None for m in model_designs):
            tm = tuned_data(data, [m.gains for m in model_designs], choose_operator(model_designs, ex.joints[0].operator.method,
                                                                                     ex.period, ex.joints[0].operator.prewarp),
                             f"{ex.name}_relay_model"[:64], f"model-based {DESIGN_FAMILIES[family].text} at the relay's w_c")
            configs.append((out / "tuned_model.toml", tm,
                            "Model-based design at the same w_c, phi_m (fopid tune relay)."))
            run_m = run_python(parse_experiment(tm, tm["experiment"]["name"], config.parent))
            met_m = run_metrics(run_m)
        for j, jj in enumerate(joints):
            jj["rig"] = {k: v for k, v in met["joints"][j].items() if k != "specification"}
            jj["model_rig"] = None if met_m is None else {k: v for k, v in met_m["joints"][j].items()
                                                           if k != "specification"}
            pmv = next(c for c in jj["relay_design_on_model"]["conditions"] if c["condition"] == "phase_margin")
            verdicts.append(judge(f"joint {jj['joint']}: the relay design (no model) meets phi_m = {jj['pm_deg']:g} deg on "
                                  f"the linearized sampled plant within 3 deg",
                                  f"phase margin at w_c {pmv['achieved']:.2f} deg; relay estimate at w_c: |P| = "
                                  f"{jj['estimate']['mag']:.4g} (model {jj['model_at_wc']['mag']:.4g}), arg P = "
                                  f"{jj['estimate']['phase_deg']:.2f} deg (model {jj['model_at_wc']['phase_deg']:.2f})",
                                  abs(pmv["achieved"] - jj["pm_deg"]), Criterion("|PM - phi_m|", "<=", 3.0, "deg")))
            # what the command does to the amplifier: |C S| on the linearized sampled plant, the law at Nyquist, the rig
            a = cc.noise_amplitude(ex_t, j)
            jj["command"] = {"noise_sensitivity": cc.noise_sensitivity(relay_gains[j].fotf(), plants[j], jj["wc_rad_s"]),
                             "nyquist_gain_v_per_rad": cc.nyquist_gain(implemented_tf(ex_t, j), ex.period),
                             "noise_amplitude_rad": a}
            verdicts += cc.command_verdicts(j, "relay design", jj["command"]["noise_sensitivity"],
                                            jj["command"]["nyquist_gain_v_per_rad"], a, ex.io.dac_range_v,
                                            met["joints"][j], limits)
    result["verdicts"] = verdicts
    result["plots"] = _plots(out, joints, plants, ex, run_r if ok else None, run_m if ok else None)
    result["command_limits"] = limits
    result["command_failures"] = cc.rig_failures(verdicts)
    result = finite_or_none(result)
    write_text(out / "design.json", strict_json(result) + "\n")
    write_text(out / "report.md", "\n".join(_report(config, result, table)) + "\n")
    for path, doc, text in configs:  # last: after the report they belong to (as tune freq's)
        write_config(path, doc, text, source_dir=config.parent)
    return (0 if ok and not result["command_failures"] else 3), result


def _plots(out: Path, joints: list[dict], plants, ex, run_r, run_m) -> list[str]:
    """Per joint: ``relay_jointK.png``, each relay test's |P| and arg P (describing function, first
    harmonics) on the linearized sampled plant's response; ``step_jointK.png``, the rig's step of the
    relay design (tuned.toml) and of the model-based one (tuned_model.toml), when written. Returns the names."""
    from ..lti.plots import new_figure, save_figure, step_png

    names = []
    for jj, pl in zip(joints, plants):
        k = jj["joint"]
        ws = [t["w_rad_s"] for t in jj["tests"]] + [jj["wc_rad_s"]]
        lo, hi = min(ws) / 3, max(ws) * 3
        if pl.nyquist:
            hi = min(hi, 0.999 * pl.nyquist)
        w = np.geomspace(lo, hi, 300)
        v = pl.response(w)
        ph = np.degrees(np.unwrap(np.angle(v)))
        ph -= 360.0 * np.ceil(ph[0] / 360.0)  # the phase lag shown in (-360, 0] deg at the lowest frequency
        fig, (a1, a2) = new_figure(2, (7, 6))
        a1.loglog(w, np.abs(v), color="0.4", label="model: linearized sampled plant")
        a2.semilogx(w, ph, color="0.4", label="model: linearized sampled plant")
        for key, mark, lab in (("df", "o", "relay test, describing function"), ("fourier", "x", "relay test, first harmonics")):
            tw = [t["w_rad_s"] for t in jj["tests"]]
            a1.loglog(tw, [t[key]["mag"] for t in jj["tests"]], mark, label=lab)
            a2.semilogx(tw, [t[key]["phase_deg"] for t in jj["tests"]], mark, label=lab)
        for ax in (a1, a2):
            ax.axvline(jj["wc_rad_s"], color="r", lw=0.8, ls=":")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
        a1.set_ylabel("|P| [rad/V]")
        a2.set_ylabel("arg P [deg]")
        a2.set_xlabel("frequency [rad/s] (dotted: the design's w_c)")
        a1.set_title(f"joint {k}: relay tests against the model")
        save_figure(fig, out / f"relay_joint{k}.png")
        names.append(f"relay_joint{k}.png")
        if run_r is not None:
            t = ex.period * np.arange(run_r.q.shape[0])
            ys, labs = [run_r.q[:, k - 1]], ["relay design (tuned.toml), rig"]
            if run_m is not None:
                ys.append(run_m.q[:, k - 1])
                labs.append("model-based design (tuned_model.toml), rig")
            step_png(t, ys, out / f"step_joint{k}.png", labels=labs, title=f"joint {k}: steps on the rig",
                     ylabel="position")
            names.append(f"step_joint{k}.png")
    return names


def _report(config, res, table) -> list[str]:
    from ..fo.sampled import operator_text
    from ..sim.numtext import num as fmt

    lines = [f"# fopid tune relay: {DESIGN_FAMILIES[res['family']].text} on {config.name}", "",
             "Model-free: relay tests with hysteresis on the simulated rig (DAC, encoder, I/O delay), the plant's "
             f"gain and phase from the {'describing function' if res['estimate'] == 'df' else 'first harmonics'}, the "
             "phase slope from relay tests with added delays; then the flat-phase equalities at w_c. Side by side: "
             "the model-based design at the same w_c and phi_m (docs/frequency_design.md).", ""]
    if res.get("operator"):
        lines += [operator_text(res["operator"]), ""]
    for jj in res["joints"]:
        lines += [f"## Joint {jj['joint']}", "", f"Relay d = {jj['amplitude_v']:g} V, eps = {jj['hysteresis_rad']:.3g} rad; "
                  f"w_u = {jj['wu_rad_s']:.4g} rad/s (no added delay); design w_c = {jj['wc_rad_s']:.4g} rad/s, "
                  f"phi_m = {jj['pm_deg']:g} deg.", "",
                  "| delay [samples] | w [rad/s] | a [rad] | DF |P| | DF arg P [deg] | Fourier |P| | Fourier arg P [deg] | "
                  "model |P| | model arg P [deg] |", "|---|---|---|---|---|---|---|---|---|"]
        for t in jj["tests"]:
            lines.append(f"| {t['delay_samples']} | {t['w_rad_s']:.4g} | {t['amplitude_rad']:.3g} | {t['df']['mag']:.4g} | "
                         f"{t['df']['phase_deg']:.2f} | {t['fourier']['mag']:.4g} | {t['fourier']['phase_deg']:.2f} | "
                         f"{t['model']['mag']:.4g} | {t['model']['phase_deg']:.2f} |")
        if jj.get("error"):
            lines += ["", f"No design: {jj['error']}", ""]
            continue
        e, m = jj["estimate"], jj["model_at_wc"]
        lines += ["", f"At w_c: |P| = {e['mag']:.4g} (model {m['mag']:.4g}), arg P = {e['phase_deg']:.2f} deg (model "
                  f"{m['phase_deg']:.2f}), d arg P/d w = {e['slope_rad_per_rad_s']:.4g} s (model {m['slope_rad_per_rad_s']:.4g}).",
                  "", "Margins of both designs by one convention, that of `fopid tune freq`: the exact loop on the linearized "
                  "sampled plant, every crossing (`fopid.runtime.lti.freq.margins_of_response`): PM at the worst gain "
                  "crossover [deg], GM the smallest over the phase crossovers [dB] (none: infinite); arg L(j w_c) + 180 deg "
                  "is the phase margin the design aimed at w_c.", "",
                  "| design | K_p | T_i | T_d | lambda | alpha | PM [deg] | at [rad/s] | arg L(j w_c) + 180 [deg] | "
                  "phase slope [deg/decade] | GM [dB] | rig overshoot [%] | rig settling [s] |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        rows = [("relay (model-free)", jj["controller"], jj["relay_design_on_model"], jj.get("rig"))]
        if jj.get("model_design"):
            rows.append(("model-based", jj["model_design"]["controller"], jj["model_design"], jj.get("model_rig")))
        for lab, c, ev, rig in rows:
            cd = {x["condition"]: x for x in ev["conditions"]}
            slope = cd.get("flat_phase", {}).get("achieved")
            mg = ev["margins"]
            lines.append(f"| {lab} | {fmt(c['Kp'])} | {fmt(c['Ti'])} | {fmt(c['Td'], none='-')} | {fmt(c['lam'])} | "
                         f"{fmt(c['alpha'], none='-')} | {fmt(mg['phase_margin_deg'], '.2f', none='none')} | "
                         f"{fmt(mg['gain_crossover'], '.4g', none='none')} | {cd['phase_margin']['achieved']:.2f} | "
                         f"{fmt(slope, '.3g', none='-')} | {fmt(mg['gain_margin_db'], '.3g', none='infinite')} | "
                         f"{fmt(None if rig is None else rig['overshoot_pct'], '.2f')} | "
                         f"{fmt(None if rig is None else rig['settling_time_s'], '.3g', none='not settled')} |")
        lines.append("")
    lim = res["command_limits"]
    lines += [f"Command limits held on the rig run of tuned.toml: command noise <= {lim['command_noise_v_rms']:g} V rms, "
              f"chatter <= {lim['chatter_pct']:g} % (the design paths' defaults unless the config's [spec], "
              "`--spec-command-noise` or `--spec-chatter` set others)"
              + (": NOT met: " + "; ".join(res["command_failures"]) if res.get("command_failures") else "") + ".", ""]
    if res.get("verdicts"):
        lines += table(res["verdicts"])
    if res.get("plots"):
        lines += [""] + [f"![{p[:-4]}]({p})" for p in res["plots"]]
    return lines
