"""What friction changes: the figures of a config on a rig with friction, and the verdicts of a
fractional-order controller against an integer-order one there (docs/friction.md, "What friction
changes").

Three measurements per config, each in the batch kernel (bit for bit the Python runtime's):

* the config's own step: each joint's steady-state error (metrics.py's e_ss, the mean error over the
  last 5 % of the run) and its hunting figures (runtime/sim/hunting.py: limit-cycle amplitude and
  period over the last half of the run, hunting iff a sustained cycle of more than
  :data:`~fopid.runtime.sim.hunting.HUNTING_COUNTS` encoder counts at the joint);
* the same config with a trapezoid reference (:data:`TRAPEZOID`: the same q0 and r, per joint
  ``v_max`` and ``a_max``): each joint's tracking RMS of r(t) - q over the run.

The verdict of a pair: **FO beats IO on the friction rig iff** (1) its worst |e_ss| is smaller, (2) its
worst hunting amplitude (0 for a joint that does not hunt) is no larger, and (3) its worst tracking RMS
on the trapezoid is smaller; each clause is also reported on its own. A run that stopped has no figures,
and a clause without a figure does not hold.
"""
from __future__ import annotations

import copy
from pathlib import Path

from ..sim.config import parse_experiment
from ..sim.friction import friction_of
from ..sim.hunting import run_hunting
from ..sim.kernel import run_kernel
from ..sim.numtext import num
from ..sim.metrics import run_metrics
from ..sim.verdicts import Criterion, all_of, judge

__all__ = ["FEEDFORWARD", "TRAPEZOID", "feedforward_variant", "trapezoid_variant", "measure_friction_rig", "friction_claims", "friction_table"]

#: The trapezoid of the tracking figures: per joint v_max [rad/s] and a_max [rad/s^2] (for the rojas
#: steps of 0.5 rad: 0.2 s of acceleration, 0.3 s at 1 rad/s, 0.2 s of deceleration).
TRAPEZOID = {"kind": "trapezoid", "v_max": 1.0, "a_max": 5.0}


#: The friction feedforward of the "+ FF" variants (docs/controllers.md, "Friction compensation"), with
#: the rig's own F_c (a perfectly identified Coulomb friction): v_eps = 0.01 rad/s and tau_e = 0.01 s,
#: so that the tanh of e/(v_eps tau_e) is 1e-4 rad wide, four encoder counts of the rojas joints.
FEEDFORWARD = {"velocity_rad_s": 0.01, "error_time_s": 0.01}


def feedforward_variant(data: dict) -> dict:
    """A copy of ``data`` whose controller compensates the config's ``[friction] coulomb_v`` (the model
    file's defaults included) by :data:`FEEDFORWARD` (``controller.friction_compensation`` without its
    own coulomb_v: the plant's; a config without Coulomb friction is refused when it is parsed)."""
    out = copy.deepcopy(data)
    out.setdefault("controller", {})["friction_compensation"] = dict(FEEDFORWARD)
    out.setdefault("experiment", {})["name"] = out.get("experiment", {}).get("name", "experiment") + "_ff"
    return out


def trapezoid_variant(data: dict) -> dict:
    """A copy of the config document ``data`` with :data:`TRAPEZOID` as its reference (q0, r kept)."""
    out = copy.deepcopy(data)
    ref = out.setdefault("reference", {})
    ref.update(TRAPEZOID)
    out.setdefault("experiment", {})["name"] = out.get("experiment", {}).get("name", "experiment") + "_trapezoid"
    return out


def _worst(values):
    """The largest of the values; None if any is None (a figure that does not exist)."""
    values = list(values)
    return None if not values or any(v is None for v in values) else max(values)


