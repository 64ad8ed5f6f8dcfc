"""Samples to walk against the Adam step, per action space, with interval estimates
(Duan et al., ICRA 2021, Experiment 1, asked best against best).

Every run is placed by what its configuration *is*, not by its name: a run belongs to the
sweep at step s of its space when it differs from ``+experiment=step action=<space>
ppo.learning_rate=s`` in nothing that changes learning (the keys of
:data:`analysis.ablations.IGNORED` left out), so arm h's runs are task space's 3.68e-4 and the
walking recipe's are 1e-3 in both spaces. A run at a constant step (the recipe without its
drop at 3.01 M samples, e.g. arm e1 at 1e-4) is the same step marked "no drop". Runs of other
recipes are left out and listed.

Per run, from its walking-bar table on every ``--grid`` th checkpoint (as
``analysis/ablations.py``): samples at the first walking checkpoint and at the start of the
first hold (``--hold`` walking checkpoints in a row); a run that has not walked counts as
censored at its last evaluated checkpoint. With ``--confirmed`` a checkpoint walks only when
its second evaluation on fresh episodes walks too (``walking_bar.py --confirm-seed``); a run
whose first walking checkpoint has no second evaluation is "unconfirmed" and has no first
walk. ``--late-tilt`` is the second view: a checkpoint walks when it meets the bar with the
tilt limit applied from 1 s on (``walks_late_tilt``, and with ``--confirmed`` its second
evaluation's ``walks_late_tilt_confirmed``), for the first walk and the hold alike; the gap
between the two views is what the start from the initial state costs. A row that meets the
bar walks in this view too; one that misses it and lacks the late-tilt columns (evaluated
before they existed; ``walking_bar.py --fill-late`` adds them where the checkpoint is kept)
is unknown, and a seed with an unknown row before its first walk is "unknown", not guessed.

Per (space, step): seeds, how many walked, mean and median samples to first walk over the
seeds that walked, and a 95 % bootstrap confidence interval of the mean
(``scipy.stats.bootstrap``, BCa, 10,000 resamples). Between the spaces, each at the step
whose mean first walk is lowest (their "best", over steps with ≥ ``--min-seeds`` walked
seeds): the ratio of means task / joint and the probability that a task seed walks before a
joint seed (U / (n_task · n_joint)), each with its two-sample bootstrap CI, and the exact
two-sided Mann–Whitney p (``scipy.stats.mannwhitneyu``).

Figures: ``step_sweep.png`` (samples to first walk against the Adam step, one colour per
space, one point per seed; open markers: not walked yet, at their last evaluated samples)
and ``profile.png`` (the fraction of seeds that have walked against samples, per space at
its best step and at the shared 1e-3, with 95 % bootstrap bands over seeds).

    python analysis/step_sweep.py runs --out outputs/figures/step_sweep
"""

from __future__ import annotations

import argparse
import functools
import os
import sys

import numpy as np
import pandas as pd

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from analysis.ablations import differs, on_grid, run_config, walk_measures  # noqa: E402
from analysis.common import (SPACE_COLORS, AnalysisError, cli, find_runs, load_metrics, out_dir,  # noqa: E402
                             run_info, save_figure, space_order, write_json)
from analysis.samples_to_walk import read_table  # noqa: E402

