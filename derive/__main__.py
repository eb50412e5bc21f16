"""fopid derive [--check] [--out DIR]: regenerate generated/ (the shipped modules and models);
fopid derive --model FILE --out DIR [--check]: derive a user's model (a TOML model file or a URDF) into DIR."""
from __future__ import annotations

import argparse
import contextlib
import json
import signal
import sys
import time
from pathlib import Path

__all__ = ["main"]


def main(argv=None) -> int:
    try:
        with contextlib.ExitStack() as stack:
            return _main(argv, stack)
    except KeyboardInterrupt:  # Ctrl-C: one line, exit 130 (the files written so far are whole: each renamed into place)
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # fopid passes the terminal's Ctrl-C on too: one is enough
        print("fopid derive: interrupted (Ctrl-C); the output folder may be partly updated (derive again)",
              file=sys.stderr)
        return 130


def _main(argv, stack) -> int:
    # SymPy, CasADi and the generators load here, inside main's Ctrl-C handling (a second or more)
    from .pipeline import GENERATED_DIR, derive_all, derive_model, differences, write

    ap = argparse.ArgumentParser(prog="fopid derive", description=__doc__)
    ap.add_argument("--check", action="store_true",
                    help="do not write; exit 1 if the checked-in files differ from a fresh derivation")
    ap.add_argument("--out", type=Path, default=None, help="output folder (default: generated/ of the installed fopid; required with --model)")
    ap.add_argument("--model", type=Path, default=None, help="a model file (.toml) or a URDF to derive into --out (default: the shipped modules and models)")
    ap.add_argument("--export-plant", type=Path, default=None, metavar="MODEL",
                    help=argparse.SUPPRESS)  # internal: fopid export plant
    ap.add_argument("--params", default=None, help=argparse.SUPPRESS)       # internal, with --export-plant
    ap.add_argument("--prefix", default="fopid_", help=argparse.SUPPRESS)   # internal, with --export-plant
    ap.add_argument("--bake", action="store_true", help=argparse.SUPPRESS)  # internal, with --export-plant
    ap.add_argument("--friction", default=None, help=argparse.SUPPRESS)    # internal, with --export-plant
    args = ap.parse_args(argv)
    if args.export_plant is not None:
        from .generators.export_plant import plant_files
        from .model_reader import load
        from .sources.expressions import ExpressionError
        from .sources.model_file import ModelError
        from .symbolic.chain import ChainModel

        if args.out is None or args.params is None:
            print("fopid derive: error: --export-plant needs --out and --params", file=sys.stderr)
            return 2
        try:
            files = plant_files(ChainModel(load(args.export_plant)), json.loads(args.params), args.prefix, args.bake,
                                None if args.friction is None else json.loads(args.friction))
        except (ModelError, ExpressionError, ValueError, TypeError) as exc:
            print(f"fopid derive: error: {exc}", file=sys.stderr)
            return 2
        args.out.mkdir(parents=True, exist_ok=True)
        for name, data in files.items():
            (args.out / name).write_bytes(data)
        print(json.dumps(sorted(files)))
        return 0
    t0 = time.perf_counter()
    if args.model is not None:
        from .sources.expressions import ExpressionError
        from .sources.model_file import ModelError

        if args.out is None:
            print("fopid derive: error: --out: required with --model (the model's generated folder)", file=sys.stderr)
            return 2
        if args.out.resolve() == GENERATED_DIR.resolve():
            print(f"fopid derive: error: --out: {args.out} holds fopid's own generated modules; derive a model into "
                  "a folder of its own", file=sys.stderr)
            return 2
        if not args.check:  # a user's folder: the rule of every output folder (docs/output-folders.md), before the work
            from fopid.runtime.sim.outfolder import OutFolder, OutFolderError

            try:
                stack.enter_context(OutFolder(args.out, "derive"))
            except OutFolderError as exc:
                print(f"fopid derive: error: {exc}", file=sys.stderr)
                return 2
        try:
            files = derive_model(args.model)
        except (ModelError, ExpressionError) as exc:
            print(f"fopid derive: error: {exc}", file=sys.stderr)
            return 2
        except RecursionError:  # a last guard: every known case is a ModelError with its key
            print(f"fopid derive: error: model: {args.model} is nested too deeply to derive", file=sys.stderr)
            return 2
    else:
        from .sources.model_file import ModelError

        try:
            files = derive_all()
        except ModelError as exc:  # e.g. a shipped URDF model without the 'urdf' extra: a message, no traceback
            print(f"fopid derive: error: {exc}", file=sys.stderr)
            return 2
    args.out = args.out or GENERATED_DIR
    if args.check:
        diff = differences(files, args.out, None if args.model is None else json.loads(files['manifest.json'])['module'])
        if diff:
            print(f"{args.out} is out of date ({len(diff)} file(s) differ): {', '.join(diff)}; "
                  + ("run `make derive`" if args.model is None else "derive the model again"))
            return 1
        print(f"{args.out} matches a fresh derivation ({len(files)} files, {time.perf_counter() - t0:.1f} s)")
        return 0
    # generated/ (no --model) is fopid's own: no marker there, its files are the manifest's byte for byte
    changed = write(files, args.out, None if args.model is None else json.loads(files['manifest.json'])['module'])
    print(f"derived {len(files)} files into {args.out} in {time.perf_counter() - t0:.1f} s; "
          f"{len(changed)} changed" + (f": {', '.join(changed)}" if changed else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
