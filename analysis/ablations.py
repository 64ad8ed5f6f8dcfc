"""The ablation table: which difference from the paper's setup makes joint space walk first
here (Duan et al., ICRA 2021, Experiment 1; docs/results.md, "Ablations").

Every arm is one ``conf/experiment/<arm>.yaml`` that differs from the walking recipe
(``+experiment=walk``, the baseline of the five seeds per space) in one thing. A run's arm
is its config's ``experiment_name``; the baseline runs (``--baseline``, by default the ten
seed runs ``runs/{task,joint}_fast_step_s0..4``, trained with that recipe before it had a
name) are the arm ``walk``. What an arm really changes is read, not assumed: every
configuration key in which its runs differ from the baseline runs of the same space
(seed, run length, resources and logging left out).

Per run, from its walking-bar table (``walking_bar.csv``, ``analysis/walking_bar.py``)
restricted to every ``--grid`` th (20) checkpoint, so that every run is measured on the
same grid:

- ``first``: samples at the first checkpoint that walks;
- ``hold``: samples at the start of the first streak of ``--hold`` (5) walking checkpoints
  in a row (the stop rule);
- ``star``: samples at the training-metric ★ of ``analysis/learning_curves.py`` (fall rate
  ≤ 5 %, episode length ≥ 95 %, speed error ≤ 0.2 m/s for 5 iterations, from metrics.csv);
- ``status``: ``holds``, ``cap`` (trained to ``--cap`` samples without a hold),
  ``behind at 3 M`` (its mean episode length around 3 M samples, 2.9–3.1 M, is below every
  baseline seed's of the same space: the early-stop rule; ``, trained to <n> M`` follows, as
  the rule allows a stop but does not force one), or ``trained to <n> M`` (none of these
  yet: in progress, or stopped by hand).

The early signal, for runs that have not walked yet: the mean episode length (of 150) at
0.5, 1, 2 and 3 M samples (± 0.1 M), the arm's mean over its seeds.

Per arm and space (task residuals through IK, ``action=task_ik``, against task space): seeds, how many walk, mean ± std (n − 1) of each measure over the runs
that reach it, the ratio of the first-walk mean to the baseline's, and the exact two-sided
Mann–Whitney U test of first-walk samples against the baseline (scipy). A run that has not
walked yet enters the test only when its last evaluated checkpoint is beyond every
baseline value (its rank is then known); otherwise the test is marked provisional.

The cheap screen (``--screen N``): N episodes of the arm's recipe with zero residuals from
the training initial states (``analysis/episode_ends.py --policy zero --override
+experiment=<arm>``): the mean episode length says what the controller and the recipe
give a policy to start from. Kept in ``<out>/screens/<arm>_<space>/`` and reused.
The exploration screen of the noise arms is ``analysis/noise_coverage.py --variants``.

Outputs in ``--out`` (default ``outputs/figures/ablations``): ``runs.csv``, ``arms.csv``,
``ablations.md`` (the table of docs/results.md), ``ablations.json`` and ``ablations.png``
(samples to walk per arm, one point per seed, the baseline's mean ± std band behind).

    python analysis/ablations.py runs/ablate_init_ref_* runs/paper_* --screen 40

(docs/results.md gives the command over every arm run that writes its table with
``--update docs/results.md``; a run not trained with ``+experiment=<arm>`` is refused.)
"""

from __future__ import annotations

import argparse
import glob
import os
import sys

import numpy as np
import pandas as pd

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from analysis.common import (SPACE_COLORS, AnalysisError, cli, find_runs, load_metrics, out_dir,  # noqa: E402
                             run_info, save_figure, space_order, write_json)
from analysis.learning_curves import CRITERIA_COLUMNS, Criteria, first_held, stable_mask  # noqa: E402
from analysis.samples_to_walk import read_table  # noqa: E402
from tsloco.config import EXPERIMENT_KEYS, leaves  # noqa: E402