SPACES = ("task", "joint")
SHARED_STEP = 1e-3  # the walking recipe's step, shared by both spaces
RESAMPLES = 10_000


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="run directories, or folders holding them (e.g. runs)")
    p.add_argument("--grid", type=int, default=20, help="use walking-bar checkpoints at multiples of this")
    p.add_argument("--hold", type=int, default=5, help="walking checkpoints in a row that make a hold")
    p.add_argument("--min-seeds", type=int, default=2, help="walked seeds a step needs to be a space's best")
    p.add_argument("--seed", type=int, default=0, help="seed of the bootstrap resampling")
    p.add_argument("--confirmed", action="store_true",
                   help="count a checkpoint as walking only if its walk is confirmed on fresh episodes "
                        "(walking_bar.py --confirm-seed: walks_confirmed); a run whose first walk is not "
                        "confirmable is marked unconfirmed")
    p.add_argument("--late-tilt", action="store_true",
                   help="walks = the bar with its tilt limit from 1 s on (walks_late_tilt), for first walk and hold")
    p.add_argument("--out", default=None)
    a = p.parse_args(argv)
    if a.grid < 1 or a.hold < 1 or a.min_seeds < 1:
        p.error("need --grid, --hold and --min-seeds >= 1")
    return a


# --- which sweep point a run is ------------------------------------------------------------
@functools.lru_cache(maxsize=None)
def _recipe(space: str, lr: float):
    """The sweep's configuration at ``lr`` in ``space`` (composed once per point, not per run)."""
    from tsloco.config import compose

    return compose("train", ["+experiment=step", f"action={space}", f"ppo.learning_rate={lr!r}"])


def sweep_point(cfg) -> tuple[float, bool] | None:
    """(Adam step, has the drop) if the run configuration ``cfg`` is the sweep's recipe at its
    own step (with the drop to 0.3x from 3.01 M samples, or without any drop); else None."""
    from omegaconf import OmegaConf

    space = cfg.action.name
    if space not in SPACES:
        return None
    d = differs(cfg, _recipe(space, float(cfg.ppo.learning_rate)))
    lr = float(cfg.ppo.learning_rate)
    if not d:
        return lr, True
    steps = OmegaConf.to_container(cfg.ppo, resolve=True).get("learning_rate_steps") or []
    if set(d) == {"ppo.learning_rate_steps"} and not steps:
        return lr, False
    return None


def run_row(run: str, a) -> dict | None:
    point = sweep_point(run_config(run))
    if point is None:
        return None
    info = run_info(run)
    metrics = load_metrics(run)
    try:
        table = on_grid(read_table(run, None), a.grid)
    except AnalysisError as exc:  # a run not yet put to the bar is no seed that failed it
        print(f"warning: {exc}; not counted", file=sys.stderr)
        return None
    unknown, unknown_rows = False, pd.Series(False, index=table.index)
    if a.late_tilt:
        table, unknown_rows = late_view(table)
        w = table["walks"].where(~unknown_rows, False).to_numpy(bool)
        table = table.assign(walks=w)
        unknown = bool(unknown_rows.to_numpy()[:int(np.argmax(w)) if w.any() else len(w)].any())  # before the first
    unconfirmed, hold = False, walk_measures(table, a.hold)["hold_samples"]  # the hold: the bar's own rows
    if a.confirmed and len(table):
        confirmed = table.get("walks_confirmed", pd.Series(np.nan, index=table.index))
        raw = table["walks"].astype(bool)
        walks = raw & (confirmed == True)  # noqa: E712  (NaN: not confirmed)
        before = raw & confirmed.isna()  # walks whose second evaluation is missing (checkpoint gone)
        if walks.any():
            before = before & (table.index < walks.idxmax())
        unconfirmed = bool(before.any())  # an earlier walk might have confirmed: not guessed
        table = table.assign(walks=walks)
    m = walk_measures(table, a.hold)
    if unconfirmed or unknown:  # not guessed: the seed has no first walk to count
        m["first_samples"] = np.nan
    if unknown_rows[table["samples"] < (hold if np.isfinite(hold) else np.inf)].any():
        hold = np.nan  # an unknown row before it might have begun an earlier hold
    return {"space": info["space"], "step": point[0], "drop": point[1], "seed": info["seed"],
            "unconfirmed": unconfirmed, "unknown": unknown,
            "run": os.path.basename(os.path.normpath(run)), "trained_samples": float(metrics["samples"].iloc[-1]),
            "first_samples": m["first_samples"], "hold_samples": hold,
            "last_evaluated_samples": m["last_evaluated_samples"]}


