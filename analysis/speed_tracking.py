"""Commanded velocity tracking (Duan et al., ICRA 2021, Experiment 2).

Each policy (``--task RUN``, ``--joint RUN``; ``zero`` = the controller following the
references with zero residuals) runs one episode per commanded speed of a sweep
(``tsloco.eval.run_eval`` at 2 kHz, reused from ``<run>/eval/speed_sweep_*/rollouts.parquet``
when the same sweep exists). Achieved speed = the mean forward base velocity (world
velocity rotated into the heading frame) over the steady window, from ``--settle``
seconds to the end of the episode (a fall ends it early; such speeds are drawn hollow
and flagged ``fell``).

Outputs: ``speed_tracking.png`` (achieved vs commanded, identity line),
``speed_tracking.csv`` (per space and speed: mean, std, window, fell) and
``speed_tracking.json`` (mean absolute tracking error per space).

    python analysis/speed_tracking.py --task outputs/runs/<task run> --joint outputs/runs/<joint run>
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np
import pandas as pd

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from analysis.common import (SPACE_COLORS, SPACES, AnalysisError, cli, check_sweep_args,  # noqa: E402
                             load_sweeps, out_dir, save_figure, sweep_args, to_heading, write_json)


def steady_speeds(df: pd.DataFrame, settle: float) -> pd.DataFrame:
    """Per episode: commanded speed, whether it fell, the steady window and its forward-speed samples' stats."""
    rows = []
    for ep, g in df.groupby("episode", sort=True):
        fwd, _ = to_heading(g, "base_vx", "base_vy")
        t = g["t"].to_numpy()
        win = t >= settle
        rows.append({"episode": int(ep), "cmd_vx": float(g["cmd_vx"].iloc[0]),
                     "fell": bool(g["terminated"].any()), "seconds": float(t[-1] - t[0]),
                     "window_s": float(t[win][-1] - t[win][0]) if win.sum() > 1 else 0.0,
                     "n": int(win.sum()), "sum": float(fwd[win].sum()), "sum2": float((fwd[win] ** 2).sum())})
    return pd.DataFrame(rows)


def per_speed(eps: pd.DataFrame) -> pd.DataFrame:
    """Per commanded speed: achieved speed mean and std over the pooled steady-window samples."""
    rows = []
    for cmd, g in eps.groupby("cmd_vx", sort=True):
        n = int(g["n"].sum())
        mean = g["sum"].sum() / n if n else np.nan
        var = g["sum2"].sum() / n - mean ** 2 if n else np.nan
        rows.append({"cmd_vx": float(cmd), "episodes": len(g), "fell": int(g["fell"].sum()),
                     "window_s": float(g["window_s"].sum()), "speed_mean": mean,
                     "speed_std": float(np.sqrt(max(var, 0.0))) if n else np.nan,
                     "abs_error": abs(mean - cmd) if n else np.nan})
    return pd.DataFrame(rows)


def tracking_error(table: pd.DataFrame) -> dict:
    """Mean absolute tracking error over the speeds with a steady window, and how many speeds fell."""
    ok = table["abs_error"].notna()
    return {"mean_abs_error_mps": float(table.loc[ok, "abs_error"].mean()) if ok.any() else float("nan"),
            "speeds_measured": int(ok.sum()), "speeds": len(table),
            "speeds_with_fall": int((table["fell"] > 0).sum())}


def plot(tables: dict, labels: dict, errors: dict, settle: float, path: str) -> str:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.8, 6))
    lo = min(t["cmd_vx"].min() for t in tables.values())
    hi = max(t["cmd_vx"].max() for t in tables.values())
    ax.plot([lo, hi], [lo, hi], "k--", lw=1, label="identity (perfect tracking)")
    for space, t in tables.items():
        c = SPACE_COLORS[space]
        e = errors[space]
        err = (f"mean |error| {e['mean_abs_error_mps']:.2f} m/s over {e['speeds_measured']}/{e['speeds']} speeds"
               if e["speeds_measured"] else f"no speed lasted past {settle:g} s")
        ax.errorbar(t["cmd_vx"], t["speed_mean"], yerr=t["speed_std"], color=c, lw=1.5, capsize=3,
                    label=f"{labels[space]}: {err}")
        fell = t["fell"] > 0
        ax.scatter(t.loc[~fell, "cmd_vx"], t.loc[~fell, "speed_mean"], color=c, zorder=3)
        ax.scatter(t.loc[fell, "cmd_vx"], t.loc[fell, "speed_mean"], facecolor="white", edgecolor=c, zorder=3,
                   label=f"{space}: fell before the episode's end" if fell.any() else None)
    ax.set(xlabel="commanded forward speed (m/s)", ylabel="achieved forward speed (m/s)",
           title="Commanded velocity tracking")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.text(0.5, -0.02, f"Achieved = mean forward base velocity (heading frame) from {settle:g} s to the end of "
             "the episode;\nerror bars: its standard deviation (within-gait oscillation).", ha="center", fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sweep_args(p, "speed_tracking")
    a = p.parse_args(argv)
    check_sweep_args(p, a)
    return a


def run(a, sweeps: dict | None = None) -> dict:
    """``sweeps``: the result of :func:`analysis.common.load_sweeps` (evaluated here when None)."""
    out = out_dir(a.out, "speed_tracking")
    sweeps = sweeps or load_sweeps(a, out)
    tables, labels, errors, where = {}, {}, {}, {}
    for space in SPACES:
        pol, df, ev = sweeps[space]
        if df.empty:
            raise AnalysisError(f"{ev}: the rollout table is empty")
        t = per_speed(steady_speeds(df, a.settle))
        t.insert(0, "space", space)
        tables[space], labels[space], errors[space], where[space] = t, pol["label"], tracking_error(t), ev
        if errors[space]["speeds_measured"] < len(t):
            print(f"warning: {space}: {len(t) - errors[space]['speeds_measured']} speeds end before "
                  f"--settle {a.settle:g} s (no steady window)", file=sys.stderr)
    table = pd.concat(tables.values(), ignore_index=True)
    table.to_csv(os.path.join(out, "speed_tracking.csv"), index=False)
    fig = plot(tables, labels, errors, a.settle, os.path.join(out, "speed_tracking.png"))
    res = {"spaces": {s: {**errors[s], "policy": labels[s], "eval_dir": where[s]} for s in SPACES},
           "settle_s": a.settle, "seconds": a.seconds, "speeds": a.speeds, "figure": fig,
           "table": table.to_dict("records")}
    write_json(res, os.path.join(out, "speed_tracking.json"))
    return res


def report(res: dict) -> None:
    for s, e in res["spaces"].items():
        print(f"{s}: mean |achieved − commanded| = {e['mean_abs_error_mps']:.3f} m/s over {e['speeds_measured']}"
              f"/{e['speeds']} speeds; {e['speeds_with_fall']} speeds fell")


def main(argv=None) -> dict:
    return cli(parse_args, run, report, argv)


if __name__ == "__main__":
    main()
