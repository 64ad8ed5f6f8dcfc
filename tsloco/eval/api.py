"""Evaluation options, the configuration a rollout runs with, and :func:`run_eval`.

See :mod:`tsloco.eval` for what is written. For a checkpoint, the training run's
``.hydra/config.yaml`` supplies action space, gains, reward, reference library and
``env`` settings; the evaluation's own ``sim``, ``seed``, ``workers``, ``speeds`` /
``seconds`` / ``episodes``, ``init_noise`` and ``init_joint_vel`` replace the corresponding entries. With
``policy=zero`` and no checkpoint, ``conf/eval.yaml``'s groups (the training
defaults plus any overrides such as ``reference=standing``) are used.
"""

from __future__ import annotations

import math
import os
import time
import warnings

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from tsloco.config import compose
from tsloco.env.cassie_env import TICK_DT, TICKS
from tsloco.runs import Run, open_run

POLICIES, RATES = ("checkpoint", "zero"), ("policy", "control")


class EvalError(ValueError):
    """An invalid evaluation option (the message names it)."""


def check_options(cfg) -> None:
    """Raise :class:`EvalError` for invalid evaluation options (no files read)."""
    from tsloco.config import ConfigError, check_kinds

    try:
        check_kinds(cfg)
    except ConfigError as exc:
        raise EvalError(str(exc)) from None
    if cfg.policy not in POLICIES:
        raise EvalError(f"policy must be one of {', '.join(POLICIES)}, got {cfg.policy!r}")
    if cfg.rate not in RATES:
        raise EvalError(f"rate must be one of {', '.join(RATES)}, got {cfg.rate!r}")
    if cfg.policy == "checkpoint" and not cfg.checkpoint:
        raise EvalError("give checkpoint=<run dir or .pt> (or policy=zero for the reference-following baseline)")
    try:
        speeds = [float(s) for s in (cfg.speeds if not isinstance(cfg.speeds, (int, float)) else [cfg.speeds])]
    except (TypeError, ValueError):
        raise EvalError(f"speeds must be a list of numbers, got {cfg.speeds!r}") from None
    if not speeds or any(not (s >= 0.0) for s in speeds):
        raise EvalError(f"speeds must be a non-empty list of speeds >= 0 (m/s), got {speeds}")
    if not float(cfg.seconds) > 0:
        raise EvalError(f"seconds must be > 0, got {cfg.seconds}")
    if int(cfg.episodes) < 1:
        raise EvalError(f"episodes must be >= 1, got {cfg.episodes}")
    from tsloco.viz.rollout import EYES, LAYOUTS, OPEN_AT

    from tsloco.eval.perturb import Push, PushError

    try:
        Push.from_config(cfg.get("perturb"))
    except PushError as exc:
        raise EvalError(str(exc)) from None
    if cfg.log.get("rerun_layout", "plots") not in LAYOUTS:
        raise EvalError(f"log.rerun_layout must be one of {', '.join(LAYOUTS)}, got {cfg.log.rerun_layout!r}")
    if cfg.log.get("rerun_open", "start") not in OPEN_AT:
        raise EvalError(f"log.rerun_open must be one of {', '.join(OPEN_AT)}, got {cfg.log.rerun_open!r}")
    if cfg.log.get("rerun_eye", "side") not in EYES:
        raise EvalError(f"log.rerun_eye must be one of {', '.join(EYES)}, got {cfg.log.rerun_eye!r}")
    if cfg.get("randomize") is not None:
        from tsloco.env.randomize import RandomizeConfig

        try:
            r = RandomizeConfig.from_config(OmegaConf.to_container(cfg.randomize, resolve=True))
        except (TypeError, ValueError) as exc:
            raise EvalError(str(exc)) from None
        if r.pushes:
            raise EvalError(f"randomize={r.name} pushes at random: in an evaluation a push is perturb.push_force, "
                            "perturb.push_time, perturb.push_duration (randomize=dynamics draws the dynamics)")
    if cfg.phase is not None and not 0.0 <= float(cfg.phase) < 1.0:
        raise EvalError(f"phase must be in [0, 1) or null (random), got {cfg.phase}")


def check(cfg) -> Run | None:
    """Raise :class:`EvalError` for invalid evaluation options (before any directory), and
    open the checkpoint: its :class:`~tsloco.runs.Run`, or None without one."""
    check_options(cfg)
    return open_run(cfg.checkpoint) if cfg.checkpoint else None


