"""Trained policies that ship with the package: ``checkpoint=pretrained:<name>``.

A shipped policy is a small run directory under ``tsloco/data/policies/<name>/``
(``TSLOCO_POLICY_DIR`` points elsewhere): ``checkpoints/latest.pt`` (the final
checkpoint, rsl-rl format), ``.hydra/config.yaml`` (the run's resolved
configuration), ``manifest.json`` and ``metrics.csv``. Everything that takes a run
directory (eval, export, the analysis scripts) takes ``pretrained:<name>`` too.
Outputs for a shipped policy (evaluations, exports) go to
``outputs/pretrained/<name>/`` instead of into the installed package.

Finding a shipped policy is :mod:`tsloco.runs`' (the layer below, which opens every run);
this module ships them. ``python -m tsloco.policies list`` shows what is shipped; ``python -m tsloco.policies
ship <run> --name task`` copies a training run's latest checkpoint and files in
(``ship <run>/checkpoints/model_<it>.pt`` ships that checkpoint, with metrics.csv up
to its iteration).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys

from tsloco.runs import (POLICY_FILES as FILES, PREFIX, CheckpointError, PolicyNotFound, available_policies as available,
                         is_shipped, load_checkpoint, output_dir, policy_root, resolve, shipped_run_dir)
from tsloco.training.run_files import MetricsCSV

__all__ = ["FILES", "PREFIX", "PolicyNotFound", "available", "is_shipped", "output_dir", "policy_root",
           "shipped_run_dir", "ship", "main"]


def ship(path: str, name: str, root: str | None = None) -> str:
    """Copy a run's checkpoint (its latest, or the ``.pt`` named), resolved config, manifest
    and metrics into the policy library; metrics.csv is cut back to the checkpoint's iteration."""
    try:
        run_dir, ckpt_path = resolve(path)
    except CheckpointError as exc:
        raise PolicyNotFound(str(exc)) from None
    files = [ckpt_path] + [os.path.join(run_dir, f) for f in FILES[1:]]
    missing = [os.path.relpath(f, run_dir) for f in files if not os.path.isfile(f)]
    if missing:
        raise PolicyNotFound(f"{run_dir} is not a complete training run (missing {', '.join(missing)})")
    ckpt = load_checkpoint(ckpt_path)
    dest = os.path.join(root or policy_root(), name)
    tmp = dest + ".tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    for f in FILES:
        os.makedirs(os.path.dirname(os.path.join(tmp, f)), exist_ok=True)
        shutil.copy2(ckpt_path if f == FILES[0] else os.path.join(run_dir, f), os.path.join(tmp, f))
    MetricsCSV(os.path.join(tmp, "metrics.csv")).truncate(int(ckpt.get("iter", 0)))
    with open(os.path.join(tmp, "manifest.json")) as f:
        man = json.load(f)
    man["shipped"] = {"from": os.path.abspath(ckpt_path), "iteration": int(ckpt.get("iter", 0)),
                      "samples": int((ckpt.get("infos") or {}).get("samples", 0))}
    with open(os.path.join(tmp, "manifest.json"), "w") as f:
        json.dump(man, f, indent=2)
    shutil.rmtree(dest, ignore_errors=True)
    os.replace(tmp, dest)
    return dest


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m tsloco.policies", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("list", help="the shipped policies")
    sp = sub.add_parser("ship", help="copy a training run's checkpoint into the policy library")
    sp.add_argument("run", help="training run directory (its latest checkpoint) or a checkpoint .pt of one")
    sp.add_argument("--name", required=True, help="policy name, e.g. task or joint")
    a = ap.parse_args(argv)
    try:
        if a.cmd == "list":
            for n in available():
                with open(os.path.join(policy_root(), n, "manifest.json")) as f:
                    info = json.load(f).get("shipped", {})
                print(f"pretrained:{n}  iteration {info.get('iteration', '?')}, {info.get('samples', '?')} samples")
            if not available():
                print(f"no shipped policies in {policy_root()}")
        else:
            print(f"shipped {ship(a.run, a.name)}")
    except (PolicyNotFound, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