def late_view(table: pd.DataFrame) -> tuple[pd.DataFrame, pd.Series]:
    """The table with ``walks`` (and ``walks_confirmed``) the late-tilt verdicts, and which rows
    are unknown. The late bar is the looser, so a row that meets the bar walks in it too
    (and a confirmed walk is a confirmed late walk); a row that misses the bar and lacks the
    late-tilt columns is unknown."""
    nan = pd.Series(np.nan, index=table.index, dtype=object)
    bar = table["walks"].astype(bool)
    late = table.get("walks_late_tilt", nan).astype(object)
    late = late.where(late.notna(), bar.where(bar, np.nan).astype(object))
    conf = table.get("walks_late_tilt_confirmed", nan).astype(object)
    bar_conf = table.get("walks_confirmed", nan).astype(object)
    conf = conf.where(conf.notna(), bar_conf.where(bar_conf == True, np.nan))  # noqa: E712
    return table.assign(walks=late, walks_confirmed=conf), late.isna()


# --- statistics ------------------------------------------------------------------------------
def mean_ci(x: np.ndarray, rng) -> tuple[float, float]:
    """95 % BCa bootstrap CI of the mean (NaN with fewer than 2 values or no spread)."""
    from scipy.stats import bootstrap

    if len(x) < 2 or np.all(x == x[0]):
        return (np.nan, np.nan) if len(x) < 2 else (float(x[0]), float(x[0]))
    ci = bootstrap((x,), np.mean, n_resamples=RESAMPLES, method="BCa", random_state=rng).confidence_interval
    return float(ci.low), float(ci.high)


def superiority(t: np.ndarray, j: np.ndarray, axis=-1) -> np.ndarray:
    """P(a task seed walks before a joint seed), ties counting one half: U / (n_t n_j)."""
    d = t[..., :, None] - j[..., None, :]
    return ((d < 0).sum((-1, -2)) + 0.5 * (d == 0).sum((-1, -2))) / (t.shape[-1] * j.shape[-1])


def compare(t: np.ndarray, j: np.ndarray, rng) -> dict:
    """Task against joint first-walk samples: ratio of means, P(task first), both with
    percentile bootstrap CIs (two independent samples), and the exact Mann–Whitney p."""
    from scipy.stats import bootstrap, mannwhitneyu

    out = {"n_task": len(t), "n_joint": len(j), "ratio": np.nan, "ratio_ci": (np.nan, np.nan),
           "p_task_first": np.nan, "p_task_first_ci": (np.nan, np.nan), "mannwhitney_p": np.nan}
    if not (len(t) and len(j)):
        return out
    out["ratio"] = float(t.mean() / j.mean())
    out["p_task_first"] = float(superiority(t, j))
    out["mannwhitney_p"] = float(mannwhitneyu(t, j, alternative="two-sided", method="exact").pvalue)
    if len(t) > 1 and len(j) > 1:
        ratio = lambda x, y, axis=-1: np.mean(x, axis=axis) / np.mean(y, axis=axis)  # noqa: E731
        for key, stat in (("ratio_ci", ratio), ("p_task_first_ci", superiority)):
            ci = bootstrap((t, j), stat, n_resamples=RESAMPLES, method="percentile", vectorized=True,
                           random_state=rng).confidence_interval
            out[key] = (float(ci.low), float(ci.high))
    return out


