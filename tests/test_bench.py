"""The benchmark's comparisons are like for like: the compiled loop's trajectories, replayed
open loop by MuJoCo's own ``mujoco.rollout`` from the same states, end in the same states
(so the loop does nothing to the simulation but set its controls)."""

import numpy as np
import pytest

from tsloco import bench
from tsloco.bench import all_cores, one_core


@pytest.mark.parametrize("action", ["task", "joint"])
def test_training_like_trajectories_replay_bare_to_the_same_states(action):
    r = all_cores.training_states(action, threads=2, reps=1)
    assert r["replay_drift"] < 1e-9
    assert r["loop"] > 0 and r["bare"] > 0 and r["ratio"] > 0


def test_controlled_and_bare_pairs_share_the_trajectory():
    from tsloco.sim.batch import BatchLoop

    loop = BatchLoop(1, "task", threads=1, frame=one_core.FRAME)
    r = one_core.controlled_vs_bare(loop, reps=2)  # raises if the replay diverges
    assert np.isfinite(r["ratio"]) and r["ratio"] > 0


def test_repeated_runs_report_medians_and_ranges():
    runs = [{"task_ratio": 0.7, "bare": 1000.0, "all_cores": {"threads": 2}, "parts": {"a": 1.0}},
            {"task_ratio": 0.9, "bare": 1200.0, "all_cores": {"threads": 2}, "parts": {"a": 3.0}},
            {"task_ratio": 0.8, "bare": 900.0, "all_cores": {"threads": 2}, "parts": {"a": 2.0}}]
    s = bench.summarize(runs)
    assert s["task_ratio"] == 0.8 and s["bare"] == 1000.0 and s["parts"] == {"a": 2.0}
    assert s["all_cores"] == {"threads": 2} and s["range"]["bare"] == [900.0, 1200.0]
    assert s["runs"] == runs and bench.summarize(runs[:1]) == runs[0]


def test_iteration_breakdown_times_every_part_and_puts_the_objects_back(tmp_path):
    import tsloco.env.cassie_env as cassie_env
    from tsloco.config import compose, make_env, ppo_config
    from tsloco.training.runner import TslocoRunner

    cfg = compose("train", ["action=joint", "log.rerun=false", "env.num_envs=2", "env.workers=1",
                            "ppo.samples_per_iteration=40", "ppo.minibatch_size=20", "reference=standing"])
    env = make_env(cfg)
    runner = TslocoRunner(env, ppo_config(cfg, env.num_envs), str(tmp_path), save_every_min=0)
    rewards = cassie_env.reward_terms
    b = all_cores.profile_iteration(runner)
    parts = [label for label, _, _ in all_cores.PARTS]
    assert set(b) == {"total", *parts}
    assert all(b[p] > 0 for p in parts if p != "resets (initial states)")  # 20 steps: maybe no episode ends
    assert b["env stepping (2 kHz loop)"] + b["PPO update"] + b["policy inference"] < b["total"]
    assert cassie_env.reward_terms is rewards
    assert "run" not in vars(env.loop) and "update" not in vars(runner.alg) and "_observe" not in vars(env)
    assert runner.current_learning_iteration == 1


def test_the_tables_print_every_figure_of_a_result(capsys):
    """The human-readable output of a full result (this JSON's keys, made-up values)."""
    keys = ["task_steps_per_s", "bare_task_trajectory_steps_per_s", "task_ratio", "joint_steps_per_s",
            "bare_joint_trajectory_steps_per_s", "joint_ratio", "bare_steps_per_s", "bare_all_cores_steps_per_s",
            "task_steps_per_s_all_cores", "joint_steps_per_s_all_cores", "task_pinocchio_steps_per_s",
            "task_python_loop_compiled_controller_steps_per_s", "task_python_loop_numpy_steps_per_s"]
    res = {k: 100.0 + i for i, k in enumerate(keys)}
    for action in ("task", "joint"):
        res.update({f"{action}_training_states_steps_per_s_all_cores": 90.0,
                    f"bare_{action}_training_states_steps_per_s_all_cores": 100.0,
                    f"{action}_training_states_ratio_all_cores": 0.9, f"train_samples_per_s_{action}": 80.0,
                    f"train_ratio_{action}": 0.8, f"train_collect_s_{action}": 3.0, f"train_learn_s_{action}": 0.2,
                    f"train_samples_per_s_{action}_workers1": 50.0,
                    f"train_breakdown_s_{action}": {"total": 4.0, **{label: 0.4 for label, _, _ in all_cores.PARTS}}})
    res["all_cores"] = {"threads": 2, "num_envs": 32}
    bench.print_tables(res, train_workers=[1])
    out = capsys.readouterr().out
    assert "joint PD (compiled loop)" in out and "0.80" in out and "env.workers=1" in out
    assert "the rest (the env's and the runner's own Python)" in out and "30%" in out  # 4.0 − 7 × 0.4
