"""Sample efficiency: learning curves per action space (Duan et al., ICRA 2021, Experiment 1).

Reads ``metrics.csv`` of training runs (run directories or sweep directories holding
them), groups them by ``action.name`` from ``.hydra/config.yaml`` and plots the mean ±
standard deviation over seeds of the mean episode return against environment samples and
against wall-clock hours (of the machine that trained; the paper's are on 50 cores).

"Walks stably" (marked on the curves): the first iteration from which, for ``--hold`` (5)
consecutive iterations, fall_rate ≤ 5 %, mean_episode_length ≥ 95 % of the horizon
(env.episode_steps, 150) and mean_speed_error ≤ 0.2 m/s. It is evaluated per run and on
the seed-mean metrics of each space (the mark on the figure); a run whose
mean_episode_length is NaN (no episode ended in that iteration) does not qualify.

    python analysis/learning_curves.py outputs/multirun/<sweep>
    python analysis/learning_curves.py RUN_A RUN_B ... --out outputs/figures/learning_curves
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from analysis.common import (SPACE_COLORS, AnalysisError, cli, find_runs, load_metrics,  # noqa: E402
                             out_dir, run_info, save_figure, space_order, write_json)

CRITERIA_COLUMNS = ("fall_rate", "mean_episode_length", "mean_speed_error")
CURVE_COLUMNS = ("mean_reward", "fall_rate", "mean_episode_length", "mean_speed_error")


@dataclass(frozen=True)
class Criteria:
    fall_rate: float = 0.05
    length_fraction: float = 0.95
    speed_error: float = 0.2
    hold: int = 5

    def text(self, horizon: int | None = None) -> str:
        h = f" ({self.length_fraction * horizon:.1f} steps)" if horizon else ""
        return (f"fall rate ≤ {self.fall_rate:.0%}, mean episode length ≥ "
                f"{self.length_fraction:.0%} of the horizon{h}, mean speed error ≤ {self.speed_error:g} m/s, "
                f"held for {self.hold} consecutive iterations")


def stable_mask(df: pd.DataFrame, horizon: int, crit: Criteria) -> np.ndarray:
    """Per iteration: do the metrics meet the criteria (NaN fails)?"""
    with np.errstate(invalid="ignore"):
        return ((df["fall_rate"].to_numpy(float) <= crit.fall_rate)
                & (df["mean_episode_length"].to_numpy(float) >= crit.length_fraction * horizon)
                & (df["mean_speed_error"].to_numpy(float) <= crit.speed_error))


def first_held(ok: np.ndarray, hold: int) -> int | None:
    """Index of the first ``True`` that starts a run of ``hold`` consecutive ``True``s (None if none)."""
    run = 0
    for i, v in enumerate(np.asarray(ok, bool)):
        run = run + 1 if v else 0
        if run >= hold:
            return i - hold + 1
    return None


def load_runs(paths: list[str]) -> list[dict]:
    runs = []
    for r in find_runs(paths):
        info = run_info(r)
        info["metrics"] = load_metrics(r, required=("iteration", "samples", "wall_time_s", "mean_reward",
                                                     *CRITERIA_COLUMNS))
        runs.append(info)
    return runs


def aggregate(runs: list[dict]) -> pd.DataFrame:
    """Per space and iteration: mean and std over runs (iterations all runs of the space have)."""
    rows = []
    for space in sorted({r["space"] for r in runs}, key=space_order):
        group = [r for r in runs if r["space"] == space]
        horizons = {r["horizon"] for r in group}
        if len(horizons) > 1:
            raise AnalysisError(f"{space} runs have different horizons {sorted(horizons)}; compare like with like")
        n = min(len(r["metrics"]) for r in group)
        if any(len(r["metrics"]) != n for r in group):
            print(f"warning: {space} runs have {sorted({len(r['metrics']) for r in group})} iterations; "
                  f"the curves use the first {n} (common to all)", file=sys.stderr)
        stack = {c: np.vstack([r["metrics"][c].to_numpy(float)[:n] for r in group])
                 for c in ("iteration", "samples", "wall_time_s", *CURVE_COLUMNS)}
        df = pd.DataFrame({"space": space, "iteration": stack["iteration"].mean(0).astype(int),
                           "n_runs": len(group), "horizon": horizons.pop(),
                           "samples": stack["samples"].mean(0), "hours": stack["wall_time_s"].mean(0) / 3600.0})
        with warnings.catch_warnings():  # all-NaN columns (no episode ended yet) stay NaN
            warnings.simplefilter("ignore", RuntimeWarning)
            for c in CURVE_COLUMNS:
                df[f"{c}_mean"] = np.nanmean(stack[c], 0)
                df[f"{c}_std"] = np.nanstd(stack[c], 0) if len(group) > 1 else 0.0
        rows.append(df)
    return pd.concat(rows, ignore_index=True)


def time_to_walk(runs: list[dict], agg: pd.DataFrame, crit: Criteria) -> pd.DataFrame:
    """First stable iteration per run and on each space's seed-mean metrics (NaN where never)."""
    rows = []

    def row(space, what, seed, df, ok):
        i = first_held(ok, crit.hold)
        hit = i is not None
        return {"space": space, "which": what, "seed": seed, "walks_stably": hit,
                "iteration": int(df["iteration"].iloc[i]) if hit else np.nan,
                "samples": float(df["samples"].iloc[i]) if hit else np.nan,
                "hours": float(df["hours"].iloc[i]) if hit else np.nan,
                "iterations_trained": int(df["iteration"].iloc[-1])}

    for r in runs:
        m = r["metrics"].assign(hours=r["metrics"]["wall_time_s"] / 3600.0)
        rows.append(row(r["space"], r["run"], r["seed"], m, stable_mask(m, r["horizon"], crit)))
    for space, g in agg.groupby("space", sort=True):
        g = g.reset_index(drop=True)
        mean = g.rename(columns={f"{c}_mean": c for c in CRITERIA_COLUMNS})
        rows.append(row(space, "seed mean", np.nan, g, stable_mask(mean, int(g["horizon"].iloc[0]), crit)))
    out = pd.DataFrame(rows)
    return out.astype({"seed": "Int64", "iteration": "Int64"})


