"""From the Hydra configuration to validated parts: env, gains, reward, PPO config.

:func:`build` turns a composed configuration into :class:`Parts` once: every value
checked and typed, the reference loaded, and :meth:`Parts.make_env` builds the env from
them; :func:`validate` is the same check without loading the reference.

:func:`compose` is the one way to compose ``conf/`` (``train.yaml``, ``eval.yaml``)
outside a Hydra app: the commands' checks before any directory exists, the analysis
scripts, the benchmark and the tests. Everything is checked here, before any run
directory exists (``tsloco.train`` composes and validates first), so bad values fail
fast with a clear message.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from omegaconf import DictConfig, OmegaConf

from tsloco.sim.actuator import ActuatorConfig
from tsloco.control.gains import Gains
from tsloco.defaults import CONF_DIR
from tsloco.env.cassie_env import ACT_DIM, CassieVecEnv, EnvConfig
from tsloco.env.rewards import RewardConfig
from tsloco.sim.batch import ACTIONS
from tsloco.robot.model import SimVariant


class ConfigError(ValueError):
    """An invalid configuration value (message names the key)."""


def compose(config_name: str = "train", overrides=()) -> DictConfig:
    """``conf/<config_name>.yaml`` composed with Hydra ``overrides`` (``key=value`` strings).

    Works inside a running Hydra app too (a training's callbacks): the app's global
    Hydra state is restored afterwards. Hydra's own exceptions pass through.
    """
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    hydra = GlobalHydra.instance()
    running = hydra.hydra if hydra.is_initialized() else None
    hydra.clear()
    try:
        with initialize_config_dir(config_dir=CONF_DIR, version_base=None):
            return hydra_compose(config_name, overrides=list(overrides))
    finally:
        if running is not None:
            hydra.clear()
            hydra.initialize(running)


def compose_error(exc: Exception) -> str:
    """One line for an error of :func:`compose`; an unknown group choice lists the valid ones."""
    from hydra.errors import MissingConfigException

    if isinstance(exc, MissingConfigException):
        options, name = getattr(exc, "options", None), getattr(exc, "missing_cfg_file", "") or ""
        if options and "/" in name:
            group, choice = name.rsplit("/", 1)
            return f"unknown {group} {choice!r}; valid choices: {', '.join(sorted(options))}"
    return str(exc)


def leaves(node, prefix: str = "", out: dict | None = None) -> dict:
    """``{dotted.key: value}`` of a configuration (sub)tree given as plain containers
    (``OmegaConf.to_container``): the form in which two configurations are compared key by key."""
    out = {} if out is None else out
    if isinstance(node, dict):
        for k, v in node.items():
            leaves(v, f"{prefix}{k}.", out)
    else:
        out[prefix[:-1]] = node
    return out


def _plain(node):
    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node


# Keys that name a run's experiment (conf/experiment) and do not change what it learns
EXPERIMENT_KEYS = ("experiment_name", "experiment_spaces")

# What a key missing from a saved run's config meant when that run was trained, where it is
# not today's default (every other missing key means the value conf/ gives it now).
LEGACY_DEFAULTS = {"env.init_joint_vel": "zero"}  # runs saved before the option: joints at rest


def env_config(cfg) -> EnvConfig:
    e = dict(_plain(cfg.env))
    e.setdefault("init_joint_vel", LEGACY_DEFAULTS["env.init_joint_vel"])
    e["action_scale"] = _plain(cfg.action.scale)
    e["task_frame"] = cfg.action.get("frame", "heading")
    return EnvConfig(**e)


def sim_variant(cfg) -> tuple[SimVariant, ActuatorConfig]:
    s = _plain(cfg.sim)
    actuator = ActuatorConfig(**s.get("actuator", {}))
    return SimVariant(s["name"], s.get("weld_height"), tuple(s.get("weld_solref", (0.001, 1.0)))), actuator


def reference_table(cfg):
    """The reference named by ``cfg.reference`` as the kernel reads it (a
    :class:`~tsloco.references.table.RefTable`; its ``hash`` is the library's)."""
    from tsloco.references.table import RefTable

    r = _plain(cfg.reference)
    if r.get("name") == "standing":
        from tsloco.robot.model import robot_model

        return RefTable.standing(robot_model())
    from tsloco.references import load_library

    lib = load_library(path=r.get("path"), phi_ramp=r.get("phi_ramp"), swing_height=r.get("swing_height"),
                       robot_mass=r.get("robot_mass"))
    return RefTable.from_library(lib)


def ppo_config(cfg, num_envs: int) -> dict:
    """rsl-rl ``OnPolicyRunner`` train_cfg from ``cfg.ppo`` and ``cfg.action``."""
    p = _plain(cfg.ppo)
    samples = int(p["samples_per_iteration"])
    if samples < 1:
        raise ConfigError("ppo.samples_per_iteration must be >= 1")
    steps = math.ceil(samples / num_envs)
    batches = max(1, round(steps * num_envs / int(p["minibatch_size"])))
    log_std = float(cfg.action.log_std)
    for key in ("learning_rate", "clip", "max_grad_norm"):
        if not float(p[key]) > 0:
            raise ConfigError(f"ppo.{key} must be > 0, got {p[key]}")
    if p["schedule"] not in ("fixed", "adaptive"):
        raise ConfigError(f"ppo.schedule must be fixed or adaptive, got {p['schedule']!r}")
    steps_lr = [[float(n), float(lr)] for n, lr in (p.get("learning_rate_steps") or [])]
    if any(lr <= 0 for _, lr in steps_lr) or any(b[0] <= a[0] for a, b in zip(steps_lr, steps_lr[1:])):
        raise ConfigError(f"ppo.learning_rate_steps must be [[samples, rate], ...] with rates > 0 and "
                          f"increasing samples, got {p.get('learning_rate_steps')}")
    if steps_lr and p["schedule"] != "fixed":
        raise ConfigError("ppo.learning_rate_steps needs ppo.schedule: fixed")
    model = {"class_name": "MLPModel", "hidden_dims": list(p["hidden_dims"]), "activation": p["activation"],
             "obs_normalization": bool(p["obs_normalization"])}
    return {
        "num_steps_per_env": steps,
        "learning_rate_steps": steps_lr,  # tsloco's (TslocoRunner), not rsl-rl's
        "save_interval": int(cfg.train.save_interval),
        "obs_groups": {"actor": ["policy"], "critic": ["policy"]},
        "check_for_nan": True,
        "logger": "tensorboard",
        "algorithm": {"class_name": "PPO", "learning_rate": float(p["learning_rate"]),
                      "num_learning_epochs": int(p["epochs"]), "num_mini_batches": int(batches),
                      "clip_param": float(p["clip"]), "gamma": float(p["gamma"]), "lam": float(p["lam"]),
                      "entropy_coef": float(p["entropy_coef"]), "value_loss_coef": float(p["value_loss_coef"]),
                      "max_grad_norm": float(p["max_grad_norm"]), "schedule": p["schedule"],
                      "desired_kl": float(p["desired_kl"])},
        "actor": {**model, "distribution_cfg": {
            "class_name": "tsloco.training.policy:TanhGaussianDistribution", "init_std": float(np.exp(log_std)),
            "std_type": "log", "learn_std": False}},
        "critic": dict(model),
    }


@dataclass
class Parts:
    """A configuration as validated, typed parts (:func:`build`)."""

    action: str  # task or joint
    env: EnvConfig
    gains: Gains
    reward: RewardConfig
    variant: SimVariant
    actuator: ActuatorConfig
    ppo: dict  # rsl-rl OnPolicyRunner train_cfg (ppo_config)
    seed: int
    reference: object | None  # RefTable; None from validate (nothing loaded)

    def make_env(self, seed: int | None = None) -> CassieVecEnv:
        if self.reference is None:
            raise ValueError("these parts were built without their reference (validate); use build(cfg)")
        return CassieVecEnv(self.action, self.reference, self.env, self.gains, self.reward, self.variant,
                            self.actuator, seed=self.seed if seed is None else int(seed))


def build(cfg, reference: bool = True, table=None) -> Parts:
    """The parts of ``cfg``, every value checked (:class:`ConfigError` names the key).
    ``reference``: load the reference library (``table``: one the caller already has)."""
    try:
        if cfg.action.name not in ACTIONS:
            raise ConfigError(f"action.name must be one of {', '.join(ACTIONS)}")
        env_cfg = env_config(cfg)
        gains = Gains.from_config(_plain(cfg.gains))
        reward_cfg = RewardConfig.from_config(_plain(cfg.reward))
        variant, actuator = sim_variant(cfg)
        ppo = ppo_config(cfg, env_cfg.num_envs)
        if int(cfg.train.iterations) < 0:
            raise ConfigError("train.iterations must be >= 0")
        if int(cfg.train.save_interval) < 1:
            raise ConfigError("train.save_interval must be >= 1")
        if cfg.train.get("update_threads") is not None and int(cfg.train.update_threads) < 1:
            raise ConfigError("train.update_threads must be >= 1 or null (= env.workers)")
        if not math.isfinite(float(cfg.action.log_std)):
            raise ConfigError("action.log_std must be finite")
        if len(np.atleast_1d(_plain(cfg.action.scale))) not in (1, ACT_DIM):
            raise ConfigError(f"action.scale must be a number or {ACT_DIM} numbers")
        log = _plain(cfg.get("log")) or {}
        if int(log.get("rerun_rollout_every", 0) or 0) < 0:
            raise ConfigError("log.rerun_rollout_every must be >= 0 (0 = off)")
        if float(log.get("rerun_hz", 200.0)) <= 0:
            raise ConfigError("log.rerun_hz must be > 0")
    except ConfigError:
        raise
    except (ValueError, TypeError, KeyError) as exc:
        raise ConfigError(str(exc)) from None
    if reference and table is None:
        table = reference_table(cfg)
    return Parts(cfg.action.name, env_cfg, gains, reward_cfg, variant, actuator, ppo, int(cfg.seed),
                 table if reference else None)


def validate(cfg) -> None:
    """Raise :class:`ConfigError` for any invalid value (no side effects, nothing loaded)."""
    build(cfg, reference=False)


def make_env(cfg, seed: int | None = None, table=None) -> CassieVecEnv:
    """The training environment of ``cfg``; ``table`` (from :func:`reference_table`)
    saves loading the reference library again when the caller already has it."""
    return build(cfg, table=table).make_env(seed)
