"""One training run inside its Hydra run directory (see :mod:`tsloco.train`)."""

from __future__ import annotations

import os
import random
import sys

import numpy as np
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from tsloco.config import build
from tsloco.runs import open_resume
from tsloco.training.resume import override_keys, resumed_config, write_config
from tsloco.training.run_files import MetricsCSV, write_manifest
from tsloco.training.runner import TrainingInterrupted, TslocoRunner, apply_learning_rate
from tsloco.viz.training import from_config as rerun_recorder  # train.rrd


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def update_threads(cfg: DictConfig, env) -> int:
    """``train.update_threads``, or the envs' threads (``env.workers``; all cores when null)."""
    n = cfg.train.get("update_threads")  # checked by tsloco.config.build
    return int(env.loop.threads) if n is None else int(n)


def train(cfg: DictConfig) -> str:
    run_dir = HydraConfig.get().runtime.output_dir
    resumed, resume_it, changed = None, None, {}
    if cfg.resume:
        resumed = open_resume(cfg.resume, warn=lambda m: print(m, file=sys.stderr))
        run_dir, resume_it = resumed.run_dir, resumed.iteration
        cfg, changed = resumed_config(resumed.config, cfg, override_keys(HydraConfig.get().overrides.task))
        if changed.get("action.clock", (None, 0))[1] is None:  # refused before anything is written
            raise SystemExit(f"error: resume: action.clock {changed['action.clock'][0]} -> null: the clock "
                             "action's output cannot be removed on resume")
        if changed:
            write_config(run_dir, cfg)
            print("resume: " + ", ".join(f"{k} {a} -> {b}" for k, (a, b) in changed.items()), file=sys.stderr)
        before, kept = MetricsCSV(os.path.join(run_dir, "metrics.csv")).truncate(resume_it)
        if kept != before:
            print(f"resume: metrics.csv cut back from {before} to {kept} rows (checkpoint iteration {resume_it})",
                  file=sys.stderr)
    parts = build(cfg)  # every value checked, the reference loaded: once
    torch.set_num_threads(int(cfg.train.torch_threads))
    seed_everything(parts.seed)
    env = parts.make_env()
    runner = TslocoRunner(env, parts.ppo, run_dir, device=cfg.train.device,
                          save_every_min=float(cfg.train.get("save_every_min", 10.0) or 0.0), purge_step=resume_it,
                          update_threads=update_threads(cfg, env))
    recorder = rerun_recorder(run_dir, cfg, resume_iteration=resume_it)
    if recorder is not None:
        runner.callbacks.append(recorder)
    if resumed is not None:
        from tsloco.training.policy import widen_actions

        try:
            state, added = widen_actions(resumed.state, runner.alg.actor, runner.alg.optimizer)
        except ValueError as exc:
            raise SystemExit(f"error: resume: {exc} (action.clock: null -> a number adds the clock action; "
                             "a number -> null is refused)") from None
        if added:
            print(f"resume: the policy widened from {env.num_actions - added} to {env.num_actions} outputs "
                  "(new rows zero: the same actions at first)", file=sys.stderr)
        runner.load_state(state)
        if "ppo.learning_rate" in changed:
            apply_learning_rate(runner.alg, cfg.ppo.learning_rate)
        print(f"resumed {resumed.checkpoint} at iteration {runner.current_learning_iteration}")
    extra = {"action": parts.action, "seed": parts.seed}
    if resumed is not None:
        history = list(resumed.manifest.get("resumes", []))
        if changed:
            history.append({"iteration": resume_it, "changed": changed})
        extra["resumes"] = history
        if "forked_from" in resumed.manifest:  # resume=<run> fork=<dir>: where this run began
            extra["forked_from"] = resumed.manifest["forked_from"]
    write_manifest(run_dir, parts.reference.hash, extra)
    print(f"run directory: {run_dir}")
    try:
        runner.learn(int(cfg.train.iterations))
    except TrainingInterrupted as exc:
        print(f"\ninterrupted by {exc}: checkpoint saved to {exc.checkpoint} (resume with resume={run_dir})",
              file=sys.stderr)
        raise SystemExit(128 + int(exc.signum)) from None
    finally:
        if recorder is not None:
            recorder.close()
    return run_dir
