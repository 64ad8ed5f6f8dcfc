"""``python -m tsloco.bench``: the 2 kHz substep loop against bare MuJoCo, in one run.

For each controller (task space, joint PD) a 0.5 s standing trajectory (20 policy
steps × 50 ticks, zero residuals, standing reference, Cassie on the floor and still
up) is run by the compiled loop on one core; its applied per-tick controls are then
replayed open loop by ``mujoco.rollout`` (MuJoCo's C loop) from the same initial
state, so states and contacts match (the replay's final state is checked). The two
are timed alternately, ``--reps`` pairs; ``<action>_ratio`` is the median over pairs
of bare ÷ controlled time on that same trajectory (robust to this machine's speed
drifting between seconds), the steps/s figures the best of each. Task space runs in
the pelvis frame, training's default ``action.frame``. ``task_dynamics_ratio``: the same
with ``randomize=dynamics``'s loop (each simulation its own model, the controller's mass
matrix from a nominal ``mjData`` fed the estimated state every tick). The Pinocchio backend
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

The one-core timings live in :mod:`tsloco.bench.one_core`, the all-core and training
ones in :mod:`tsloco.bench.all_cores`; this module runs them and prints the tables.
"""

from __future__ import annotations

import argparse
import json
import os

from rich.console import Console
from rich.table import Table

from tsloco.bench.all_cores import (PARTS, all_cores_steps_per_s, bare_all_cores_timer, train_samples_per_s,
                                    training_states)
from tsloco.bench.one_core import (FRAME, controlled_vs_bare, pinocchio_steps_per_s,
                                   python_loop_compiled_controller_steps_per_s, python_loop_numpy_steps_per_s)
from tsloco.sim.batch import BatchLoop


def run(reps: int = 5, envs: int = 32, threads: int | None = None, train: bool = True,
        train_workers=()) -> dict:
    """Every figure of the benchmark once, as a flat dict (the keys the module docstring names)."""
    threads = threads or os.cpu_count() or 1
    out = {}
    for action in ("task", "joint"):
        loop = BatchLoop(1, action, threads=1, frame=FRAME)
        loop.run(n_ticks=1)  # compile / load the cached kernel
        r = controlled_vs_bare(loop, reps)
        out[f"{action}_steps_per_s"] = r["controlled"]
        out[f"bare_{action}_trajectory_steps_per_s"] = r["bare"]
        out[f"{action}_ratio"] = r["ratio"]
        out[f"{action}_steps_per_s_all_cores"] = all_cores_steps_per_s(action, envs, threads, reps)
        if action == "task":
            # randomize=dynamics's loop: each simulation its own model, the controller's the nominal one
            # (copies of it here: the same trajectory, the cost of the second mjData per tick)
            dyn = BatchLoop(1, action, threads=1, frame=FRAME)
            dyn.own_models(controller_nominal=True)
            rd = controlled_vs_bare(dyn, reps)
            out["task_dynamics_steps_per_s"], out["task_dynamics_ratio"] = rd["controlled"], rd["ratio"]
            bare_timer = bare_all_cores_timer(loop, r["ctrl"], envs, threads)
            out["bare_all_cores_steps_per_s"] = max(bare_timer() for _ in range(reps))
    out["bare_steps_per_s"] = out["bare_task_trajectory_steps_per_s"]
    for action in ("task", "joint"):  # the states training visits cost more physics than standing
        r = training_states(action, threads, reps)
        out[f"{action}_training_states_steps_per_s_all_cores"] = r["loop"]
        out[f"bare_{action}_training_states_steps_per_s_all_cores"] = r["bare"]
        out[f"{action}_training_states_ratio_all_cores"] = r["ratio"]  # median of the paired ratios
        out[f"{action}_training_states_replay_drift_m"] = r["replay_drift"]
        out[f"{action}_training_states_fallen"] = r["fallen"]  # pelvis below 0.6 m at the end
    if train:
        for action in ("task", "joint"):
            t = train_samples_per_s(action, bare=bare_timer)
            out[f"train_samples_per_s_{action}"] = t["samples_per_s"]
            out[f"train_ratio_{action}"] = t["ratio"]
            out[f"train_bare_all_cores_steps_per_s_{action}"] = t["bare"]
            out[f"train_collect_s_{action}"], out[f"train_learn_s_{action}"] = t["collect_s"], t["learn_s"]
            out[f"train_breakdown_s_{action}"] = t["breakdown"]
            for w in train_workers:
                out[f"train_samples_per_s_{action}_workers{w}"] = train_samples_per_s(action, workers=w)["samples_per_s"]
    out["task_pinocchio_steps_per_s"] = pinocchio_steps_per_s()
    out["task_python_loop_compiled_controller_steps_per_s"] = python_loop_compiled_controller_steps_per_s()
    out["task_python_loop_numpy_steps_per_s"] = python_loop_numpy_steps_per_s()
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
    ap = argparse.ArgumentParser(prog="python -m tsloco.bench", description="Substep-loop throughput vs bare MuJoCo (policy steps/s).")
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
    if "task_dynamics_ratio" in res:
        tab.add_row("task space, randomize=dynamics (own models, nominal controller model)",
                    f"{res['task_dynamics_steps_per_s']:.0f}", f"{res['task_dynamics_ratio']:.2f}")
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
