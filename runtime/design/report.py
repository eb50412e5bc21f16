"""``fopid tune spec``: run a design (runtime/design/search.py), verify it, write what it found.

Outputs in DIR: ``tuned.toml`` (a config ``fopid simulate`` runs as is), ``report.md``
(before/after per joint and step, the spec clause by clause with margins, the optimizer's
history, the robustness pass rate), PNG plots (step responses, voltages, convergence) and
``tuning.json`` (gains, objective, every spec value, iterations, wall time).

The verdict "meets the specification" is computed from the verification runs: the tuned
config run in the Python runtime (what ``fopid simulate`` runs) on every design step,
every joint's every clause against the spec's criterion.
"""
from __future__ import annotations

import copy
from dataclasses import replace
import hashlib
import importlib
import math
import threading
from pathlib import Path

import numpy as np

from ..design import DEFAULT_BUDGET, DEFAULT_TIME_LIMIT_S, DESIGN_COMMAND_LIMITS
from ..sim.config_writer import rebased, write_config
from ..sweep.cluster import CONNECT_TIMEOUT_S
from ..sim.outfolder import claim, savefig, write_text
from ..sim.config import ConfigError, parse_experiment
from ..design.search import (SpecDesign, DesignError, Problem, SearchSpace, TUNED, design_spec, make_problem, population,
                             run_candidate, step_text)
from ..sim.loop import run_python
from ..sim.metrics import run_metrics
from ..sim.shipped import DEFAULT_MODEL
from ..sim.outputs import write_json
from ..sim.spec import CLAUSES, Specification
from ..sim.readfile import read_bytes
from ..sim.tomlfile import load_toml
from ..sim.units import common
from ..sim.verdicts import md_cell
from ..fo.sampled import accuracy_text, band_ceiling, clip_band, operator_accuracy

__all__ = ["NO_FEASIBLE", "load_config", "robust_variants", "SPEC_FLAGS", "command_limits_text", "tune_spec",
           "joint_units"]

#: Exit code of a design that found no feasible gains.
NO_FEASIBLE = 3


def _fmt(v, f=".3g"):
    return "n/a" if v is None else format(v, f)


def load_config(path: Path) -> dict:
    """The config's TOML document, with the errors ``fopid simulate`` gives (as a DesignError)."""
    return load_toml(path, "config", DesignError)


def robust_variants(sweep_file: Path, samples: int) -> tuple[list[dict], list[dict]]:
    """(variants used in the search: the sweep's first ``samples`` runs, or the nominal plant only when
    ``samples`` is 0; every variant of the sweep, on which the tuned gains are verified)."""
    from ..sweep.runner import Sweep, SweepError

    try:
        sw = Sweep(sweep_file)
    except SweepError as exc:
        raise DesignError(f"--robust: {exc}") from None
    every = [{p: col[i] for p, col in zip(sw.paths, sw.columns)} for i in range(sw.n_runs)]
    if not 0 <= samples <= len(every):
        raise DesignError(f"--robust-samples: {samples} is out of range; allowed: 0 .. {len(every)} (the variants "
                          f"of {sweep_file})")
    return (every[:samples] if samples else [{}]), every


#: The command-line flag of each clause.
SPEC_FLAGS = {k: c.flag for k, c in CLAUSES.items()}


def _spec_from(args_spec: dict, ex_spec: Specification) -> Specification:
    """The design's spec: the design paths' command limits (:data:`DESIGN_COMMAND_LIMITS`), the config's
    spec on top and the flags given on top of that; a flag out of range is named as the flag."""
    given = {k: v for k, v in args_spec.items() if v is not None}
    for k, v in given.items():
        c = CLAUSES[k]
        if not 0 < v <= c.upper:  # the config schema's range, named as the flag
            raise DesignError(f"{c.flag}: {v:g} is out of range; allowed: 0 < value <= {c.upper:g} {c.unit}")
    return Specification(**{**DESIGN_COMMAND_LIMITS, **ex_spec.as_dict(), **given})