def default_out_dir(cfg, run: Run | None = None) -> str:
    """``<train run>/eval/<tag>`` for a checkpoint (``outputs/pretrained/<name>/eval/<tag>`` for a
    shipped policy), ``outputs/eval/<time>_<policy>_<sim>`` otherwise. ``run``: the opened
    checkpoint (from :func:`check`), else it is opened here."""
    stamp = time.strftime("%Y-%m-%d_%H-%M-%S")
    if not cfg.checkpoint:
        return os.path.abspath(os.path.join("outputs", "eval", f"{stamp}_{cfg.policy}_{cfg.sim.name}"))
    from tsloco.runs import output_dir

    run = run or open_run(cfg.checkpoint)
    tag = cfg.tag or f"it{run.iteration}_{cfg.policy}_{cfg.sim.name}_{stamp}"
    return os.path.join(output_dir(run.run_dir), "eval", str(tag))


def _override(value) -> str:
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(str(float(v)) for v in value) + "]"
    return "null" if value is None else str(value)


def run_eval(checkpoint=None, policy: str = "checkpoint", speeds=(0.5,), seconds: float = 2.0, episodes: int = 1,
             sim: str = "floor", seed: int = 0, rate: str = "policy", out_dir: str | None = None,
             rerun: bool = True, overrides=()):
    """Evaluate and write the eval directory; returns ``(DataFrame, out_dir)``.

    ``overrides``: further ``key=value`` strings for ``conf/eval.yaml`` (e.g.
    ``"phase=0.0"``, ``"log.rerun_hz=2000"``, ``"reference=standing"``).
    """
    if checkpoint is not None and policy == "checkpoint" and not str(checkpoint):
        raise EvalError("checkpoint is empty")
    from tsloco.runs import PREFIX

    path = None if checkpoint is None else str(checkpoint)
    if path is not None and not path.startswith(PREFIX):
        path = os.path.abspath(path)
    ov = [f"checkpoint={_override(path)}",
          f"policy={policy}", f"speeds={_override(list(speeds))}", f"seconds={float(seconds)}",
          f"episodes={int(episodes)}", f"sim={sim}", f"seed={int(seed)}", f"rate={rate}",
          f"log.rerun={str(bool(rerun)).lower()}", *overrides]
    cfg = compose("eval", ov)
    run = check(cfg)
    return evaluate(cfg, out_dir or default_out_dir(cfg, run), run)




# --- the rollout -----------------------------------------------------------------------------
def run_config(cfg, run: Run | None = None):
    """(configuration to build the environment from, info dict) for evaluation ``cfg``.

    With a checkpoint (``run``, else opened here: clear :class:`CheckpointError`
    otherwise), a copy of the training run's configuration.
    """
    from tsloco.config import ConfigError, validate

    info = {"checkpoint": None, "run_dir": None, "iteration": None, "run": None}
    if cfg.checkpoint:
        run = run or open_run(cfg.checkpoint)
        info.update(checkpoint=run.checkpoint, run_dir=run.run_dir, iteration=run.iteration, run=run)
        base = run.config_copy()
    else:
        base = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    speeds = [float(v) for v in cfg.speeds]
    steps = max(1, math.ceil(round(float(cfg.seconds) / (TICKS * TICK_DT), 6)))
    base.sim = OmegaConf.create(OmegaConf.to_container(cfg.sim, resolve=True))
    base.seed = int(cfg.seed)
    base.env.num_envs = len(speeds) * int(cfg.episodes)
    base.env.workers = cfg.workers
    base.env.episode_steps = steps
    if not cfg.init_noise:
        base.env.init_base_vel_std = [0.0] * 6
    if cfg.get("init_joint_vel") is not None:
        base.env.init_joint_vel = cfg.init_joint_vel
    # the evaluation's own randomize (default none, not the training's); dynamics only: pushes are perturb.*
    base.randomize = OmegaConf.create(OmegaConf.to_container(cfg.randomize, resolve=True)) \
        if cfg.get("randomize") is not None else OmegaConf.create({"name": "none"})
    try:
        validate(base)
    except ConfigError as exc:
        raise EvalError(f"invalid configuration{' of ' + info['run_dir'] if info['run_dir'] else ''}: {exc}") from None
    return base, {**info, "speeds": speeds, "steps": steps}


def _summary(ep, df) -> dict:
    rows = df[df["episode"] == ep.index]
    return {"episode": ep.index, "cmd_vx": ep.cmd_vx, "steps": ep.steps, "seconds": ep.steps * TICKS * ep.dt,
            "terminated": bool(ep.terminated[-1]), "mean_reward": float(np.mean(ep.reward)),
            "mean_base_vx": float(rows["base_vx"].mean()),
            "distance_x": float(rows["base_x"].iloc[-1] - rows["base_x"].iloc[0])}


