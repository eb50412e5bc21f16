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
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..sim.outfolder import claim, write_bytes, write_text
from ..sim.config import parse_experiment
from ..sim.tomlfile import load_toml
from . import DEFAULT_FAMILIES, NOISE_STD_RAD, DesignError
from ..design.report import command_limits_text, tune_spec
from ..sim.spec import Specification
from ..sim.loop import run_python
from ..sim.verdicts import Criterion, judge, table
from ..sim.outputs import write_json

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
            write_bytes(Path(ship) / f"{tuned_name(config, fam)}.toml", (out / fam / "tuned.toml").read_bytes())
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
    return lines
