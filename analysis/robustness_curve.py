"""Push survival over a training run: the sweep of ``analysis/robustness.py`` on its checkpoints.

For every ``checkpoints/model_<it>.pt`` of each run (every ``--every`` iterations, from
``--start``) and its ``latest.pt``, the push sweep of :mod:`analysis.robustness` with the
options given here (speeds, forces, directions, phases, push time and duration, seed). It is
what a robust fine-tune is measured by while it trains (docs/evaluation.md, "Robust
policies"), as ``analysis/walking_bar.py`` is for walking. Checkpoints already in the run's
table are not evaluated again, so the script can be re-run while a training goes on; a
table made with other sweep options is refused (give another ``--out``).

Outputs per run, in ``--out`` (default ``outputs/figures/robustness_curve``): ``<run>.csv``
(one row per checkpoint × push magnitude × direction, and direction ``all`` pooling a
magnitude's directions: iteration, samples, episodes, falls, survival), ``<run>.json``
(the sweep options) and ``<run>.png`` (survival against samples, one line per row kind);
with several runs also ``robustness_curve.png``, their pooled survival side by side.

    python analysis/robustness_curve.py runs/task_robust_s0 --every 50 --forces 200 --directions left,right
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile

import pandas as pd

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from analysis import robustness  # noqa: E402
from analysis.common import AnalysisError, checkpoint_position, cli, find_runs, out_dir, save_figure, write_json  # noqa: E402
from analysis.walking_bar import pending  # noqa: E402

SWEEP = ("speeds", "forces", "directions", "phases", "push_time", "duration", "seconds", "tol", "seed")


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n")[-1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="training run directories")
    p.add_argument("--every", type=int, default=50, help="evaluate model_<it>.pt with it a multiple of this")
    p.add_argument("--start", type=int, default=0, help="first iteration to evaluate")
    p.add_argument("--stop", type=int, default=None, help="last iteration to evaluate (default: all)")
    p.add_argument("--skip-latest", action="store_true",
                   help="leave latest.pt out (a training still running: it changes every few iterations)")
    p.add_argument("--speeds", default="0.5,1.0,1.5", help="commanded speeds, m/s")
    p.add_argument("--forces", default="200", help="push magnitudes, N (default 200)")
    p.add_argument("--directions", default="left,right", help="push directions in the heading frame")
    p.add_argument("--phases", default="0,0.25,0.5,0.75", help="initial gait phases, one episode each")
    p.add_argument("--push-time", type=float, default=1.5)
    p.add_argument("--duration", type=float, default=0.1)
    p.add_argument("--seconds", type=float, default=5.0)
    p.add_argument("--tol", type=float, default=0.15)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--out", default=None)
    a = p.parse_args(argv)
    if a.every < 1:
        p.error("need --every >= 1")
    return a


def _options(a) -> dict:
    return {k: getattr(a, k) for k in SWEEP}


def checkpoint_rows(ckpt: str, a) -> list[dict]:
    """The sweep on one checkpoint: a row per magnitude × direction, and per magnitude ``all``."""
    position = checkpoint_position(ckpt)
    tmp = tempfile.mkdtemp(prefix="robustness_curve_")
    try:
        sweep = robustness.parse_args(["--policy", ckpt, "--out", tmp, "--workers", str(a.workers),
                                       *(f"--{k.replace('_', '-')}={getattr(a, k)}" for k in SWEEP)])
        summary = robustness.run(sweep)["summary"]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    rows = []
    for force, g in summary.groupby("force_N", sort=True):
        parts = [(str(r["direction"]), int(r["episodes"]), int(r["falls"])) for _, r in g.iterrows()]
        if len(parts) > 1:
            parts.append(("all", sum(p[1] for p in parts), sum(p[2] for p in parts)))
        rows += [{**position, "force_N": float(force), "direction": d, "episodes": n, "falls": f,
                  "survival": 1.0 - f / n} for d, n, f in parts]
    return rows


def curve(run: str, a, folder: str, table: str | None = None) -> pd.DataFrame:
    """The run's curve table, with the checkpoints it lacks evaluated: kept at ``table``
    (default ``<folder>/<run>.csv``), its options and figure in ``folder``."""
    from tqdm import tqdm

    name = os.path.basename(os.path.abspath(run))
    path, meta = table or os.path.join(folder, f"{name}.csv"), os.path.join(folder, f"{name}.json")
    old = pd.read_csv(path) if os.path.isfile(path) else pd.DataFrame(columns=["iteration"])
    if len(old) and os.path.isfile(meta):
        with open(meta) as f:
            made = json.load(f).get("options")
        if made != _options(a):
            raise AnalysisError(f"{path} was made with other sweep options ({made}); give another --out")
    write_json({"run": os.path.abspath(run), "options": _options(a)}, meta)
    done = set(old["iteration"].astype(int)) if len(old) else set()
    rows = old.to_dict("records")
    for c in tqdm(pending(run, a, done), desc=f"push survival {name}", unit="ckpt"):
        rows += checkpoint_rows(c, a)
        pd.DataFrame(rows).sort_values(["iteration", "force_N"], kind="stable").to_csv(path, index=False)
    if not rows:
        raise AnalysisError(f"{run}: no checkpoint at a multiple of --every {a.every} from --start {a.start}")
    table = pd.DataFrame(rows).sort_values(["iteration", "force_N"], kind="stable").reset_index(drop=True)
    table.to_csv(path, index=False)
    _plot(table, name, os.path.join(folder, f"{name}.png"))
    return table


def _plot(table: pd.DataFrame, name: str, path: str) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    for (force, d), g in table.groupby(["force_N", "direction"], sort=True):
        ax.plot(g["samples"] / 1e6, g["survival"], "o-" if d == "all" else ".--", ms=4,
                lw=2 if d == "all" else 0.8, label=f"{force:g} N {d}")
    ax.axhline(0.9, color="k", ls=":", lw=0.8)
    ax.set(xlabel="samples (M)", ylabel="survival", ylim=(-0.05, 1.05),
           title=f"{name}: push survival per checkpoint (dotted: 90 %)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path)


def _compare(tables: dict, path: str) -> None:
    """Pooled survival of each run against samples, one line per run and magnitude."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.8, 4.0))
    for name, t in tables.items():
        pooled = t[t["direction"] == "all"] if (t["direction"] == "all").any() else t
        for force, g in pooled.groupby("force_N", sort=True):
            ax.plot(g["samples"] / 1e6, g["survival"], "o-", ms=3, label=f"{name} ({force:g} N)")
    ax.axhline(0.9, color="k", ls=":", lw=0.8)
    ax.set(xlabel="samples (M)", ylabel="survival", ylim=(-0.05, 1.05),
           title="push survival per checkpoint (dotted: 90 %)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path)


def run(a) -> dict:
    folder = out_dir(a.out, "robustness_curve")
    res = {os.path.basename(os.path.abspath(r)): {"table": curve(r, a, folder), "path": os.path.join(
        folder, f"{os.path.basename(os.path.abspath(r))}.csv")} for r in find_runs(a.runs)}
    if len(res) > 1:
        _compare({k: v["table"] for k, v in res.items()}, os.path.join(folder, "robustness_curve.png"))
    return res


def pooled_rows(table: pd.DataFrame) -> pd.DataFrame:
    """A curve table's rows with the directions pooled (``all``; the one direction if only one)."""
    if table.empty:
        return table
    return table[table["direction"] == ("all" if (table["direction"] == "all").any() else table["direction"].iloc[0])]


def report(res: dict) -> None:
    for name, r in res.items():
        t = r["table"]
        pooled = pooled_rows(t)
        last = pooled[pooled["iteration"] == pooled["iteration"].max()]
        text = ", ".join(f"{row.force_N:g} N {row.survival:.0%}" for row in last.itertuples())
        print(f"{name}: {t['iteration'].nunique()} checkpoints; at iteration {int(last['iteration'].iloc[0])} "
              f"survival {text} -> {r['path']}")


def main(argv=None):
    return cli(parse_args, run, report, argv)


if __name__ == "__main__":
    main()
