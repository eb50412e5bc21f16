"""``fopid simulate``: one closed-loop experiment (or the open loop), CSV, JSON and PNG."""
from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

from ..sim import openloop
from ..sim.outfolder import claim, open_atomic
from ..sim.outputs import write_json
from ..sim.shipped import DEFAULT_MODEL
from ..sim.units import common, position_units
from .common import DEFAULT_CONFIG_HELP, Choices, config_or_default, ranged

__all__ = ["simulate_to", "spec_note", "OPEN_LOOP_ONLY", "register", "run"]

def simulate_to(config: Path, out: Path, runtime: str = "python") -> int:
    """Run one experiment and write trajectory.csv, metrics.json and the plots into ``out``."""
    from ..fo.sampled import experiment_warnings
    from ..sim.config import load_experiment
    from ..sim.loop import run_python
    from ..sim.trajectory import write_trajectory
    from ..sim.metrics import run_metrics
    from ..sim.plots import plot_run

    ex = load_experiment(config)
    out = claim(out)  # before the run: a bad --out loses no computed result
    for w in experiment_warnings(ex):
        print(f"warning: {w}", file=sys.stderr)
    if runtime == "c":
        from ..sim.c_runtime import run_c

        run = run_c(ex, out / "trajectory.csv")
    else:
        run = run_python(ex)
        write_trajectory(run, out / "trajectory.csv")
    metrics = run_metrics(run)
    metrics["runtime"] = runtime
    write_json(out / "metrics.json", metrics)  # inf/NaN -> null (docs/simulate.md: strict JSON)
    pngs = plot_run(run, out)
    law = ex.joints[0]
    print(f"{ex.name} ({runtime} runtime, {law.family} {law.mode} law): {run.t.size} samples -> {out}/trajectory.csv, "
          "metrics.json, " + ", ".join(p.name for p in pngs))
    units = position_units(ex.model)
    volts = ex.model.input_unit
    for j, m in enumerate(metrics["joints"]):
        fmt = lambda v, f, unit: "n/a" if v is None else f"{v:{f}} {unit}"  # noqa: E731  (no unit on n/a)
        spec = m["specification"]
        why = ", ".join(k for k, c in spec.items() if k != "meets_specification" and c["holds"] is False)
        na = [k for k, c in spec.items() if k != "meets_specification" and c.get("applicable") is False]
        # a step that never settles (or never reaches 10/90 %) says so; "n/a" stays for a joint without a step
        settling = ("not within the run" if m["settling_time_s"] is None and not na
                    else fmt(m["settling_time_s"], ".3f", "s"))
        rise = "not reached" if m["rise_time_s"] is None and not na else fmt(m["rise_time_s"], ".3f", "s")
        print(f"  joint {j + 1}: overshoot {fmt(m['overshoot_pct'], '.2f', '%')}, rise {rise}, "
              f"settling {settling}, e_ss {fmt(m['steady_state_error_rad'], '.2e', units[j])}, "
              f"peak command {fmt(m['peak_command_v'], '.2f', volts)}, applied {fmt(m['peak_applied_v'], '.2f', volts)}, "
              "spec " + ("met" if spec["meets_specification"] else f"NOT met ({why})")
              + (f"; not applicable: {', '.join(na)} (no step: the reference ends where it starts)" if na else ""))
        if ex.reference.kind != "step":  # a trajectory: how closely q followed r(t)
            print(f"           tracking ({ex.reference.kind}): RMS {fmt(m['tracking_rms_rad'], '.2e', units[j])}, "
                  f"max {fmt(m['tracking_max_rad'], '.2e', units[j])}")
    if not all(m["specification"]["meets_specification"] for m in metrics["joints"]):
        print(spec_note(ex, Path(config)))
    if metrics.get("bad_samples"):
        print(f"  {metrics['bad_samples']} bad sample(s) (a measurement NaN, infinite or beyond the controller's input "
              "limit): the controllers kept their state and commanded 0 V (docs/export.md, a bad sample)")
    if run.stopped:
        print(f"run stopped early: {run.stopped}", file=sys.stderr)
        return 3
    return 0


def _as_shipped(ex) -> bool:
    """True when ``ex`` is one of fopid's shipped configs as shipped (same name and every setting)."""
    from ..sim.config import ConfigError, load_experiment
    from ..sim.shipped import shipped_configs

    path = next((p for p in shipped_configs() if p.stem == ex.name), None)
    if path is None:
        return False
    try:
        return load_experiment(path) == ex
    except (ConfigError, OSError):
        return False


