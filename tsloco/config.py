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

import functools
import math
from dataclasses import dataclass

import numpy as np
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import InterpolationResolutionError

import tsloco.resolvers  # noqa: F401  (the recipes' ${tsloco.*} interpolations)
from tsloco.sim.actuator import ActuatorConfig
from tsloco.control.gains import Gains
from tsloco.defaults import CONF_DIR
from tsloco.env.cassie_env import ACT_DIM, CassieVecEnv, EnvConfig, num_actions
from tsloco.env.randomize import RandomizeConfig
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


# Hydra's command-line flags that take a value (``--cfg job``, ``-cn train``, ...)
HYDRA_FLAGS_WITH_VALUE = {"--cfg", "-c", "--package", "-p", "--config-path", "-cp", "--config-name", "-cn",
                     "--config-dir", "-cd", "--experimental-rerun"}


def overrides_only(argv: list[str]) -> list[str]:
    """The ``key=value`` overrides of ``argv``: flags and the values of flags dropped."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
        elif a.startswith("-"):
            skip = a in HYDRA_FLAGS_WITH_VALUE
        else:
            out.append(a)
    return out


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

# What a key meant in a run saved before the key existed, where that is not today's default:
# the value the run is read with (env_config, reference_table) and what resume and
# analysis/ablations.py compare against (training/resume.applied_value).
LEGACY_DEFAULTS = {
    "env.init_joint_vel": "zero",   # joints at rest
    "action.frame": "heading",      # the task-space frame before the pelvis frame
    "reference.library": "default",  # the one library before the bouncing one
    "ppo.mirror_loss_coeff": 0.0,   # no mirror loss before the option
    "ppo.mirror_augment": False,
}


# --- value kinds: a bad value names its key -------------------------------------------------
# Keys whose values must be integers (or integer lists), and the kinds of keys whose conf/
# default is null. Every other key takes the kind of its default in conf/ (a boolean, a number
# or a list of numbers); strings are checked where they are used (they list the valid choices).
INTEGER_KEYS = frozenset({
    "seed", "env.num_envs", "env.workers", "env.episode_steps", "train.iterations", "train.save_interval",
    "train.torch_threads", "train.update_threads", "ppo.samples_per_iteration",
    "ppo.minibatch_size", "ppo.epochs", "ppo.hidden_dims", "log.rerun_rollout_every", "episodes", "workers",
})
NULL_DEFAULT_KINDS = {  # key: kind, for keys whose default is null (null stays valid for them)
    "env.workers": "integer", "env.max_tilt_deg": "number", "train.update_threads": "integer",
    "reference.robot_mass": "number", "sim.weld_height": "number", "sim.floor_friction": "number", "phase": "number",
    "randomize.push_interval": "number", "action.clock": "number",
}
NULLABLE_KEYS = frozenset(NULL_DEFAULT_KINDS) | {"workers"}
SCALAR_OR_LIST = ("gains.", "action.scale")  # a number here means the same number on every entry
_KIND_TEXT = {"integer": "an integer", "number": "a number", "boolean": "true or false",
              "numbers": "a list of numbers", "integers": "a list of integers"}


def plain(value):
    """``value`` with numpy scalars and arrays as Python numbers and lists: how messages show them."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return type(value)(plain(v) for v in value)
    return value


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


@functools.lru_cache(maxsize=1)
def _default_kinds() -> dict:
    """{dotted key: kind} of every numeric or boolean key of conf/ (``eval.yaml`` includes ``train.yaml``)."""
    kinds = {}
    for key, default in leaves(OmegaConf.to_container(compose("eval"), resolve=False)).items():
        integer = key in INTEGER_KEYS
        if isinstance(default, bool):
            kinds[key] = "boolean"
        elif _is_number(default):
            kinds[key] = "integer" if integer else "number"
        elif isinstance(default, list) and default and all(_is_number(x) for x in default):
            kinds[key] = "integers" if integer else "numbers"
    kinds.update(NULL_DEFAULT_KINDS)
    return kinds


def kind_error(key: str, value, kind: str) -> str | None:
    """The message for ``value`` at ``key`` if it is not of ``kind``; None when it is."""
    if value is None and key in NULLABLE_KEYS:
        return None
    if key.startswith(SCALAR_OR_LIST) and kind in ("number", "numbers"):
        kind = "numbers"
    ok = {"integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
          "number": _is_number,
          "boolean": lambda v: isinstance(v, bool),
          "numbers": lambda v: isinstance(v, list) and all(_is_number(x) for x in v)
          or (key.startswith(SCALAR_OR_LIST) and _is_number(v)),
          "integers": lambda v: isinstance(v, list) and all(isinstance(x, int) and not isinstance(x, bool)
                                                           for x in v)}[kind]
    if ok(value):
        return None
    text = _KIND_TEXT[kind] + (" or null" if key in NULLABLE_KEYS else "")
    if kind == "numbers" and key.startswith(SCALAR_OR_LIST):
        text = "a number or a list of numbers"
    return f"{key} must be {text}, got {plain(value)!r}"


