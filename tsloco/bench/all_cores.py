"""All-core timings (:mod:`tsloco.bench`): the batched loop on standing and on
training-like states against bare ``mujoco.rollout`` on MuJoCo's thread pool, the real
training loop's samples/s, and where one training iteration's time goes."""

from __future__ import annotations

import os
import time

import mujoco
import mujoco.rollout
import numpy as np

from tsloco.bench.one_core import FRAME, STEPS, keyframe_state
from tsloco.env.cassie_env import TICKS
from tsloco.sim.batch import BatchLoop


def all_cores_steps_per_s(action: str, n_envs: int, threads: int, reps: int) -> float:
    """Policy steps/s of ``n_envs`` standing envs on ``threads`` threads (best of ``reps``
    runs of the benchmark trajectory's length)."""
    loop = BatchLoop(n_envs, action, threads=threads, frame=FRAME)
    loop.run(n_ticks=TICKS)
    best = np.inf
    for _ in range(reps):
        for e in range(n_envs):
            loop.reset(e)
        t = time.perf_counter()
        for _ in range(STEPS):
            loop.run(n_ticks=TICKS)
        best = min(best, time.perf_counter() - t)
    return STEPS * n_envs / best


def bare_all_cores_timer(loop: BatchLoop, ctrl: np.ndarray, n: int, threads: int):
    """A function returning bare MuJoCo's policy steps/s on ``threads`` threads for one
    replay of ``n`` copies of the trajectory's open-loop controls."""
    m = loop.m
    datas = [mujoco.MjData(m) for _ in range(threads)]
    x0 = keyframe_state(m, datas[0])
    u = np.zeros((n, len(ctrl), m.nu))
    u[:, :, loop.idx.actuator] = ctrl
    x0 = np.repeat(x0[None], n, axis=0)

    def timed() -> float:
        t = time.perf_counter()
        mujoco.rollout.rollout([m] * n, datas, x0, u, persistent_pool=True)
        return n * STEPS / (time.perf_counter() - t)

    return timed


def training_states(action: str, threads: int, reps: int) -> dict:
    """The loop and bare MuJoCo on training-like trajectories, all cores: the training
    environment's envs from its initial states (random speed and phase), actions drawn
    like the untrained policy's (N(0, e^log_std) clipped to [−1, 1]), ``STEPS`` policy
    steps without resets (robots fall as early in training); the bare replay is
    ``mujoco.rollout`` of the applied controls from the same states on ``threads`` threads.
    ``loop`` / ``bare``: the best of ``reps`` (steps/s); ``ratio``: the median over the
    ``reps`` pairs, each bare replay timed right after its loop run."""
    from tsloco.config import compose, make_env

    cfg = compose("train", [f"action={action}", "log.rerun=false", f"env.workers={int(threads)}"])
    env = make_env(cfg, seed=0)
    loop, rng = env.loop, np.random.default_rng(0)
    sigma = float(np.exp(float(cfg.action.log_std)))
    residuals = [env.cfg.action_scale * np.clip(rng.normal(0.0, sigma, (env.num_envs, 10)), -1, 1)
                 for _ in range(STEPS)]
    start = [(d.qpos.copy(), d.qvel.copy(), float(loop.speed[e]), float(loop.phase[e]))
             for e, d in enumerate(loop.datas)]

    def restart():
        for e, (q, v, speed, phase) in enumerate(start):
            loop.reset(e, q, v, speed=speed, phase=phase)

    restart()
    m, spec = loop.m, mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.zeros((env.num_envs, mujoco.mj_stateSize(m, spec)))
    for e, d in enumerate(loop.datas):
        mujoco.mj_getState(m, d, x0[e], spec)
    tau = np.concatenate([loop.run(r, TICKS, log=True)["tau"] for r in residuals], axis=1)
    final = np.array([d.qpos.copy() for d in loop.datas])
    u = np.zeros((env.num_envs, tau.shape[1], m.nu))
    u[:, :, loop.idx.actuator] = tau / loop.idx.gear
    datas = [mujoco.MjData(m) for _ in range(threads)]
    import statistics

    pairs = []  # (loop, bare) seconds, timed one right after the other
    for _ in range(reps):
        restart()
        t = time.perf_counter()
        for r in residuals:
            loop.run(r, TICKS)
        t_loop = time.perf_counter() - t
        t = time.perf_counter()
        state, _ = mujoco.rollout.rollout([m] * env.num_envs, datas, x0, u, persistent_pool=True)
        pairs.append((t_loop, time.perf_counter() - t))
    drift = float(np.max(np.abs(state[:, -1, 1:1 + m.nq] - final)))
    n = env.num_envs * STEPS
    fallen = float(np.mean(final[:, 2] < 0.6))
    return {"loop": n / min(p[0] for p in pairs), "bare": n / min(p[1] for p in pairs),
            "ratio": statistics.median(b / lp for lp, b in pairs), "replay_drift": drift, "fallen": fallen}


