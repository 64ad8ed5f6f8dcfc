"""What a resumed run may change (``python -m tsloco.train resume=RUN key=value``).

A resumed run keeps the configuration its checkpoints were trained with. Only the keys
in :data:`RESUME_KEYS` can change on resume: the length of training, resources, logging,
the Adam step (``ppo.learning_rate``, ``ppo.schedule``) for a lowered step late in
training, three curriculum keys (``env.init_joint_vel``, ``env.max_tilt_deg``,
``gains.xd_ref_swing``), the left-right mirror loss (``ppo.mirror_loss_coeff``,
``ppo.mirror_augment``), the clock action (``action.clock``: null → a number widens the
policy by one output, :func:`tsloco.training.policy.widen_actions`), ``randomize.*`` and
the reward table's ``reward.weights.*`` and ``reward.scales.*`` (a fine-tune that pays
more for one term; the return's scale changes with them, the critic re-learns it), and
``seed`` (a fork's second seed of a fine-tune: its environment and PyTorch streams).
Any other override is accepted only where it asks for the value
the run already has (so the run's own command line with ``resume=RUN`` appended works,
``+experiment=<arm>`` and group choices included); a real change is refused, naming each
key with its saved and requested value and the keys that may change. A
change is written back to the run's ``.hydra/config.yaml`` (the run's current recipe,
so a later plain resume keeps it) and recorded in ``manifest.json`` under ``resumes``;
``metrics.csv`` has the learning rate of every iteration.
"""

from __future__ import annotations

import os

import numpy as np
from omegaconf import DictConfig, ListConfig, OmegaConf

from tsloco.config import EXPERIMENT_KEYS, LEGACY_DEFAULTS, ConfigError, env_config, plain
from tsloco.config import leaves as config_leaves
from tsloco.env.randomize import NOISE_GROUPS
from tsloco.env.rewards import SCALES, TERMS

RANDOMIZE_KEYS = tuple(f"randomize.{k}" for k in ("name", "push_force_max", "push_duration", "push_time",
                                                   "push_interval",
                                                   "mass_scale", "damping_scale", "floor_friction", "delay_ticks",
                                                   *(f"obs_noise.{g}" for g in NOISE_GROUPS), "obs_noise_scale",
                                                   "obs_delay"))
MIRROR_KEYS = ("ppo.mirror_loss_coeff", "ppo.mirror_augment")  # the left-right mirror (env/mirror.py)
# the reward table's weights and scales (env/rewards.py), e.g. a heavier speed term for a fine-tune
REWARD_KEYS = (*(f"reward.weights.{t}" for t in TERMS), *(f"reward.scales.{s}" for s in SCALES))
RESUME_KEYS = ("train.iterations", "train.save_every_min", "train.save_interval", "train.torch_threads",
               "train.update_threads",
               "env.workers", "ppo.learning_rate", "ppo.schedule", "ppo.learning_rate_steps", "env.init_joint_vel",
               "env.max_tilt_deg", "gains.xd_ref_swing", "action.clock", *MIRROR_KEYS,
               *RANDOMIZE_KEYS, *REWARD_KEYS,
               "log.rerun_rollout_every", "log.rerun_rollout_speed", "log.rerun_hz", "seed")
# changes to the learning itself (a step-size schedule, a curriculum, randomization): recorded
RECIPE_KEYS = ("ppo.learning_rate", "ppo.schedule", "ppo.learning_rate_steps", "env.init_joint_vel",
               "env.max_tilt_deg", "gains.xd_ref_swing", "action.clock", *MIRROR_KEYS,
               *RANDOMIZE_KEYS, *REWARD_KEYS, "seed")


def override_keys(overrides) -> list[str]:
    """The config keys of Hydra command-line overrides (``+``/``~`` prefixes dropped);
    ``+experiment=NAME`` stands for the keys its file sets (:func:`experiment_keys`)."""
    keys = []
    for o in overrides:
        if "=" not in o and not o.startswith("~"):
            continue
        k, _, value = o.partition("=")
        k = k.lstrip("+~")
        if k == "experiment" and value:
            keys.extend(experiment_keys(value))
        elif k not in ("resume", "fork"):
            keys.append(k)
    return keys


def experiment_keys(name: str, _seen: tuple = ()) -> list[str]:
    """The keys ``conf/experiment/<name>.yaml`` sets, whatever their values: its own leaves, the
    group of each ``override /<group>: choice`` and the keys of the experiments it includes.

    A key the experiment sets to the value of ``conf/train.yaml``'s default is still set: on
    resume it replaces the run's value (a fine-tune from a run whose value differs)."""
    from tsloco.defaults import CONF_DIR

    path = os.path.join(CONF_DIR, "experiment", f"{name}.yaml")
    if name in _seen or not os.path.isfile(path):
        return []  # an unknown experiment: Hydra's own error names it
    node = OmegaConf.to_container(OmegaConf.load(path), resolve=False)
    keys = []
    for entry in node.pop("defaults", None) or []:
        if isinstance(entry, str) and entry != "_self_":
            keys.extend(experiment_keys(entry, (*_seen, name)))
        elif isinstance(entry, dict):  # "override /group/sub": the config subtree group.sub
            groups = (k.split()[-1].strip("/").replace("/", ".") for k in entry)
            keys.extend(g for g in groups if g.split(".")[0] != "hydra")
    keys.extend(k for k in config_leaves({k: v for k, v in node.items() if k != "hydra"})
                if k not in EXPERIMENT_KEYS)
    return keys




