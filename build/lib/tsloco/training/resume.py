"""What a resumed run may change (``python -m tsloco.train resume=RUN key=value``).

A resumed run keeps the configuration its checkpoints were trained with. Only the keys
in :data:`RESUME_KEYS` can change on resume: the length of training, resources, logging,
the Adam step (``ppo.learning_rate``, ``ppo.schedule``) for a lowered step late in
training, and three curriculum keys (``env.init_joint_vel``, ``env.max_tilt_deg``,
``gains.xd_ref_swing``). Any other override is refused with the list of valid ones. A
change is written back to the run's ``.hydra/config.yaml`` (the run's current recipe,
so a later plain resume keeps it) and recorded in ``manifest.json`` under ``resumes``;
``metrics.csv`` has the learning rate of every iteration.
"""

from __future__ import annotations

import os

from omegaconf import DictConfig, ListConfig, OmegaConf

from tsloco.config import ConfigError, env_config

RESUME_KEYS = ("train.iterations", "train.save_every_min", "train.save_interval", "train.torch_threads",
               "train.update_threads",
               "env.workers", "ppo.learning_rate", "ppo.schedule", "ppo.learning_rate_steps", "env.init_joint_vel",
               "env.max_tilt_deg", "gains.xd_ref_swing",
               "log.rerun_rollout_every", "log.rerun_rollout_speed", "log.rerun_hz")
# changes to the learning itself (a step-size schedule, a curriculum): recorded
RECIPE_KEYS = ("ppo.learning_rate", "ppo.schedule", "ppo.learning_rate_steps", "env.init_joint_vel",
               "env.max_tilt_deg", "gains.xd_ref_swing")


def override_keys(overrides) -> list[str]:
    """The config keys of Hydra command-line overrides (``+``/``~`` prefixes dropped)."""
    keys = []
    for o in overrides:
        if "=" not in o and not o.startswith("~"):
            continue
        k = o.split("=", 1)[0].lstrip("+~")
        if k != "resume":
            keys.append(k)
    return keys


def _py(value):
    return OmegaConf.to_container(value, resolve=True) if isinstance(value, (DictConfig, ListConfig)) else value


def applied_value(cfg: DictConfig, key: str):
    """The value ``key`` had in the run configuration ``cfg``, also where ``cfg`` was saved
    before the key existed: then the value the run was read with (``env.*`` through
    :func:`tsloco.config.env_config`, ``gains.*`` the paper's gains, ``ppo.learning_rate_steps`` none)."""
    absent = object()
    value = OmegaConf.select(cfg, key, default=absent)
    if value is not absent:
        return _py(value)
    group, name = key.split(".", 1)
    if group == "env":
        return getattr(env_config(cfg), name)
    if group == "gains":
        from tsloco.control.gains import Gains

        return [float(v) for v in getattr(Gains.from_config(_py(cfg.get("gains"))), name)]
    if key == "ppo.learning_rate_steps":
        return []
    return None


def resumed_config(saved: DictConfig, given: DictConfig, keys) -> tuple[DictConfig, dict]:
    """``saved`` with the values of ``keys`` taken from ``given`` (the resume command's
    composed configuration), and the recipe keys whose value changed ({key: [old, new]}).
    A key outside :data:`RESUME_KEYS` raises :class:`ConfigError`."""
    bad = [k for k in keys if k not in RESUME_KEYS]
    if bad:
        raise ConfigError(f"resume keeps the run's configuration; {', '.join(bad)} cannot change on resume "
                          f"(valid: {', '.join(RESUME_KEYS)})")
    cfg = saved.copy()
    changed = {}
    for k in dict.fromkeys(["train.iterations", "train.save_every_min", *keys]):
        new = OmegaConf.select(given, k)
        old = applied_value(cfg, k) if k in RECIPE_KEYS else None
        OmegaConf.update(cfg, k, new, force_add=True)
        if k in RECIPE_KEYS and old != _py(new):
            changed[k] = [old, _py(new)]
    return cfg, changed


def write_config(run_dir: str, cfg: DictConfig) -> None:
    """The run's ``.hydra/config.yaml`` replaced atomically by ``cfg``."""
    path = os.path.join(run_dir, ".hydra", "config.yaml")
    tmp = path + ".tmp"
    OmegaConf.save(cfg, tmp)
    os.replace(tmp, path)