def command_limits_text(spec: Specification, flags: bool = True) -> str:
    """The report's sentence on the command limits a design holds: each of
    :data:`DESIGN_COMMAND_LIMITS` with its number and whether it is the design path's default."""
    parts = []
    for k, default in DESIGN_COMMAND_LIMITS.items():
        c, v = CLAUSES[k], getattr(spec, k)
        if v is None:
            parts.append(f"{c.text}: none")
        else:
            src = "the design paths' default" if v == default else f"set by the config or {c.flag}; default {default:g}"
            parts.append(f"{c.text} {c.op} {v:g} {c.unit} ({src})")
    how = " (`" + "`, `".join(CLAUSES[k].flag for k in DESIGN_COMMAND_LIMITS) + "` or the config's [spec] set others)"
    return "Command limits held: " + "; ".join(parts) + (how if flags else "") + "."


def tune_spec(config: Path, out: Path, *, family: str | None = None, objective: str = "itae", mode: str = "feedback",
              steps=None, robust: Path | None = None, robust_samples: int = 8, budget: int = DEFAULT_BUDGET,
              time_limit_s: float = DEFAULT_TIME_LIMIT_S, seed: int = 1, workers: int | None = None, scheduler: str | None = None,
              spec_overrides: dict | None = None, bounds: dict | None = None, tune_operator: bool = False, fixed=(),
              progress: bool = True, name: str | None = None, connect_timeout_s: float = CONNECT_TIMEOUT_S) -> tuple[int, dict]:
    """The whole ``fopid tune spec`` job: search, verify, write tuned.toml, tuning.json, report.md
    and the plots into ``out`` (docs/tuning.md).

    Parameters
    ----------
    config : str or Path
        The config to tune.
    out : str or Path
        The output folder.
    family : str, optional
        The controller family (default the config's).
    objective : {"itae", "iae", "energy", "settling"}
        What is minimized among feasible gains.
    mode : {"feedback", "paper"}
        The controller's mode in the tuned config.
    steps : list, optional
        The design steps [rad, m for a prismatic joint]: one list for all joints or one per joint.
    robust : Path, optional
        A sweep file whose variants the tuned gains are checked on (and searched on, ``robust_samples``).
    robust_samples : int
        Variants of ``robust`` used in the search.
    budget : int
        Candidates, at most.
    time_limit_s : float
        Wall time of the search, at most [s].
    seed : int
        The optimizer's seed.
    workers : int, optional
        Dask workers of a LocalCluster.
    scheduler : str, optional
        The address of a running Dask scheduler.
    spec_overrides : dict, optional
        Clauses of the specification replacing the config's.
    bounds : dict, optional
        {quantity: (low, high)} search ranges replacing the defaults.
    tune_operator : bool
        Also tune the fractional operator's order and band.
    fixed : tuple of str
        Gains kept at the config's values.
    progress : bool
        Show a progress bar.
    name : str, optional
        The tuned experiment's name.
    connect_timeout_s : float
        How long to wait for ``scheduler`` [s].

    Returns
    -------
    tuple of (int, dict)
        The exit code (0 when the verified gains meet the specification, 3 otherwise) and the
        content of tuning.json.

    Raises
    ------
    DesignError
        A malformed request, naming the option.
    """

    config = Path(config)
    if robust_samples < 0:  # refused with or without --robust
        raise DesignError(f"--robust-samples: {robust_samples} is out of range; allowed: 0 .. the variants of the "
                          "--robust sweep")
    data = load_config(config)
    try:
        ex0 = parse_experiment(data, config.stem, config.parent)
    except ConfigError as exc:
        raise DesignError(f"config: {exc}") from None
    spec = _spec_from(spec_overrides or {}, ex0.spec)
    base_c = copy.deepcopy(data.get("controller", {}))
    family = family or base_c.get("family", "PDa")
    if mode not in ("paper", "feedback"):
        raise DesignError(f"--mode: {mode!r} is not one of paper, feedback")
    base_c["mode"] = mode
    lowered = _band_within_nyquist(base_c, ex0.period)
    space = SearchSpace(family, ex0.n_joints, bounds, tune_operator, tuple(fixed), band_ceiling(ex0.period))
    population(space, budget)  # a bad --budget is refused before anything starts
    variants, every = ([{}], [{}]) if robust is None else robust_variants(Path(robust), robust_samples)
    problem = make_problem(data, config.parent, steps, variants, spec, objective)
    out = claim(out)  # before the search: a bad --out loses nothing

    client = cluster = None
    from ..sweep.cluster import quiet_dask, check_workers, connect, local_cluster

    _import_in_background("scipy.optimize")  # the optimizer's library (1-1.5 s) loads while the cluster starts
    try:
        n_workers = check_workers(workers)
        if scheduler:
            client = connect(scheduler, connect_timeout_s)
        elif n_workers > 1:
            client, cluster = local_cluster(n_workers)
    except ValueError as exc:
        raise DesignError(str(exc)) from None
    # the plots' library loads while the search runs (its runs hold no GIL): not after it, on the clock
    _import_in_background("fopid.runtime.sim.plots")
    try:
        d = design_spec(problem, space, base_c, budget=budget, time_limit_s=time_limit_s, seed=seed, client=client,
                   progress=progress)
        tuned_c = space.controller(d.best_z, base_c)
        robust_result = None
        if robust is not None:
            robust_result = _robustness(problem, tuned_c, every, client)
    finally:
        with quiet_dask():  # closing while tasks run (Ctrl-C) logs their cancellation: not the user's business
            if client is not None:
                client.close()
            if cluster is not None:
                cluster.close()

    tuned = _tuned_config(data, tuned_c, spec, name or f"{ex0.name}_tuned", config, out)
    tuned_path = out / "tuned.toml"
    _write_tuned(tuned_path, tuned, None)
    verification = _verify(problem, data, tuned, config.parent, tuned_path)
    meets = all(r["meets"] for r in verification["after"]) and verification["simulate"]["meets"]
    result = _summary(config, d, spec, tuned_c, verification, robust_result, problem, meets, seed, budget)
    result["config_mode"] = ex0.joints[0].mode  # the law the config ran (--mode may have changed it)
    result["operator_accuracy"] = _operator_accuracy(ex0, tuned_c)
    result["operator_band_lowered_from_rad_s"] = lowered
    # the report before the verdict in tuned.toml's header: a Ctrl-C between them leaves the header that
    # says "being verified", never one that cites a report.md that is not there
    _write(out, result, d, verification, problem, spec)
    _write_tuned(tuned_path, tuned, result, problem, spec)
    return (0 if meets else NO_FEASIBLE), result