def evaluate(cfg: DictConfig, out_dir: str, run: Run | None = None):
    """Run the evaluation ``cfg`` (``conf/eval.yaml``) and write ``out_dir``; ``(DataFrame, out_dir)``.

    ``run``: the checkpoint :func:`check` opened (else it is opened here)."""
    from tsloco.config import make_env, reference_table
    from tsloco.eval.rollout import Kinematics, action_names, episode_table, policy_fn, rollout
    from tsloco.eval.walking import walking_report
    from tsloco.provenance import git_sha

    if run is None:
        run = check(cfg)
    else:
        check_options(cfg)
    base, info = run_config(cfg, run)
    os.makedirs(out_dir, exist_ok=True)
    table = reference_table(base)
    env = make_env(base, table=table)
    if abs(env.loop.dt - TICK_DT) > 1e-12:
        raise EvalError(f"the model's timestep is {env.loop.dt}, expected {TICK_DT}")
    lo, hi = float(table.speeds.min()), float(table.speeds.max())
    outside = [v for v in info["speeds"] if not lo <= v <= hi] if len(table.speeds) > 1 else []
    if outside:
        warnings.warn(f"speeds {outside} are outside the reference library's {lo}..{hi} m/s: its "
                      "references are clamped to the nearest speed", stacklevel=2)
    speeds = np.repeat(info["speeds"], int(cfg.episodes))
    rng = np.random.default_rng(int(cfg.seed))
    phases = rng.uniform(0.0, 1.0, len(speeds)) if cfg.phase is None else np.full(len(speeds), float(cfg.phase))
    env.reset_all(speeds, phases)
    if cfg.policy == "zero":
        policy = lambda obs: np.zeros((len(obs), env.num_actions))  # noqa: E731
    else:
        policy = policy_fn(run.actor(), bool(cfg.stochastic))
    from tsloco.eval.perturb import Push

    push = Push.from_config(cfg.get("perturb"))
    from tsloco.env.randomize import dynamics_of

    dynamics = dynamics_of(env)  # each episode's masses, friction, damping, delay (drawn: randomize=dynamics)
    episodes = rollout(env, policy, info["steps"], progress=bool(cfg.log.progress), push=push)
    kin = Kinematics(env.loop.m)
    df = pd.concat([episode_table(ep, kin, cfg.rate) for ep in episodes], ignore_index=True)
    df.to_parquet(os.path.join(out_dir, "rollouts.parquet"), index=False)
    rrd = None
    if cfg.log.rerun:
        from tsloco.viz.rollout import episode_blueprint, log_episode, open_recording

        rrd = os.path.join(out_dir, "rollout.rrd")
        prefixes = [f"episodes/{ep.index:02d}_v{ep.cmd_vx:.2f}" for ep in episodes]
        open_at = str(cfg.log.get("rerun_open", "start"))
        at = 0 if open_at == "start" else -1  # each eye begins at the pelvis of the frame the viewer opens on
        starts = [ep.qpos[at, at, 0:3] for ep in episodes]
        blueprint = episode_blueprint(prefixes, starts=starts, layout=str(cfg.log.get("rerun_layout", "plots")),
                                      open_at=open_at, eye=str(cfg.log.get("rerun_eye", "side")))
        rec = open_recording(rrd, "tsloco_eval", blueprint=blueprint)
        names = action_names(env.action, env.cfg.clock is not None)
        for ep, prefix in zip(episodes, prefixes):
            log_episode(rec, env.loop.m, ep, prefix, float(cfg.log.rerun_hz), names, kinematics=kin,
                        floor=env.loop.variant.name != "hung")
        rec.flush()
        rec.disconnect()
    ref_hash = table.hash
    trained_hash = run.trained_reference_hash if run else None
    change = run.reference_change(ref_hash) if run else None
    if change:
        warnings.warn(change, stacklevel=2)
    opts = {k: OmegaConf.to_container(cfg[k], resolve=True) if isinstance(cfg[k], DictConfig) else cfg[k]
            for k in ("checkpoint", "policy", "speeds", "seconds", "episodes", "seed", "rate", "phase",
                      "init_noise", "init_joint_vel", "stochastic", "tag", "workers", "perturb")
            if k in cfg}
    opts["push"] = None if push is None else {"force_heading_N": list(push.force), "first_step": push.first_step,
                                              "steps": push.n_steps, "impulse_Ns": push.impulse}
    opts["speeds"] = [float(v) for v in cfg.speeds]
    opts["sim"] = str(cfg.sim.name)
    doc = {"eval": opts, "checkpoint": info["checkpoint"], "run_dir": info["run_dir"],
           "checkpoint_iteration": info["iteration"], "action": env.action,
           "reference_library_hash": ref_hash, "trained_reference_library_hash": trained_hash,
           "files": {"rollouts": "rollouts.parquet", "rerun": "rollout.rrd" if rrd else None},
           "rows": len(df), "written": time.strftime("%Y-%m-%dT%H:%M:%S"), **git_sha(),
           "episodes": [{**_summary(ep, df), "dynamics": dynamics[ep.index]} for ep in episodes],
           "walking": walking_report(df) if len(df) else None,
           "config": OmegaConf.to_container(base, resolve=True)}
    OmegaConf.save(OmegaConf.create(doc), os.path.join(out_dir, "eval.yaml"))
    return df, out_dir
