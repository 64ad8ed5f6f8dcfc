"""``python -m tsloco.bench``: the 2 kHz substep loop against bare MuJoCo, in one run.

For each controller (task space, joint PD) a 0.5 s standing trajectory (20 policy
steps × 50 ticks, zero residuals, standing reference, Cassie on the floor and still
up) is run by the compiled loop on one core; its applied per-tick controls are then
replayed open loop by ``mujoco.rollout`` (MuJoCo's C loop) from the same initial
state, so states and contacts match (the replay's final state is checked). The two
are timed alternately, ``--reps`` pairs; ``<action>_ratio`` is the median over pairs
of bare ÷ controlled time on that same trajectory (robust to this machine's speed
drifting between seconds), the steps/s figures the best of each. Task space runs in
the pelvis frame, training's default ``action.frame``. The Pinocchio backend
(the hardware path: Python per tick) and all-core throughput of the batched loop
in the training configuration are reported too.

Training throughput, in the same run: ``bare_all_cores_steps_per_s`` replays the task
trajectory's controls on ``envs`` copies with ``mujoco.rollout`` on one thread per
core (MuJoCo's own thread pool); ``train_samples_per_s_<action>`` runs a few
iterations of the real training loop (``tsloco.train``'s environment, rsl-rl PPO with
``ppo=paper``, the default 32 envs on all cores, update included; median of the
iterations after the first) with its collect / learn split; ``train_ratio_<action>``
= training samples/s ÷ bare all-cores policy steps/s, the median over iterations of each
iteration's samples/s against a bare replay timed right after it
(``train_bare_all_cores_steps_per_s_<action>``: the median of those). The states training visits
(robots stepping, stumbling and falling) cost more physics than standing:
``<action>_training_states_*`` run the loop on the training environment's envs from its
initial states with actions drawn like the untrained policy's, and replay their controls
bare from the same states on all cores (``_replay_drift_m``: the replay's largest
final-position difference).

``--json`` prints one JSON object. ``--runs N`` repeats everything N times and reports
the medians (with ``range`` and ``runs`` in the JSON).
"""

from __future__ import annotations

import argparse
import json
import os
import time

import mujoco
import mujoco.rollout
import numpy as np
from rich.console import Console
from rich.table import Table

from tsloco.env.cassie_env import TICKS
from tsloco.sim.batch import BatchLoop

STEPS = 20  # policy steps of the benchmark trajectory (0.5 s)
FRAME = "pelvis"  # the task-space frame training uses by default (action.frame)


def _trajectory(loop: BatchLoop) -> tuple[np.ndarray, np.ndarray]:
    """The benchmark trajectory of the loop's one env: its applied controls and final qpos."""
    loop.reset(0)
    log = [loop.run(n_ticks=TICKS, log=True)["tau"][0] for _ in range(STEPS)]
    return np.concatenate(log) / loop.idx.gear, loop.datas[0].qpos.copy()


def _time_controlled(loop: BatchLoop, final: np.ndarray) -> float:
    """Seconds for the trajectory by the compiled loop (one env)."""
    loop.reset(0)
    t = time.perf_counter()
    for _ in range(STEPS):
        loop.run(n_ticks=TICKS)
    dt = time.perf_counter() - t
    np.testing.assert_allclose(loop.datas[0].qpos, final, atol=1e-9)  # deterministic
    return dt


