"""Run-directory files: manifest.json and resolving ``resume=`` / ``checkpoint=`` paths."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from importlib import metadata

PACKAGES = ("tsloco", "mujoco", "mujoco-menagerie", "pin", "torch", "rsl-rl-lib", "hydra-core",
            "rerun-sdk", "numpy", "numba", "pandas", "gymnasium")


def git_sha() -> dict:
    here = os.path.dirname(os.path.abspath(__file__))
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True,
                             timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain"], cwd=here, capture_output=True, text=True,
                               timeout=10).stdout.strip() != ""
        return {"git_sha": sha or "unknown", "git_dirty": dirty}
    except (OSError, subprocess.SubprocessError):
        return {"git_sha": "unknown", "git_dirty": None}


def write_manifest(run_dir: str, reference_hash: str, extra: dict | None = None) -> str:
    versions = {}
    for p in PACKAGES:
        try:
            versions[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            versions[p] = None
    man = {**git_sha(), "packages": versions, "python": sys.version.split()[0],
           "reference_library_hash": reference_hash, "command": " ".join(sys.argv),
           "host": platform.node(), "cpus": os.cpu_count(), "started": time.strftime("%Y-%m-%dT%H:%M:%S"),
           **(extra or {})}
    path = os.path.join(run_dir, "manifest.json")
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(man, f, indent=2)
    os.replace(tmp, path)
    return path


class CheckpointError(FileNotFoundError):
    pass


class MetricsError(ValueError):
    """A run's metrics.csv is missing, unreadable, empty or lacks a needed column."""


def read_metrics(run_dir: str, required=("iteration", "samples")):
    """A run's ``metrics.csv`` as a DataFrame sorted by iteration (clear errors otherwise)."""
    import pandas as pd

    path = os.path.join(run_dir, "metrics.csv")
    try:
        df = pd.read_csv(path)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise MetricsError(f"{path}: cannot read ({exc})") from None
    missing = [c for c in required if c not in df.columns]
    if missing:
        raise MetricsError(f"{path}: missing columns {', '.join(missing)}")
    if df.empty:
        raise MetricsError(f"{path}: no iterations")
    return df.sort_values("iteration").reset_index(drop=True)


def resolve_checkpoint(path: str) -> tuple[str, str]:
    """(run_dir, checkpoint file) from a run directory, a .pt file or ``pretrained:<name>``
    (a policy shipped with the package, :mod:`tsloco.policies`); clear errors otherwise."""
    from tsloco import policies

    if str(path).startswith(policies.PREFIX):
        try:
            path = policies.resolve(str(path))
        except policies.PolicyNotFound as exc:
            raise CheckpointError(str(exc)) from None
    path = os.path.abspath(os.path.expanduser(str(path)))
    if os.path.isdir(path):
        ckpt = os.path.join(path, "checkpoints", "latest.pt")
        folder = os.path.dirname(ckpt)
        if not os.path.isfile(ckpt) and not (os.path.isdir(folder) and any(
                checkpoint_iteration(f) >= 0 for f in os.listdir(folder))):
            raise CheckpointError(f"{path} is not a tsloco run directory with checkpoints/latest.pt")
        return path, ckpt
    if not os.path.isfile(path):
        raise CheckpointError(f"checkpoint {path} does not exist")
    run_dir = os.path.dirname(os.path.dirname(path)) if os.path.basename(os.path.dirname(path)) == "checkpoints" \
        else os.path.dirname(path)
    return run_dir, path


def checkpoint_iteration(path: str) -> int:
    """The ``<it>`` of a ``model_<it>.pt`` file name (-1 if it is not one)."""
    name = os.path.basename(path)
    if name.startswith("model_") and name.endswith(".pt") and name[6:-3].isdigit():
        return int(name[6:-3])
    return -1


def resume_checkpoint(path: str, warn=print) -> tuple[str, str, dict]:
    """(run_dir, checkpoint file, its contents) to resume from.

    A run directory resumes from ``checkpoints/latest.pt``; if that file is truncated or
    corrupt, ``warn`` gets one line and the newest intact ``model_<it>.pt`` is used
    instead. An explicitly named ``.pt`` file must be intact."""
    run_dir, ckpt = resolve_checkpoint(path)
    if not os.path.isdir(os.path.abspath(os.path.expanduser(str(path)))):
        return run_dir, ckpt, load_checkpoint_dict(ckpt)
    try:
        return run_dir, ckpt, load_checkpoint_dict(ckpt)
    except CheckpointError:
        folder = os.path.dirname(ckpt)
        models = sorted((f for f in os.listdir(folder) if checkpoint_iteration(f) >= 0),
                        key=checkpoint_iteration, reverse=True)
        for name in models:
            try:
                d = load_checkpoint_dict(os.path.join(folder, name))
            except CheckpointError:
                continue
            warn(f"resume: {ckpt} is truncated or corrupt; falling back to {name} "
                 f"(iteration {d.get('iter')})")
            return run_dir, os.path.join(folder, name), d
        raise CheckpointError(f"{ckpt} is truncated or corrupt and no intact checkpoints/model_<it>.pt "
                              f"exists in {folder}") from None


def load_checkpoint_dict(path: str) -> dict:
    import torch

    try:
        d = torch.load(path, weights_only=False, map_location="cpu")
    except Exception as exc:  # not a torch file
        raise CheckpointError(f"{path} is not a checkpoint ({type(exc).__name__}: {exc})") from None
    if not isinstance(d, dict) or "actor_state_dict" not in d:
        raise CheckpointError(f"{path} is not an rsl-rl checkpoint (no actor_state_dict)")
    return d