def train_samples_per_s(action: str, iterations: int = 4, workers: int | None = None, bare=None) -> dict:
    """Samples/s of the real training loop (env + policy + PPO update), median of the
    iterations after the first. ``bare``: a function timing bare MuJoCo on all cores
    (:func:`bare_all_cores_timer`), called after every iteration; ``ratio`` is then the
    median over iterations of samples/s ÷ that iteration's bare figure (paired, like the
    one-core ratios: this machine's speed drifts between seconds)."""
    import statistics
    import tempfile

    import torch

    from tsloco.config import compose, make_env, ppo_config
    from tsloco.training.runner import TslocoRunner
    from tsloco.training.train_run import update_threads

    cfg = compose("train", [f"action={action}", "log.rerun=false",
                            f"env.workers={'null' if workers is None else int(workers)}"])
    torch.set_num_threads(int(cfg.train.torch_threads))
    env = make_env(cfg)
    paired = []
    callbacks = [lambda runner, row: paired.append((row["samples_per_s"], bare()))] if bare else []
    with tempfile.TemporaryDirectory() as tmp:
        runner = TslocoRunner(env, ppo_config(cfg, env.num_envs), tmp, save_every_min=0, callbacks=callbacks,
                              update_threads=update_threads(cfg, env))
        runner.learn(iterations)
        import pandas as pd

        df = pd.read_csv(os.path.join(tmp, "metrics.csv")).iloc[1:]
        runner.callbacks = []
        breakdown = profile_iteration(runner)
    out = {"samples_per_s": statistics.median(df["samples_per_s"]),
           "collect_s": statistics.median(df["collect_time_s"]), "learn_s": statistics.median(df["learn_time_s"]),
           "num_envs": int(cfg.env.num_envs), "iterations": iterations, "breakdown": breakdown}
    if paired:
        later = paired[1:] or paired  # the first iteration compiles and warms up
        out["ratio"] = statistics.median(t / b for t, b in later)
        out["bare"] = statistics.median(b for _, b in later)
    return out


# where one training iteration's time goes: (label, object path from the runner, method)
PARTS = (("env stepping (2 kHz loop)", "env.loop", "run"),
         ("observation", "env", "_observe"),
         ("resets (initial states)", "env", "_reset_envs"),
         ("rewards", "env", "reward_terms"),
         ("policy inference", "alg", "act"),
         ("PPO bookkeeping", "alg", "process_env_step"),
         ("PPO update", "alg", "update"))


def profile_iteration(runner) -> dict:
    """Wall seconds per part of one more iteration: each part's function is wrapped in a
    ``perf_counter`` timer on the runner's own objects for that iteration (≈ 1 µs per call;
    cProfile, used before, inflated the Python-heavy parts several-fold); ``total`` is the
    whole iteration."""
    import tsloco.env.cassie_env as cassie_env

    spent = {label: 0.0 for label, _, _ in PARTS}

    def timed(label, fn):
        def wrapper(*args, **kwargs):
            t = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[label] += time.perf_counter() - t
        return wrapper

    patched = []
    for label, path, name in PARTS:
        if name == "reward_terms":  # a module function the env calls by name
            patched.append((cassie_env, name, cassie_env.reward_terms))
            cassie_env.reward_terms = timed(label, cassie_env.reward_terms)
            continue
        obj = runner
        for attr in path.split("."):
            obj = getattr(obj, attr)
        patched.append((obj, name, None))
        setattr(obj, name, timed(label, getattr(obj, name)))
    try:
        t = time.perf_counter()
        runner.learn(1)
        total = time.perf_counter() - t
    finally:
        for obj, name, original in patched:
            if original is None:
                delattr(obj, name)  # the instance attribute: the class's method shows again
            else:
                setattr(obj, name, original)
    return {"total": total, **spent}