def _keyframe_state(m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
    """``d`` reset to the keyframe (the benchmark trajectory's start) and its full physics state."""
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.zeros(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, x0, spec)
    return x0


def _bare_replay(loop: BatchLoop, ctrl: np.ndarray, final: np.ndarray):
    """A function timing ``mujoco.rollout`` replaying the controls from the same state (s)."""
    m = loop.m
    d = mujoco.MjData(m)
    x0 = _keyframe_state(m, d)
    u = np.zeros((1, len(ctrl), m.nu))
    u[0][:, loop.idx.actuator] = ctrl

    def timed() -> float:
        t = time.perf_counter()
        state, _ = mujoco.rollout.rollout(m, d, x0[None], u)
        dt = time.perf_counter() - t
        qpos_end = state[0, -1, 1:1 + m.nq]  # FULLPHYSICS = [time, qpos, qvel, ...]
        if np.max(np.abs(qpos_end - final)) > 1e-6:
            raise RuntimeError("bare replay diverged from the controlled trajectory")
        return dt

    return timed


def _controlled_vs_bare(loop: BatchLoop, reps: int) -> dict:
    """Controlled and bare timings of the same trajectory, alternating, ``reps`` pairs:
    best policy steps/s of each, and the ratio as the median over pairs (this machine's
    speed drifts by tens of percent between seconds; a pair shares the drift)."""
    ctrl, final = _trajectory(loop)
    bare = _bare_replay(loop, ctrl, final)
    pairs = [(_time_controlled(loop, final), bare()) for _ in range(reps)]
    return {"controlled": STEPS / min(p[0] for p in pairs), "bare": STEPS / min(p[1] for p in pairs),
            "ratio": float(np.median([b / c for c, b in pairs])), "ctrl": ctrl}


def _pinocchio(seconds_steps: int = 4) -> float:
    """Task-space controller on the Pinocchio backend, Python per tick (hardware path)."""
    from tsloco.control.task_space import TaskSpaceController
    from tsloco.dynamics import PinocchioDynamics
    from tsloco.robot.model import robot_model
    from tsloco.references.table import F_REF, PHI, X_REF, RefTable
    from tsloco.sim.single import CassieSim

    sim = CassieSim("floor")
    dyn = PinocchioDynamics(robot_model())
    ctl = TaskSpaceController()
    ref = RefTable.standing(sim.m).evaluate(0.0, 0.0)
    x_ref, F_ref, phi = ref[X_REF].reshape(2, 3), ref[F_REF].reshape(2, 3), ref[PHI]
    est = sim.state()
    ctl.torque(dyn.compute(est), est, x_ref, F_ref, phi)  # compile outside the timing
    t = time.perf_counter()
    for _ in range(seconds_steps * TICKS):
        est = sim.state()
        sim.step(ctl.torque(dyn.compute(est), est, x_ref, F_ref, phi))
    return seconds_steps / (time.perf_counter() - t)


def _python_loop_compiled_controller(steps: int = 10) -> float:
    """The alternative to the whole-loop kernel: a Python loop per tick calling the same
    compiled controller (``controller_torque_into``, one workspace) between ``mj_step1`` and
    ``mj_step2``."""
    from tsloco.control.gains import Gains
    from tsloco.sim.actuator import actuate
    from tsloco.control.laws import ControlGains, controller_torque_into, controller_work
    from tsloco.dynamics.mujoco_compiled import LegLayout, MjArrays
    from tsloco.references.table import RefTable
    from tsloco.sim.single import CassieSim

    sim = CassieSim("floor")
    m, d, idx, g = sim.m, sim.d, sim.idx, Gains()
    lay, gains = LegLayout.from_model(m, FRAME), ControlGains.from_gains(g)
    work = controller_work(lay)
    row = RefTable.standing(m).evaluate(0.0, 0.0)
    data = MjArrays.of(d)
    res = np.zeros(10)
    buf, head = np.zeros((sim.actuator.cfg.delay_ticks + 1, 10)), 0

    def tick():
        nonlocal head
        mujoco.mj_step1(m, d)
        q, qd = d.qpos[idx.motor_qpos], d.qvel[idx.motor_dof]
        controller_torque_into(True, q, qd, row, res, data, lay, gains, work)
        applied, head = actuate(work.tau, qd, idx.torque_limit, idx.max_speed, buf, head, True)
        d.ctrl[idx.actuator] = applied / idx.gear
        mujoco.mj_step2(m, d)

    tick()
    t = time.perf_counter()
    for _ in range(steps * TICKS):
        tick()
    return steps / (time.perf_counter() - t)


def _python_loop_numpy(steps: int = 4) -> float:
    """Task space with the numpy MuJoCo backend (``MujocoDynamics``) per tick."""
    from tsloco.control.task_space import TaskSpaceController
    from tsloco.dynamics import MujocoDynamics
    from tsloco.references.table import F_REF, PHI, X_REF, RefTable
    from tsloco.sim.single import CassieSim

    sim = CassieSim("floor")
    dyn, ctl = MujocoDynamics(sim.m, sim.d), TaskSpaceController()
    ref = RefTable.standing(sim.m).evaluate(0.0, 0.0)
    x_ref, F_ref, phi = ref[X_REF].reshape(2, 3), ref[F_REF].reshape(2, 3), ref[PHI]
    ctl.torque(dyn.compute(), sim.state(), x_ref, F_ref, phi)
    t = time.perf_counter()
    for _ in range(steps * TICKS):
        mujoco.mj_forward(sim.m, sim.d)
        sim.step(ctl.torque(dyn.compute(), sim.state(), x_ref, F_ref, phi))
    return steps / (time.perf_counter() - t)


def _all_cores(action: str, n_envs: int, threads: int, reps: int) -> float:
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


def _bare_all_cores_timer(loop: BatchLoop, ctrl: np.ndarray, n: int, threads: int):
    """A function returning bare MuJoCo's policy steps/s on ``threads`` threads for one
    replay of ``n`` copies of the trajectory's open-loop controls."""
    m = loop.m
    datas = [mujoco.MjData(m) for _ in range(threads)]
    x0 = _keyframe_state(m, datas[0])
    u = np.zeros((n, len(ctrl), m.nu))
    u[:, :, loop.idx.actuator] = ctrl
    x0 = np.repeat(x0[None], n, axis=0)

    def timed() -> float:
        t = time.perf_counter()
        mujoco.rollout.rollout([m] * n, datas, x0, u, persistent_pool=True)
        return n * STEPS / (time.perf_counter() - t)

    return timed


def _training_states(action: str, threads: int, reps: int) -> dict:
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


def _train_samples_per_s(action: str, iterations: int = 4, workers: int | None = None, bare=None) -> dict:
    """Samples/s of the real training loop (env + policy + PPO update), median of the
    iterations after the first. ``bare``: a function timing bare MuJoCo on all cores
    (:func:`_bare_all_cores_timer`), called after every iteration; ``ratio`` is then the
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
        breakdown = _profile_iteration(runner)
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


def _profile_iteration(runner) -> dict:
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


def run(reps: int = 5, envs: int = 32, threads: int | None = None, train: bool = True,
        train_workers=()) -> dict:
    threads = threads or os.cpu_count() or 1
    out = {}
    for action in ("task", "joint"):
        loop = BatchLoop(1, action, threads=1, frame=FRAME)
        loop.run(n_ticks=1)  # compile / load the cached kernel
        r = _controlled_vs_bare(loop, reps)
        out[f"{action}_steps_per_s"] = r["controlled"]
        out[f"bare_{action}_trajectory_steps_per_s"] = r["bare"]
        out[f"{action}_ratio"] = r["ratio"]
        out[f"{action}_steps_per_s_all_cores"] = _all_cores(action, envs, threads, reps)
        if action == "task":
            bare_timer = _bare_all_cores_timer(loop, r["ctrl"], envs, threads)
            out["bare_all_cores_steps_per_s"] = max(bare_timer() for _ in range(reps))
    out["bare_steps_per_s"] = out["bare_task_trajectory_steps_per_s"]
    for action in ("task", "joint"):  # the states training visits cost more physics than standing
        r = _training_states(action, threads, reps)
        out[f"{action}_training_states_steps_per_s_all_cores"] = r["loop"]
        out[f"bare_{action}_training_states_steps_per_s_all_cores"] = r["bare"]
        out[f"{action}_training_states_ratio_all_cores"] = r["ratio"]  # median of the paired ratios
        out[f"{action}_training_states_replay_drift_m"] = r["replay_drift"]
        out[f"{action}_training_states_fallen"] = r["fallen"]  # pelvis below 0.6 m at the end
    if train:
        for action in ("task", "joint"):
            t = _train_samples_per_s(action, bare=bare_timer)
            out[f"train_samples_per_s_{action}"] = t["samples_per_s"]
            out[f"train_ratio_{action}"] = t["ratio"]
            out[f"train_bare_all_cores_steps_per_s_{action}"] = t["bare"]
            out[f"train_collect_s_{action}"], out[f"train_learn_s_{action}"] = t["collect_s"], t["learn_s"]
            out[f"train_breakdown_s_{action}"] = t["breakdown"]
            for w in train_workers:
                out[f"train_samples_per_s_{action}_workers{w}"] = _train_samples_per_s(action, workers=w)["samples_per_s"]
    out["task_pinocchio_steps_per_s"] = _pinocchio()
    out["task_python_loop_compiled_controller_steps_per_s"] = _python_loop_compiled_controller()
    out["task_python_loop_numpy_steps_per_s"] = _python_loop_numpy()
    out["all_cores"] = {"threads": threads, "num_envs": envs}
    return out


def summarize(results: list[dict]) -> dict:
    """The median of every figure over repeated :func:`run` results (nested dicts per
    key), with ``range``: {key: [min, max]} of the top-level figures and ``runs``: the
    results themselves. One result is returned as it is."""
    import statistics

    if len(results) == 1:
        return results[0]

    def med(values):
        if isinstance(values[0], dict):
            return {k: med([v[k] for v in values]) for k in values[0]}
        if isinstance(values[0], (int, float)) and not isinstance(values[0], bool):
            return statistics.median(values)
        return values[0]

    out = med(results)
    out["range"] = {k: [min(r[k] for r in results), max(r[k] for r in results)] for k, v in results[0].items()
                    if isinstance(v, float)}
    out["runs"] = results
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description="Substep-loop throughput vs bare MuJoCo (policy steps/s).")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--reps", type=int, default=5, help="timing repetitions (steps/s: the best; ratios: the median over alternating pairs)")
    ap.add_argument("--envs", type=int, default=32, help="environments for the all-cores figure")
    ap.add_argument("--threads", type=int, default=None, help="threads for the all-cores figure")
    ap.add_argument("--no-train", action="store_true", help="skip the training-loop figures (~1 min)")
    ap.add_argument("--train-workers", type=int, nargs="*", default=[],
                    help="also time training with these env.workers (e.g. 1: one of two runs side by side)")
    ap.add_argument("--runs", type=int, default=1,
                    help="repeat the whole benchmark and report medians (and the range in --json): this "
                         "machine's speed drifts by tens of percent between runs")
    args = ap.parse_args(argv)
    if args.runs < 1:
        ap.error("--runs must be >= 1")
    res = summarize([run(args.reps, args.envs, args.threads, train=not args.no_train,
                         train_workers=args.train_workers) for _ in range(args.runs)])
    if args.json:
        print(json.dumps(res))
        return
    print_tables(res, args.train_workers)


def print_tables(res: dict, train_workers=()) -> None:
    """The human-readable form of a :func:`run` (or :func:`summarize`) result."""
    tab = Table(title="policy steps/s (50 ticks at 2 kHz each), one core unless noted")
    for col in ("path", "steps/s", "ratio to bare"):
        tab.add_column(col)
    tab.add_row("bare MuJoCo (rollout, task trajectory)", f"{res['bare_task_trajectory_steps_per_s']:.0f}", "1")
    tab.add_row("task space, MuJoCo backend (compiled loop)", f"{res['task_steps_per_s']:.0f}", f"{res['task_ratio']:.2f}")
    tab.add_row("bare MuJoCo (rollout, joint trajectory)", f"{res['bare_joint_trajectory_steps_per_s']:.0f}", "1")
    tab.add_row("joint PD (compiled loop)", f"{res['joint_steps_per_s']:.0f}", f"{res['joint_ratio']:.2f}")
    bare = res["bare_steps_per_s"]
    for key, label in (("task_python_loop_compiled_controller_steps_per_s",
                        "task space, Python loop per tick + compiled controller"),
                       ("task_python_loop_numpy_steps_per_s", "task space, Python loop per tick, numpy MuJoCo backend"),
                       ("task_pinocchio_steps_per_s", "task space, Pinocchio backend (Python per tick)")):
        tab.add_row(label, f"{res[key]:.1f}", f"{res[key] / bare:.3f}")
    ac = res["all_cores"]
    tab.add_row(f"task space, {ac['num_envs']} envs on {ac['threads']} threads", f"{res['task_steps_per_s_all_cores']:.0f}", "")
    tab.add_row(f"joint PD, {ac['num_envs']} envs on {ac['threads']} threads", f"{res['joint_steps_per_s_all_cores']:.0f}", "")
    allb = res["bare_all_cores_steps_per_s"]
    tab.add_row(f"bare MuJoCo, {ac['num_envs']} copies on {ac['threads']} threads", f"{allb:.0f}", "1 (all cores)")
    for action in ("task", "joint"):
        tab.add_row(f"bare MuJoCo, training-like {action} states, all cores",
                    f"{res[f'bare_{action}_training_states_steps_per_s_all_cores']:.0f}", "1")
        tab.add_row(f"{action}, training-like states, compiled loop, all cores",
                    f"{res[f'{action}_training_states_steps_per_s_all_cores']:.0f}",
                    f"{res[f'{action}_training_states_ratio_all_cores']:.2f}")
    for action in ("task", "joint"):
        if f"train_samples_per_s_{action}" in res:
            tab.add_row(f"training ({action}; collect {res[f'train_collect_s_{action}']:.1f} s + "
                        f"learn {res[f'train_learn_s_{action}']:.1f} s per iteration)",
                        f"{res[f'train_samples_per_s_{action}']:.0f}", f"{res[f'train_ratio_{action}']:.2f} (all cores)")
        for w in train_workers:
            key = f"train_samples_per_s_{action}_workers{w}"
            if key in res:
                tab.add_row(f"training ({action}, env.workers={w})", f"{res[key]:.0f}", "")
    Console().print(tab)
    for action in ("task", "joint"):
        b = res.get(f"train_breakdown_s_{action}")
        if b:
            parts = Table(title=f"one training iteration, {action} space (wall s)")
            for col in ("part", "s", "share"):
                parts.add_column(col)
            for label, _, _ in PARTS:
                parts.add_row(label, f"{b[label]:.2f}", f"{b[label] / b['total']:.0%}")
            rest = b["total"] - sum(b[label] for label, _, _ in PARTS)
            parts.add_row("the rest (the env's and the runner's own Python)", f"{rest:.2f}", f"{rest / b['total']:.0%}")
            parts.add_row("whole iteration", f"{b['total']:.2f}", "100%")
            Console().print(parts)


if __name__ == "__main__":
    main()