def _same(a, b) -> bool:
    """Equal values, a number and a one-element list of it included (old configs)."""
    if a == b:
        return True
    try:
        x, y = np.ravel(np.asarray(a, float)), np.ravel(np.asarray(b, float))
    except (TypeError, ValueError):
        return False
    return x.shape == y.shape and bool(np.all(x == y))


def list_plain(x):
    """:func:`tsloco.config.plain` with tuples as lists: a value as the YAML and manifest write it."""
    x = plain(x)
    return [list_plain(v) for v in x] if isinstance(x, (list, tuple)) else x


def touched_keys(given: DictConfig, keys, defaults: DictConfig) -> list[str]:
    """The leaf keys the command's overrides ``keys`` set: those under an explicit key, and,
    since a group choice or ``+experiment`` sets a whole subtree, those where ``given``
    differs from ``defaults`` (the configuration composed without overrides)."""
    leaves = config_leaves(_py(given))
    touched = {k for k, v in leaves.items() if not _same(v, OmegaConf.select(defaults, k))}
    for key in keys:
        touched |= {k for k in leaves if k == key or k.startswith(key + ".")}
    return sorted(k for k in touched if not k.startswith(("hydra.", "resume", "fork")) and k not in EXPERIMENT_KEYS)


def conflicts(saved: DictConfig, given: DictConfig, touched) -> list[tuple]:
    """``(key, saved value, requested value)`` for every ``touched`` key outside
    :data:`RESUME_KEYS` whose requested value is not the run's."""
    out = []
    for k in touched:
        if k in RESUME_KEYS:
            continue
        old, new = applied_value(saved, k), _py(OmegaConf.select(given, k))
        if not _same(old, new):
            out.append((k, list_plain(old), list_plain(new)))
    return out


def _py(value):
    return OmegaConf.to_container(value, resolve=True) if isinstance(value, (DictConfig, ListConfig)) else value


def applied_value(cfg: DictConfig, key: str):
    """The value ``key`` had in the run configuration ``cfg``, also where ``cfg`` was saved
    before the key existed: then the value the run was read with (:data:`tsloco.config.LEGACY_DEFAULTS`,
    ``env.*`` through :func:`tsloco.config.env_config`, ``gains.*`` the paper's gains,
    ``randomize.*`` none, ``ppo.learning_rate_steps`` none); None for any other key."""
    absent = object()
    value = OmegaConf.select(cfg, key, default=absent)
    if value is not absent:
        return _py(value)
    if key in LEGACY_DEFAULTS:
        return LEGACY_DEFAULTS[key]
    group, _, name = key.partition(".")
    if group == "env":
        value = getattr(env_config(cfg), name, None)
        return _py(list(value)) if isinstance(value, np.ndarray) else value
    if group == "gains":  # a gain the run's config lacks: the paper's (Gains' default), as conf/ writes it
        from tsloco.control.gains import PAPER
        from tsloco.defaults import conf_values

        return _py(conf_values(PAPER).get(name))
    if key == "ppo.learning_rate_steps":
        return []
    if group == "randomize":  # runs saved before the group: randomize=none
        from tsloco.env.randomize import RandomizeConfig

        if name.startswith("obs_noise."):  # runs saved before sensor noise: perfect sensors
            return 0.0
        value = getattr(RandomizeConfig(), name, None)
        return list(value) if isinstance(value, tuple) else value
    return None


def resumed_config(saved: DictConfig, given: DictConfig, keys, defaults: DictConfig | None = None
                   ) -> tuple[DictConfig, dict]:
    """``saved`` with the values of the keys in :data:`RESUME_KEYS` that the command sets
    taken from ``given`` (the resume command's composed configuration), and the recipe keys
    whose value changed ({key: [old, new]}). Other keys the command sets must keep the run's
    values (:func:`conflicts`); a real change raises :class:`ConfigError` naming each.
    ``defaults``: ``conf/train.yaml`` composed without overrides (composed here if None)."""
    if defaults is None:
        from tsloco.config import compose

        defaults = compose("train")
    touched = touched_keys(given, keys, defaults)
    bad = conflicts(saved, given, touched)
    if bad:
        raise ConfigError("resume keeps the run's configuration; "
                          + "; ".join(f"{k} cannot change on resume (saved {old!r}, requested {new!r})"
                                      for k, old, new in bad)
                          + f" (valid: {', '.join(RESUME_KEYS)})")
    cfg = saved.copy()
    changed = {}
    for k in dict.fromkeys(["train.iterations", "train.save_every_min", *(k for k in touched if k in RESUME_KEYS)]):
        new = OmegaConf.select(given, k)
        old = applied_value(cfg, k) if k in RECIPE_KEYS else None
        OmegaConf.update(cfg, k, new, force_add=True)
        if k in RECIPE_KEYS and not _same(old, _py(new)):
            changed[k] = [old, _py(new)]
    return cfg, changed


def write_config(run_dir: str, cfg: DictConfig) -> None:
    """The run's ``.hydra/config.yaml`` replaced atomically by ``cfg``."""
    path = os.path.join(run_dir, ".hydra", "config.yaml")
    tmp = path + ".tmp"
    OmegaConf.save(cfg, tmp)
    os.replace(tmp, path)
