"""The ``fopid`` command line."""
from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np


def _derive(argv) -> int:
    # A separate process: the runtime never imports the derive stage.
    return subprocess.call([sys.executable, "-m", "fopid.derive", *argv])


DEFAULT_CONFIG = "configs/rojas_fopd.toml"


def _default_config() -> Path:
    here = Path(DEFAULT_CONFIG)
    return here if here.exists() else Path(__file__).resolve().parents[1] / DEFAULT_CONFIG


def simulate_to(config: Path, out: Path, runtime: str = "python") -> int:
    """Run one experiment and write trajectory.csv, metrics.json and the plots into ``out``."""
    from .config import load_experiment
    from .experiment import run_python
    from .trajectory import write_trajectory
    from .metrics import run_metrics
    from .plots import plot_run

    ex = load_experiment(config)
    _writable_folder(out)  # before the run: a bad --out loses no computed result
    if runtime == "c":
        from .c_runtime import run_c

        run = run_c(ex, out / "trajectory.csv")
    else:
        run = run_python(ex)
        write_trajectory(run, out / "trajectory.csv")
    metrics = run_metrics(run)
    metrics["runtime"] = runtime
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    pngs = plot_run(run, out)
    print(f"{ex.name} ({runtime} runtime): {run.t.size} samples -> {out}/trajectory.csv, metrics.json, "
          + ", ".join(p.name for p in pngs))
    for j, m in enumerate(metrics["joints"]):
        fmt = lambda v, f: "n/a" if v is None else format(v, f)  # noqa: E731
        print(f"  joint {j + 1}: overshoot {fmt(m['overshoot_pct'], '.2f')} %, rise {fmt(m['rise_time_s'], '.3f')} s, "
              f"settling {fmt(m['settling_time_s'], '.3f')} s, e_ss {fmt(m['steady_state_error_rad'], '.2e')} rad, "
              f"peak command {fmt(m['peak_command_v'], '.2f')} V, applied {fmt(m['peak_applied_v'], '.2f')} V, "
              f"spec {'met' if m['specification']['meets_specification'] else 'NOT met'}")
    if run.stopped:
        print(f"run stopped early: {run.stopped}", file=sys.stderr)
        return 3
    return 0