def spec_note(ex, config: Path) -> str:
    """Why a run may miss the spec, and where gains that meet it are: the paper's configs run the
    paper's Section VIII gains on the realistic rig (DAC, +-10 V, encoders), which the paper's ideal
    loop never had; tuned configs beside them meet the spec on this rig. Said only of a shipped config
    run as shipped: a changed copy gets the general note."""
    from ..sim.controllers import FRACTIONAL
    from ..sim.shipped import shipped_config

    spec = ex.spec.text().replace(" rad", " " + common(position_units(ex.model)))  # m for prismatic joints
    shipped = _as_shipped(ex)
    tuned = shipped_config(f"{ex.name}_tuned") if shipped and not ex.name.endswith("_tuned") else None
    if shipped and ex.name.startswith("rojas_") and "paper" in ex.description.lower():
        base = (f"  ({ex.name}: the paper's Section VIII gains on the realistic rig, 16-bit DAC, +-10 V saturation "
                f"and encoders, not the paper's ideal loop; the spec is {spec})")
    else:
        base = f"  (the spec: {spec}; the config's [spec] table or paper 000's)"
        if ex.joints[0].mode == "paper" and ex.joints[0].family in FRACTIONAL:
            base += ("\n  controller.mode = \"paper\" (the default when a config gives none): the fractional terms are "
                     "paper 000's closed forms (Rojas-Moreno & Jara-Sandoval, Section IV), not a fractional operator of "
                     "the measured error; mode = \"feedback\" applies the operator to the error")
    if tuned is not None and tuned.exists():
        base += f"\n  gains tuned to meet it on this rig: {tuned} (make tune, fopid tune spec)"
    else:
        base += f"\n  gains that meet it: fopid tune spec {config} --out DIR"
    return base


OPEN_LOOP_ONLY = ("model", "q0", "voltage", "duration", "period", "substeps")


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
    return simulate_to(config_or_default(args.config), Path(args.out), args.runtime)


def _per_joint(values, n: int, default: list[float], option: str) -> list[float]:
    """An open-loop option's values: one per joint, or one for every joint; the default when not given."""
    if values is None:
        return default
    if len(values) == 1:
        return values * n
    if len(values) != n:
        raise ValueError(f"{option}: {len(values)} values; allowed: one per joint ({n}) or a single number")
    return values


def _open_loop(args) -> int:
    from ..sim.models import load_model
    from ..sim.openloop import simulate_open_loop
    from ..sim.plots import plot_positions_and_voltages
    from ..sim.units import common, position_units

    model = args.model or DEFAULT_MODEL
    try:
        plant = load_model(model)
    except ValueError as exc:
        raise ValueError(f"--model: {exc}".replace("--model: model: ", "--model: ")) from None
    n = plant.n_joints
    # the paper's arm starts from its Fig. pose; any other model from q = 0
    q0 = _per_joint(args.q0, n, [0.0, 0.3, -0.3] if model == DEFAULT_MODEL else [0.0] * n, "--q0")
    volts = _per_joint(args.voltage, n, [1.0] * n, "--voltage")
    out = claim(args.out)
    x0 = np.r_[q0, np.zeros(n)]
    traj = simulate_open_loop(x0, volts, args.duration, args.period, args.substeps, model=plant)
    with open_atomic(out / "trajectory.csv", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t", *[f"q{j + 1}" for j in range(n)], *[f"qd{j + 1}" for j in range(n)],
                    *[f"u{j + 1}" for j in range(n)]])
        for t, x, u in zip(traj.t, traj.x, traj.u):
            w.writerow([f"{t:.6f}", *(f"{v:.12g}" for v in x[:2 * n]), *(f"{v:.6g}" for v in u)])
    unit = plant.input_unit
    png = plot_positions_and_voltages(traj.t, traj.q, traj.u, out / "positions.png",
                                      f"{plant.MODEL_NAME} open loop, u = {volts} {unit} from q0 = {q0}",
                                      labels=list(plant.joint_names), unit=unit,
                                      position_unit=common(position_units(plant)))
    print(f"wrote {out / 'trajectory.csv'}, {png}")
    if traj.stopped:
        print(f"run stopped early: {traj.stopped}", file=sys.stderr)
        return 3
    return 0


def register(sub) -> None:
    s = sub.add_parser("simulate", help="run a closed-loop experiment (TOML config) and write CSV, JSON and PNG")
    s.add_argument("config", nargs="?", default=None, help=f"experiment TOML (default: {DEFAULT_CONFIG_HELP})")
    s.add_argument("--out", default="out/simulate", help="output folder")
    s.add_argument("--runtime", choices=Choices("fopid.runtime.sim", "RUNTIMES"), default="python",
                   help="python loop over the generated C, or the standalone C program")
    s.add_argument("--open-loop", action="store_true", help="no controller: constant voltages (see --voltage)")
    s.add_argument("--model", default=None, help="open loop only: the model (a shipped name, a model file or a "
                   f"derived folder; default: {DEFAULT_MODEL})")
    s.add_argument("--q0", type=ranged(float), nargs="+", default=None, metavar="Q",
                   help="open loop only: start pose, one per joint or one for all [rad, m for prismatic joints] "
                        f"(default: 0 0.3 -0.3 on {DEFAULT_MODEL}, else 0)")
    s.add_argument("--voltage", type=ranged(float), nargs="+", default=None, metavar="V",
                   help="open loop only: constant input, one per joint or one for all [V; N m without motors] "
                        "(default: 1)")
    s.add_argument("--duration", type=float, default=openloop.DURATION_S, help="open loop only: duration [s]")
    s.add_argument("--period", type=float, default=openloop.PERIOD_S, help="open loop only: period [s]")
    s.add_argument("--substeps", type=int, default=openloop.SUBSTEPS, help="open loop only: RK4 substeps per period")
    s.set_defaults(func=run)


def run(args) -> int:
    given = {k for k in OPEN_LOOP_ONLY for x in args.argv
             if x == "--" + k.replace("_", "-") or x.startswith("--" + k.replace("_", "-") + "=")}
    return _simulate(args, given)