def _band_within_nyquist(controller: dict, period: float) -> list | None:
    """The band rule (:mod:`fopid.runtime.fo.sampled`) on a config's ``[controller.operator]`` band, in
    place: an upper edge past pi/(k T) is lowered to it (the search then runs, and tuned.toml carries, the
    band the sampled controller can implement); a band within it is left as given. Returns the band as
    given when it was lowered, else None."""
    op = controller.get("operator")
    if isinstance(op, dict) and "band" in op:
        given = [float(b) for b in op["band"]]
        band = clip_band(given, period)
        if band != tuple(given):
            op["band"] = list(band)
            return given
    return None


def _operator_accuracy(ex0, controller: dict) -> dict | None:
    """The tuned operator's accuracy as discretized (:func:`fopid.runtime.fo.sampled.operator_accuracy`),
    for the orders nu the tuned joints run; None without a rational operator in feedback mode."""
    from ..sim.config import with_controller
    from ..sim.controllers import FRACTIONAL, HAS_D, HAS_I

    ex = with_controller(ex0, controller)
    jc = ex.joints[0]
    if jc.family not in FRACTIONAL or jc.mode != "feedback":
        return None
    nus = sorted({nu for j in ex.joints for nu, on in ((j.alpha, j.family in HAS_D), (-j.lam, j.family in HAS_I)) if on})
    return operator_accuracy(jc.operator, nus, ex.period)


