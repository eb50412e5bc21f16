"""``fopid tune compare``: does fractional order beat integer order, with everything else equal?

Each family is tuned by :func:`fopid.runtime.design.report.tune_spec` with the same
optimizer, seed, budget, specification, design steps and rig; then each tuned config is
measured the same way: the objective, the worst margin of each clause, the robustness
pass rate (every variant of a sweep file, every design step), the peak command voltage
and the noise sensitivity (the standard deviation of the command in the last second of
the config's own step with Gaussian encoder noise of ``noise_std_rad`` added to the rig's
quantization, worst joint [V]).

The verdict of each pair (PD^alpha against PD, PI^lambda D^alpha against PID) is
computed: the FO family "beats" the integer one iff both meet the specification and the
FO objective is lower (ratio FO/IO < 1); the report says so either way.

On a config with friction (``[friction]``, docs/friction.md) each tuned config, which keeps that
friction, is also measured on the friction rig (runtime/sim/friction_rig.py: steady-state error,
hunting, tracking of a trapezoid), and each pair gets the friction rig's verdicts: FO beats IO there
iff its worst |e_ss| is smaller, its worst hunting amplitude no larger and its tracking RMS smaller;
and the same with the friction feedforward on (friction_rig.feedforward_variant).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..sim.outfolder import claim, write_bytes, write_text
from ..sim.config import parse_experiment
from ..sim.config_writer import rebased, write_config
from ..sim.tomlfile import load_toml
from . import DEFAULT_FAMILIES, NOISE_STD_RAD, DesignError
from ..design.report import command_limits_text, tune_spec
from ..sim.spec import Specification
from ..sim.loop import run_python
from ..sim.verdicts import Criterion, judge, table
from ..sim.outputs import write_json
from ..sim.friction_rig import feedforward_variant, friction_claims, friction_table, measure_friction_rig

__all__ = ["PAIRS", "SHORT", "noise_sensitivity", "tuned_name", "compare_families"]

PAIRS = (("PDa", "PD"), ("PIlDa", "PID"))
#: Short names of the tuned configs: ``<config stem's first word>_<short>_tuned``.
SHORT = {"P": "p", "PD": "pd", "PID": "pid", "PDa": "fopd", "PIl": "fopi", "PIlDa": "fopid"}


def noise_sensitivity(tuned_toml: Path, noise_std_rad: float, window_s: float = 1.0) -> float:
    """Std of the command [V] over the last ``window_s`` of the config's own step with encoder noise, worst joint."""
    data = load_toml(Path(tuned_toml), "config", DesignError)
    data.setdefault("io", {})["noise_std_rad"] = noise_std_rad
    ex = parse_experiment(data, "noise", Path(tuned_toml).parent)
    run = run_python(ex)
    tail = run.t >= run.t[-1] - window_s
    return float(np.max(np.std(run.u[tail], axis=0)))


def _has_friction(tuned_toml: Path) -> bool:
    """Whether a tuned config's plant has friction (its own [friction], or its model file's)."""
    from ..sim.friction import friction_of

    return friction_of(parse_experiment(load_toml(tuned_toml, "config", DesignError), "friction", tuned_toml.parent)).active


def tuned_name(config: Path, family: str) -> str:
    return f"{Path(config).stem.split('_')[0]}_{SHORT[family]}_tuned"


