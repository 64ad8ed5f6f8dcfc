"""One training run inside its Hydra run directory (see :mod:`tsloco.train`)."""

from __future__ import annotations

import os
import random

import numpy as np
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from tsloco.training.run_files import load_checkpoint_dict, resolve_checkpoint, write_manifest
from tsloco.training.runner import TslocoRunner
from tsloco.training.setup import make_env, ppo_config, reference_table, validate
from tsloco.viz.training import from_config as rerun_recorder  # train.rrd (issue 6)


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def train(cfg: DictConfig) -> str:
    run_dir = HydraConfig.get().runtime.output_dir
    ckpt = None
    if cfg.resume:
        run_dir, ckpt = resolve_checkpoint(cfg.resume)
        load_checkpoint_dict(ckpt)  # clear error if it is not a checkpoint
        saved = OmegaConf.load(os.path.join(run_dir, ".hydra", "config.yaml"))
        saved.train.iterations = cfg.train.iterations
        cfg = saved
    validate(cfg)
    torch.set_num_threads(int(cfg.train.torch_threads))
    seed_everything(int(cfg.seed))
    table, lib = reference_table(cfg)
    env = make_env(cfg, table=table)
    runner = TslocoRunner(env, ppo_config(cfg, env.num_envs), run_dir, device=cfg.train.device)
    recorder = rerun_recorder(run_dir, cfg)
    if recorder is not None:
        runner.callbacks.append(recorder)
    if ckpt:
        runner.load(ckpt)
        print(f"resumed {ckpt} at iteration {runner.current_learning_iteration}")
    write_manifest(run_dir, getattr(lib, "hash", "unknown"), {"action": cfg.action.name, "seed": int(cfg.seed)})
    print(f"run directory: {run_dir}")
    try:
        runner.learn(int(cfg.train.iterations))
    finally:
        if recorder is not None:
            recorder.close()
    return run_dir
