"""Where a robust fine-tune stands and whether its stop rule fires: the recipe's checks on its grid checkpoints.

For each run (``runs/<name>``, a fine-tune of ``+experiment=robust``), on its
``checkpoints/model_<it>.pt`` at multiples of ``--every`` from ``--start`` (``latest.pt``
left out: the training may still run):

- the lateral curve: ``analysis/robustness_curve.py`` at 200 N to the left and right, 0.5 / 1 /
  1.5 m/s, 4 initial phases (24 episodes), kept in the run as ``robustness_curve.csv``;
- the 300 N curve in all four directions (48 episodes), ``robustness_curve_all300.csv``;
- the walking bar, ``analysis/walking_bar.py``, ``walking_bar.csv``.

Each table lives in the run directory (committed with it) and only checkpoints not in it are
evaluated, so the command is re-run as the training goes on. Then the recipe's stop rule
(docs/evaluation.md, "The recipe"): it fires at the first grid checkpoint whose lateral
survival is no better than the best before it while it and the grid checkpoint before it
pass the walking bar; otherwise the run goes on to its ``train.iterations``. The candidates
are the checkpoints up to there that pass the bar with the best lateral survival; measure
them with ``analysis/robust_cells.py``.

Written to ``--out`` (default ``outputs/figures/robust_progress``): ``progress.md`` (a table
per run and the verdict) and ``progress.json``.

    python analysis/robust_progress.py runs/robust_task_s0 runs/robust_joint_s0 --start 1100 --bar-start 1500
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np
import pandas as pd

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from analysis import robustness_curve, walking_bar  # noqa: E402
from analysis.common import AnalysisError, cli, find_runs, load_metrics, out_dir, write_json  # noqa: E402

# table in the run: (robustness_curve.py options) or None for the walking bar
TABLES = {"robustness_curve.csv": ["--forces", "200", "--directions", "left,right"],
          "robustness_curve_all300.csv": ["--forces", "300", "--directions", "forward,backward,left,right"],
          walking_bar.TABLE: None}


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n")[-1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="robust fine-tune run directories")
    p.add_argument("--every", type=int, default=100, help="the grid: model_<it>.pt with it a multiple of this")
    p.add_argument("--start", type=int, default=0, help="first iteration to evaluate (e.g. the parent's + 1)")
    p.add_argument("--all300-start", type=int, default=None,
                   help="first iteration of the 300 N curve (default --start)")
    p.add_argument("--bar-start", type=int, default=None, help="first iteration of the walking bar (default --start)")
    p.add_argument("--phases", default="0,0.25,0.5,0.75", help="the curves' initial gait phases")
    p.add_argument("--seconds", type=float, default=5.0, help="the curves' episode length, s")
    p.add_argument("--push-time", type=float, default=1.5, help="s after the start (default 1.5)")
    p.add_argument("--bar-seconds", type=float, default=10.0, help="the walking bar's episode length (default 10)")
    p.add_argument("--bar-episodes", type=int, default=4, help="the walking bar's episodes per speed (default 4)")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--out", default=None, help="output folder (default outputs/figures/robust_progress)")
    a = p.parse_args(argv)
    if a.every < 1:
        p.error("need --every >= 1")
    return a


def update(run: str, a, folder: str) -> dict[str, pd.DataFrame]:
    """The run's three tables, with the grid checkpoints they lack evaluated and written back."""
    starts = {"robustness_curve.csv": a.start, "robustness_curve_all300.csv": a.all300_start,
              walking_bar.TABLE: a.bar_start}
    tables = {}
    for fname, curve in TABLES.items():
        start = a.start if starts[fname] is None else starts[fname]
        grid = ["--every", str(a.every), "--start", str(start), "--skip-latest"]
        stage = os.path.join(folder, fname.removesuffix(".csv"))  # the sweeps' options and figures
        os.makedirs(stage, exist_ok=True)
        mine = os.path.join(run, fname)
        if not os.path.isfile(mine) and not walking_bar.checkpoints(run, a.every, start, latest=False):
            tables[fname] = pd.DataFrame(columns=["iteration", "direction", "survival", "walks", "falls",
                                                  "max_speed_error", "max_tilt_deg"])
            continue  # no grid checkpoint from its start yet
        if curve is None:
            args = walking_bar.parse_args([run, *grid, "--seconds", str(a.bar_seconds),
                                           "--episodes", str(a.bar_episodes), "--out", stage])
            table = walking_bar.sweep(run, args, stage, mine)
        else:
            args = robustness_curve.parse_args([run, *grid, *curve, "--phases", a.phases, "--seconds", str(a.seconds),
                                                "--push-time", str(a.push_time), "--workers", str(a.workers),
                                                "--out", stage])
            table = robustness_curve.curve(run, args, stage, table=mine)
        tables[fname] = table
    return tables


