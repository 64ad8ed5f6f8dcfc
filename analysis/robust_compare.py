"""Which action space is the more robust: the push sweep and five perturbation axes on several
policies, in one command.

For every ``--policy`` (default: the shipped nominal and robust policies of both spaces,
those that exist), through :mod:`analysis.robustness`:

1. **pushes**: its sweep, push magnitude (``--forces``) × direction × initial gait phase ×
   commanded speed;
2. **axes**: one perturbation at a time, each value with no push and with a lateral push of
   ``--axis-force`` N to either side (the episodes of the push sweep otherwise):

   - ``mass``: every body's mass and inertia × k (``randomize.mass_scale=[k,k]``; the
     controller keeps the nominal model);
   - ``friction``: the floor's sliding friction (``sim.floor_friction``);
   - ``damping``: every joint's damping × k (``randomize.damping_scale=[k,k]``);
   - ``delay``: the actuator delay in 2 kHz ticks (``sim.actuator.delay_ticks``);
   - ``sensors``: the robust recipe's sensor noise and latency (``randomize=sensors``) with every
     std × k (``randomize.obs_noise_scale``).

Outputs in ``--out`` (default ``outputs/figures/robust_compare``): ``pushes/`` and
``axes/<axis>/`` (each the sweep's own files, ``pushes/robustness.png`` the survival heatmaps
side by side), ``compare.csv`` (per policy, axis, value and push magnitude, the directions
pooled: episodes, falls, survival with its 95 % Clopper–Pearson interval, median time to
recover), ``compare.md`` (the same as one markdown table, a column per policy: the
docs' table) and ``compare.png`` (survival under the lateral push against each axis's
values, a line per policy, the intervals as bars).

A policy's episode sets already in ``--out`` are reused (the sweep's ``sweep_key.json``: same checkpoint file, same
settings), unless ``--fresh``: adding a policy to the comparison evaluates only that policy.

    python analysis/robust_compare.py --policy pretrained:task --policy pretrained:joint
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np
import pandas as pd

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from analysis import robustness  # noqa: E402
from analysis.common import AnalysisError, cli, out_dir, save_figure  # noqa: E402

SHIPPED = ("pretrained:task", "pretrained:joint", "pretrained:task_robust", "pretrained:joint_robust")
# axis: (the sweep's --vary key, its values, --set settings, the value's label)
AXES = {
    "mass": ("randomize.mass_scale", ["[0.85,0.85]", "[1.0,1.0]", "[1.15,1.15]"], [], "mass and inertia x"),
    "friction": ("sim.floor_friction", ["0.4", "0.7", "1.0"], [], "floor friction"),
    "damping": ("randomize.damping_scale", ["[0.5,0.5]", "[1.0,1.0]", "[1.5,1.5]"], [], "joint damping x"),
    "delay": ("sim.actuator.delay_ticks", ["0", "6", "12"], [], "actuator delay (ticks)"),
    "sensors": ("randomize.obs_noise_scale", ["0", "1", "2", "4"], ["randomize=sensors"], "sensor noise x"),
}


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n")[-1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", action="append", default=None,
                   help="pretrained:NAME, a run directory or .pt (repeat; default: the shipped policies that exist)")
    p.add_argument("--speeds", default="0.5,1.0,1.5", help="commanded speeds, m/s (default 0.5,1.0,1.5)")
    p.add_argument("--forces", default="0,100,200,300", help="the push sweep's magnitudes, N (default 0,100,200,300)")
    p.add_argument("--phases", default="0,0.25,0.5,0.75", help="initial gait phases, one episode each")
    p.add_argument("--axis-force", type=float, default=200.0, help="the axes' lateral push, N (default 200)")
    p.add_argument("--axes", default=",".join(AXES), help=f"which axes, of {', '.join(AXES)} (default all)")
    p.add_argument("--seconds", type=float, default=5.0, help="episode length, s (default 5)")
    p.add_argument("--seed", type=int, default=0, help="initial-state seed, as tsloco.eval's")
    p.add_argument("--workers", type=int, default=1, help="threads stepping the simulations")
    p.add_argument("--fresh", action="store_true", help="evaluate every policy again, even one already in --out")
    p.add_argument("--out", default=None, help="output folder (default outputs/figures/robust_compare)")
    return p.parse_args(argv)


def _policies(given) -> list[str]:
    if given:
        return list(given)
    from tsloco.runs import CheckpointError, open_run

    out = []
    for name in SHIPPED:
        try:
            open_run(name)
        except CheckpointError:
            continue
        out.append(name)
    return out


def _sweep(a, policies, out: str, forces: str, directions: str, vary=None, fixed=()) -> pd.DataFrame:
    """One :mod:`analysis.robustness` sweep into ``out``; its episodes (``episodes.csv``)."""
    args = [x for p in policies for x in ("--policy", p)]
    args += ["--speeds", a.speeds, "--forces", forces, "--directions", directions, "--phases", a.phases,
             "--seconds", str(a.seconds), "--seed", str(a.seed), "--workers", str(a.workers), "--out", out]
    args += [x for s in fixed for x in ("--set", s)] + (["--vary", vary] if vary else [])
    args += ["--fresh"] if a.fresh else []
    robustness.run(robustness.parse_args(args))
    return pd.read_csv(os.path.join(out, "episodes.csv"), dtype={"value": str})  # values as --vary wrote them


def pooled(episodes: pd.DataFrame, axis: str) -> pd.DataFrame:
    """Per policy, value and push magnitude, the directions pooled: episodes, falls, survival
    with its 95 % interval and the median time to recover of the episodes that recovered."""
    g = (episodes.assign(value=episodes["value"].fillna(""))
         .groupby(["policy", "value", "force_N"], sort=False)
         .agg(episodes=("fell", "size"), falls=("fell", "sum"), recover_s_median=("recover_s", "median"))
         .reset_index())
    g["survival"] = 1.0 - g["falls"] / g["episodes"]
    g["survival_lo"], g["survival_hi"] = robustness.survival_ci(g["episodes"] - g["falls"], g["episodes"])
    return g.assign(axis=axis)[["policy", "axis", "value", "force_N", "episodes", "falls", "survival", "survival_lo",
                                "survival_hi", "recover_s_median"]]


def run(a):
    policies = _policies(a.policy)
    if not policies:
        raise AnalysisError("no policy: give --policy (no shipped policy was found)")
    axes = [x.strip() for x in a.axes.split(",") if x.strip()]
    bad = [x for x in axes if x not in AXES]
    if bad:
        raise AnalysisError(f"--axes: unknown {bad}; valid: {', '.join(AXES)}")
    out = out_dir(a.out, "robust_compare")
    pushes = _sweep(a, policies, os.path.join(out, "pushes"), a.forces, "forward,backward,left,right")
    rows = [pooled(pushes, "push")]
    for axis in axes:
        key, values, fixed, _ = AXES[axis]
        s = _sweep(a, policies, os.path.join(out, "axes", axis), f"0,{a.axis_force:g}", "left,right",
                   vary=f"{key}={','.join(values)}", fixed=fixed)
        rows.append(pooled(s, axis))
    table = pd.concat(rows, ignore_index=True)
    table.to_csv(os.path.join(out, "compare.csv"), index=False)
    md = markdown(table, a.axis_force)
    with open(os.path.join(out, "compare.md"), "w") as f:
        f.write(md)
    _figure(table, list(table["policy"].unique()), axes, a.axis_force, os.path.join(out, "compare.png"))
    return {"out": out, "table": table, "pushes": pushes, "markdown": md}


def _figure(table: pd.DataFrame, policies, axes, force: float, path: str) -> str:
    """Survival against push force (all directions), then against each axis's values: solid
    under the lateral push, dashed without one; a colour per policy, 95 % intervals as bars."""
    import matplotlib.pyplot as plt

    fig, panels = plt.subplots(1, len(axes) + 1, figsize=(3.3 * (len(axes) + 1), 3.2), squeeze=False, sharey=True)
    colors = {pol: f"C{i}" for i, pol in enumerate(policies)}
    for ax, axis in zip(panels[0], ["push", *axes]):
        rows = table[table["axis"] == axis]
        for i, pol in enumerate(policies):
            for pushed in ([None] if axis == "push" else [True, False]):
                r = rows[rows["policy"] == pol]
                if pushed is not None:
                    r = r[(r["force_N"] == force) == pushed]
                if r.empty:
                    continue
                x = r["force_N"].to_numpy() if axis == "push" else np.arange(len(r), dtype=float)
                y = r["survival"].to_numpy()
                err = np.vstack([y - r["survival_lo"].to_numpy(), r["survival_hi"].to_numpy() - y])
                shift = 0.04 * (i - (len(policies) - 1) / 2) * (np.ptp(x) or 1)
                ax.errorbar(x + shift, y, yerr=err, fmt="o-" if pushed in (None, True) else "s--", capsize=2,
                            color=colors[pol], lw=1, ms=4, label=pol if pushed in (None, True) else None)
        if axis == "push":
            ax.set(xlabel="push force (N), all directions", title="push")
        else:
            ax.set_xticks(range(len(AXES[axis][1])), [v.strip("[]").split(",")[0] for v in AXES[axis][1]])
            ax.set(xlabel=AXES[axis][3], title=f"{axis}: {force:g} N lateral (solid), none (dashed)")
            ax.title.set_fontsize(8)
        ax.set_ylim(-0.05, 1.05)
    panels[0][0].set_ylabel("survival (95 % CI)")
    panels[0][0].legend(fontsize=7)
    return save_figure(fig, path)


def markdown(table: pd.DataFrame, force: float) -> str:
    """The comparison as one markdown table: a row per push magnitude (all directions) and per
    axis value under the lateral push, a column per policy: survived / episodes and the 95 %
    interval; the last column the median time to recover, per policy."""
    policies = list(table["policy"].unique())
    rows = []
    for axis in table["axis"].unique():
        t = table[table["axis"] == axis]
        if axis != "push":
            t = t[t["force_N"] == force]
        for key, g in t.groupby("force_N" if axis == "push" else "value", sort=False):
            label = f"push {key:g} N, all directions" if axis == "push" else \
                f"{axis} {str(key).strip('[]').split(',')[0]}, {force:g} N lateral"
            cells, rec = [], []
            for pol in policies:
                r = g[g["policy"] == pol]
                if r.empty:
                    cells.append("")
                    rec.append("")
                    continue
                r = r.iloc[0]
                k = int(r.episodes - r.falls)
                cells.append(f"{k}/{int(r.episodes)} ({r.survival_lo:.2f}–{r.survival_hi:.2f})")
                rec.append("—" if pd.isna(r.recover_s_median) else f"{r.recover_s_median:.2f}")
            rows.append(f"| {label} | " + " | ".join(cells) + " | " + " / ".join(rec) + " |")
    head = "| cell | " + " | ".join(f"`{p}`" for p in policies) + " | median recovery (s) |"
    return "\n".join([head, "|" + "---|" * (len(policies) + 2), *rows]) + "\n"


def report(res):
    print(res["markdown"])
    print(f"-> {res['out']}")


def main(argv=None):
    return cli(parse_args, run, report, argv)


if __name__ == "__main__":
    main()
