"""Exploration noise in action space (Duan et al., ICRA 2021, "Exploration Noise").

Zero-mean Gaussian actions a ~ N(0, σ²) on all 10 action entries (the policy's mean
replaced by 0, so the robot follows the reference plus pure noise), through the same
environment as training (``CassieVecEnv``; actions clipped to [−1, 1], action scale 1:
metres / radians). Defaults: task space log σ = −2.5 and joint space log σ = −1.5 (the
paper's training noise), plus joint space at log σ = −1.0 ("more noise does not widen the
feet range, the robot just falls sooner").

Scenarios (a *sample* = both feet positions after one 40 Hz policy step, relative to the
pelvis in the heading frame, observation entries 39:45):

* ``single_step``: from a small set of initial states (``--init-states`` reference states
  at random speed and phase, without the training's base-velocity disturbance, identical
  for every space), one noisy step, then the feet are recorded. The displacement from the
  noise-free step from the same state is reported too (it isolates the noise's effect).
* ``episode``: training's initial conditions (random speed, phase, base-velocity
  disturbance), a fresh noise action every step until the fall (base < 0.6 m) or the
  150-step horizon. Feet are recorded from the observation *after* each step; the step
  that ends an episode is not recorded (the environment has already reset that
  simulation, so its observation is the next episode's first).

Coverage per panel and foot: the area of occupied 1 cm × 1 cm cells in the
forward–vertical (x–z) plane and the 5–95 % range per axis; the panel value is the mean
over the two feet; ratios task ÷ joint per scenario.

    python analysis/noise_coverage.py                       # 50,000 samples per scenario
    python analysis/noise_coverage.py --samples 500 --reference standing --out /tmp/nc
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import dataclass

import numpy as np
import pandas as pd
from tqdm import tqdm

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from analysis.common import AnalysisError, cli, make_env, out_dir, save_figure, train_config, write_json  # noqa: E402
from tsloco.env.observation import OBS_SLICES  # noqa: E402
from tsloco.robot.state import pelvis_tilt_deg  # noqa: E402

FEET = OBS_SLICES["feet_pos"]  # L x y z, R x y z (heading frame)
QUAT = OBS_SLICES["base_quat"]  # w x y z
SCENARIOS = ("single_step", "episode")
AXES = ("x", "y", "z")
DEFAULT_VARIANTS = ("task:-2.5", "joint:-1.5", "joint:-1.0")


# --- coverage measures -----------------------------------------------------------------------
def occupied_area(a: np.ndarray, b: np.ndarray, cell: float = 0.01) -> float:
    """Area (m²) of the distinct ``cell`` × ``cell`` grid cells holding at least one point (a, b)."""
    a, b = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
    if a.shape != b.shape:
        raise ValueError("occupied_area: a and b must have the same length")
    if not cell > 0:
        raise ValueError("occupied_area: cell must be > 0")
    ok = np.isfinite(a) & np.isfinite(b)
    if not ok.any():
        return 0.0
    ij = np.floor(np.column_stack([a[ok], b[ok]]) / cell).astype(np.int64)
    return float(len(np.unique(ij, axis=0)) * cell * cell)


def range_5_95(v: np.ndarray) -> float:
    """Width of the central 90 % (5th to 95th percentile) of ``v``."""
    v = np.asarray(v, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return float("nan")
    lo, hi = np.percentile(v, [5.0, 95.0])
    return float(hi - lo)


def foot_coverage(df: pd.DataFrame, cell: float) -> dict:
    """Coverage of one foot's samples (columns x, y, z): x–z cell area (cm²) and 5–95 % ranges (m)."""
    return {"area_xz_cm2": occupied_area(df["x"], df["z"], cell) * 1e4,
            **{f"range_{ax}_m": range_5_95(df[ax]) for ax in AXES}}


def _record(obs: np.ndarray) -> np.ndarray:
    """Per env: feet (6) and pelvis tilt (deg) from an observation batch."""
    return np.column_stack([obs[:, FEET], pelvis_tilt_deg(obs[:, QUAT])])