def pooled(curve: pd.DataFrame) -> pd.Series:
    """Survival per iteration, the directions pooled."""
    if curve.empty:
        return pd.Series(dtype=float)
    return robustness_curve.pooled_rows(curve).set_index("iteration")["survival"]


def stop_rule(lateral: pd.Series, walks: pd.Series, every: int) -> dict:
    """The recipe's rule on the grid: the first checkpoint no better than the best before it while
    it and the grid checkpoint before it walk; the candidates up to there (best survival among
    the walking ones)."""
    its = [int(i) for i in sorted(lateral.index) if int(i) % every == 0]
    fired = None
    for k, it in enumerate(its[1:], start=1):
        before = lateral.loc[its[:k]].max()
        if lateral.loc[it] <= before and bool(walks.get(it, False)) and bool(walks.get(its[k - 1], False)):
            fired = it
            break
    upto = [i for i in its if fired is None or i <= fired]
    ok = [i for i in upto if bool(walks.get(i, False))]
    best = max((lateral.loc[i] for i in ok), default=np.nan)
    return {"fires_at": fired, "candidates": [i for i in ok if lateral.loc[i] == best], "best_survival": best}


def _num(v: float) -> str:
    return "—" if pd.isna(v) else f"{v:.2f}"


def recipe_cap(run: str) -> int | None:
    """The iteration the recipe ends at: the fork's iteration plus ``+experiment=robust``'s
    ``train.iterations`` (None for a run that is not a fork)."""
    from tsloco.config import compose
    from tsloco.runs import read_manifest

    forked = read_manifest(run).get("forked_from")
    if not forked:
        return None
    return int(forked["iteration"]) + int(compose("train", ["+experiment=robust"]).train.iterations)


def run(a) -> dict:
    out = out_dir(a.out, "robust_progress")
    res, md = {}, []
    for r in find_runs(a.runs):
        name = os.path.basename(os.path.abspath(r))
        t = update(r, a, os.path.join(out, "tables"))
        lateral, all300 = pooled(t["robustness_curve.csv"]), pooled(t["robustness_curve_all300.csv"])
        bar = t[walking_bar.TABLE].set_index("iteration")
        walks = bar["walks"].astype(bool)
        rule = stop_rule(lateral, walks, a.every)
        samples = load_metrics(r).set_index("iteration")["samples"]
        cap = recipe_cap(r)
        rows = ["| iteration | samples (M) | lateral 200 N | 300 N, all | walking bar |", "|---|---|---|---|---|"]
        for it in sorted(set(lateral.index) | set(all300.index) | set(bar.index)):
            b = bar.loc[it] if it in bar.index else None
            btext = "" if b is None else ("walks" if b["walks"] else f"misses: {int(b['falls'])} falls, "
                                          f"{b['max_speed_error']:.3f} m/s, {b['max_tilt_deg']:.1f}°")
            rows.append(f"| {it} | {_num(samples.get(it, np.nan) / 1e6)} | {_num(lateral.get(it, np.nan))} | "
                        f"{_num(all300.get(it, np.nan))} | {btext} |")
        last = int(samples.index[-1]) if len(samples) else None
        if rule["fires_at"] is not None:
            verdict = f"the stop rule fires at it {rule['fires_at']}"
        else:
            verdict = f"the stop rule has not fired; trained to it {last}" + \
                (f", the recipe's cap is it {cap}" if cap else "")
        cands = ", ".join(f"it {i}" for i in rule["candidates"]) or "none (no grid checkpoint walks)"
        md += [f"### {name}", "", *rows, "", f"{verdict}; candidates: {cands}", ""]
        res[name] = {**rule, "trained_to": last, "cap": cap, "verdict": verdict}
    text = "\n".join(md)
    with open(os.path.join(out, "progress.md"), "w") as f:
        f.write(text)
    write_json(res, os.path.join(out, "progress.json"))
    if not res:
        raise AnalysisError("no run")
    return {"out": out, "runs": res, "markdown": text}


def report(res):
    print(res["markdown"])
    print(f"-> {res['out']}")


def main(argv=None):
    return cli(parse_args, run, report, argv)


if __name__ == "__main__":
    main()