def _import_in_background(module: str) -> None:
    """Start importing ``module`` in a thread (a later import of it waits for that one to finish)."""
    threading.Thread(target=importlib.import_module, args=(module,), daemon=True).start()


def _robustness(problem: Problem, controller: dict, every: list[dict], client) -> dict:
    """Every variant of the robustness set, every design step: the pass rate of the tuned gains."""
    from ..design.search import run_candidates

    probs = [replace(problem, variants=[v]) for v in every]
    if client is None:
        results = [run_candidate(p, controller) for p in probs]
    else:
        futs = client.map(run_candidates, probs, [[controller]] * len(probs), pure=False)
        results = [r[0] for r in client.gather(futs)]
    passed = sum(r["feasible"] for r in results)
    return {"variants": len(every), "passed": passed, "pass_rate": passed / len(every),
            "stopped": sum(r["stopped"] > 0 for r in results),  # variants with a run that stopped early
            "worst": {k: max(r["worst"].get(k, -math.inf) for r in results) for k in results[0]["worst"]}}


def _tuned_config(data: dict, controller: dict, spec: Specification, name: str, config: Path, out: Path) -> dict:
    out_cfg = copy.deepcopy(data)
    out_cfg.setdefault("experiment", {})["name"] = name
    # relative to the written file, as a config's model path is read: the folder can move as a whole
    out_cfg = rebased(out_cfg, config.parent, out)
    out_cfg["experiment"]["description"] = (f"{controller['family']} tuned by fopid tune spec to {spec.text()} "
                                            f"(from {config.name})")
    out_cfg["controller"] = controller
    out_cfg["spec"] = spec.as_dict()
    return out_cfg


def _meets(m: dict) -> bool:
    """What ``fopid simulate`` prints as "spec met" on every joint, and no early stop."""
    return m["stopped"] is None and all(j["specification"]["meets_specification"] for j in m["joints"])


def _verify(problem: Problem, original: dict, tuned: dict, base_dir: Path, tuned_path: Path) -> dict:
    """The original and the tuned config on every design step, in the Python runtime; and the written
    ``tuned.toml`` itself, loaded and run exactly as ``fopid simulate tuned.toml`` runs it."""
    from ..sim.config import load_experiment

    out = {}
    for label, data in (("before", original), ("after", tuned)):
        rows = []
        p = replace(problem, base=data, variants=[{}])
        for step in problem.steps:
            cfg = p.config(data.get("controller", {}), step, {})
            cfg["spec"] = problem.spec
            # the tuned config's model path is relative to tuned.toml: the problem's base has it absolute
            cfg.setdefault("experiment", {})["model"] = problem.base.get("experiment", {}).get("model", DEFAULT_MODEL)
            ex = parse_experiment(cfg, f"{label}_{step_text(step)}", base_dir)
            run = run_python(ex)
            m = run_metrics(run)
            rows.append({"step": step, "metrics": m, "meets": _meets(m), "run": run})
        out[label] = rows
    m = run_metrics(run_python(load_experiment(tuned_path)))
    out["simulate"] = {"config": str(tuned_path), "metrics": m, "meets": _meets(m)}
    return out