# --- sampling -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Variant:
    space: str
    log_std: float

    @property
    def key(self) -> str:
        return f"{self.space}({self.log_std:g})"

    @property
    def label(self) -> str:
        if self.log_std == -np.inf:
            return f"{self.space} space, no noise (a = 0, control)"
        return f"{self.space} space, log σ = {self.log_std:g} (σ = {np.exp(self.log_std):.3f})"


def parse_variant(text: str) -> Variant:
    try:
        space, ls = text.split(":")
        ls = float(ls)
    except ValueError:
        raise AnalysisError(f"--variants: expected SPACE:LOG_STD like task:-2.5, got {text!r}") from None
    from tsloco.sim.batch import ACTIONS

    if space not in ACTIONS:
        raise AnalysisError(f"--variants: unknown action space {space!r}; valid: {', '.join(ACTIONS)}")
    if np.isnan(ls) or ls == np.inf:
        raise AnalysisError(f"--variants: log σ must be a number or -inf (no noise), got {text!r}")
    return Variant(space, ls)


def initial_states(n: int, speed_range, seed: int) -> pd.DataFrame:
    """The single-step scenario's initial states: ``n`` (speed, phase) pairs, uniform at random."""
    rng = np.random.default_rng(seed)
    lo, hi = speed_range
    return pd.DataFrame({"speed": rng.uniform(lo, hi, n), "phase": rng.uniform(0.0, 1.0, n)})


def single_step(env, sigma: float, samples: int, states: pd.DataFrame, rng, bar=None):
    """Feet and tilt after one noisy step from each of ``states`` in turn:
    (records (n, 7), state index (n,), feet after a zero-action step from each state (K, 6))."""
    n_env, k = env.num_envs, len(states)
    speeds, phases = states["speed"].to_numpy(), states["phase"].to_numpy()
    nominal = np.empty((k, 6))  # feet after a zero-action step from each state
    for start in range(0, k, n_env):
        sel = (start + np.arange(n_env)) % k
        env.reset_all(speeds=speeds[sel], phases=phases[sel])
        obs, *_ = env.step_numpy(np.zeros((n_env, env.num_actions)))
        nominal[sel[: min(n_env, k - start)]] = obs[: min(n_env, k - start), FEET]
    feet, index, start = [], [], 0
    count = 0
    while count < samples:
        sel = (start + np.arange(n_env)) % k
        start += n_env
        env.reset_all(speeds=speeds[sel], phases=phases[sel])
        obs, _, term, tout, _ = env.step_numpy(rng.normal(0.0, sigma, (n_env, env.num_actions)))
        ok = ~(term | tout)
        take = np.where(ok)[0][: samples - count]
        feet.append(_record(obs[take]))
        index.append(sel[take])
        count += len(take)
        if bar is not None:
            bar.update(len(take))
    return np.concatenate(feet), np.concatenate(index), nominal


def episodes(env, sigma: float, samples: int, rng, bar=None):
    """Feet and tilt after every step of noisy episodes: (records (n, 7), episode id (n,), step (n,), stats)."""
    n_env = env.num_envs
    env.reset_all()
    steps = np.zeros(n_env, int)
    ep = np.arange(n_env)
    next_ep = n_env
    feet, ep_ids, step_ids, lengths, falls = [], [], [], [], 0
    count = 0
    while count < samples:
        obs, _, term, tout, _ = env.step_numpy(rng.normal(0.0, sigma, (n_env, env.num_actions)))
        steps += 1
        done = term | tout
        take = np.where(~done)[0][: samples - count]
        feet.append(_record(obs[take]))
        ep_ids.append(ep[take])
        step_ids.append(steps[take].copy())
        count += len(take)
        if bar is not None:
            bar.update(len(take))
        for e in np.where(done)[0]:
            lengths.append(int(steps[e]))
            falls += int(term[e])
            steps[e], ep[e] = 0, next_ep
            next_ep += 1
    stats = {"episodes_completed": len(lengths),
             "mean_episode_length": float(np.mean(lengths)) if lengths else float("nan"),
             "fall_fraction": falls / len(lengths) if lengths else float("nan")}
    return np.concatenate(feet), np.concatenate(ep_ids), np.concatenate(step_ids), stats


