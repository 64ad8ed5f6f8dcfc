"""Writing a run directory's files: atomic checkpoints, ``metrics.csv``, ``manifest.json``.

What the manifest records about the code is :mod:`tsloco.provenance`'. Reading them (resolving ``resume=`` / ``checkpoint=``, the saved configuration, the
metrics) is :mod:`tsloco.runs`'.
"""

from __future__ import annotations

import csv
import json
import os
import platform
import sys
import time

from tsloco.provenance import git_sha, package_versions

def write_manifest(run_dir: str, reference_hash: str, extra: dict | None = None) -> str:
    man = {**git_sha(), "packages": package_versions(), "python": sys.version.split()[0],
           "reference_library_hash": reference_hash, "command": " ".join(sys.argv),
           "host": platform.node(), "cpus": os.cpu_count(), "started": time.strftime("%Y-%m-%dT%H:%M:%S"),
           **(extra or {})}
    path = os.path.join(run_dir, "manifest.json")
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(man, f, indent=2)
    os.replace(tmp, path)
    return path


def atomic_torch_save(obj, path: str) -> None:
    tmp = f"{path}.tmp{os.getpid()}"
    import torch

    torch.save(obj, tmp)
    os.replace(tmp, path)


class MetricsCSV:
    """metrics.csv; appends (resume) keep the header, and a row with new columns (a resume
    that switches on ``randomize=push``, say) extends it, the earlier rows left empty there."""

    def __init__(self, path: str):
        self.path = path
        self.fields = None
        if os.path.exists(path) and os.path.getsize(path) > 0:
            with open(path, newline="") as f:
                self.fields = next(csv.reader(f))

    def write(self, row: dict) -> None:
        new = self.fields is None
        if new:
            self.fields = list(row)
        elif any(k not in self.fields for k in row):
            self._extend([k for k in row if k not in self.fields])
        with open(self.path, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=self.fields, extrasaction="ignore")
            if new:
                w.writeheader()
            w.writerow(row)
            f.flush()
            os.fsync(f.fileno())

    def _extend(self, columns: list[str]) -> None:
        """Rewrite the file atomically with ``columns`` appended to the header."""
        with open(self.path, newline="") as f:
            rows = list(csv.reader(f))[1:]
        self.fields = self.fields + columns
        tmp = self.path + ".tmp"
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(self.fields)
            w.writerows(r + [""] * len(columns) for r in rows)
        os.replace(tmp, self.path)

    def truncate(self, iteration: int) -> tuple[int, int]:
        """Keep the rows up to ``iteration`` (a checkpoint's); drop later, repeated and
        malformed ones (a kill mid-write). Atomic; returns (rows before, rows kept)."""
        if self.fields is None:
            return 0, 0
        with open(self.path, newline="") as f:
            rows = list(csv.reader(f))[1:]
        kept, seen = [], set()
        for r in rows:
            try:
                it = int(r[self.fields.index("iteration")])
            except (ValueError, IndexError):
                continue
            if len(r) == len(self.fields) and it <= iteration and it not in seen:
                kept.append(r)
                seen.add(it)
        tmp = f"{self.path}.tmp{os.getpid()}"
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(self.fields)
            w.writerows(kept)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path)
        return len(rows), len(kept)


def fork_run(spec: str, dst: str) -> str:
    """A new run directory ``dst`` continuing the run (or shipped policy) ``spec`` at its
    checkpoint: its ``.hydra`` configuration, ``metrics.csv`` up to the checkpoint's
    iteration, the checkpoint as ``checkpoints/latest.pt``, and its manifest with
    ``forked_from`` (run, checkpoint, iteration) added. ``resume=<spec> fork=<dst>``
    resumes there, leaving ``spec`` untouched (a shipped policy is read-only).
    :class:`~tsloco.runs.CheckpointError` if ``dst`` exists and is not empty."""
    import shutil

    from tsloco.runs import CheckpointError, load_checkpoint, read_manifest, resolve

    run_dir, ckpt = resolve(spec)
    dst = os.path.abspath(os.path.expanduser(str(dst)))
    if os.path.exists(dst) and (not os.path.isdir(dst) or os.listdir(dst)):
        raise CheckpointError(f"fork: {dst} exists and is not empty (a fork starts a new run directory)")
    iteration = int(load_checkpoint(ckpt).get("iter", 0))
    os.makedirs(os.path.join(dst, "checkpoints"), exist_ok=True)
    shutil.copytree(os.path.join(run_dir, ".hydra"), os.path.join(dst, ".hydra"))
    shutil.copyfile(ckpt, os.path.join(dst, "checkpoints", "latest.pt"))
    if os.path.isfile(os.path.join(run_dir, "metrics.csv")):
        shutil.copyfile(os.path.join(run_dir, "metrics.csv"), os.path.join(dst, "metrics.csv"))
        MetricsCSV(os.path.join(dst, "metrics.csv")).truncate(iteration)
    man = read_manifest(run_dir)
    man["forked_from"] = {"run": run_dir, "checkpoint": ckpt, "iteration": iteration}
    with open(os.path.join(dst, "manifest.json"), "w") as f:
        json.dump(man, f, indent=2)
    return dst
