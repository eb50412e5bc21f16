"""``fopid export controller|plant``: self-contained C for a servo drive or a HIL rig."""
from __future__ import annotations

from pathlib import Path

from .common import config_arg


__all__ = ["run", "register"]

def run(args) -> int:
    if args.export_command == "plant":
        from ..export.plant import export_plant

        r = export_plant(config_arg(args.config), Path(args.out), prefix=args.prefix, bake_params=args.bake_params,
                         force=args.force)
        print(f"plant of {r['model']} ({'parameters baked in' if args.bake_params else 'parameter vector input'}) "
              f"-> {args.out}: " + ", ".join(r["files"]))
        return 0
    from ..export.build import export_controller

    r = export_controller(config_arg(args.config), Path(args.out), precision=args.precision, prefix=args.prefix,
                          runtime_params=args.runtime_params, force=args.force, target=not args.no_target,
                          on_bad_sample=args.on_bad_sample)
    m = r["measured"]
    print(f"{r['family']} controller, {r['n']} joint{'s' if r['n'] != 1 else ''}, {r['precision']} -> {args.out}/{r['prefix']}controller.c, .h, "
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


def _export_args(p) -> None:
    """What both export commands take."""
    p.add_argument("config", help="config (TOML) whose controller or plant is exported")
    p.add_argument("--out", required=True, help="output folder (must be empty or new, or give --force)")
    p.add_argument("--prefix", default="fopid_", help="prefix of every C name")
    p.add_argument("--force", action="store_true", help="replace the contents of a non-empty --out")


def register(sub) -> None:
    ex_p = sub.add_parser("export", help="export a config's controller (or plant) as self-contained C")
    ex_sub = ex_p.add_subparsers(dest="export_command", required=True)
    ec = ex_sub.add_parser("controller", help="the joint controllers as C99 for a servo drive, with a test harness")
    _export_args(ec)
    ec.add_argument("--precision", default="double", help="arithmetic of the exported step: double or float")
    ec.add_argument("--runtime-params", action="store_true", help="gains in a params struct passed to step")
    ec.add_argument("--no-target", action="store_true", help="skip the Cortex-M4F build and qemu run")
    ec.add_argument("--on-bad-sample", default="zero", metavar="zero|hold",
                    help="what a bad sample (t, r or y NaN, inf or beyond the input limit) commands on every joint: "
                         "zero (0 V, default) or hold (the last good command); the state is left untouched")
    epl = ex_sub.add_parser("plant", help="the plant step (RK4 over the generated dynamics) for hardware-in-the-loop")
    _export_args(epl)
    epl.add_argument("--bake-params", action="store_true", help="the config's parameters as constants")
    ex_p.set_defaults(func=run)
