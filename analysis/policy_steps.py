"""How far each PPO update moves the policy: the KL between checkpoints ``--gap`` iterations apart.

PPO's step is set in parameter space (the Adam step, ``ppo.learning_rate``), its effect in
distribution space: a change Δμ of the policy's mean costs KL = Σ_d Δμ_d² / (2σ²) with the fixed
σ (Duan et al., "PPO hyperparameters": log σ −2.5 task, −1.5 joint). The same Adam step then
moves a task-space policy (σ 8 cm) further than a joint-space one (σ 0.22 rad) in KL when the
means move alike in action units. This script measures it on a run's saved checkpoints.

For each ``model_<it>.pt`` with ``it`` a multiple of ``--every`` whose ``model_<it+gap>.pt``
exists: the earlier policy acts (sampling, as in training) in the run's own training
environment (``--envs`` simulations, ``--steps`` policy steps, auto-reset); on the observations
it visits, both checkpoints' action distributions (each with its own observation
normalizer) give the mean KL(π_it ‖ π_it+gap) (rsl-rl's ``get_kl_divergence``, the quantity
``ppo.schedule: adaptive`` holds near ``ppo.desired_kl`` per mini-batch update), the RMS of
Δμ in action units and Δμ/σ. Pairs already in the table are not evaluated again.

Outputs in ``--out`` (default ``outputs/figures/policy_steps``): ``policy_steps.csv`` (one row
per run and pair, with the Adam step the run logged over those iterations) and
``policy_steps.png`` (KL per pair against samples, one line per run).

    python analysis/policy_steps.py runs/ablate_no_tilt_task_s0 runs/ablate_no_tilt_joint_s0 --every 50
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np
import pandas as pd

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from analysis.common import (SPACE_COLORS, AnalysisError, cli, find_runs, load_metrics, out_dir,  # noqa: E402
                             run_info, save_figure)

COLUMNS = ["run", "space", "iteration", "next_iteration", "samples", "learning_rate", "observations",
           "kl", "dmu_rms", "dmu_over_sigma", "sigma"]


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="training run directories (with checkpoints/model_<it>.pt)")
    p.add_argument("--every", type=int, default=50, help="pairs start at iterations that are multiples of this")
    p.add_argument("--gap", type=int, default=10, help="iterations between the two checkpoints of a pair")
    p.add_argument("--start", type=int, default=0)
    p.add_argument("--stop", type=int, default=None, help="last first-iteration of a pair (default: all)")
    p.add_argument("--envs", type=int, default=16, help="simulations of the rollout that samples observations")
    p.add_argument("--steps", type=int, default=64, help="policy steps of that rollout")
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--out", default=None)
    a = p.parse_args(argv)
    if a.every < 1 or a.gap < 1 or a.envs < 1 or a.steps < 1:
        p.error("need --every, --gap, --envs and --steps >= 1")
    return a


def pairs(run: str, every: int, gap: int, start: int = 0, stop: int | None = None) -> list[tuple[int, int]]:
    """(it, it + gap) for the run's ``model_<it>.pt`` files, ``it`` a multiple of ``every``."""
    from tsloco.runs import checkpoint_iteration

    folder = os.path.join(run, "checkpoints")
    its = {checkpoint_iteration(f) for f in os.listdir(folder)} if os.path.isdir(folder) else set()
    return [(i, i + gap) for i in sorted(its) if i >= max(start, 0) and i % every == 0 and i + gap in its
            and (stop is None or i <= stop)]


def distribution(actor, obs: np.ndarray):
    """The actor's action distribution parameters (mean, σ) on observations ``obs``."""
    import torch
    from tensordict import TensorDict

    o = TensorDict({"policy": torch.as_tensor(obs, dtype=torch.float32)}, batch_size=[len(obs)])
    with torch.inference_mode():
        actor(o, stochastic_output=True)  # sets the distribution from tanh(MLP(normalized obs))
        return tuple(t.clone() for t in actor.output_distribution_params)


def step_size(old_actor, new_actor, obs: np.ndarray) -> dict:
    """Mean KL(old ‖ new) over ``obs`` (rsl-rl's), the RMS of Δμ and Δμ/σ (σ of the old policy)."""
    old, new = distribution(old_actor, obs), distribution(new_actor, obs)
    kl = old_actor.get_kl_divergence(old, new)
    dmu = (new[0] - old[0]).numpy()
    sigma = float(old[1].numpy().mean())
    rms = float(np.sqrt(np.mean(dmu ** 2)))
    return {"kl": float(kl.mean()), "dmu_rms": rms, "dmu_over_sigma": rms / sigma, "sigma": sigma}


def visited_observations(env, actor, steps: int) -> np.ndarray:
    """Observations the actor visits, sampling its actions (training's exploration), auto-reset."""
    from tsloco.eval.rollout import policy_fn

    act = policy_fn(actor, stochastic=True)
    env.reset_all()
    obs, seen = env.observation_array(), []
    for _ in range(steps):
        seen.append(obs.copy())
        obs, *_ = env.step_numpy(act(obs))
    return np.concatenate(seen)


def logged_rate(metrics: pd.DataFrame, first: int, last: int) -> float:
    """Mean ``learning_rate`` a run logged over iterations ``first``..``last`` (NaN if not logged)."""
    if "learning_rate" not in metrics:
        return float("nan")
    rows = metrics[(metrics.iteration >= first) & (metrics.iteration <= last)]
    return float(rows.learning_rate.mean()) if len(rows) else float("nan")