def _summary(config, d: SpecDesign, spec, tuned_c, verification, robust_result, problem, meets, seed, budget) -> dict:
    clauses = spec.clauses()
    per_step = []
    for row in verification["after"]:
        per_step.append({"step": list(row["step"]), "meets": row["meets"], "stopped": row["metrics"]["stopped"],
                         "joints": [{k: {kk: vv for kk, vv in j["specification"][k].items()} for k in clauses}
                                    for j in row["metrics"]["joints"]]})
    worst_margin = {}
    for k in clauses:
        vals = [j["specification"][k]["margin"] for r in verification["after"] for j in r["metrics"]["joints"]]
        worst_margin[k] = None if any(v is None for v in vals) else min(vals)
    gains = {key: tuned_c[key] for key in TUNED[d.family]}  # fixed ones included, as run
    if d.space.tune_operator:
        gains["operator"] = tuned_c["operator"]
    return {"config": str(config), "config_sha256": hashlib.sha256(read_bytes(config, "config", DesignError)).hexdigest(),
            "family": d.family, "mode": tuned_c["mode"], "objective": problem.objective,
            "objective_value": d.best["objective"], "start_objective_value": d.start["objective"],
            "start_feasible": d.start["feasible"],
            "start_violates": [k for k, g in d.start["violation"].items() if g > 0],
            "specification": spec.as_dict(), "meets_specification": meets, "feasible_in_search": d.feasible,
            "worst_margin": worst_margin,
            "peak_command_v": max(j["peak_command_v"] for r in verification["after"] for j in r["metrics"]["joints"]),
            "steps": [list(c) for c in problem.steps], "joint_units": joint_units(problem),
            "simulate_tuned_toml_meets": verification["simulate"]["meets"], "gains": gains,
            "search": {"optimizer": "scipy.optimize.differential_evolution (constraints: feasibility rules)",
                       "variables": [v.name for v in d.space.variables], "bounds": d.space.ranges,
                       "seed": seed, "budget": budget, "evaluations": d.evaluations, "runs": d.runs,
                       "generations": len(d.history), "stopped_by": d.stopped_by, "wall_s": d.wall_s,
                       "kernel_s": d.kernel_s,
                       "robust_variants_in_search": len(problem.variants),
                       "robust_search": bool(problem.variants != [{}])},
            "history": d.history, "verification": per_step, "robustness": robust_result}


def _write_tuned(path: Path, tuned: dict, result: dict | None, problem: Problem | None = None, spec=None) -> None:
    """tuned.toml; its header states the verdict once the verification has measured it."""
    if result is None:
        header = "tuned by `fopid tune spec`: being verified"
    else:
        header = (f"{result['family']} tuned by `fopid tune spec {Path(result['config']).name}`: objective "
                  f"{result['objective']}, spec {spec.text()}.\nMeets the specification on every design step "
                  f"({', '.join(step_text(s) for s in problem.steps)}) and as `fopid simulate` runs this file: "
                  f"{'yes' if result['meets_specification'] else 'NO'} (measured, report.md).")
    write_config(path, tuned, header)


def joint_units(problem: Problem) -> list[str]:
    """Position unit of each joint (rad, or m for a prismatic joint)."""
    from ..sim.units import position_units

    return position_units(parse_experiment(problem.base, "units", Path(problem.base_dir)).model)


def _write(out: Path, result: dict, d: SpecDesign, verification, problem: Problem, spec) -> None:
    write_json(out / "tuning.json", result)
    _plots(out, verification, d, problem)
    write_text(out / "report.md", "\n".join(_report(result, verification, d, problem, spec)) + "\n")


def _units_text(result) -> str:
    u = result["joint_units"]
    return u[0] if len(set(u)) == 1 else ", ".join(f"joint {j + 1} {x}" for j, x in enumerate(u))