def _writable_folder(out: Path) -> Path:
    """Create ``out`` (if needed) and check that files can be written there; a clear error otherwise."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out: {out} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".fopid-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise ValueError(f"--out: {out} is not a writable folder ({exc.strerror})") from None
    return out


OPEN_LOOP_ONLY = ("q0", "voltage", "duration", "period", "substeps")


def _simulate(args, given: set) -> int:
    if args.open_loop:
        if args.config is not None:
            raise ValueError("--open-loop: takes no CONFIG (the open loop has no controller); "
                             "give --q0, --voltage, --duration, --period, --substeps instead")
        if args.runtime != "python":
            raise ValueError("--runtime: the open loop runs in the Python runtime only")
        return _open_loop(args)
    extra = [f"--{k.replace('_', '-')}" for k in OPEN_LOOP_ONLY if k in given]
    if extra:
        raise ValueError(f"{extra[0]}: only with --open-loop (a closed-loop run takes its settings from CONFIG)")
    return simulate_to(Path(args.config) if args.config else _default_config(), Path(args.out), args.runtime)


def _json(out: dict) -> str:
    """JSON with a clear error instead of bare NaN/Infinity (which is not JSON)."""
    def bad(v, path):
        if isinstance(v, float) and not np.isfinite(v):
            return path
        if isinstance(v, dict):
            return next((b for k, x in v.items() if (b := bad(x, f"{path}.{k}" if path else k))), None)
        if isinstance(v, (list, tuple)):
            return next((b for i, x in enumerate(v) if (b := bad(x, f"{path}[{i}]"))), None)
        return None
    where = bad(out, "")
    if where:
        raise ValueError(f"{where}: the result is not finite for these inputs (NaN or infinity)")
    return json.dumps(out, indent=2, allow_nan=False)


def _open_loop(args) -> int:
    from .openloop import simulate_open_loop
    from .plots import plot_positions_and_voltages

    out = _writable_folder(Path(args.out))
    x0 = np.r_[args.q0, 0.0, 0.0, 0.0]
    traj = simulate_open_loop(x0, args.voltage, args.duration, args.period, args.substeps)
    with open(out / "trajectory.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t", "q1", "q2", "q3", "qd1", "qd2", "qd3", "u1", "u2", "u3"])
        for t, x, u in zip(traj.t, traj.x, traj.u):
            w.writerow([f"{t:.6f}", *(f"{v:.12g}" for v in x), *(f"{v:.6g}" for v in u)])
    png = plot_positions_and_voltages(traj.t, traj.q, traj.u, out / "positions.png",
                                      f"open loop, u = {args.voltage} V from q0 = {args.q0} rad")
    print(f"wrote {out / 'trajectory.csv'}, {png}")
    if traj.stopped:
        print(f"run stopped early: {traj.stopped}", file=sys.stderr)
        return 3
    return 0


def _sweep(args) -> int:
    from .sweep import SweepError, SweepInterrupted, run_sweep, write_run_config

    try:
        if args.run is not None:
            path = write_run_config(args.sweep, args.run, args.out)
            print(f"wrote {path}; run it with: fopid simulate {path}")
            return 0
        if args.workers is not None and args.scheduler:
            raise SweepError("--workers: not with --scheduler (the cluster has its own workers)")
        summary = run_sweep(args.sweep, args.out, workers=args.workers, scheduler=args.scheduler,
                            trajectories=args.trajectories)
    except SweepInterrupted as exc:
        print(f"fopid: {exc}", file=sys.stderr)
        return 130
    except SweepError as exc:
        print(f"fopid: error: {exc}", file=sys.stderr)
        return 2
    print(f"{summary['runs']} runs -> {args.out}/results.parquet, summary.json; meets the specification: "
          f"{summary['meets_specification']} ({100 * summary['pass_rate']:.1f} %), stopped: {summary['stopped']}")
    return 0


def _reproduce(args) -> int:
    if args.paper == "lino":
        from .reproduce_lino import reproduce as reproduce_lino

        return reproduce_lino(Path(args.out))
    from .reproduce_rojas import reproduce

    return reproduce(Path(args.out))


def _floats(text: str, option: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise ValueError(f"{option}: {text!r} is not a comma-separated list of numbers") from None


def _tune_spec(args) -> int:
    from .design_report import tune_spec

    bounds = {}
    for b in args.bound or []:
        key, _, rng = b.partition("=")
        vals = _floats(rng, f"--bound {key}")
        if len(vals) != 2:
            raise ValueError(f"--bound: {b!r}; expected KEY=LOW,HIGH (e.g. Kp=1,500)")
        bounds[key] = tuple(vals)
    spec = {"overshoot_pct": args.spec_overshoot, "settling_time_s": args.spec_settling,
            "steady_state_error_rad": args.spec_ess, "peak_voltage_v": args.spec_peak_voltage,
            "peak_rate_v_per_s": args.spec_peak_rate}
    steps = _floats(args.steps, "--steps") if args.steps else None
    kw = {} if steps is None else {"steps": steps}
    config = Path(args.config) if args.config else _default_config()
    code, result = tune_spec(config, Path(args.out), family=args.family, objective=args.objective,
                             mode=args.mode, robust=args.robust, robust_samples=args.robust_samples,
                             budget=args.budget, time_limit_s=args.time_limit, seed=args.seed, workers=args.workers,
                             scheduler=args.scheduler, spec_overrides=spec, bounds=bounds,
                             tune_operator=args.tune_operator, progress=not args.quiet,
                             fixed=tuple(f.strip() for f in (args.fix or "").split(",") if f.strip()), **kw)
    s = result["search"]
    print(f"{result['family']}: {s['evaluations']} candidates ({s['runs']} runs) in {s['wall_s']:.1f} s; "
          f"{result['objective']} = {result['objective_value']:.5g} -> {args.out}/tuned.toml, report.md, tuning.json")
    for k, v in result["gains"].items():
        print(f"  {k} = {v}")
    if result["robustness"] is not None:
        print(f"  robustness: {result['robustness']['passed']} of {result['robustness']['variants']} variants pass")
    if code:
        bad = [k for k, v in result["worst_margin"].items() if v is None or v < 0]
        print(f"no feasible gains found: the best point violates {', '.join(bad) or 'a clause'} "
              f"(see {args.out}/report.md)", file=sys.stderr)
    else:
        print("  meets the specification on every joint and design step (worst margins: "
              + ", ".join(f"{k} {v:.3g}" for k, v in result["worst_margin"].items()) + ")")
    return code


def _tune_compare(args) -> int:
    from .design_compare import compare

    config = Path(args.config) if args.config else _default_config()
    fams = [f.strip() for f in args.families.split(",") if f.strip()]
    result = compare(config, Path(args.out), fams, noise_std_rad=args.noise, robust=args.robust,
                     robust_samples=args.robust_samples, budget=args.budget, time_limit_s=args.time_limit,
                     seed=args.seed, workers=args.workers, progress=not args.quiet,
                     ship=Path(args.ship) if args.ship else None)
    for fam, r in result["families"].items():
        print(f"{fam}: meets spec {'yes' if r['meets_specification'] else 'no'}, {r['objective']} "
              f"{r['objective_value']:.4g}, noise sensitivity {r['noise_sensitivity_v']:.3g} V")
    for c in result["verdicts"]:
        print(f"  {c['claim']}: {c['verdict']} ({c['measured']})")
    print(f"-> {args.out}/compare.md, compare.json")
    return 0


def _export(args) -> int:
    if args.export_command == "plant":
        from .export_plant import export_plant

        r = export_plant(Path(args.config), Path(args.out), prefix=args.prefix, bake_params=args.bake_params,
                         force=args.force)
        print(f"plant of {r['model']} ({'parameters baked in' if args.bake_params else 'parameter vector input'}) "
              f"-> {args.out}: " + ", ".join(r["files"]))
        return 0
    from .export_build import export_controller

    r = export_controller(Path(args.config), Path(args.out), precision=args.precision, prefix=args.prefix,
                          runtime_params=args.runtime_params, force=args.force, target=not args.no_target)
    m = r["measured"]
    print(f"{r['family']} controller, {r['n']} joints, {r['precision']} -> {args.out}/{r['prefix']}controller.c, .h, "
          f"README.md, Makefile, test_{r['prefix']}controller.c")
    print(f"  replay of {m['ref_samples']} samples: max relative error {m['replay_rel']:.3e} (bound {m['tolerance']:.3e})")
    t = m["target"]
    if t["available"]:
        line = f"  Cortex-M4F: .text {t['text']} B, .data {t['data']} B, .bss {t['bss']} B, stack {t['stack_bytes']} B"
        q = t.get("qemu") or {}
        if q.get("available"):
            line += (f"; qemu replay {'PASS' if q['passed'] else 'FAIL'}, {q['instructions_per_step']:.0f} instructions "
                     f"per step ({q['us_per_step_at_168mhz']:.2f} us at 168 MHz)")
        print(line)
    else:
        print(f"  Cortex-M4F: not measured ({t['reason']})")
    return 0


def _tune(args) -> int:
    if args.tune_command == "spec":
        return _tune_spec(args)
    if args.tune_command == "compare":
        return _tune_compare(args)
    from .tuning import analyse, design_piv

    d = design_piv(args.nu, args.ub, args.eps, args.ke, args.te)
    a = analyse(d, args.order, args.center)
    out = {"nu": d.nu, "u_B": d.u_B, "eps": d.eps, "K_E": d.K_E, "T_E": d.T_E, "a": d.a, "T_C": d.T_C,
           "K_I": d.K_I, "K_P": d.K_P, "formula_pm_deg": d.formula_pm_deg, "crossover_rad_s": a.crossover_rad_s,
           "pm_exact_deg": a.pm_exact_deg, "pm_approx_deg": a.pm_approx_deg, "pm_python_control_deg": a.pm_control_deg,
           "bandwidth_rad_s": a.bandwidth_rad_s, "approx_order": a.approx_order, "approx_center_rad_s": a.approx_center_rad_s}
    if args.json:
        print(_json(out))
    else:
        print(f"PI^{d.nu} for K_E = {d.K_E}, T_E = {d.T_E} s, u_B = {d.u_B}, eps = {d.eps}:")
        print(f"  a~ = {d.a:.6g}, T_C = {d.T_C:.6g} s^nu, K_I = {d.K_I:.6g}, K_P = {d.K_P:.6g}")
        print(f"  phase margin: formula (eq. 20) {d.formula_pm_deg:.2f} deg, exact loop {a.pm_exact_deg:.3f} deg at "
              f"{a.crossover_rad_s:.4g} rad/s, Maione N = {a.approx_order}: {a.pm_approx_deg:.3f} deg")
        print(f"  closed-loop bandwidth (-3 dB) {a.bandwidth_rad_s:.4g} rad/s")
    return 0


def _fo_approx(args) -> int:
    from .fo_approx import approximate

    approx = approximate(args.method, args.nu, args.order, args.band, args.center)
    out = {"method": approx.method, "nu": approx.nu, "order": approx.order, "band_rad_s": list(approx.band),
           "center_rad_s": approx.center, "num": approx.num.tolist(), "den": approx.den.tolist(),
           **approx.errors()}
    if args.period is not None:
        d = approx.discretize(args.period, args.prewarp)
        out["discrete"] = {"period_s": d.period, "prewarp_rad_s": d.prewarp, "b": d.b.tolist(), "a": d.a.tolist(),
                           "sos": d.sos.tolist(), "max_pole_abs": float(np.abs(d.poles).max()),
                           **{k: v for k, v in d.errors().items()}}
    if args.json:
        print(_json(out))
    else:
        print(f"{approx.method} approximation of s^{approx.nu} (N = {approx.order}) on "
              f"[{approx.band[0]:g}, {approx.band[1]:g}] rad/s")
        print(f"  num = {out['num']}\n  den = {out['den']}")
        print(f"  max phase error {out['max_phase_error_deg']:.4g} deg, max magnitude error "
              f"{out['max_mag_error_db']:.4g} dB")
        if "discrete" in out:
            dd = out["discrete"]
            print(f"  Tustin at T = {dd['period_s']:g} s: {len(dd['sos'])} sections, max |pole| = "
                  f"{dd['max_pole_abs']:.6f}, phase error {dd['max_phase_error_deg']:.4g} deg, "
                  f"magnitude error {dd['max_mag_error_db']:.4g} dB")
    return 0


def _export_args(p) -> None:
    """What both export commands take."""
    p.add_argument("config", help="config (TOML)")
    p.add_argument("--out", required=True, help="output folder (must be empty or new, or give --force)")
    p.add_argument("--prefix", default="fopid_", help="prefix of every C name (default fopid_)")
    p.add_argument("--force", action="store_true", help="replace the contents of a non-empty --out")


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "derive":
        return _derive(argv[1:])
    ap = argparse.ArgumentParser(prog="fopid", description="fractional-order position control of DC servos")
    sub = ap.add_subparsers(dest="command", required=True)
    sub.add_parser("derive", help="regenerate generated/ (python -m fopid.derive; --check to verify)")
    s = sub.add_parser("simulate", help="run a closed-loop experiment (TOML config) and write CSV, JSON and PNG")
    s.add_argument("config", nargs="?", default=None, help=f"experiment TOML (default: {DEFAULT_CONFIG})")
    s.add_argument("--out", default="out/simulate", help="output folder")
    s.add_argument("--runtime", choices=["python", "c"], default="python",
                   help="python loop over the generated C, or the standalone C program")
    s.add_argument("--open-loop", action="store_true", help="no controller: constant voltages (see --voltage)")
    s.add_argument("--q0", type=float, nargs=3, default=[0.0, 0.3, -0.3], metavar="RAD", help="open loop only")
    s.add_argument("--voltage", type=float, nargs=3, default=[1.0, 1.0, 1.0], metavar="V", help="open loop only")
    s.add_argument("--duration", type=float, default=2.0, help="open loop only [s]")
    s.add_argument("--period", type=float, default=1e-3, help="open loop only: period [s]")
    s.add_argument("--substeps", type=int, default=10, help="open loop only: RK4 substeps per period")
    tp = sub.add_parser("tune", help="controller tuning rules")
    tsub = tp.add_subparsers(dest="tune_command", required=True)
    tv = tsub.add_parser("piv", help="Lino & Maione's PI^nu loop-shaping rule (eqs. 19-22) and its exact analysis")
    tv.add_argument("--nu", type=float, required=True, help="fractional order, 0 < nu < 1")
    tv.add_argument("--ub", type=float, default=0.07, help="u_B = w_B T_E (default 0.07)")
    tv.add_argument("--eps", type=float, default=0.01, help="A(u_B) B(u_B) = eps (default 0.01)")
    tv.add_argument("--ke", type=float, default=None, help="K_E [rad/(V s)] (default 0.9779)")
    tv.add_argument("--te", type=float, default=None, help="T_E [s] (default 0.0798)")
    tv.add_argument("--order", type=int, default=5, help="Maione approximation order N (default 5)")
    tv.add_argument("--center", type=float, default=1.0, help="approximation centre [rad/s] (default 1, as printed)")
    tv.add_argument("--json", action="store_true")
    ts = tsub.add_parser("spec", help="design gains that meet a step-response specification on the realistic loop")
    ts.add_argument("config", nargs="?", default=None, help=f"config (TOML; default {DEFAULT_CONFIG})")
    ts.add_argument("--out", default="out/tuned", help="output folder (default out/tuned)")
    ts.add_argument("--family", default=None, choices=["P", "PD", "PID", "PDa", "PIl", "PIlDa"],
                    help="controller family (default: the config's)")
    ts.add_argument("--objective", default="itae", choices=["itae", "iae", "energy", "settling"])
    ts.add_argument("--mode", default="feedback", choices=["feedback", "paper"],
                    help="fractional terms as feedback of the error (default) or the printed law")
    ts.add_argument("--steps", default=None, help="design steps [rad], comma-separated (default 0.1,-0.1,0.5,-0.5,1,-1)")
    ts.add_argument("--robust", default=None, help="sweep file whose variants must all meet the spec")
    ts.add_argument("--robust-samples", type=int, default=8,
                    help="variants of --robust used in the search (default 8; 0: verify on them only)")
    ts.add_argument("--budget", type=int, default=1500, help="candidates to evaluate, at most (default 1500)")
    ts.add_argument("--time-limit", type=float, default=600.0, help="wall time of the search, at most [s]")
    ts.add_argument("--seed", type=int, default=1)
    ts.add_argument("--workers", type=int, default=None, help="Dask workers (default: all cores; 1: in process)")
    ts.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler")
    ts.add_argument("--spec-overshoot", type=float, default=None, help="overshoot below [%%]")
    ts.add_argument("--spec-settling", type=float, default=None, help="2 %% settling time below [s]")
    ts.add_argument("--spec-ess", type=float, default=None, help="|steady-state error| at most [rad]")
    ts.add_argument("--spec-peak-voltage", type=float, default=None, help="peak command at most [V]")
    ts.add_argument("--spec-peak-rate", type=float, default=None, help="peak command rate at most [V/s]")
    ts.add_argument("--bound", action="append", help="search range KEY=LOW,HIGH (Kp, Ti, Td, alpha, lam, order, "
                    "band_low, band_high); repeatable")
    ts.add_argument("--tune-operator", action="store_true", help="also tune the FO operator's order and band")
    ts.add_argument("--fix", default=None, help="gains kept at the config's values, comma-separated (e.g. lam)")
    ts.add_argument("--quiet", action="store_true", help="no progress bar")
    tc = tsub.add_parser("compare", help="tune FO and integer-order families alike and compare them")
    tc.add_argument("config", nargs="?", default=None, help=f"config (TOML; default {DEFAULT_CONFIG})")
    tc.add_argument("--out", default="out/compare", help="output folder (default out/compare)")
    tc.add_argument("--families", default="PD,PDa,PID,PIlDa", help="comma-separated (default PD,PDa,PID,PIlDa)")
    tc.add_argument("--robust", default=None, help="sweep file: robustness pass rate of each tuned family")
    tc.add_argument("--robust-samples", type=int, default=0, help="variants of --robust used in the search (default 0)")
    tc.add_argument("--noise", type=float, default=1e-4, help="encoder noise std for the noise sensitivity [rad]")
    tc.add_argument("--budget", type=int, default=3000, help="candidates per family (default 3000)")
    tc.add_argument("--time-limit", type=float, default=600.0)
    tc.add_argument("--seed", type=int, default=1)
    tc.add_argument("--workers", type=int, default=None)
    tc.add_argument("--quiet", action="store_true")
    tc.add_argument("--ship", default=None, help="also copy each tuned config into this folder (configs/)")
    sw = sub.add_parser("sweep", help="many closed-loop runs of a base config with values varied (Dask)")
    sw.add_argument("sweep", help="sweep file (TOML)")
    sw.add_argument("--out", required=True, help="output folder (resumes when it holds the same sweep)")
    sw.add_argument("--workers", type=int, default=None, help="workers of the local cluster (default: all cores)")
    sw.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler, tcp://HOST:PORT")
    sw.add_argument("--run", type=int, default=None, help="write the config of this row into --out and stop")
    sw.add_argument("--trajectories", action="store_true", help="also store every run's samples (Parquet per chunk)")
    ex_p = sub.add_parser("export", help="export a config's controller (or plant) as self-contained C")
    ex_sub = ex_p.add_subparsers(dest="export_command", required=True)
    ec = ex_sub.add_parser("controller", help="the joint controllers as C99 for a servo drive, with a test harness")
    _export_args(ec)
    ec.add_argument("--precision", default="double", help="double (default) or float")
    ec.add_argument("--runtime-params", action="store_true", help="gains in a params struct passed to step")
    ec.add_argument("--no-target", action="store_true", help="skip the Cortex-M4F build and qemu run")
    epl = ex_sub.add_parser("plant", help="the plant step (RK4 over the generated dynamics) for hardware-in-the-loop")
    _export_args(epl)
    epl.add_argument("--bake-params", action="store_true", help="the config's parameters as constants")
    rp = sub.add_parser("reproduce", help="run a paper's experiments and write a report")
    rp.add_argument("paper", choices=["rojas", "lino"])
    rp.add_argument("--out", default=None, help="output folder (default: out/reproduce-PAPER)")
    fo_p = sub.add_parser("fo", help="fractional operators")
    fo_sub = fo_p.add_subparsers(dest="fo_command", required=True)
    a = fo_sub.add_parser("approx", help="rational approximation of s^nu, its error and its Tustin discretization")
    a.add_argument("--method", choices=["maione", "oustaloup", "oustaloup-refined"], default="maione")
    a.add_argument("--nu", type=float, required=True, help="order, -1 < nu < 1")
    a.add_argument("--order", type=int, default=5, help="N (Maione: degree; Oustaloup: 2N + 1 zeros/poles)")
    a.add_argument("--band", type=float, nargs=2, metavar=("WB", "WH"), default=None,
                   help="band [rad/s] (default 0.01 100)")
    a.add_argument("--center", type=float, default=None, help="Maione centre [rad/s] (default: band's geometric mean)")
    a.add_argument("--period", type=float, default=None, help="discretize by Tustin at this period [s]")
    a.add_argument("--prewarp", type=float, default=None, help="Tustin prewarp frequency [rad/s]")
    a.add_argument("--json", action="store_true", help="print JSON")
    args = ap.parse_args(argv)
    given = {a.dest for a in s._actions for opt in a.option_strings for x in argv if x == opt or x.startswith(opt + "=")} \
        if args.command == "simulate" else set()
    try:
        if args.command == "simulate":
            return _simulate(args, given)
        if args.command == "fo":
            return _fo_approx(args)
        if args.command == "tune":
            return _tune(args)
        if args.command == "export":
            return _export(args)
        if args.command == "sweep":
            return _sweep(args)
        if args.command == "reproduce":
            args.out = args.out or f"out/reproduce-{args.paper}"
            return _reproduce(args)
    except (ValueError, RuntimeError, ArithmeticError, OSError) as exc:
        # bad input and failed builds: one line naming the cause, no traceback
        print(f"fopid: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