def compare_families(config: Path, out: Path, families=DEFAULT_FAMILIES, noise_std_rad: float = NOISE_STD_RAD, ship: Path | None = None,
            **tune_kw) -> dict:
    """Tune each family alike, measure each alike, judge each FO/IO pair (``fopid tune compare``).

    Parameters
    ----------
    config : str or Path
        The config every family is tuned on.
    out : str or Path
        The output folder: one :func:`~fopid.runtime.design.report.tune_spec` folder per family,
        compare.json, compare.md.
    families : tuple of str
        The families (default :data:`~fopid.runtime.design.DEFAULT_FAMILIES`).
    noise_std_rad : float
        Encoder noise std of the noise sensitivity [rad].
    ship : Path, optional
        Also copy each tuned config there as ``<name>.toml`` (how configs/rojas_*_tuned.toml are made).
    **tune_kw
        Options of :func:`~fopid.runtime.design.report.tune_spec` (budget, seed, ...), the same for
        every family.

    Returns
    -------
    dict
        The content of compare.json: per family its figures, and the verdicts of each FO/IO pair.

    Raises
    ------
    ValueError
        A family that is not one of :data:`SHORT`.
    """
    rows = {}
    for fam in families:
        if fam not in SHORT:
            raise ValueError(f"--families: {fam!r} is not one of {', '.join(SHORT)}")
    out = claim(out)
    for fam in families:
        code, res = tune_spec(config, out / fam, family=fam, name=tuned_name(config, fam), **tune_kw)
        if ship is not None:
            # one file each into a folder of the user's (configs/): written atomically, no folder rule
            # re-based: a relative model path of tuned.toml is read from out/FAMILY, the copy's from ship
            src = out / fam / "tuned.toml"
            doc = load_toml(src, "config", DesignError)
            dst = Path(ship) / f"{tuned_name(config, fam)}.toml"
            if rebased(doc, src.parent, Path(ship)) is doc:
                write_bytes(dst, src.read_bytes())
            else:
                header = "\n".join(ln[2:] for ln in src.read_text().splitlines() if ln.startswith("# "))
                write_config(dst, doc, header, source_dir=src.parent)
        rb = res["robustness"]
        rows[fam] = {"meets_specification": res["meets_specification"], "objective": res["objective"],
                     "objective_value": res["objective_value"], "worst_margin": res["worst_margin"],
                     "robust_pass_rate": None if rb is None else rb["pass_rate"],
                     "peak_command_v": res["peak_command_v"],
                     "noise_sensitivity_v": noise_sensitivity(out / fam / "tuned.toml", noise_std_rad),
                     "evaluations": res["search"]["evaluations"], "wall_s": res["search"]["wall_s"],
                     "gains": res["gains"]}
    claims = []
    for fo_f, io_f in PAIRS:
        if fo_f in rows and io_f in rows:
            a, b = rows[fo_f], rows[io_f]
            both = a["meets_specification"] and b["meets_specification"]
            ratio = a["objective_value"] / b["objective_value"] if both else None
            note = "" if both else ("not comparable: " + ", ".join(f for f, r in ((fo_f, a), (io_f, b))
                                                                    if not r["meets_specification"])
                                    + " meets no feasible point")
            claims.append(judge(f"{fo_f} beats {io_f} on the objective (same optimizer, spec, budget, rig)",
                                f"{a['objective']} {fo_f} / {io_f} = {'n/a' if ratio is None else f'{ratio:.3f}'}",
                                ratio, Criterion(f"{a['objective']} ratio FO / IO", "<", 1.0), note))
            if a["robust_pass_rate"] is not None and b["robust_pass_rate"] is not None:
                gain = a["robust_pass_rate"] - b["robust_pass_rate"] if both else None
                claims.append(judge(f"{fo_f} is more robust than {io_f} (pass rate over the robustness set)",
                                    f"pass rate {fo_f} {100 * a['robust_pass_rate']:.1f} %, {io_f} "
                                    f"{100 * b['robust_pass_rate']:.1f} %", gain,
                                    Criterion("pass rate FO - IO", ">", 0.0), note))
            nratio = a["noise_sensitivity_v"] / b["noise_sensitivity_v"] if both else None
            claims.append(judge(f"{fo_f} is less sensitive to encoder noise than {io_f}",
                                f"std of u in steady state: {fo_f} {a['noise_sensitivity_v']:.3g} V, {io_f} "
                                f"{b['noise_sensitivity_v']:.3g} V", nratio,
                                Criterion("noise sensitivity ratio FO / IO", "<", 1.0), note))
    result = {"config": str(config), "noise_std_rad": noise_std_rad, "families": rows, "verdicts": claims,
              "command_limits": command_limits_text(Specification(**res["specification"]), flags=False) if rows else ""}
    if rows and _has_friction(out / next(iter(rows)) / "tuned.toml"):
        docs = {fam: load_toml(out / fam / "tuned.toml", "config", DesignError) for fam in rows}
        friction = {fam: measure_friction_rig(d, out / fam, fam) for fam, d in docs.items()}
        # and each with the friction feedforward at the rig's own Coulomb friction (friction_rig.FEEDFORWARD)
        ff = {fam: measure_friction_rig(feedforward_variant(d), out / fam, fam + "_ff") for fam, d in docs.items()}
        result["friction"] = {"families": friction, "families_with_feedforward": ff, "verdicts": [
            c for fo_f, io_f in PAIRS if fo_f in rows and io_f in rows
            for c in friction_claims(fo_f, friction[fo_f], io_f, friction[io_f])
            + friction_claims(fo_f + " + FF", ff[fo_f], io_f + " + FF", ff[io_f])]}
    write_json(out / "compare.json", result)
    write_text(out / "compare.md", "\n".join(_report(result)) + "\n")
    return result


def _f(v, f=".4g"):
    return "n/a" if v is None else format(v, f)


def _report(result: dict) -> list[str]:
    rows = result["families"]
    clauses = list(next(iter(rows.values()))["worst_margin"])
    lines = [f"# Fractional against integer order on {Path(result['config']).name}", "",
             "Every family tuned by `fopid tune spec` with the same optimizer, seed, budget, specification, design "
             "steps and rig; each measured the same way (the worst joint and step). "
             + result.get("command_limits", ""), "",
             "| family | meets spec | objective | " + " | ".join(f"margin {k}" for k in clauses)
             + " | robustness pass rate | peak command [V] | noise sensitivity [V] | candidates | wall [s] |",
             "|---|---|---|" + "---|" * len(clauses) + "---|---|---|---|---|"]
    for fam, r in rows.items():
        lines.append(f"| {fam} | {'yes' if r['meets_specification'] else 'no'} | {_f(r['objective_value'])} | "
                     + " | ".join(_f(r["worst_margin"][k]) for k in clauses)
                     + f" | {_f(None if r['robust_pass_rate'] is None else 100 * r['robust_pass_rate'], '.1f')}"
                     f"{'' if r['robust_pass_rate'] is None else ' %'} | {_f(r['peak_command_v'])} | "
                     f"{_f(r['noise_sensitivity_v'])} | {r['evaluations']} | {r['wall_s']:.1f} |")
    lines += ["", f"Noise sensitivity: std of the command over the last second of the config's own step with "
              f"encoder noise sigma = {result['noise_std_rad']:g} rad added to the rig's quantization.", ""]
    lines += table(result["verdicts"])
    if "friction" in result:
        fr = result["friction"]
        lines += ["", "## On the friction rig", "",
                  "The config's `[friction]` (docs/friction.md): each tuned config's own step (e_ss: the mean error over "
                  "the last 5 %; hunting over the last half of the run, a sustained cycle above 2 encoder counts at the "
                  "joint) and the same step as a trapezoid (tracking RMS of r(t) - q).", ""]
        lines += table(fr["verdicts"]) + [""] + friction_table(
            {**fr["families"], **{f + " + FF": v for f, v in fr["families_with_feedforward"].items()}})
        lines += ["", "+ FF: with `controller.friction_compensation` at the rig's own coulomb_v (fopid.runtime.sim."
                  "friction_rig.FEEDFORWARD)."]
    return lines