def plot(agg: pd.DataFrame, walk: pd.DataFrame, crit: Criteria, path: str) -> str:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8))
    for ax, (xcol, xlabel) in zip(axes, (("samples", "environment samples (policy steps)"),
                                         ("hours", "wall-clock time (hours, this machine)"))):
        for space, g in sorted(agg.groupby("space"), key=lambda kv: space_order(kv[0])):
            color = SPACE_COLORS.get(space, None)
            m, s = g["mean_reward_mean"], g["mean_reward_std"]
            ax.plot(g[xcol], m, color=color, label=f"{space} space (n = {int(g['n_runs'].iloc[0])} seeds)")
            ax.fill_between(g[xcol], m - s, m + s, color=color, alpha=0.2, lw=0)
            w = walk[(walk.space == space) & (walk.which == "seed mean")]
            if len(w) and bool(w["walks_stably"].iloc[0]):
                x = float(w[xcol].iloc[0])
                ax.axvline(x, color=color, ls="--", lw=1)
                ax.plot([x], [np.interp(x, g[xcol], m)], marker="*", ms=14, color=color,
                        label=f"{space}: walks stably at {x:,.0f} samples" if xcol == "samples"
                        else f"{space}: walks stably at {x:.2f} h")
        ax.set(xlabel=xlabel, ylabel="mean episode return", title=f"Mean episode return vs {xlabel.split(' (')[0]}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    horizon = int(agg["horizon"].iloc[0])
    fig.suptitle("Learning curves: mean ± std over seeds per action space", fontsize=12)
    fig.text(0.5, -0.04, "★ / dashed line: first iteration at which the seed-mean metrics meet the criterion — "
             + "walks stably: " + crit.text(horizon) + ". No mark: not reached.", ha="center", fontsize=8, wrap=True)
    fig.tight_layout()
    return save_figure(fig, path)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="training run directories or sweep directories holding them")
    p.add_argument("--fall-rate", type=float, default=0.05, help="max fall rate (fraction of ended episodes)")
    p.add_argument("--length-fraction", type=float, default=0.95, help="min mean episode length / horizon")
    p.add_argument("--speed-error", type=float, default=0.2, help="max mean speed error (m/s)")
    p.add_argument("--hold", type=int, default=5, help="consecutive iterations the criteria must hold")
    p.add_argument("--out", default=None, help="output directory (default outputs/figures/learning_curves)")
    a = p.parse_args(argv)
    if a.hold < 1:
        p.error("--hold must be >= 1")
    if not (0 <= a.fall_rate <= 1 and 0 <= a.length_fraction <= 1 and a.speed_error >= 0):
        p.error("--fall-rate and --length-fraction must be in [0, 1], --speed-error >= 0")
    return a


def run(a) -> dict:
    crit = Criteria(a.fall_rate, a.length_fraction, a.speed_error, a.hold)
    runs = load_runs(a.runs)
    out = out_dir(a.out, "learning_curves")
    agg = aggregate(runs)
    walk = time_to_walk(runs, agg, crit)
    agg.to_csv(os.path.join(out, "learning_curves.csv"), index=False)
    walk.to_csv(os.path.join(out, "time_to_walk.csv"), index=False)
    fig = plot(agg, walk, crit, os.path.join(out, "learning_curves.png"))
    spaces = {}
    for space, g in sorted(agg.groupby("space"), key=lambda kv: space_order(kv[0])):
        w = walk[(walk.space == space) & (walk.which == "seed mean")].iloc[0]
        per_run = walk[(walk.space == space) & (walk.which != "seed mean")]
        spaces[space] = {"runs": int(g["n_runs"].iloc[0]), "iterations": int(g["iteration"].iloc[-1]),
                         "samples": float(g["samples"].iloc[-1]), "hours": float(g["hours"].iloc[-1]),
                         "final_reward_mean": float(g["mean_reward_mean"].iloc[-1]),
                         "final_reward_std": float(g["mean_reward_std"].iloc[-1]),
                         "walks_stably": bool(w["walks_stably"]), "samples_to_walk": w["samples"],
                         "hours_to_walk": w["hours"], "runs_walking": int(per_run["walks_stably"].sum())}
    result = {"criteria": "walks stably: " + crit.text(), "spaces": spaces, "figure": fig,
              "runs": [{k: v for k, v in r.items() if k != "metrics"} for r in runs]}
    write_json(result, os.path.join(out, "learning_curves.json"))
    return result


def report(res: dict) -> None:
    for space, s in res["spaces"].items():
        walk = (f"walks stably at {s['samples_to_walk']:,.0f} samples / {s['hours_to_walk']:.2f} h"
                if s["walks_stably"] else "does not walk stably yet")
        print(f"{space}: {s['runs']} runs, {s['iterations']} iterations, final return "
              f"{s['final_reward_mean']:.2f} ± {s['final_reward_std']:.2f}; {walk} "
              f"({s['runs_walking']}/{s['runs']} runs)")


def main(argv=None) -> dict:
    return cli(parse_args, run, report, argv)


if __name__ == "__main__":
    main()