BASELINE = "walk"
DEFAULT_BASELINE = ("runs/task_fast_step_s[0-4]", "runs/joint_fast_step_s[0-4]")
# keys that do not change what is learned: left out of an arm's difference from the baseline
IGNORED = ("seed", "resume", *EXPERIMENT_KEYS, "train.", "log.", "env.workers", "hydra")
CHECKPOINTS_M = (0.5, 1, 2, 3)  # mean episode length at these samples (M, ± 0.1 M): the early signal


def length_key(millions: float) -> str:
    """The column of the mean episode length at ``millions`` M samples: length_0p5M, length_3M."""
    return f"length_{millions:g}M".replace(".", "p")
BASELINE_SPACE = {"task_ik": "task"}  # task residuals through IK (arm g) are compared with task space


COLORS = {**SPACE_COLORS, "task_ik": "tab:purple"}


def base_space(space: str) -> str:
    """The baseline space an arm's runs of ``space`` are compared with."""
    return BASELINE_SPACE.get(space, space)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="run directories of the arms (their experiment_name names the arm)")
    p.add_argument("--baseline", nargs="+", default=None,
                   help="the baseline runs, arm 'walk' (default: runs/{task,joint}_fast_step_s0..4)")
    p.add_argument("--grid", type=int, default=20, help="use walking-bar checkpoints at multiples of this")
    p.add_argument("--hold", type=int, default=5, help="walking checkpoints in a row that make a hold")
    p.add_argument("--cap", type=float, default=8e6, help="samples at which an arm's run stops regardless")
    p.add_argument("--screen", type=int, default=0, metavar="N",
                   help="also the zero-residual screen of every arm, N episodes (0 = only cached screens)")
    p.add_argument("--no-planned", action="store_true",
                   help="leave out the conf/experiment arms that have no run yet")
    p.add_argument("--update", metavar="MARKDOWN", default=None,
                   help="also write the table into this page, between its lines <!-- ablations:begin --> and "
                        "<!-- ablations:end --> (docs/results.md), and the figure beside it (img/ablations.png)")
    p.add_argument("--out", default=None)
    a = p.parse_args(argv)
    if a.grid < 1 or a.hold < 1 or a.cap <= 0 or a.screen < 0:
        p.error("need --grid >= 1, --hold >= 1, --cap > 0 and --screen >= 0")
    if a.baseline is None:
        a.baseline = sorted(r for pattern in DEFAULT_BASELINE for r in glob.glob(pattern))
        if not a.baseline:
            p.error("no baseline runs found at runs/{task,joint}_fast_step_s0..4; give --baseline RUN ...")
    return a


# --- per run ----------------------------------------------------------------------------
def run_config(run: str):
    """The run's ``.hydra/config.yaml`` (what it learned with)."""
    from omegaconf import OmegaConf

    return OmegaConf.load(os.path.join(run, ".hydra", "config.yaml"))


def differs(cfg, base) -> dict:
    """Keys (not in ``IGNORED``) whose values differ between two run configurations
    (DictConfigs): ``{key: (baseline value, run value)}``. A key one config lacks takes the
    value that run was trained with (:func:`tsloco.training.resume.applied_value`, the rule
    a resume uses too)."""
    from omegaconf import OmegaConf

    from tsloco.training.resume import applied_value, list_plain

    keys = set(leaves(OmegaConf.to_container(cfg, resolve=False))) | set(leaves(OmegaConf.to_container(base, resolve=False)))
    out = {}
    for k in sorted(keys):
        if k.startswith(IGNORED):
            continue
        b, v = (list_plain(applied_value(c, k)) for c in (base, cfg))
        if b != v:
            out[k] = (b, v)
    return out


def on_grid(table: pd.DataFrame, grid: int) -> pd.DataFrame:
    return table[table["iteration"] % grid == 0].reset_index(drop=True)


