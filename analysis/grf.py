"""Ground reaction forces against the reference F_ref (Duan et al., ICRA 2021, Experiment 3).

From the same 2 kHz speed sweep as ``speed_tracking.py`` (``--task RUN --joint RUN``,
``zero`` = zero residuals; reused when present), per foot: the reference stance periods
(φ ≥ 0.5, i.e. from the reference's touchdown to its lift-off, φ's ramps being centred
on both; only stances wholly after ``--settle`` s and before the episode's end), each
resampled onto a normalized stance-time grid (0 = touchdown, 1 = lift-off, ``--grid``
points), then averaged over stances. Measured GRF (contact force of the floor on the
foot, world frame, rotated into the heading frame; +z up) and F_ref (heading frame, the
same sign convention) are compared per space, speed and foot: Pearson correlation and
RMS difference (N) of the vertical and forward components of the mean profiles; ``foot
= both`` is the mean of the two feet's profiles. The paper's finding: task space follows
F_ref (adapting its timing), joint space does not.

    python analysis/grf.py --task outputs/runs/<task run> --joint outputs/runs/<joint run>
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

COMPONENTS = (("z", "vertical"), ("x", "forward"))
MIN_TICKS = 5


def stance_segments(phi: np.ndarray, t: np.ndarray, settle: float) -> list[tuple[int, int]]:
    """[start, end) row ranges with φ ≥ 0.5 that begin after ``settle`` and end before the last row."""
    on = np.asarray(phi) >= 0.5
    edges = np.flatnonzero(np.diff(on.astype(np.int8)))
    starts = [i + 1 for i in edges if on[i + 1]]
    ends = [i + 1 for i in edges if not on[i + 1]]
    segs = []
    for s in starts:
        e = next((e for e in ends if e > s), None)
        if e is not None and t[s] >= settle and e - s >= MIN_TICKS:
            segs.append((s, e))
    return segs


def stance_profiles(df: pd.DataFrame, settle: float, grid: int = 50) -> pd.DataFrame:
    """One row per (episode, foot, stance, grid point): s ∈ [0, 1], grf_x/z and fref_x/z (N, heading frame)."""
    s_grid = np.linspace(0.0, 1.0, grid)
    parts = []
    for ep, g in df.groupby("episode", sort=True):
        g = g.sort_values("tick")
        t = g["t"].to_numpy()
        for foot in "lr":
            gx, _ = to_heading(g, f"grf_{foot}_x", f"grf_{foot}_y")
            chans = {"grf_x": gx, "grf_z": g[f"grf_{foot}_z"].to_numpy(),
                     "fref_x": g[f"fref_{foot}_x"].to_numpy(), "fref_z": g[f"fref_{foot}_z"].to_numpy()}
            for k, (a, b) in enumerate(stance_segments(g[f"phi_{foot}"].to_numpy(), t, settle)):
                u = (t[a:b] - t[a]) / (t[b - 1] - t[a])
                parts.append(pd.DataFrame({"episode": int(ep), "cmd_vx": float(g["cmd_vx"].iloc[0]), "foot": foot,
                                           "stance": k, "duration_s": t[b - 1] - t[a], "s": s_grid,
                                           **{c: np.interp(s_grid, u, v[a:b]) for c, v in chans.items()}}))
    cols = ["episode", "cmd_vx", "foot", "stance", "duration_s", "s", "grf_x", "grf_z", "fref_x", "fref_z"]
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=cols)


def mean_profiles(prof: pd.DataFrame) -> pd.DataFrame:
    """Mean (and std) over stances per speed, foot and grid point; ``foot = both`` averages l and r."""
    if prof.empty:
        return pd.DataFrame(columns=["cmd_vx", "foot", "s", "stances"])
    chans = ["grf_x", "grf_z", "fref_x", "fref_z"]
    g = prof.groupby(["cmd_vx", "foot", "s"], sort=True)
    m = g[chans].mean().join(g[["grf_x", "grf_z"]].std(ddof=0).add_suffix("_std")).reset_index()
    counts = (prof[["cmd_vx", "foot", "episode", "stance"]].drop_duplicates()
              .groupby(["cmd_vx", "foot"]).size().rename("stances").reset_index())
    m = m.merge(counts, on=["cmd_vx", "foot"])
    both = m.groupby(["cmd_vx", "s"], sort=True).mean(numeric_only=True).reset_index()
    both["stances"] = m.groupby(["cmd_vx", "s"])["stances"].sum().to_numpy()
    both["foot"] = "both"
    return pd.concat([m, both[m.columns]], ignore_index=True)


def pearson(a: np.ndarray, b: np.ndarray) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) < 2 or np.std(a) == 0 or np.std(b) == 0:
        return float("nan")
    return float(np.corrcoef(a, b)[0, 1])


def similarity(mean: pd.DataFrame) -> pd.DataFrame:
    """Per speed and foot: Pearson r and RMS difference (N) of measured vs reference, vertical and forward."""
    rows = []
    for (cmd, foot), g in mean.groupby(["cmd_vx", "foot"], sort=True):
        row = {"cmd_vx": float(cmd), "foot": foot, "stances": int(g["stances"].iloc[0])}
        for c, _ in COMPONENTS:
            d = g[f"grf_{c}"].to_numpy() - g[f"fref_{c}"].to_numpy()
            row[f"pearson_{c}"] = pearson(g[f"grf_{c}"], g[f"fref_{c}"])
            row[f"rms_{c}_N"] = float(np.sqrt(np.mean(d ** 2)))
            row[f"peak_grf_{c}_N"] = float(g[f"grf_{c}"].abs().max())
            row[f"peak_fref_{c}_N"] = float(g[f"fref_{c}"].abs().max())
        rows.append(row)
    cols = ["cmd_vx", "foot", "stances"] + [f"{k}_{c}{u}" for c, _ in COMPONENTS
                                            for k, u in (("pearson", ""), ("rms", "_N"))]
    return pd.DataFrame(rows).astype({"stances": int}) if rows else pd.DataFrame(columns=cols)


def plot(means: dict, labels: dict, speeds: list[float], settle: float, path: str) -> str:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, max(len(speeds), 1), figsize=(3.6 * max(len(speeds), 1), 6.6), squeeze=False,
                             sharey="row")
    for col, v in enumerate(speeds):
        for row, (c, name) in enumerate(COMPONENTS):
            ax = axes[row, col]
            for i, space in enumerate(SPACES):
                m = means[space]
                m = m[(m.foot == "both") & np.isclose(m.cmd_vx, v)]
                if m.empty:
                    continue
                color = SPACE_COLORS[space]
                n = int(m["stances"].iloc[0])
                ax.plot(m.s, m[f"grf_{c}"], color=color, label=f"{labels[space]} measured ({n} stances)")
                ax.fill_between(m.s, m[f"grf_{c}"] - m[f"grf_{c}_std"], m[f"grf_{c}"] + m[f"grf_{c}_std"],
                                color=color, alpha=0.15, lw=0)
                ax.plot(m.s, m[f"fref_{c}"], color="k" if i == 0 else color, ls="--" if i == 0 else ":",
                        label="F_ref (reference)" if i == 0 else f"F_ref in the {space} rollout")
            ax.set(title=f"{name} GRF, commanded {v:g} m/s", xlabel="stance time (0 = touchdown, 1 = lift-off)",
                   ylabel=f"{name} GRF (N)" if col == 0 else None)
            ax.title.set_fontsize(9)
            ax.grid(alpha=0.3)
    if not speeds:
        axes[0, 0].text(0.5, 0.5, "no complete stance in any episode", ha="center", transform=axes[0, 0].transAxes)
    handles, names = axes[0, 0].get_legend_handles_labels()
    uniq = dict(zip(names, handles))
    if uniq:
        fig.legend(uniq.values(), uniq.keys(), loc="lower center", ncol=3, fontsize=8,
                   bbox_to_anchor=(0.5, -0.06))
    fig.suptitle("Ground reaction force over the stance, mean of both feet and all stances after "
                 f"{settle:g} s (± std shaded) vs the reference F_ref", fontsize=11)
    fig.tight_layout()
    return save_figure(fig, path)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sweep_args(p, "grf")
    p.add_argument("--grid", type=int, default=50, help="points of the normalized stance-time grid")
    p.add_argument("--plot-speeds", type=int, default=5, help="speeds shown in the figure (evenly chosen)")
    a = p.parse_args(argv)
    check_sweep_args(p, a)
    if a.grid < 2 or a.plot_speeds < 1:
        p.error("--grid must be >= 2 and --plot-speeds >= 1")
    return a


def run(a, sweeps: dict | None = None) -> dict:
    out = out_dir(a.out, "grf")
    sweeps = sweeps or load_sweeps(a, out)
    means, sims, labels = {}, [], {}
    for space in SPACES:
        pol, df, _ = sweeps[space]
        missing = [c for c in ("tick", "phi_l", "grf_l_z", "fref_l_z") if c not in df.columns]
        if missing:
            raise AnalysisError(f"{space}: the rollout table lacks {', '.join(missing)}")
        prof = stance_profiles(df, a.settle, a.grid)
        means[space], labels[space] = mean_profiles(prof), pol["label"]
        s = similarity(means[space])
        s.insert(0, "space", space)
        sims.append(s)
        if prof.empty:
            print(f"warning: {space}: no complete stance after {a.settle:g} s in any episode", file=sys.stderr)
    sim = pd.concat(sims, ignore_index=True)
    sim.to_csv(os.path.join(out, "grf_similarity.csv"), index=False)
    pd.concat([m.assign(space=s) for s, m in means.items()], ignore_index=True).to_csv(
        os.path.join(out, "grf_profiles.csv"), index=False)
    measured = sorted(set(sim["cmd_vx"])) if len(sim) else []
    pick = [measured[i] for i in np.unique(np.linspace(0, len(measured) - 1, min(a.plot_speeds, len(measured)))
                                                       .round().astype(int))] if measured else []
    fig = plot(means, labels, pick, a.settle, os.path.join(out, "grf.png"))
    both = sim[sim.foot == "both"]
    summary = {s: {k: float(both.loc[both.space == s, k].mean()) if (both.space == s).any() else float("nan")
                   for k in ("pearson_z", "rms_z_N", "pearson_x", "rms_x_N")} for s in SPACES}
    res = {"spaces": summary, "speeds_plotted": pick, "figure": fig, "table": sim.to_dict("records")}
    write_json(res, os.path.join(out, "grf.json"))
    return res


def report(res: dict) -> None:
    for s, v in res["spaces"].items():
        print(f"{s}: mean over speeds — vertical r {v['pearson_z']:.2f}, RMS {v['rms_z_N']:.0f} N; "
              f"forward r {v['pearson_x']:.2f}, RMS {v['rms_x_N']:.0f} N")


def main(argv=None) -> dict:
    return cli(parse_args, run, report, argv)


if __name__ == "__main__":
    main()