def point_rows(runs: pd.DataFrame, rng) -> pd.DataFrame:
    rows = []
    for (space, step, drop), g in runs.groupby(["space", "step", "drop"]):
        x = g["first_samples"].dropna().to_numpy(float)
        lo, hi = mean_ci(x, rng)
        rows.append({"space": space, "step": step, "drop": bool(drop), "seeds": len(g), "walked": len(x),
                     "mean": x.mean() if len(x) else np.nan, "median": np.median(x) if len(x) else np.nan,
                     "ci_low": lo, "ci_high": hi, "per_seed": " / ".join(
                         ("unknown" if k else "unconfirmed" if u else "—") if np.isnan(v) else f"{v / 1e6:.2f}"
                         for v, u, k in g.sort_values("seed")[["first_samples", "unconfirmed", "unknown"]]
                         .itertuples(index=False)),
                     "holds": int(g["hold_samples"].notna().sum())})
    out = pd.DataFrame(rows)
    return out.sort_values(["space", "step", "drop"], key=lambda c: c.map(space_order) if c.name == "space" else c)


def best_step(points: pd.DataFrame, space: str, min_seeds: int):
    p = points[(points["space"] == space) & points["drop"] & (points["walked"] >= min_seeds)]
    return None if p.empty else p.loc[p["mean"].idxmin()]