def measure_friction_rig(data: dict, base: Path | None = None, name: str = "friction") -> dict:
    """The friction rig's figures of one config document ``data`` (its own [friction]).

    Returns
    -------
    dict
        ``joints`` (per joint ``steady_state_error_rad``, ``limit_cycle_amplitude_rad``,
        ``limit_cycle_period_s``, ``hunting``, ``threshold_rad`` and ``tracking_rms_rad``,
        ``tracking_max_rad`` of the trapezoid), the worst joint's ``worst_abs_e_ss_rad``,
        ``worst_hunting_amplitude_rad`` (0 when no joint hunts), ``hunting_joints`` and
        ``worst_tracking_rms_rad`` (None where a run stopped), ``stopped`` and ``friction_active``.
    """
    ex = parse_experiment(data, name, base)
    run = run_kernel(ex)
    step = run_metrics(run)
    hunt = run_hunting(run)
    trap = run_kernel(parse_experiment(trapezoid_variant(data), name + "_trapezoid", base))
    tm = run_metrics(trap)
    joints = []
    for j, (m, lc, tj) in enumerate(zip(step["joints"], hunt, tm["joints"])):
        joints.append({"steady_state_error_rad": None if run.stopped else m["steady_state_error_rad"],
                       "limit_cycle_amplitude_rad": lc["limit_cycle_amplitude_rad"],
                       "limit_cycle_period_s": lc["limit_cycle_period_s"], "hunting": lc["hunting"],
                       "threshold_rad": lc["threshold_rad"],
                       "tracking_rms_rad": None if trap.stopped else tj["tracking_rms_rad"],
                       "tracking_max_rad": None if trap.stopped else tj["tracking_max_rad"]})
    e_ss = [None if j["steady_state_error_rad"] is None else abs(j["steady_state_error_rad"]) for j in joints]
    return {"friction_active": friction_of(ex).active, "stopped": run.stopped or trap.stopped, "joints": joints,
            "worst_abs_e_ss_rad": _worst(e_ss),
            "worst_hunting_amplitude_rad": None if run.stopped else max(
                [j["limit_cycle_amplitude_rad"] for j in joints if j["hunting"]] or [0.0]),
            "hunting_joints": sum(bool(j["hunting"]) for j in joints),
            "worst_tracking_rms_rad": _worst(j["tracking_rms_rad"] for j in joints)}


def _diff(a, b):
    return None if a is None or b is None else a - b




def friction_claims(fo: str, a: dict, io: str, b: dict) -> list[dict]:
    """The report rows of the pair FO ``fo`` (figures ``a``, :func:`measure_friction_rig`) against IO
    ``io`` (``b``): the three clauses and the combined verdict (see the module's docstring)."""
    e_ss = (_diff(a["worst_abs_e_ss_rad"], b["worst_abs_e_ss_rad"]),
            Criterion("worst |e_ss| FO - IO", "<", 0.0, "rad"))
    hunt = (_diff(a["worst_hunting_amplitude_rad"], b["worst_hunting_amplitude_rad"]),
            Criterion("worst hunting amplitude FO - IO", "<=", 0.0, "rad"))
    track = (_diff(a["worst_tracking_rms_rad"], b["worst_tracking_rms_rad"]),
             Criterion("worst trapezoid tracking RMS FO - IO", "<", 0.0, "rad"))
    thr = a["joints"][0]["threshold_rad"]
    m_e = f"worst |e_ss|: {fo} {num(a['worst_abs_e_ss_rad'], '.3g', 'rad')}, {io} {num(b['worst_abs_e_ss_rad'], '.3g', 'rad')}"
    m_h = (f"joints hunting (> {thr:.3g} rad, {len(a['joints'])} joints): {fo} {a['hunting_joints']}, {io} "
           f"{b['hunting_joints']}; worst amplitude {fo} {num(a['worst_hunting_amplitude_rad'], '.3g', 'rad')}, {io} "
           f"{num(b['worst_hunting_amplitude_rad'], '.3g', 'rad')}")
    m_t = (f"worst tracking RMS on the trapezoid (v_max {TRAPEZOID['v_max']:g} rad/s, a_max {TRAPEZOID['a_max']:g} "
           f"rad/s^2): {fo} {num(a['worst_tracking_rms_rad'], '.3g', 'rad')}, {io} {num(b['worst_tracking_rms_rad'], '.3g', 'rad')}")
    return [
        judge(f"{fo} has a smaller steady-state error than {io} on the friction rig", m_e, e_ss[0], e_ss[1]),
        judge(f"{fo} hunts no more than {io} on the friction rig", m_h, hunt[0], hunt[1]),
        judge(f"{fo} tracks a trapezoid better than {io} on the friction rig", m_t, track[0], track[1]),
        all_of(f"{fo} beats {io} on the friction rig (smaller |e_ss|, no larger hunting, better tracking)",
               f"{m_e}; {m_h}; {m_t}",
               [("e_ss", *e_ss), ("hunting", *hunt), ("tracking", *track)]),
    ]


def friction_table(rows: dict) -> list[str]:
    """Markdown rows, one per joint of each config: e_ss, hunting amplitude, period, verdict, tracking."""
    lines = ["| config | joint | e_ss [rad] | limit-cycle amplitude [rad] | period [s] | hunting | "
             "trapezoid tracking RMS / max [rad] |", "|---|---|---|---|---|---|---|"]
    for label, f in rows.items():
        for j, m in enumerate(f["joints"]):
            lines.append(f"| {label} | {j + 1} | {num(m['steady_state_error_rad'], '.2e')} | "
                         f"{num(m['limit_cycle_amplitude_rad'], '.2e')} | {num(m['limit_cycle_period_s'], '.3g')} | "
                         f"{'yes' if m['hunting'] else 'no'} | {num(m['tracking_rms_rad'], '.2e')} / "
                         f"{num(m['tracking_max_rad'], '.2e')} |")
    return lines