def walk_measures(table: pd.DataFrame, hold: int) -> dict:
    """First walking checkpoint, the one before it, and the first streak of ``hold``."""
    w = table["walks"].astype(bool).to_numpy()
    it, samples = table["iteration"].to_numpy(int), table["samples"].to_numpy(float)
    out = {"evaluated": len(w), "walking": int(w.sum()), "last_evaluated_samples": samples[-1] if len(w) else np.nan,
           "first_iteration": np.nan, "first_samples": np.nan, "bracket_samples": np.nan,
           "hold_iteration": np.nan, "hold_samples": np.nan}
    if w.any():
        i = int(np.argmax(w))
        out.update(first_iteration=it[i], first_samples=samples[i], bracket_samples=samples[i - 1] if i else np.nan)
    k = first_held(w, hold)
    if k is not None:
        out.update(hold_iteration=it[k], hold_samples=samples[k])
    return out


def length_at(metrics: pd.DataFrame, millions: float) -> float:
    """Mean episode length over the iterations within ± 0.1 M of ``millions`` M samples
    (NaN if the run is not there yet)."""
    m = metrics[(metrics["samples"] - millions * 1e6).abs() <= 0.1e6]
    return float(m["mean_episode_length"].mean()) if len(m) else np.nan


def star_samples(metrics: pd.DataFrame, horizon: int) -> float:
    i = first_held(stable_mask(metrics, horizon, Criteria()), Criteria().hold)
    return float(metrics["samples"].iloc[i]) if i is not None else np.nan


def run_row(run: str, arm: str, a) -> dict:
    info = run_info(run)
    metrics = load_metrics(run, required=("iteration", "samples", "wall_time_s", "mean_reward", *CRITERIA_COLUMNS))
    try:
        table = on_grid(read_table(run, None), a.grid)
    except AnalysisError as exc:  # a run not evaluated yet: in the table with no checkpoint evaluated
        print(f"warning: {exc}", file=sys.stderr)
        table = pd.DataFrame({"iteration": [], "samples": [], "walks": []})
    row = {"arm": arm, "space": info["space"], "seed": info["seed"], "run": os.path.basename(os.path.normpath(run)),
           "trained_samples": float(metrics["samples"].iloc[-1]), "trained_iteration": int(metrics["iteration"].iloc[-1]),
           **walk_measures(table, a.hold),
           "star_samples": star_samples(metrics, info["horizon"]),
           **{length_key(n): length_at(metrics, n) for n in CHECKPOINTS_M}}
    return row


def status(row: dict, baseline_lengths: np.ndarray, cap: float) -> str:
    trained = f"trained to {row['trained_samples'] / 1e6:.2f} M"
    if not np.isnan(row["hold_samples"]):
        return "holds"
    if row["trained_samples"] >= cap:
        return "cap"
    if (row["arm"] != BASELINE and not np.isnan(row[length_key(3)]) and len(baseline_lengths)
            and row[length_key(3)] < np.nanmin(baseline_lengths)):
        return f"behind at 3 M, {trained}"
    return trained


# --- per arm ----------------------------------------------------------------------------
def rank_test(g: pd.DataFrame, base: pd.DataFrame) -> dict:
    """Exact two-sided Mann–Whitney U of the arm's first-walk samples against the baseline's.
    A run that has not walked counts (as +inf) only if its last evaluated checkpoint lies
    beyond every baseline value; otherwise it is left out and the test is provisional."""
    from scipy.stats import mannwhitneyu

    y = base["first_samples"].dropna().to_numpy(float)
    x, provisional = [], False
    for r in g.itertuples():
        if not np.isnan(r.first_samples):
            x.append(r.first_samples)
        elif len(y) and r.last_evaluated_samples > y.max():
            x.append(np.inf)
        else:
            provisional = True
    if not (x and len(y)):
        return {"U": np.nan, "p": np.nan, "n": len(x), "provisional": True}
    res = mannwhitneyu(np.asarray(x), y, alternative="two-sided", method="exact")
    return {"U": float(res.statistic), "p": float(res.pvalue), "n": len(x), "provisional": provisional}


def _stats(x: pd.Series) -> tuple[float, float, int]:
    v = x.dropna().to_numpy(float)
    return (v.mean() if len(v) else np.nan, v.std(ddof=1) if len(v) > 1 else np.nan, len(v))