def _rows(variant: Variant, scenario: str, feet: np.ndarray, episode: np.ndarray, step: np.ndarray) -> pd.DataFrame:
    n = len(feet)
    parts = []
    for f, off in (("l", 0), ("r", 3)):
        parts.append(pd.DataFrame({"space": variant.space, "log_std": variant.log_std, "scenario": scenario,
                                   "foot": f, "x": feet[:, off], "y": feet[:, off + 1], "z": feet[:, off + 2],
                                   "tilt_deg": feet[:, 6], "sample": np.arange(n), "episode": episode,
                                   "step": step}))
    return pd.concat(parts, ignore_index=True)


def collect(variants, samples: int, states: pd.DataFrame, reference: str, num_envs: int, workers, seed: int):
    """All samples (long table) and per-panel episode statistics."""
    frames, stats = [], {}
    wk = "null" if workers is None else str(workers)
    for vi, v in enumerate(variants):
        base = [f"action={v.space}", f"reference={reference}", f"env.num_envs={num_envs}", f"env.workers={wk}"]
        sigma = float(np.exp(v.log_std))
        rng = np.random.default_rng([seed, vi])
        env, _ = make_env(base + ["env.init_base_vel_std=[0,0,0,0,0,0]"], seed=seed)
        with tqdm(total=samples, desc=f"{v.key} single step", unit="sample", dynamic_ncols=True) as bar:
            feet, idx, nominal = single_step(env, sigma, samples, states, rng, bar)
        disp = feet[:, :6] - nominal[idx]
        frames.append(_rows(v, "single_step", feet, idx, np.ones(len(feet), int)))
        stats[(v.key, "single_step")] = {
            "episodes_completed": None, "mean_episode_length": None, "fall_fraction": None,
            "displacement_std_m": {f"{f}_{ax}": float(np.std(disp[:, 3 * j + a]))
                                   for j, f in enumerate("lr") for a, ax in enumerate(AXES)}}
        env, _ = make_env(base, seed=seed)
        with tqdm(total=samples, desc=f"{v.key} episodes", unit="sample", dynamic_ncols=True) as bar:
            feet, ep, st, s = episodes(env, sigma, samples, rng, bar)
        frames.append(_rows(v, "episode", feet, ep, st))
        stats[(v.key, "episode")] = s
    return pd.concat(frames, ignore_index=True), stats


# --- numbers ------------------------------------------------------------------------------
def summarize(df: pd.DataFrame, variants, stats: dict, cell: float, upright_tilt: float = 30.0) -> dict:
    """Per panel (variant × scenario): coverage per foot and its mean over feet; the same area for the
    *upright* samples only (pelvis tilt ≤ ``upright_tilt`` deg); task ÷ joint ratios."""
    panels = []
    for v in variants:
        for sc in SCENARIOS:
            sub = df[(df.space == v.space) & (df.log_std == v.log_std) & (df.scenario == sc)]
            feet = {f: foot_coverage(sub[sub.foot == f], cell) for f in ("l", "r")}
            mean = {k: float(np.mean([feet[f][k] for f in feet])) for k in feet["l"]}
            up = sub[sub.tilt_deg <= upright_tilt]
            upright = {"upright_fraction": float(len(up) / len(sub)) if len(sub) else float("nan"),
                       "upright_area_xz_cm2": float(np.mean([occupied_area(up.x[up.foot == f], up.z[up.foot == f],
                                                                           cell) * 1e4 for f in ("l", "r")])),
                       "tilt_deg_median": float(sub.tilt_deg.median()),
                       "tilt_deg_95": float(sub.tilt_deg.quantile(0.95))}
            panels.append({"variant": v.key, "space": v.space, "log_std": v.log_std, "scenario": sc,
                           "samples": int(sub["sample"].nunique()), **stats[(v.key, sc)], **mean, **upright,
                           "feet": feet})
    by = {(p["variant"], p["scenario"]): p for p in panels}
    ratios = {}
    for t in (v for v in variants if v.space != "joint"):  # task space, and task residuals through IK
        for j in (v for v in variants if v.space == "joint" and np.isinf(v.log_std) == np.isinf(t.log_std)):
            ratios[f"{t.key}/{j.key}"] = {
                sc: {k: by[(t.key, sc)][k] / by[(j.key, sc)][k] if by[(j.key, sc)][k] else float("nan")
                     for k in ("area_xz_cm2", "range_x_m", "range_y_m", "range_z_m", "upright_area_xz_cm2")}
                for sc in SCENARIOS}
    return {"panels": panels, "ratios": ratios, "upright_tilt_deg": upright_tilt}


