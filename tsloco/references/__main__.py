"""``python -m tsloco.references build | show [--library default|bouncing] [--json]`` (paper: "References")."""

from __future__ import annotations

import argparse
import json
import sys


def _build(args) -> int:
    from tqdm import tqdm

    from tsloco.references.build import build_library

    bars = {}

    def progress(stage, i, n, info):
        if stage not in bars:
            for b in bars.values():
                b.close()
            desc = "optimize gaits" if stage == "optimize" else "joint references (IK)"
            bars[stage] = tqdm(total=n, desc=desc, unit="speed")
        bars[stage].update(1)
        bars[stage].set_postfix({k: (f"{v:.3g}" if isinstance(v, float) else v) for k, v in info.items()})

    from tsloco.references.build import LIBRARY_PARAMS
    from tsloco.references.library import library_path

    res = build_library(args.out or library_path(args.library), params=LIBRARY_PARAMS[args.library],
                        progress=progress)
    for b in bars.values():
        b.close()
    print(f"wrote {res['path']} (hash {res['hash']}) in {res['seconds']:.1f} s "
          f"(optimization {res['optimize_seconds']:.1f} s)")
    if not res["all_success"]:
        print(f"WARNING: IPOPT did not converge at speeds {res['failed']}", file=sys.stderr)
        return 1
    return 0


def _show(args) -> int:
    from tsloco.references import load_library
    from tsloco.references.metrics import format_table, summarize

    lib = load_library(args.path, library=args.library)
    summary = summarize(lib)
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        print(f"library {args.path or args.library}  hash {lib.hash}  robot mass {lib.robot_mass:.3f} kg")
        print(format_table(summary))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tsloco.references", description=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("build", help="optimize the gaits and write the library file")
    b.add_argument("--library", default="default", choices=("default", "bouncing"),
                   help="which packaged library: default (effort-minimal gaits) or bouncing (the authors' "
                        "CoM bounce and mid-stance unloading)")
    b.add_argument("--out", default=None, help="output .npz (default: the library's packaged file)")
    s = sub.add_parser("show", help="print the per-speed summary")
    s.add_argument("--library", default="default", choices=("default", "bouncing"), help="packaged library")
    s.add_argument("--path", default=None, help="library file (default: the packaged --library)")
    s.add_argument("--json", action="store_true", help="JSON: {speed: {key: value}}")
    args = ap.parse_args(argv)
    return _build(args) if args.cmd == "build" else _show(args)


if __name__ == "__main__":
    sys.exit(main())
