"""Samples to walk per action space over seeds (Duan et al., ICRA 2021, Experiment 1, with
the walking bar as the measure in place of a training-metric criterion).

Reads each run's walking-bar table, ``<run>/walking_bar.csv`` (or ``<tables>/<run name>.csv``
as ``analysis/walking_bar.py --out <tables>`` writes it), and groups the runs by action
space (``.hydra/config.yaml``). Per run:

- ``first_samples``: the first evaluated checkpoint that walks; the true first one lies
  after ``bracket_samples``, the evaluated checkpoint before it (the table's spacing
  there is the figure's resolution);
- ``walking`` of ``evaluated`` checkpoints walk;
- ``holds_from_samples``: where the last unbroken streak of walking checkpoints starts,
  when it reaches the last evaluated checkpoint (``holds_checkpoints`` long); empty when
  the last evaluated checkpoint misses the bar.

Per space: runs, runs that walk, and the mean, standard deviation (n − 1), min and max of
``first_samples`` over the runs that walk (runs that never walk are listed, not averaged).
With both spaces walking in at least one run each, the exact two-sided Mann–Whitney U
test (scipy) of task against joint first-walk samples: a rank test, fit for 5 seeds.

Outputs in ``--out`` (default ``outputs/figures/samples_to_walk``): ``runs.csv``,
``spaces.csv``, ``samples_to_walk.json`` and ``samples_to_walk.png`` (every run's
first-walk samples with its bracket, per space, and the space's mean).

    python analysis/samples_to_walk.py runs/task_fast_step_s{0,1,2,3,4} runs/joint_fast_step_s{0,1,2,3,4}
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np
import pandas as pd

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from analysis.common import (SPACE_COLORS, AnalysisError, cli, find_runs, out_dir, run_info,  # noqa: E402
                             save_figure, space_order, write_json)
from analysis.walking_bar import TABLE, first_walking  # noqa: E402

COLUMNS = ("iteration", "samples", "walks")


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="training run directories or sweep directories")
    p.add_argument("--tables", default=None,
                   help=f"folder of walking_bar.py tables <run name>.csv (default: each run's own {TABLE})")
    p.add_argument("--out", default=None)
    return p.parse_args(argv)


def read_table(run: str, tables: str | None) -> pd.DataFrame:
    """The run's walking-bar table, sorted by iteration, with the columns this script needs."""
    name = os.path.basename(os.path.abspath(run))
    path = os.path.join(tables, f"{name}.csv") if tables else os.path.join(run, TABLE)
    if not os.path.isfile(path):
        raise AnalysisError(f"{run}: no walking-bar table {path} "
                            f"(make one with python analysis/walking_bar.py {run})")
    table = pd.read_csv(path)
    missing = [c for c in COLUMNS if c not in table.columns]
    if missing or not len(table):
        raise AnalysisError(f"{path}: " + (f"no column {', '.join(missing)}" if missing else "no rows"))
    return table.sort_values("iteration").drop_duplicates("iteration", keep="last").reset_index(drop=True)


def run_row(table: pd.DataFrame) -> dict:
    """First walking checkpoint (with the evaluated one before it) and the final streak."""
    first = first_walking(table)  # the first walking checkpoint, as walking_bar.py reports it
    w = table["walks"].astype(bool).to_numpy()
    it, samples = table["iteration"].to_numpy(int), table["samples"].to_numpy(int)
    row = {"evaluated": first["evaluated"], "walking": first["walking"], "last_iteration": int(it[-1]),
           "last_samples": int(samples[-1]), "first_iteration": first["first_iteration"],
           "first_samples": first["first_samples"], "bracket_iteration": None, "bracket_samples": None,
           "holds_from_iteration": None, "holds_from_samples": None, "holds_checkpoints": 0}
    if first["first_iteration"] is None:
        return row
    before = it < first["first_iteration"]
    if before.any():
        row.update(bracket_iteration=int(it[before][-1]), bracket_samples=int(samples[before][-1]))
    if w[-1]:
        k = len(w) - 1
        while k > 0 and w[k - 1]:
            k -= 1
        row.update(holds_from_iteration=int(it[k]), holds_from_samples=int(samples[k]),
                   holds_checkpoints=len(w) - k)
    return row