def measure_run(run: str, todo: list[tuple[int, int]], a) -> list[dict]:
    import torch
    from tqdm import tqdm

    from tsloco.config import ConfigError, make_env, ppo_config, validate
    from tsloco.runs import CheckpointError, load_actor, load_checkpoint, saved_config

    info = run_info(run)
    cfg = saved_config(run)
    cfg.env.num_envs, cfg.env.workers = a.envs, 1  # the training environment otherwise (randomize included)
    try:
        validate(cfg)
    except ConfigError as exc:
        raise AnalysisError(f"invalid configuration of {run}: {exc}") from None
    env, train_cfg = make_env(cfg, seed=a.seed), ppo_config(cfg, a.envs)
    metrics = load_metrics(run, ("iteration", "samples"))
    torch.manual_seed(a.seed)
    rows = []
    for it, nxt in tqdm(todo, desc=f"policy steps {os.path.basename(run)}", unit="pair", leave=False):
        try:
            states = [load_checkpoint(os.path.join(run, "checkpoints", f"model_{i}.pt")) for i in (it, nxt)]
            old, new = (load_actor(train_cfg, s) for s in states)
        except CheckpointError as exc:
            raise AnalysisError(str(exc)) from None
        obs = visited_observations(env, old, a.steps)
        rows.append({"run": os.path.basename(run), "space": info["space"], "iteration": it, "next_iteration": nxt,
                     "samples": int((states[0].get("infos") or {}).get("samples", 0)),
                     "learning_rate": logged_rate(metrics, it + 1, nxt), "observations": len(obs),
                     **step_size(old, new, obs)})
    return rows


def figure(table: pd.DataFrame, path: str) -> str:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    styles = ["-", "--", ":", "-."]
    for k, (name, g) in enumerate(table.groupby("run", sort=True)):
        g = g.sort_values("samples")
        kw = {"color": SPACE_COLORS.get(g.space.iloc[0], "gray"), "ls": styles[k % len(styles)], "marker": "o",
              "ms": 3, "label": name}
        axes[0].plot(g.samples / 1e6, g.kl, **kw)
        axes[1].plot(g.samples / 1e6, g.dmu_rms, **kw)
    gap = int((table.next_iteration - table.iteration).median())
    axes[0].set(yscale="log", xlabel="samples (M)", ylabel=f"KL(π_it ‖ π_it+{gap}), mean over visited states",
                title="policy change per pair of checkpoints")
    axes[1].set(xlabel="samples (M)", ylabel="RMS Δμ (action units: m, rad)", title="mean action change")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    return save_figure(fig, path)


def run(a) -> dict:
    runs = find_runs(a.runs)
    out = out_dir(a.out, "policy_steps")
    csv = os.path.join(out, "policy_steps.csv")
    table = pd.read_csv(csv) if os.path.isfile(csv) else pd.DataFrame(columns=COLUMNS)
    new = []
    for r in runs:
        mine = table[table.run == os.path.basename(r)]
        done = set(zip(mine.iteration, mine.next_iteration))
        todo = [p for p in pairs(r, a.every, a.gap, a.start, a.stop) if p not in done]
        if not todo and not done:
            raise AnalysisError(f"{r}: no pair of checkpoints model_<it>.pt, model_<it+{a.gap}>.pt "
                                f"with it a multiple of {a.every}")
        new += measure_run(r, todo, a) if todo else []
    if new:
        table = pd.concat([table, pd.DataFrame(new, columns=COLUMNS)], ignore_index=True) if len(table) \
            else pd.DataFrame(new, columns=COLUMNS)
        table = table.sort_values(["run", "iteration"]).reset_index(drop=True)
        table.to_csv(csv, index=False)
    names = {os.path.basename(r) for r in runs}
    shown = table[table.run.isin(names)]
    return {"table": shown, "csv": csv, "figure": figure(shown, os.path.join(out, "policy_steps.png")),
            "evaluated": len(new)}


def summary(table: pd.DataFrame, windows=((0, 1), (1, 2), (2, 3), (3, 5), (5, 8))) -> pd.DataFrame:
    """Median KL per pair and median Δμ/σ of each run within sample windows (M)."""
    rows = []
    for name, g in table.groupby("run", sort=True):
        row = {"run": name, "space": g.space.iloc[0]}
        for lo, hi in windows:
            w = g[(g.samples >= lo * 1e6) & (g.samples < hi * 1e6)]
            row[f"kl {lo}-{hi} M"] = float(w.kl.median()) if len(w) else float("nan")
            row[f"dmu/sigma {lo}-{hi} M"] = float(w.dmu_over_sigma.median()) if len(w) else float("nan")
            row[f"lr {lo}-{hi} M"] = float(w.learning_rate.median()) if len(w) else float("nan")
        rows.append(row)
    return pd.DataFrame(rows).dropna(axis=1, how="all")  # windows no run reaches


def report(res: dict) -> None:
    s = summary(res["table"])
    with pd.option_context("display.width", 200, "display.max_columns", 40):
        print(s.to_string(index=False, float_format=lambda v: f"{v:.3g}"))
    print(f"{res['evaluated']} pairs evaluated -> {res['csv']}, {res['figure']}")


def main(argv=None):
    return cli(parse_args, run, report, argv)


if __name__ == "__main__":
    main()