# --- figure -------------------------------------------------------------------------------
def plot(df: pd.DataFrame, variants, summary: dict, path: str, max_points: int = 20000, seed: int = 0) -> str:
    import matplotlib.pyplot as plt

    planes = (("x", "z", "forward x (m)", "vertical z (m)"), ("x", "y", "forward x (m)", "lateral y (m)"))
    by = {(p["variant"], p["scenario"]): p for p in summary["panels"]}
    fig, axes = plt.subplots(len(variants), 4, figsize=(18, 3.9 * len(variants)), squeeze=False)
    rng = np.random.default_rng(seed)
    lims = {ax: (df[ax].quantile(0.0005) - 0.03, df[ax].quantile(0.9995) + 0.03) for ax in AXES}
    for r, v in enumerate(variants):
        for c, (sc, (h, vert, hl, vl)) in enumerate((s, p) for s in SCENARIOS for p in planes):
            ax = axes[r, c]
            sub = df[(df.space == v.space) & (df.log_std == v.log_std) & (df.scenario == sc)]
            for foot, color, name in (("l", "tab:blue", "left foot"), ("r", "tab:orange", "right foot")):
                pts = sub[sub.foot == foot]
                if len(pts) > max_points:
                    pts = pts.iloc[rng.choice(len(pts), max_points, replace=False)]
                alpha = float(np.clip(1500.0 / max(len(pts), 1), 0.02, 0.5))
                ax.scatter(pts[h], pts[vert], s=1, alpha=alpha, color=color, rasterized=True, label=name)
            p = by[(v.key, sc)]
            text = f"x–z area {p['area_xz_cm2']:.0f} cm² / foot" if vert == "z" else \
                f"5–95 %: x {p['range_x_m'] * 100:.1f} cm, y {p['range_y_m'] * 100:.1f} cm"
            if sc == "episode":
                el = p.get("mean_episode_length")
                text += f"\nmean episode {el:.0f} steps" if el == el else "\nno episode ended yet"
                text += (f"\npelvis tilt > {summary['upright_tilt_deg']:g}° in "
                         f"{1 - p['upright_fraction']:.0%} of samples")
            ax.text(0.02, 0.98, text, transform=ax.transAxes, va="top", fontsize=8,
                    bbox=dict(facecolor="white", alpha=0.8, lw=0))
            ax.set(xlim=lims[h], ylim=lims[vert], xlabel=hl, ylabel=vl,
                   title=f"{v.label}\n{sc.replace('_', ' ')}, {hl.split()[0]}–{vl.split()[0]} plane")
            ax.title.set_fontsize(9)
            if r == 0 and c == 0:
                leg = ax.legend(loc="lower right", fontsize=8, markerscale=8)
                for lh in leg.legend_handles:
                    lh.set_alpha(1)
    fig.suptitle("Feet positions relative to the pelvis (heading frame) under zero-mean Gaussian residual "
                 "actions\n(single step from a fixed set of reference states; whole episodes of random actions "
                 "until fall or 150 steps)", fontsize=11)
    fig.tight_layout()
    return save_figure(fig, path)


