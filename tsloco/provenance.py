"""Where a result came from: the code's git commit and the versions of the packages.

Every file that records a result carries this: a training run's ``manifest.json``
(:mod:`tsloco.training.run_files`), an evaluation's ``eval.yaml`` (:mod:`tsloco.eval`) and
an export's ``policy.json`` (:mod:`tsloco.export`). It sits below them and imports nothing
of tsloco.
"""

from __future__ import annotations

import os
import subprocess
from importlib import metadata

PACKAGES = ("tsloco", "mujoco", "mujoco-menagerie", "pin", "torch", "rsl-rl-lib", "hydra-core",
            "rerun-sdk", "numpy", "numba", "pandas", "gymnasium")


def git_sha() -> dict:
    """``{"git_sha": commit of the checkout tsloco runs from, "git_dirty": uncommitted changes}``;
    ``"unknown"`` / None outside a git checkout (an installed wheel)."""
    here = os.path.dirname(os.path.abspath(__file__))
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True,
                             timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain"], cwd=here, capture_output=True, text=True,
                               timeout=10).stdout.strip() != ""
        return {"git_sha": sha or "unknown", "git_dirty": dirty}
    except (OSError, subprocess.SubprocessError):
        return {"git_sha": "unknown", "git_dirty": None}


def package_versions() -> dict:
    """``{package: installed version or None}`` for the packages a result depends on."""
    versions = {}
    for p in PACKAGES:
        try:
            versions[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            versions[p] = None
    return versions