def arm_rows(runs: pd.DataFrame, changes: dict) -> pd.DataFrame:
    rows = []
    for (arm, space), g in sorted(runs.groupby(["arm", "space"]),
                                  key=lambda kv: (kv[0][0] != BASELINE, kv[0][0], space_order(kv[0][1]))):
        base = runs[(runs["arm"] == BASELINE) & (runs["space"] == base_space(space))]
        row = {"arm": arm, "space": space, "differs": changes.get((arm, space), ""), "seeds": len(g),
               "statuses": "; ".join(f"s{r.seed}: {r.status}" for r in g.itertuples())}
        for what in ("first", "hold", "star"):
            mean, std, n = _stats(g[f"{what}_samples"])
            row.update({f"{what}_mean": mean, f"{what}_std": std, f"{what}_n": n})
        for n in CHECKPOINTS_M:
            v = g[length_key(n)].dropna()
            row[length_key(n)] = v.mean() if len(v) else np.nan
        row["first_per_seed"] = " / ".join("—" if np.isnan(v) else f"{v / 1e6:.2f}" for v in g["first_samples"])
        bmean = base["first_samples"].mean() if len(base) else np.nan
        row["first_ratio"] = row["first_mean"] / bmean if arm != BASELINE else 1.0
        t = rank_test(g, base) if arm != BASELINE else {"U": np.nan, "p": np.nan, "provisional": False}
        row.update({"U": t["U"], "p": t["p"], "provisional": t["provisional"]})
        rows.append(row)
    return pd.DataFrame(rows)


def planned_rows(arms: pd.DataFrame) -> pd.DataFrame:
    """A row for every arm of ``conf/experiment`` and space it is for (``experiment_spaces``)
    that has no run yet: what it changes (from the composed configurations) and "not
    started", so that the table lists the whole campaign and the screens come first."""
    from omegaconf import OmegaConf

    from tsloco.config import compose
    from tsloco.defaults import CONF_DIR

    have = set(zip(arms["arm"], arms["space"]))
    rows = []
    for path in sorted(glob.glob(os.path.join(CONF_DIR, "experiment", "*.yaml"))):
        arm = os.path.splitext(os.path.basename(path))[0]
        if arm == BASELINE:
            continue
        for space in OmegaConf.load(path).get("experiment_spaces") or ():
            if (arm, space) in have:
                continue
            cfg = compose("train", [f"action={space}", f"+experiment={arm}"])
            base = compose("train", [f"action={base_space(space)}", f"+experiment={BASELINE}"])
            rows.append({"arm": arm, "space": space, "seeds": 0, "statuses": "not started",
                         "differs": ", ".join(f"`{k}` {b} → {v}" for k, (b, v) in differs(cfg, base).items()),
                         "first_per_seed": "—", "provisional": False,
                         **{c: np.nan for c in arms.columns if c.endswith(("_mean", "_std", "_ratio", "M"))
                            or c in ("U", "p")},
                         **{f"{w}_n": 0 for w in ("first", "hold", "star")}})
    return pd.concat([arms, pd.DataFrame(rows)], ignore_index=True) if rows else arms


def screen(arm: str, space: str, out: str, episodes: int) -> dict | None:
    """The arm's zero-residual episodes (``analysis/episode_ends.py``), cached in ``out``;
    None when not cached and ``episodes`` is 0, or the arm has no conf/experiment file."""
    import json

    from analysis import episode_ends
    from tsloco.defaults import CONF_DIR

    folder = os.path.join(out, "screens", f"{arm}_{space}")
    path = os.path.join(folder, "summary.json")
    if not os.path.isfile(path):
        if not episodes or not os.path.isfile(os.path.join(CONF_DIR, "experiment", f"{arm}.yaml")):
            return None
        episode_ends.run(episode_ends.parse_args(["--policy", "zero", "--action", space, "--override",
                                                  f"+experiment={arm}", "--episodes", str(episodes), "--out", folder]))
    with open(path) as f:
        return json.load(f)