def _report(result, verification, d: SpecDesign, problem: Problem, spec: Specification) -> list[str]:
    clauses = spec.clauses()
    pos = common(result["joint_units"])  # rad, m, or "rad or m": the position clauses' unit (as simulate's)
    lines = [f"# fopid tune spec: {result['family']} on {Path(result['config']).name}", ""]
    if result["meets_specification"]:
        lines.append(f"**The tuned gains meet the specification** ({spec.text().replace(' rad', ' ' + pos)}) on every "
                     "joint for every design "
                     "step, measured in the Python runtime, and `fopid simulate tuned.toml` (the written file, run as "
                     "that command runs it) meets it too.")
    else:
        sim = "meets" if verification["simulate"]["meets"] else "does not meet"
        lines.append("**No feasible gains found**: the best point found violates the clauses marked below "
                     f"(`fopid simulate tuned.toml` {sim} the specification).")
    lines += ["", command_limits_text(spec)]
    start_note = "" if result["start_feasible"] else (
        f", infeasible: it violates {', '.join(result['start_violates'])}; the search ranks the violation before "
        "the objective")
    lines += ["", f"Objective: {result['objective']} = {result['objective_value']:.6g} (start: "
              f"{result['start_objective_value']:.6g}{start_note}). Mode: {result['mode']}"
              + (f" (the config's: {result['config_mode']}; `--mode {result['config_mode']}` keeps it)"
                 if result.get("config_mode", result["mode"]) != result["mode"] else "") + ". SpecDesign steps: "
              f"{', '.join(step_text(s) for s in problem.steps)} ({_units_text(result)}) from the start pose, all "
              "joints at once (the config's own step among them).", ""]
    lines += ["## Gains", "", "| quantity | " + " | ".join(f"joint {j + 1}" for j in range(problem.n_joints)) + " |",
              "|---|" + "---|" * problem.n_joints]
    for key in TUNED[d.family]:
        lines.append(f"| {key} | " + " | ".join(f"{v:.6g}" for v in result["gains"][key]) + " |")
    if "operator" in result["gains"]:
        lines += ["", f"Operator: {result['gains']['operator']}"]
    if result.get("operator_accuracy"):
        lines += ["", accuracy_text(result["operator_accuracy"])]
    if result.get("operator_band_lowered_from_rad_s"):
        lo, hi = result["operator_band_lowered_from_rad_s"]
        lines += ["", f"The config's controller.operator.band [{lo:g}, {hi:g}] rad/s reached past pi/(k T): its upper "
                  "edge was lowered to it (the band rule, docs/frequency_design.md)."]
    lines += ["", "## Specification, clause by clause (worst over joints and steps)", "",
              "| clause | worst margin | verdict |", "|---|---|---|"]
    for k, c in clauses.items():
        vals = [(j["specification"][k]["value"], j["specification"][k]["holds"]) for r in verification["after"]
                for j in r["metrics"]["joints"]]
        ok = all(h is not False for _, h in vals) and all(r["metrics"]["stopped"] is None for r in verification["after"])
        unit = pos if c.unit == "rad" else c.unit
        lines.append(f"| {md_cell(c.text().replace(' rad', ' ' + pos))} | {_fmt(result['worst_margin'][k])} {unit} | "
                     f"{'holds' if ok else 'does not hold'} |")
    lines += ["", "## Before (the config as given) and after, per joint and step", "",
              f"| step [{pos}] | joint | " + " | ".join(f"{k} before | after" for k in clauses) + " |",
              "|---|---|" + "---|---|" * len(clauses)]
    for b, a in zip(verification["before"], verification["after"]):
        for j in range(problem.n_joints):
            jb = b["metrics"]["joints"][j]["specification"] if b["metrics"]["joints"] else {}
            ja = a["metrics"]["joints"][j]["specification"]
            cells = []
            for k in clauses:
                vb = jb.get(k, {}).get("value")
                cells.append(f"{_fmt(vb)} | {_fmt(ja[k]['value'])}{'' if ja[k]['holds'] else ' ✗'}")
            lines.append(f"| {step_text(b['step'])} | {j + 1} | " + " | ".join(cells) + " |")
    rb = result["robustness"]
    lines += ["", "## Robustness", ""]
    if rb is None:
        lines.append("No robustness set given (`--robust SWEEP`).")
    else:
        used = result["search"]["robust_variants_in_search"]
        lines.append(f"{rb['passed']} of {rb['variants']} variants meet the specification on every step "
                     f"(pass rate {100 * rb['pass_rate']:.1f} %; " + (f"the search used the first {used})."
                     if result["search"]["robust_search"] else "the search used the nominal plant only)."))
        lines += ["", "| clause | worst over the variants, joints and steps | on every variant |", "|---|---|---|"]
        for k, c in clauses.items():
            unit = pos if c.unit == "rad" else c.unit
            worst = rb["worst"].get(k)
            worst = None if worst is None or not math.isfinite(worst) else worst  # no run had the figure
            ok = c.holds(worst) and rb["stopped"] == 0  # a variant whose run stopped has no figure to hold
            lines.append(f"| {md_cell(c.text().replace(' rad', ' ' + pos))} | {_fmt(worst)} {unit} | "
                         f"{'holds' if ok else 'does not hold'} |")
        if rb["stopped"]:
            lines += ["", f"{rb['stopped']} of {rb['variants']} variants had a run that stopped early (no figures)."]
    s = result["search"]
    lines += ["", "## Search", "", f"{s['optimizer']}; seed {s['seed']}; {s['evaluations']} candidates "
              f"({s['runs']} closed-loop runs) in {s['wall_s']:.1f} s, "
              + (f"{s['generations']} generation{'' if s['generations'] == 1 else 's'} after the initial population"
                 if s["generations"] else "the initial population only") + ", stopped by "
              f"{s['stopped_by']}; the runs took {s['kernel_s']:.1f} s in the generated C, summed over the workers."]
    if d.history:  # one row per generation after the initial population
        lines += ["", "| generation | candidates | wall [s] | best objective | best violation | best feasible objective |",
                  "|---|---|---|---|---|---|"]
    for h in d.history:
        lines.append(f"| {h['generation']} | {h['evaluations']} | {h['wall_s']:.1f} | {_fmt(h['best_objective'], '.5g')} "
                     f"| {_fmt(h['best_violation'], '.3g')} | {_fmt(h['best_feasible_objective'], '.5g')} |")
    lines += ["", "Plots: step_responses.png, voltages.png, convergence.png."]
    return lines