# --- figures ---------------------------------------------------------------------------------
def _plot_sweep(runs: pd.DataFrame, points: pd.DataFrame, path: str) -> str:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for space in sorted(runs["space"].unique(), key=space_order):
        c = SPACE_COLORS.get(space, "k")
        g = runs[runs["space"] == space]
        shift = 1.04 if space == "joint" else 1 / 1.04  # the two spaces side by side at a shared step
        for drop, marker, what in ((True, "o", ""), (False, "^", ", no drop")):
            gd = g[g["drop"] == drop]
            walked, todo = gd[gd["first_samples"].notna()], gd[gd["first_samples"].isna()]
            ax.scatter(walked["step"] * shift, walked["first_samples"] / 1e6, color=c, marker=marker, zorder=3,
                       label=f"{space}{what}: a seed" if len(walked) else None)
            ax.scatter(todo["step"] * shift, todo["last_evaluated_samples"].fillna(todo["trained_samples"]) / 1e6,
                       facecolors="none", edgecolors=c, marker=marker, zorder=3,
                       label=f"{space}{what}: not walked, at its last evaluation" if len(todo) else None)
        p = points[(points["space"] == space) & points["drop"]]
        ax.plot(p["step"] * shift, p["mean"] / 1e6, color=c, alpha=0.6)
        ax.errorbar(p["step"] * shift, p["mean"] / 1e6, yerr=[(p["mean"] - p["ci_low"]) / 1e6,
                    (p["ci_high"] - p["mean"]) / 1e6], fmt="none", ecolor=c, alpha=0.6, capsize=3)
    ax.set_xscale("log")
    ax.set_xlabel("Adam step (before the drop to 0.3x at 3.01 M samples)")
    ax.set_ylabel("samples to first walk (M)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def _plot_profile(runs: pd.DataFrame, conditions: list[tuple[str, float, str]], path: str, rng) -> str:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    shown = runs[[any(r.space == s and r.step == st and r.drop for s, st, _ in conditions) for r in runs.itertuples()]]
    grid = np.linspace(0, max(shown["trained_samples"].max() if len(shown) else 1.0, 1.0), 200)
    for space, step, label in conditions:
        g = runs[(runs["space"] == space) & (runs["step"] == step) & runs["drop"]]
        x = g["first_samples"].fillna(np.inf).to_numpy(float)
        if not len(x):
            continue
        frac = (x[:, None] <= grid[None, :]).mean(0)
        boot = x[rng.integers(0, len(x), (RESAMPLES // 10, len(x)))]
        band = np.quantile((boot[:, :, None] <= grid[None, None, :]).mean(1), [0.025, 0.975], axis=0)
        c = SPACE_COLORS.get(space, "k")
        ls = "-" if step != SHARED_STEP or label.endswith("best") else "--"
        ax.step(grid / 1e6, frac, where="post", color=c, ls=ls, label=f"{label} ({len(x)} seeds)")
        ax.fill_between(grid / 1e6, band[0], band[1], step="post", color=c, alpha=0.12)
    ax.set_xlabel("samples (M)")
    ax.set_ylabel("fraction of seeds that have walked")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def run(a) -> dict:
    out = out_dir(a.out, "step_sweep_late_tilt" if a.late_tilt else "step_sweep")
    rows, other = [], []
    for r in find_runs(a.runs):
        row = run_row(r, a)
        (rows if row else other).append(row or os.path.basename(os.path.normpath(r)))
    if not rows:
        raise AnalysisError("no run of the step sweep (+experiment=step, or a run with the same configuration)")
    runs = pd.DataFrame(rows).sort_values(["space", "step", "seed"])
    rng = np.random.default_rng(a.seed)
    points = point_rows(runs, rng)
    best = {s: best_step(points, s, a.min_seeds) for s in SPACES}
    x = lambda s, step: runs.loc[(runs["space"] == s) & (runs["step"] == step) & runs["drop"],  # noqa: E731
                                 "first_samples"].dropna().to_numpy(float)
    comparisons = {"shared": {"steps": [SHARED_STEP, SHARED_STEP], **compare(x("task", SHARED_STEP),
                                                                             x("joint", SHARED_STEP), rng)}}
    if all(b is not None for b in best.values()):
        steps = [float(best["task"]["step"]), float(best["joint"]["step"])]
        comparisons["best"] = {"steps": steps, **compare(x("task", steps[0]), x("joint", steps[1]), rng)}
    conditions = [(s, SHARED_STEP, f"{s} at {SHARED_STEP:g}") for s in SPACES]
    conditions += [(s, float(b["step"]), f"{s} at {float(b['step']):g}, its best")
                   for s, b in best.items() if b is not None and float(b["step"]) != SHARED_STEP]
    runs.to_csv(os.path.join(out, "runs.csv"), index=False)
    points.to_csv(os.path.join(out, "points.csv"), index=False)
    view = ("late tilt" if a.late_tilt else "the bar") + (", confirmed" if a.confirmed else "")
    res = {"view": view, "runs": runs.to_dict("records"), "points": points.to_dict("records"),
           "comparisons": comparisons,
           "left_out": other, "out": out, "figure": _plot_sweep(runs, points, os.path.join(out, "step_sweep.png")),
           "profile": _plot_profile(runs, conditions, os.path.join(out, "profile.png"), rng)}
    write_json(res, os.path.join(out, "step_sweep.json"))
    return res


def _m(v) -> str:
    return "—" if v is None or np.isnan(v) else f"{v / 1e6:.2f}"


def report(res: dict) -> None:
    print(f"walks = {res['view']}")
    print("| space | Adam step | seeds | walked | first walk per seed (M) | mean (M) [95 % CI] | median | holds |")
    print("|---|---|---|---|---|---|---|---|")
    for p in res["points"]:
        step = f"{p['step']:g}" + ("" if p["drop"] else " (no drop)")
        print(f"| {p['space']} | {step} | {p['seeds']} | {p['walked']} | {p['per_seed']} | {_m(p['mean'])} "
              f"[{_m(p['ci_low'])}, {_m(p['ci_high'])}] | {_m(p['median'])} | {p['holds']} |")
    for name, c in res["comparisons"].items():
        lo, hi = c["ratio_ci"]
        plo, phi = c["p_task_first_ci"]
        print(f"{name} (task {c['steps'][0]:g}, joint {c['steps'][1]:g}; {c['n_task']} and {c['n_joint']} walked "
              f"seeds): task / joint mean {c['ratio']:.2f} [{lo:.2f}, {hi:.2f}], P(task first) "
              f"{c['p_task_first']:.2f} [{plo:.2f}, {phi:.2f}], Mann-Whitney p = {c['mannwhitney_p']:.3g}")
    print(f"-> {res['out']}")


def main(argv=None):
    return cli(parse_args, run, report, argv)


if __name__ == "__main__":
    main()