def _m(v, std=None) -> str:
    if v is None or np.isnan(v):
        return "—"
    return f"{v / 1e6:.2f}" + ("" if std is None or np.isnan(std) else f" ± {std / 1e6:.2f}")


def _of(v, std, n, seeds) -> str:
    """A mean over the ``n`` of ``seeds`` runs that reach it, the count shown when some do not."""
    return _m(v, std) + ("" if n == seeds or not n else f" ({n} of {seeds})")


def markdown(arms: pd.DataFrame) -> str:
    lines = ["| arm | space | differs from `walk` | seeds walking | first walk per seed (M) | first walk mean ± std (M)"
             " | × walk | Mann–Whitney p | hold mean ± std (M) | ★ mean ± std (M) | status | zero-residual episode (steps)"
             " | mean episode length at 0.5 / 1 / 2 / 3 M samples |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in arms.itertuples():
        p = "—" if np.isnan(r.p) else f"{r.p:.3f}" + (" (provisional)" if r.provisional else "")
        ratio = "—" if np.isnan(r.first_ratio) else f"{r.first_ratio:.2f}"
        lines.append(f"| {r.arm} | {r.space} | {r.differs or '—'} | {r.first_n} of {r.seeds} | {r.first_per_seed} | "
                     f"{_m(r.first_mean, r.first_std)} | {ratio} | {p} | {_of(r.hold_mean, r.hold_std, r.hold_n, r.seeds)} | "
                     f"{_of(r.star_mean, r.star_std, r.star_n, r.seeds)} | {r.statuses} | "
                     f"{'—' if np.isnan(r.zero_steps) else f'{r.zero_steps:.1f}'} | "
                     + " / ".join("—" if np.isnan(getattr(r, length_key(n))) else f"{getattr(r, length_key(n)):.1f}"
                                  for n in CHECKPOINTS_M) + " |")
    return "\n".join(lines) + "\n"


def _plot(runs: pd.DataFrame, arms: pd.DataFrame, path: str) -> str:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 0.55 * len(arms) + 1.6))
    for k, r in enumerate(arms.itertuples()):
        y = len(arms) - 1 - k
        color = COLORS.get(r.space, "k")
        # the baseline's band; task residuals through IK get joint space's too (which does it resemble?)
        for space in dict.fromkeys([base_space(r.space)] + (["joint"] if r.space == "task_ik" else [])):
            base = arms[(arms["arm"] == BASELINE) & (arms["space"] == space)]
            if len(base) and not np.isnan(base["first_mean"].iloc[0]):
                m, s = base["first_mean"].iloc[0] / 1e6, np.nan_to_num(base["first_std"].iloc[0]) / 1e6
                ax.fill_betweenx([y - 0.4, y + 0.4], m - s, m + s, color=COLORS[space], alpha=0.12, lw=0)
                ax.plot([m, m], [y - 0.4, y + 0.4], color=COLORS[space], alpha=0.5, lw=1)
        g = runs[(runs["arm"] == r.arm) & (runs["space"] == r.space)].reset_index(drop=True)
        for j, s in g.iterrows():
            yy = y + (j - (len(g) - 1) / 2) * 0.12
            if np.isnan(s["first_samples"]):
                ax.plot(s["last_evaluated_samples"] / 1e6, yy, ">", color=color, mfc="none", ms=8)
            else:
                ax.plot(s["first_samples"] / 1e6, yy, "o", color=color, ms=6)
    ax.set_yticks(range(len(arms)), [f"{r.arm} ({r.space})" for r in arms.itertuples()][::-1], fontsize=8)
    ax.set_xlim(left=0)
    ax.set_xlabel("samples to the first checkpoint that walks (M)")
    ax.grid(axis="x", alpha=0.3)
    ax.set_title("Ablations: samples to walk per seed (●), ▷ not yet walking at its last evaluated checkpoint;\n"
                 "band: the walk recipe's mean ± std over 5 seeds of the same space (task_ik: task and joint)",
                 fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)