def _plots(out: Path, verification, d: SpecDesign, problem: Problem) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..sim.plots import fixed_margins

    n, steps = problem.n_joints, problem.steps
    units = joint_units(problem)
    pos = units[0] if len(set(units)) == 1 else "rad or m"
    for what, fname, ylabel in (("q", "step_responses.png", f"q [{pos}]"), ("u", "voltages.png", "u [V]")):
        fig, axes = plt.subplots(len(steps), n, figsize=(3.2 * n, 1.9 * len(steps)), sharex=True, squeeze=False)
        for i, (b, a) in enumerate(zip(verification["before"], verification["after"])):
            for j in range(n):
                ax = axes[i][j]
                for row, style, label in ((b, dict(color="0.6", lw=0.9), "before"), (a, dict(color="C0"), "after")):
                    run = row["run"]
                    ax.plot(run.t, getattr(run, what)[:, j], label=label, **style)
                if what == "q":
                    ax.plot(a["run"].t, a["run"].r[:, j], "k--", lw=0.6)
                ax.grid(True, alpha=0.3)
                if i == 0:
                    ax.set_title(f"joint {j + 1}")
                if j == 0:
                    ax.set_ylabel(f"{step_text(steps[i])}\n{ylabel}")
        axes[0][0].legend(fontsize=7)
        for ax in axes[-1]:
            ax.set_xlabel("t [s]")
        fixed_margins(fig, left=0.95, top=0.3, wgap=0.55, hgap=0.2)
        savefig(fig, out / fname, dpi=90)
        plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ev = [h["evaluations"] for h in d.history]
    feas = [h["best_feasible_objective"] for h in d.history]
    ax.plot(ev, [np.nan if f is None else f for f in feas], "o-", ms=3, label="best feasible objective")
    ax.set_xlabel("candidates evaluated")
    ax.set_ylabel(problem.objective)
    ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    ax2 = ax.twinx()
    ax2.plot(ev, [h["best_violation"] or 0.0 for h in d.history], "C3--", lw=0.8, label="violation of the best")
    ax2.set_ylabel("total relative violation", color="C3")
    ax.legend(loc="upper right", fontsize=7)
    fixed_margins(fig, left=1.15, right=0.8)  # a log axis within a decade labels its minor ticks (5.95e-3)
    savefig(fig, out / "convergence.png", dpi=90)
    plt.close(fig)
