"""``fopid sweep``: many closed-loop runs of a base config with values varied (Dask)."""
from __future__ import annotations

import sys


__all__ = ["run", "register"]

def run(args) -> int:
    from ..sweep.cluster import CONNECT_TIMEOUT_S
    from ..sweep.runner import SweepError, SweepInterrupted, run_sweep, write_run_config
    from .common import Interrupted

    try:
        if args.run is not None:
            path = write_run_config(args.sweep, args.run, args.out)
            print(f"wrote {path}; run it with: fopid simulate {path}")
            return 0
        if args.workers is not None and args.scheduler:
            raise SweepError("--workers: not with --scheduler (the cluster has its own workers)")
        if args.connect_timeout is not None and not args.scheduler:
            raise SweepError("--connect-timeout: only with --scheduler")
        summary = run_sweep(args.sweep, args.out, workers=args.workers, scheduler=args.scheduler,
                            trajectories=args.trajectories, progress=not args.quiet,
                            connect_timeout_s=args.connect_timeout if args.connect_timeout is not None
                            else CONNECT_TIMEOUT_S)
    except SweepInterrupted as exc:  # one line and exit 130, as every command (fopid's main)
        raise Interrupted(str(exc)) from None
    except SweepError as exc:
        print(f"fopid: error: {exc}", file=sys.stderr)
        return 2
    for note in summary["without_effect"]:
        print(f"fopid: note: {note}", file=sys.stderr)
    print(f"{summary['runs']} runs -> {args.out}/results.parquet, summary.json; meets the specification: "
          f"{summary['meets_specification']} ({100 * summary['pass_rate']:.1f} %), stopped: {summary['stopped']}")
    return 0


def register(sub) -> None:
    sw = sub.add_parser("sweep", help="many closed-loop runs of a base config with values varied (Dask)")
    sw.add_argument("sweep", help="sweep file (TOML)")
    sw.add_argument("--out", required=True, help="output folder (required; resumes when it holds the same sweep)")
    sw.add_argument("--workers", type=int, default=None,
                    help="workers of the local cluster, 1 .. 4 per core (at most 64); default: one per core")
    sw.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler, tcp://HOST:PORT (default: a local cluster)")
    sw.add_argument("--connect-timeout", type=float, default=None, metavar="S",
                    help="seconds to wait for --scheduler to answer (default: 10)")
    sw.add_argument("--run", type=int, default=None, help="write the config of this row into --out and stop (default: run the sweep)")
    sw.add_argument("--trajectories", action="store_true", help="also store every run's samples (Parquet per chunk)")
    sw.add_argument("--quiet", action="store_true", help="no progress bar (for logs)")
    sw.set_defaults(func=run)