BEGIN, END = "<!-- ablations:begin -->", "<!-- ablations:end -->"


def update_page(page: str, md: str, figure: str) -> None:
    """The table into ``page`` between its ``BEGIN`` and ``END`` lines; the figure to
    ``img/ablations.png`` beside the page."""
    import shutil

    with open(page) as f:
        text = f.read()
    if text.count(BEGIN) != 1 or text.count(END) != 1 or text.index(BEGIN) > text.index(END):
        raise AnalysisError(f"--update {page}: needs one line {BEGIN} and, after it, one line {END}")
    head, rest = text.split(BEGIN)
    tail = rest.split(END)[1]
    with open(page, "w") as f:
        f.write(f"{head}{BEGIN}\n{md}{END}{tail}")
    os.makedirs(os.path.join(os.path.dirname(page) or ".", "img"), exist_ok=True)
    shutil.copyfile(figure, os.path.join(os.path.dirname(page) or ".", "img", "ablations.png"))


def run(a) -> dict:
    out = out_dir(a.out, "ablations")
    baseline = find_runs(a.baseline)
    arms_runs = [r for r in find_runs(a.runs) if os.path.abspath(r) not in {os.path.abspath(b) for b in baseline}]
    rows, cfgs = [], {}
    for r in baseline + arms_runs:
        cfg = run_config(r)
        arm = BASELINE if r in baseline else cfg.get("experiment_name")
        if arm is None:
            raise AnalysisError(f"{r}: its config has no experiment_name (not trained with +experiment=<arm>); "
                                f"give baseline runs with --baseline")
        rows.append(run_row(r, str(arm), a))
        cfgs[r] = cfg
    runs = pd.DataFrame(rows)
    base_cfg = {s: cfgs[r] for r, s in zip(baseline, runs["space"])}
    changes = {}
    for r, row in zip(baseline + arms_runs, rows):
        if row["arm"] == BASELINE or base_space(row["space"]) not in base_cfg:
            continue
        d = differs(cfgs[r], base_cfg[base_space(row["space"])])
        text = ", ".join(f"`{k}` {b} → {v}" for k, (b, v) in d.items())
        key = (row["arm"], row["space"])
        if changes.setdefault(key, text) != text:
            raise AnalysisError(f"the runs of arm {row['arm']} ({row['space']}) differ from each other: "
                                f"{changes[key]!r} against {text!r} ({r})")
    lengths = {s: runs.loc[(runs["arm"] == BASELINE) & (runs["space"] == s), length_key(3)].to_numpy(float)
               for s in runs["space"].unique()}
    runs["status"] = [status(r, lengths.get(base_space(r["space"]), np.array([])), a.cap)
                      for r in runs.to_dict("records")]
    runs = runs.sort_values(["arm", "space", "seed"], key=lambda c: c.map(space_order) if c.name == "space" else c)
    arms = arm_rows(runs, changes)
    if not a.no_planned:
        arms = planned_rows(arms)
    screens = [screen(r.arm, r.space, out, a.screen) for r in arms.itertuples()]
    arms["zero_steps"] = [s["all"]["mean_steps"] if s else np.nan for s in screens]
    arms["zero_episodes"] = [s["episodes"] if s else 0 for s in screens]
    runs.to_csv(os.path.join(out, "runs.csv"), index=False)
    arms.to_csv(os.path.join(out, "arms.csv"), index=False)
    md = markdown(arms)
    with open(os.path.join(out, "ablations.md"), "w") as f:
        f.write(md)
    res = {"runs": runs.to_dict("records"), "arms": arms.to_dict("records"), "markdown": md,
           "figure": _plot(runs, arms, os.path.join(out, "ablations.png")), "out": out}
    if a.update:
        update_page(a.update, md, res["figure"])
    write_json(res, os.path.join(out, "ablations.json"))
    return res


def report(res: dict) -> None:
    print(res["markdown"], end="")
    print(f"-> {res['out']}")


def main(argv=None):
    return cli(parse_args, run, report, argv)


if __name__ == "__main__":
    main()
