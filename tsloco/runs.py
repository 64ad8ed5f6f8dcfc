"""Open a training run: its checkpoint, saved configuration, manifest and actor.

A run directory (docs/training.md, "Run directory") holds ``checkpoints/model_<it>.pt``
and ``checkpoints/latest.pt`` (rsl-rl's format; ``iter`` = completed iterations),
``.hydra/config.yaml`` (the configuration it was trained with), ``manifest.json``
(versions and the reference library's content hash) and ``metrics.csv`` (one row per
iteration). Everything that takes a run — ``resume=``, ``tsloco.eval checkpoint=``,
``tsloco.export``, the analysis scripts, the sweep browser — takes a run directory, a
``.pt`` file or ``pretrained:<name>`` (a policy shipped in ``tsloco/data/policies/``) and reads
it here:

* :func:`open_run` — one checkpoint with its run's configuration and manifest, as a
  :class:`Run` (its :meth:`Run.actor`, the checked reference-library hash);
* :func:`open_resume` — the same for ``resume=``, falling back to the newest intact
  ``model_<it>.pt`` when ``latest.pt`` is truncated;
* :func:`find_runs`, :func:`run_summary`, :func:`read_metrics` — run discovery (run
  and sweep directories) and what the learning-curve readers need.

Writing these files is the training side's (:mod:`tsloco.training.runner`,
:mod:`tsloco.training.run_files`).
"""

from __future__ import annotations

import copy
import json
import os
from dataclasses import dataclass

CONFIG = os.path.join(".hydra", "config.yaml")
MANIFEST = "manifest.json"
METRICS = "metrics.csv"
LATEST = os.path.join("checkpoints", "latest.pt")


class CheckpointError(FileNotFoundError):
    """A checkpoint, or the run it belongs to, cannot be opened (the message says why)."""


class MetricsError(ValueError):
    """A run's metrics.csv is missing, unreadable, empty or lacks a needed column."""


class RunError(ValueError):
    """A path holds no training run, or a run lacks what a reader needs."""


# --- shipped policies (pretrained:<name>; shipping them is tsloco.policies') ---------------
PREFIX = "pretrained:"
POLICY_FILES = ("checkpoints/latest.pt", ".hydra/config.yaml", "manifest.json", "metrics.csv")


class PolicyNotFound(FileNotFoundError):
    pass


def policy_root() -> str:
    env = os.environ.get("TSLOCO_POLICY_DIR")
    return os.path.abspath(env) if env else os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "policies")


def available_policies() -> list[str]:
    root = policy_root()
    if not os.path.isdir(root):
        return []
    return sorted(n for n in os.listdir(root) if os.path.isfile(os.path.join(root, n, POLICY_FILES[0])))


def shipped_run_dir(spec: str) -> str:
    """The run directory of ``pretrained:<name>`` (clear error listing what is shipped)."""
    name = spec[len(PREFIX):] if spec.startswith(PREFIX) else spec
    path = os.path.join(policy_root(), name)
    if not name or not os.path.isfile(os.path.join(path, POLICY_FILES[0])):
        have = available_policies()
        raise PolicyNotFound(f"no shipped policy {name!r} in {policy_root()}; available: "
                             f"{', '.join(have) if have else 'none yet'}")
    return path


def is_shipped(run_dir: str) -> bool:
    return os.path.dirname(os.path.abspath(run_dir)) == policy_root()


def output_dir(run_dir: str) -> str:
    """Where outputs about a run go: the run itself, or ``outputs/pretrained/<name>`` for a shipped one."""
    if is_shipped(run_dir):
        return os.path.abspath(os.path.join("outputs", "pretrained", os.path.basename(os.path.abspath(run_dir))))
    return run_dir


# --- paths and files ---------------------------------------------------------------------
def resolve(path: str) -> tuple[str, str]:
    """(run_dir, checkpoint file) from a run directory, a .pt file or ``pretrained:<name>``
    (a policy shipped with the package, :mod:`tsloco.policies`); clear errors otherwise."""
    if str(path).startswith(PREFIX):
        try:
            path = shipped_run_dir(str(path))
        except PolicyNotFound as exc:
            raise CheckpointError(str(exc)) from None
    path = os.path.abspath(os.path.expanduser(str(path)))
    if os.path.isdir(path):
        ckpt = os.path.join(path, LATEST)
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