def space_rows(runs: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for space in sorted(runs["space"].unique(), key=space_order):
        g = runs[runs["space"] == space]
        x = g["first_samples"].dropna().to_numpy(float)
        rows.append({"space": space, "runs": len(g), "runs_walking": len(x),
                     "mean_samples": x.mean() if len(x) else np.nan,
                     "std_samples": x.std(ddof=1) if len(x) > 1 else np.nan,
                     "min_samples": x.min() if len(x) else np.nan, "max_samples": x.max() if len(x) else np.nan,
                     "never_walk": ", ".join(g.loc[g["first_samples"].isna(), "run"])})
    return pd.DataFrame(rows)


def rank_test(runs: pd.DataFrame) -> dict | None:
    """Exact two-sided Mann–Whitney U of task against joint first-walk samples."""
    from scipy.stats import mannwhitneyu

    x = {s: runs.loc[runs["space"] == s, "first_samples"].dropna().to_numpy(float) for s in ("task", "joint")}
    if not (len(x["task"]) and len(x["joint"])):
        return None
    res = mannwhitneyu(x["task"], x["joint"], alternative="two-sided", method="exact")
    return {"U_task": float(res.statistic), "p_two_sided": float(res.pvalue),
            "n_task": len(x["task"]), "n_joint": len(x["joint"])}


def _plot(runs: pd.DataFrame, spaces: pd.DataFrame, path: str) -> str:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4))
    for k, s in enumerate(spaces.itertuples()):
        g = runs[runs["space"] == s.space].reset_index(drop=True)
        color = SPACE_COLORS.get(s.space)
        for j, r in g.iterrows():
            y = k + (j - (len(g) - 1) / 2) * 0.08
            if pd.isna(r["first_samples"]):  # never walks up to its last evaluated checkpoint
                ax.plot(r["last_samples"] / 1e6, y, ">", color=color, mfc="none", ms=8)
                continue
            lo = r["bracket_samples"] if pd.notna(r["bracket_samples"]) else r["first_samples"]
            ax.plot([lo / 1e6, r["first_samples"] / 1e6], [y, y], "-", color=color, lw=1.5)
            ax.plot(r["first_samples"] / 1e6, y, "o", color=color, ms=6)
            ax.annotate(f"s{r['seed']}", (r["first_samples"] / 1e6, y), xytext=(4, -3),
                        textcoords="offset points", fontsize=7)
        if s.runs_walking:
            ax.plot([s.mean_samples / 1e6] * 2, [k - 0.3, k + 0.3], "k-", lw=2)
    ax.set_yticks(range(len(spaces)), [f"{s.space}\n({s.runs_walking} of {s.runs} walk)" for s in spaces.itertuples()])
    ax.set_ylim(-0.6, len(spaces) - 0.4)
    ax.set_xlim(left=0)
    ax.set_xlabel("samples to the first checkpoint that walks (M)")
    ax.grid(axis="x", alpha=0.3)
    ax.set_title("Samples to walk per seed (●: first walking checkpoint, line: from the one before;\n"
                 "bar: mean over the seeds that walk; ▷: never walks up to there)", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)


def run(a) -> dict:
    out = out_dir(a.out, "samples_to_walk")
    rows = []
    for r in find_runs(a.runs):
        info = run_info(r)
        rows.append({"run": os.path.basename(r), "space": info["space"], "seed": info["seed"],
                     **run_row(read_table(r, a.tables))})
    runs = pd.DataFrame(rows).sort_values(["space", "seed"]).reset_index(drop=True)
    spaces = space_rows(runs)
    runs.astype({c: "Int64" for c in runs.columns if c.endswith(("_iteration", "_samples"))}).to_csv(
        os.path.join(out, "runs.csv"), index=False)
    spaces.to_csv(os.path.join(out, "spaces.csv"), index=False)
    res = {"runs": runs.to_dict("records"), "spaces": spaces.to_dict("records"), "rank_test": rank_test(runs),
           "figure": _plot(runs, spaces, os.path.join(out, "samples_to_walk.png")), "out": out}
    write_json(res, os.path.join(out, "samples_to_walk.json"))
    return res


def report(res: dict) -> None:
    for r in res["runs"]:
        if pd.isna(r["first_samples"]):
            print(f"{r['run']} ({r['space']}, seed {r['seed']}): no evaluated checkpoint walks "
                  f"(to it {r['last_iteration']}, {r['last_samples'] / 1e6:.2f} M)")
            continue
        before = (f" (the one before: it {r['bracket_iteration']:.0f}, {r['bracket_samples'] / 1e6:.2f} M)"
                  if pd.notna(r["bracket_samples"]) else "")
        holds = (f"holds from it {r['holds_from_iteration']:.0f} ({r['holds_from_samples'] / 1e6:.2f} M, "
                 f"{r['holds_checkpoints']} checkpoints)" if r["holds_checkpoints"] else "the last one misses")
        print(f"{r['run']} ({r['space']}, seed {r['seed']}): walks first at it {r['first_iteration']:.0f}, "
              f"{r['first_samples'] / 1e6:.2f} M{before}; {r['walking']} of {r['evaluated']} walk; {holds}")
    for s in res["spaces"]:
        if s["runs_walking"]:
            print(f"{s['space']}: {s['runs_walking']} of {s['runs']} runs walk, first at "
                  f"{s['mean_samples'] / 1e6:.2f} ± {np.nan_to_num(s['std_samples']) / 1e6:.2f} M samples "
                  f"(min {s['min_samples'] / 1e6:.2f}, max {s['max_samples'] / 1e6:.2f})")
        else:
            print(f"{s['space']}: none of {s['runs']} runs walks")
    t = res["rank_test"]
    if t:
        print(f"Mann–Whitney U (task vs joint, exact, two-sided): U = {t['U_task']:.0f}, p = {t['p_two_sided']:.4f} "
              f"(n = {t['n_task']} and {t['n_joint']})")
    print(f"-> {res['out']}")


def main(argv=None):
    return cli(parse_args, run, report, argv)


if __name__ == "__main__":
    main()