def check_kinds(cfg) -> None:
    """:class:`ConfigError` naming the first key whose value is not of its kind
    (``env.num_envs=abc``: "env.num_envs must be an integer, got 'abc'")."""
    kinds = _default_kinds()
    try:
        values = leaves(OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else dict(cfg))
    except InterpolationResolutionError as exc:  # a recipe's ${tsloco.*} arithmetic refused its input
        why = str(exc).splitlines()[0].split("resolving interpolation: ", 1)[-1]
        raise ConfigError(f"{exc.full_key}: {why}") from None
    for key, value in values.items():
        kind = kinds.get(key)
        msg = kind and kind_error(key, value, kind)
        if msg:
            raise ConfigError(msg)


def env_config(cfg) -> EnvConfig:
    e = dict(_plain(cfg.env))
    e.setdefault("init_joint_vel", LEGACY_DEFAULTS["env.init_joint_vel"])
    e["action_scale"] = _plain(cfg.action.scale)
    e["task_frame"] = cfg.action.get("frame", LEGACY_DEFAULTS["action.frame"])
    e["clock"] = cfg.action.get("clock")  # runs saved before the clock action: none (None)
    return EnvConfig(**e)


def sim_variant(cfg) -> tuple[SimVariant, ActuatorConfig]:
    s = _plain(cfg.sim)
    actuator = ActuatorConfig(**s.get("actuator", {}))
    return SimVariant(s["name"], s.get("weld_height"), tuple(s.get("weld_solref", (0.001, 1.0))),
                      s.get("floor_friction")), actuator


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
                       robot_mass=r.get("robot_mass"), library=r.get("library", LEGACY_DEFAULTS["reference.library"]))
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
    mirror_coeff = float(p.get("mirror_loss_coeff", LEGACY_DEFAULTS["ppo.mirror_loss_coeff"]))
    mirror_augment = bool(p.get("mirror_augment", LEGACY_DEFAULTS["ppo.mirror_augment"]))
    if not (math.isfinite(mirror_coeff) and mirror_coeff >= 0):
        raise ConfigError(f"ppo.mirror_loss_coeff must be >= 0 (0 = no mirror loss), got {p['mirror_loss_coeff']}")
    symmetry = None  # rsl-rl's symmetry extension with tsloco's left-right mirror (tsloco/env/mirror.py)
    if mirror_coeff > 0 or mirror_augment:
        symmetry = {"data_augmentation_func": "tsloco.env.mirror:augment", "use_data_augmentation": mirror_augment,
                    "use_mirror_loss": mirror_coeff > 0, "mirror_loss_coeff": mirror_coeff}
    model = {"class_name": "MLPModel", "hidden_dims": list(p["hidden_dims"]), "activation": p["activation"],
             "obs_normalization": bool(p["obs_normalization"])}
    return {
        "num_steps_per_env": steps,
        "num_actions": num_actions(cfg.action.get("clock")),  # tsloco's (runs.load_actor)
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
                      "desired_kl": float(p["desired_kl"]), "symmetry_cfg": symmetry},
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
    randomize: RandomizeConfig = None  # randomize=none (the paper) unless chosen

    def make_env(self, seed: int | None = None) -> CassieVecEnv:
        if self.reference is None:
            raise ValueError("these parts were built without their reference (validate); use build(cfg)")
        return CassieVecEnv(self.action, self.reference, self.env, self.gains, self.reward, self.variant,
                            self.actuator, seed=self.seed if seed is None else int(seed), randomize=self.randomize)


def build(cfg, reference: bool = True, table=None) -> Parts:
    """The parts of ``cfg``, every value checked (:class:`ConfigError` names the key).
    ``reference``: load the reference library (``table``: one the caller already has)."""
    check_kinds(cfg)
    try:
        if cfg.action.name not in ACTIONS:
            raise ConfigError(f"action.name must be one of {', '.join(ACTIONS)}")
        env_cfg = env_config(cfg)
        gains = Gains.from_config(_plain(cfg.gains))
        reward_cfg = RewardConfig.from_config(_plain(cfg.reward))
        variant, actuator = sim_variant(cfg)
        ppo = ppo_config(cfg, env_cfg.num_envs)
        r = _plain(cfg.get("randomize")) or {}  # runs saved before the group: none
        randomize = RandomizeConfig.from_config(r)
        if int(cfg.train.iterations) < 0:
            raise ConfigError("train.iterations must be >= 0")
        if int(cfg.train.save_interval) < 1:
            raise ConfigError("train.save_interval must be >= 1")
        if cfg.train.get("update_threads") is not None and int(cfg.train.update_threads) < 1:
            raise ConfigError("train.update_threads must be >= 1 or null (= env.workers)")
        library = (_plain(cfg.get("reference")) or {}).get("library", "default")
        from tsloco.references.library import LIBRARIES

        if library not in LIBRARIES:
            raise ConfigError(f"unknown reference.library {library!r}; valid: {', '.join(LIBRARIES)}")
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
                 table if reference else None, randomize)


def validate(cfg) -> None:
    """Raise :class:`ConfigError` for any invalid value (no side effects, nothing loaded)."""
    build(cfg, reference=False)


def make_env(cfg, seed: int | None = None, table=None) -> CassieVecEnv:
    """The training environment of ``cfg``; ``table`` (from :func:`reference_table`)
    saves loading the reference library again when the caller already has it."""
    return build(cfg, table=table).make_env(seed)