def load_checkpoint(path: str) -> dict:
    """The contents of an rsl-rl checkpoint file (on the CPU)."""
    import torch

    try:
        state = torch.load(path, weights_only=False, map_location="cpu")
    except Exception as exc:  # not a torch file
        raise CheckpointError(f"{path} is not a checkpoint ({type(exc).__name__}: {exc})") from None
    if not isinstance(state, dict) or "actor_state_dict" not in state:
        raise CheckpointError(f"{path} is not an rsl-rl checkpoint (no actor_state_dict)")
    return state


def saved_config(run_dir: str):
    """The run's ``.hydra/config.yaml`` (the configuration its checkpoints were trained with)."""
    from omegaconf import OmegaConf

    import tsloco.resolvers  # noqa: F401  (a recipe's ${tsloco.*} interpolations in the saved config)

    path = os.path.join(run_dir, CONFIG)
    if not os.path.isfile(path):
        raise CheckpointError(f"{run_dir} has no .hydra/config.yaml: not a tsloco training run (its "
                              "configuration is needed to rebuild the action space, gains and references)")
    return OmegaConf.load(path)


def read_manifest(run_dir: str) -> dict:
    """The run's ``manifest.json`` ({} when there is none)."""
    path = os.path.join(run_dir, MANIFEST)
    if not os.path.isfile(path):
        return {}
    with open(path) as f:
        return json.load(f)


def read_metrics(run_dir: str, required=("iteration", "samples")):
    """A run's ``metrics.csv`` as a DataFrame sorted by iteration (clear errors otherwise)."""
    import pandas as pd

    path = os.path.join(run_dir, METRICS)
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


# --- one checkpoint ----------------------------------------------------------------------
@dataclass
class Run:
    """One checkpoint of a training run, read once: its contents, the run's configuration
    and manifest."""

    run_dir: str
    checkpoint: str  # the .pt file
    state: dict  # its contents (rsl-rl's checkpoint dict)
    config: object  # the run's .hydra/config.yaml (DictConfig)
    manifest: dict

    @property
    def iteration(self) -> int:
        """Completed training iterations at this checkpoint."""
        return int(self.state.get("iter", 0))

    @property
    def trained_reference_hash(self) -> str | None:
        """The reference library's content hash when the run was trained (manifest)."""
        return self.manifest.get("reference_library_hash")

    def reference_change(self, current_hash: str) -> str | None:
        """A warning line when the reference library changed since training, else None."""
        trained = self.trained_reference_hash
        if trained and trained != current_hash:
            return f"the reference library changed since training ({trained} -> {current_hash})"
        return None

    def config_copy(self):
        """A copy of the saved configuration to modify (the evaluation's own settings)."""
        return copy.deepcopy(self.config)

    def actor(self):
        """The checkpoint's rsl-rl actor, built from the run's own configuration."""
        from tsloco.config import ppo_config

        return load_actor(ppo_config(self.config, int(self.config.env.num_envs)), self.state)


def open_run(path: str) -> Run:
    """The :class:`Run` of a run directory, a .pt file or ``pretrained:<name>``."""
    run_dir, ckpt = resolve(path)
    state = load_checkpoint(ckpt)
    return Run(run_dir, ckpt, state, saved_config(run_dir), read_manifest(run_dir))


def open_resume(path: str, warn=print) -> Run:
    """The :class:`Run` to resume from.

    A run directory resumes from ``checkpoints/latest.pt``; if that file is truncated or
    corrupt, ``warn`` gets one line and the newest intact ``model_<it>.pt`` is used
    instead. An explicitly named ``.pt`` file must be intact."""
    run_dir, ckpt = resolve(path)
    try:
        state = load_checkpoint(ckpt)
    except CheckpointError:
        if not os.path.isdir(os.path.abspath(os.path.expanduser(str(path)))):
            raise
        ckpt, state = _newest_intact(ckpt, warn)
    return Run(run_dir, ckpt, state, saved_config(run_dir), read_manifest(run_dir))