# --- command line -------------------------------------------------------------------------
def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--samples", type=int, default=50000, help="samples (policy steps) per scenario and variant")
    p.add_argument("--variants", nargs="+", default=list(DEFAULT_VARIANTS), metavar="SPACE:LOG_STD",
                   help="action spaces and their log σ (default: task:-2.5 joint:-1.5 joint:-1.0)")
    p.add_argument("--reference", default="default", help="reference library config group (default: walking)")
    p.add_argument("--init-states", type=int, default=10, help="initial states of the single-step scenario")
    p.add_argument("--num-envs", type=int, default=32, help="parallel simulations")
    p.add_argument("--workers", type=int, default=None, help="threads stepping them (default: all cores)")
    p.add_argument("--cell", type=float, default=0.01, help="coverage cell size (m)")
    p.add_argument("--upright-tilt", type=float, default=30.0,
                   help="pelvis tilt (deg) up to which a sample counts as upright (secondary coverage number)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None, help="output directory (default outputs/figures/noise_coverage)")
    a = p.parse_args(argv)
    for name in ("samples", "init_states", "num_envs"):
        if getattr(a, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be >= 1")
    if a.workers is not None and a.workers < 1:
        p.error("--workers must be >= 1")
    if not a.cell > 0:
        p.error("--cell must be > 0")
    return a


def run(a) -> dict:
    t0 = time.time()
    variants = [parse_variant(v) for v in a.variants]
    if len(set(variants)) != len(variants):
        raise AnalysisError("--variants: duplicate entries")
    out = out_dir(a.out, "noise_coverage")
    cfg = train_config([f"reference={a.reference}"])
    states = initial_states(a.init_states, tuple(cfg.env.speed_range), a.seed)
    df, stats = collect(variants, a.samples, states, a.reference, a.num_envs, a.workers, a.seed)
    summary = summarize(df, variants, stats, a.cell, a.upright_tilt)
    for c in ("space", "scenario", "foot"):
        df[c] = df[c].astype("category")
    df.to_parquet(os.path.join(out, "noise_samples.parquet"), index=False)
    flat = pd.DataFrame([{**{k: v for k, v in p.items() if k not in ("feet", "displacement_std_m")},
                          "foot": f, **vals} for p in summary["panels"] for f, vals in p["feet"].items()])
    flat.to_csv(os.path.join(out, "noise_coverage.csv"), index=False)
    fig = plot(df, variants, summary, os.path.join(out, "noise_coverage.png"), seed=a.seed)
    result = {"samples_per_scenario": a.samples, "cell_m": a.cell, "reference": a.reference, "seed": a.seed,
              "num_envs": a.num_envs, "initial_states": states.to_dict("records"),
              "sample_definition": "both feet after one 40 Hz policy step, relative to the pelvis, heading frame "
                                   "(obs[39:45], after the step; the step ending an episode is not recorded)",
              **summary, "wall_time_s": round(time.time() - t0, 1), "figure": fig}
    write_json(result, os.path.join(out, "noise_coverage.json"))
    return result


def print_summary(res: dict) -> None:
    up = res["upright_tilt_deg"]
    print(f"{'variant':<12} {'scenario':<12} {'area cm²':>9} {'x 5-95 m':>8} {'y 5-95 m':>8} {'z 5-95 m':>8} "
          f"{'upright':>7} {'area≤' + format(up, 'g') + '° cm²':>14} {'tilt med':>8} {'ep len':>7}")
    for p in res["panels"]:
        el = p.get("mean_episode_length")
        print(f"{p['variant']:<12} {p['scenario']:<12} {p['area_xz_cm2']:9.1f} {p['range_x_m']:8.3f} "
              f"{p['range_y_m']:8.3f} {p['range_z_m']:8.3f} {p['upright_fraction']:7.2f} "
              f"{p['upright_area_xz_cm2']:14.1f} {p['tilt_deg_median']:8.1f} {'' if el is None else f'{el:7.1f}'}")
        if p.get("displacement_std_m"):
            d = p["displacement_std_m"]
            print("    single-step displacement std (mm): " + ", ".join(f"{k} {v * 1e3:.1f}" for k, v in d.items()))
    for k, r in res["ratios"].items():
        print(f"{k}: " + "; ".join(f"{sc}: area ×{v['area_xz_cm2']:.2f}, x ×{v['range_x_m']:.2f}, "
                                    f"y ×{v['range_y_m']:.2f}, z ×{v['range_z_m']:.2f}, "
                                    f"upright area ×{v['upright_area_xz_cm2']:.2f}" for sc, v in r.items()))
    print(f"wall time {res['wall_time_s']:.0f} s")


def main(argv=None) -> dict:
    return cli(parse_args, run, print_summary, argv)


if __name__ == "__main__":
    main()