def _newest_intact(latest: str, warn) -> tuple[str, dict]:
    folder = os.path.dirname(latest)
    models = sorted((f for f in os.listdir(folder) if checkpoint_iteration(f) >= 0),
                    key=checkpoint_iteration, reverse=True)
    for name in models:
        try:
            state = load_checkpoint(os.path.join(folder, name))
        except CheckpointError:
            continue
        warn(f"resume: {latest} is truncated or corrupt; falling back to {name} (iteration {state.get('iter')})")
        return os.path.join(folder, name), state
    raise CheckpointError(f"{latest} is truncated or corrupt and no intact checkpoints/model_<it>.pt "
                          f"exists in {folder}") from None


def load_actor(train_cfg: dict, checkpoint: dict):
    """The rsl-rl actor (``MLPModel`` + tanh head) of checkpoint contents, in eval mode.

    ``train_cfg``: :func:`tsloco.config.ppo_config` of the run's configuration. A
    checkpoint whose network does not match that configuration raises
    :class:`CheckpointError`.
    """
    import torch
    from rsl_rl.utils import resolve_class
    from tensordict import TensorDict

    from tsloco.env.cassie_env import ACT_DIM, OBS_DIM

    cls, kwargs = resolve_class(train_cfg["actor"])
    obs = TensorDict({"policy": torch.zeros(1, OBS_DIM)}, batch_size=[1])
    actor = cls(obs, {"actor": ["policy"]}, "actor", int(train_cfg.get("num_actions", ACT_DIM)), **kwargs)
    try:
        actor.load_state_dict(checkpoint["actor_state_dict"], strict=True)
    except RuntimeError as exc:
        raise CheckpointError(f"the checkpoint's actor does not match the run's configuration: {exc}") from None
    return actor.eval()


# --- runs of a sweep ---------------------------------------------------------------------
def _has_metrics(path: str) -> bool:
    return os.path.isfile(os.path.join(path, METRICS))


def _has_config(path: str) -> bool:
    return os.path.isfile(os.path.join(path, CONFIG))


def find_runs(paths: list[str]) -> tuple[list[str], list[str]]:
    """(run directories holding metrics.csv, sweep members skipped for having none yet) from
    run directories, ``pretrained:<name>`` and sweep directories (searched two levels deep)."""
    runs, skipped = [], []
    for p in paths:
        if p.startswith(PREFIX):
            try:
                p = shipped_run_dir(p)
            except PolicyNotFound as exc:
                raise RunError(str(exc)) from None
        p = os.path.abspath(os.path.expanduser(p))
        if not os.path.isdir(p):
            raise RunError(f"{p} is not a directory")
        if _has_metrics(p):
            runs.append(p)
            continue
        if _has_config(p):
            raise RunError(f"{p}: no metrics.csv (the run has not finished an iteration)")
        found = []
        for root, dirs, _ in os.walk(p):
            dirs[:] = sorted(d for d in dirs if not d.startswith("."))
            if _has_metrics(root):
                found.append(root)
                dirs[:] = []
            elif _has_config(root):
                skipped.append(root)
                dirs[:] = []
            elif root[len(p):].count(os.sep) >= 2:
                dirs[:] = []
        if not found:
            raise RunError(f"{p} holds no training run (no metrics.csv in it or its subdirectories)")
        runs += found
    return sorted(dict.fromkeys(runs)), skipped


def run_summary(run_dir: str) -> dict:
    """Action space, seed and episode horizon of a run (its ``.hydra/config.yaml``)."""
    from omegaconf import OmegaConf

    if not _has_config(run_dir):
        raise RunError(f"{run_dir}: no .hydra/config.yaml (cannot tell its action space and seed)")
    cfg = OmegaConf.load(os.path.join(run_dir, CONFIG))
    action = OmegaConf.select(cfg, "action.name")
    if action is None:
        raise RunError(f"{run_dir}: .hydra/config.yaml has no action.name")
    horizon = OmegaConf.select(cfg, "env.episode_steps")
    return {"action": str(action), "seed": int(cfg.get("seed", 0)),
            "horizon": int(horizon) if horizon is not None else None}
