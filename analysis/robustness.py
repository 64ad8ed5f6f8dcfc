"""Robustness to pushes: a perturbation sweep for any policy.

Each policy (``--policy pretrained:task``, a run directory or ``.pt``, or ``zero`` = the
controller with zero residuals in ``--action`` space; repeat ``--policy`` to compare)
walks at each commanded speed and gets one push on the pelvis (``tsloco.eval``'s
``perturb.*`` options, :mod:`tsloco.eval.perturb`) for every magnitude × direction ×
initial gait phase of the sweep. Episodes start from the same initial states as
``tsloco.eval`` (``--seed``); the push starts at ``--push-time`` and lasts
``--duration`` (whole 25 ms policy steps), its direction in the robot's heading frame.

Per episode: whether it fell (the training termination: pelvis below 0.6 m or, if the
run was trained with it, tilted past ``env.max_tilt_deg``), the gait phase when the push
began, the peak sideways and forward pelvis speed change, the time to recover (from the
push's end until the 0.5 s mean forward speed is back within ``--tol`` of the command
for the rest of the episode; empty if it fell or never did) and the mean |v − cmd| after
the push. Written: ``episodes.csv``, ``summary.csv`` (per policy, magnitude, direction:
survival, median recovery, speed error), ``robustness.json`` and ``robustness.png``
(survival heatmap, magnitude × direction, one panel per policy).

``--vary KEY=V1,V2,...`` repeats the sweep for each value of one setting that an evaluation
applies to any policy: the simulator (``sim.*``, e.g. the actuator delay
``--vary sim.actuator.delay_ticks=0,6,12``, 0–6 ms at 2 kHz) or the evaluation's own
``init_noise``, ``init_joint_vel``, ``stochastic``, or ``randomize`` (``--vary
randomize=none,dynamics``: the nominal simulator, then every episode's masses, damping,
floor friction and actuator delay drawn as in training, from ``--seed``; a trained
policy's env, gains and reward are its run's), or one ``randomize.*`` key. Values split at commas outside brackets;
``summary.csv`` then has a row per value and ``robustness_vary.png`` draws survival against it, one line per push
magnitude. ``--set KEY=VALUE`` (repeatable, the same keys) applies to every episode of the sweep: the sensor-noise
sweep is ``--set randomize=sensors --vary randomize.obs_noise_scale=0,1,2,4`` (tsloco/env/sensors.py).

Each episode set's rollouts (``evals/<tag>/``) are reused when that directory's ``sweep_key.json`` shows the
same checkpoint file (its SHA-1), settings, speeds, length and seed, unless ``--fresh``: a sweep over more policies or
values evaluates only what is new. Evaluate afresh after changing the simulator or a controller.

Survival comes with its 95 % binomial confidence interval (Clopper–Pearson, ``scipy.stats.binomtest``):
``survival_lo``, ``survival_hi`` in ``summary.csv``.

    python analysis/robustness.py --policy pretrained:task --policy pretrained:joint
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys

import numpy as np
import pandas as pd

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from analysis.common import AnalysisError, cli, out_dir, parse_floats, save_figure, to_heading, write_json  # noqa: E402

DIRECTIONS = {"forward": (1.0, 0.0), "backward": (-1.0, 0.0), "left": (0.0, 1.0), "right": (0.0, -1.0)}
VARY_EVAL_KEYS = ("init_noise", "init_joint_vel", "stochastic", "randomize")


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n")[-1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", action="append", required=True,
                   help="pretrained:NAME, a run directory or .pt, or zero (repeat to compare policies)")
    p.add_argument("--action", default="task", help="action space of --policy zero (task, joint, task_ik)")
    p.add_argument("--speeds", default="0.5,1.0,1.5", help="commanded speeds, m/s (default 0.5,1.0,1.5)")
    p.add_argument("--forces", default="0,100,200,300", help="push magnitudes, N (default 0,100,200,300)")
    p.add_argument("--directions", default="forward,backward,left,right",
                   help=f"push directions in the heading frame, of {', '.join(DIRECTIONS)}")
    p.add_argument("--phases", default="0,0.25,0.5,0.75", help="initial gait phases, one episode each")
    p.add_argument("--push-time", type=float, default=1.5, help="s after the start (default 1.5)")
    p.add_argument("--duration", type=float, default=0.1, help="push duration, s (default 0.1)")
    p.add_argument("--seconds", type=float, default=5.0, help="episode length, s (default 5)")
    p.add_argument("--tol", type=float, default=0.15, help="recovered: |v - cmd| within this, m/s (default 0.15)")
    p.add_argument("--vary", default=None, metavar="KEY=V1,V2,...",
                   help="repeat the sweep for each value of one tsloco.eval setting (e.g. sim.actuator.delay_ticks=0,6,12, "
                        "randomize.obs_noise_scale=0,1,2,4)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="fixed",
                   help="an evaluation setting for every episode, of --vary's keys (e.g. randomize=sensors); repeatable")
    p.add_argument("--seed", type=int, default=0, help="initial-state seed, as tsloco.eval's")
    p.add_argument("--workers", type=int, default=1, help="threads stepping the simulations")
    p.add_argument("--fresh", action="store_true", help="evaluate every episode set again, even one already in --out")
    p.add_argument("--out", default=None, help="output folder (default outputs/figures/robustness)")
    return p.parse_args(argv)


def _sweep(a):
    speeds, forces, phases = (parse_floats(getattr(a, k), f"--{k}") for k in ("speeds", "forces", "phases"))
    dirs = [d.strip() for d in a.directions.split(",") if d.strip()]
    bad = [d for d in dirs if d not in DIRECTIONS]
    if bad or not dirs:
        raise AnalysisError(f"--directions: unknown {bad}; valid: {', '.join(DIRECTIONS)}")
    if any(f < 0 for f in forces) or any(not 0 <= p < 1 for p in phases):
        raise AnalysisError("--forces must be >= 0 and --phases in [0, 1)")
    if not a.push_time + a.duration < a.seconds:
        raise AnalysisError("--push-time + --duration must end before --seconds")
    # a zero force has no direction: one episode set for it
    pushes = [(f, d) for f in forces for d in (dirs if f > 0 else ["none"])]
    for item in a.fixed:
        key, eq, value = item.partition("=")
        if not eq or not value.strip():
            raise AnalysisError(f"--set: expected KEY=VALUE, got {item!r}")
        _check_key(key.strip(), "--set")
    return speeds, pushes, phases, _vary(a.vary)


def _check_key(key: str, flag: str) -> None:
    if not (key.startswith(("sim.", "randomize.")) or key in VARY_EVAL_KEYS):
        raise AnalysisError(f"{flag} {key}: only sim.*, randomize.* and {', '.join(VARY_EVAL_KEYS)} apply to every "
                            "policy (a trained policy's env, gains and reward are its run's)")


def _vary(text: str | None) -> tuple[str | None, list[str]]:
    """``KEY=V1,V2`` as (KEY, [V1, V2]); commas inside brackets belong to a value."""
    if not text:
        return None, [None]
    key, eq, values = text.partition("=")
    out, depth, cur = [], 0, ""
    for ch in values:
        if ch in "[(":
            depth += 1
        elif ch in "])":
            depth -= 1
        if ch == "," and depth == 0:
            out.append(cur)
            cur = ""
        else:
            cur += ch
    out.append(cur)
    out = [v.strip() for v in out if v.strip()]
    key = key.strip()
    if not eq or not out:
        raise AnalysisError(f"--vary: expected KEY=V1,V2,..., got {text!r}")
    _check_key(key, "--vary")
    return key, out


def survival_ci(survived, episodes, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Clopper–Pearson (exact binomial) intervals of survival, per row: (low, high)."""
    from scipy.stats import binomtest

    cis = [binomtest(int(k), int(n)).proportion_ci(level, method="exact") for k, n in zip(survived, episodes)]
    return np.array([c.low for c in cis]), np.array([c.high for c in cis])


def episode_metrics(df: pd.DataFrame, tol: float, push_start: float, push_end: float) -> pd.DataFrame:
    """One row per episode of a rollout table with its push: fell, phase at the push,
    speed changes, recovery time and speed error after the push."""
    from tsloco.eval.perturb import STEP_DT

    rows = []
    for ep, g in df.groupby("episode", sort=True):
        t = g["t"].to_numpy()
        fwd, side = to_heading(g, "base_vx", "base_vy")
        cmd = float(g["cmd_vx"].iloc[0])
        pushed = (g[["push_x", "push_y", "push_z"]].abs().sum(axis=1) > 0).to_numpy()
        start = int(np.argmax(pushed)) if pushed.any() else int(np.searchsorted(t, push_start - 1e-9))
        fell = bool(g["terminated"].any())
        after = t >= push_end
        mean_fwd = pd.Series(fwd).rolling(round(0.5 / STEP_DT), min_periods=1).mean().to_numpy()
        off = np.abs(mean_fwd - cmd) > tol
        recover = np.nan
        if not fell and after.any():
            late_off = np.nonzero(off & after)[0]
            first_ok = (late_off[-1] + 1) if len(late_off) else int(np.argmax(after))
            if first_ok < len(t):
                recover = max(0.0, float(t[first_ok] - push_end))
        base = slice(max(0, start - 4), max(start, 1))  # the 4 steps before the push
        rows.append({"episode": int(ep), "cmd_vx": cmd, "fell": fell, "fell_at_s": float(t[-1]) if fell else np.nan,
                     "phase_at_push": float(g["phase"].iloc[min(start, len(g) - 1)]),
                     "peak_side_speed": float(np.max(np.abs(side[start:] - side[base].mean()))) if start < len(t)
                     else np.nan,
                     "peak_forward_change": float(np.max(np.abs(fwd[start:] - fwd[base].mean()))) if start < len(t)
                     else np.nan,
                     "recover_s": recover,
                     "speed_error_after": float(np.mean(np.abs(fwd[after] - cmd))) if after.any() else np.nan})
    return pd.DataFrame(rows)


def _policy_spec(value: str, action: str) -> dict:
    if value == "zero":
        return {"label": f"zero ({action})", "checkpoint": None, "policy": "zero", "overrides": [f"action={action}"]}
    from tsloco.runs import CheckpointError, open_run

    try:
        run = open_run(value)
    except CheckpointError as exc:
        raise AnalysisError(f"--policy {value}: {exc}") from None
    label = value if value.startswith("pretrained:") else os.path.basename(run.run_dir)
    with open(run.checkpoint, "rb") as f:
        sha = hashlib.sha1(f.read()).hexdigest()
    return {"label": label, "checkpoint": value, "policy": "checkpoint", "overrides": [], "sha1": sha}


def _evaluate(spec: dict, overrides: list[str], speeds, a, where: str) -> pd.DataFrame:
    """One episode set's rollout table: ``where``'s, if its ``sweep_key.json`` matches, else evaluated there."""
    from tsloco.eval import EvalError, run_eval
    from tsloco.provenance import git_sha

    key = {"policy": spec["policy"], "checkpoint_sha1": spec.get("sha1"),
           "overrides": [o for o in overrides if not o.startswith("workers=")],  # threads change no episode
           "speeds": [float(v) for v in speeds], "seconds": float(a.seconds), "seed": int(a.seed)}
    key_path, table = os.path.join(where, "sweep_key.json"), os.path.join(where, "rollouts.parquet")
    if not a.fresh and os.path.isfile(key_path) and os.path.isfile(table):
        with open(key_path) as f:
            if {k: v for k, v in json.load(f).items() if k in key} == key:
                return pd.read_parquet(table)
    try:
        df, _ = run_eval(checkpoint=spec["checkpoint"], policy=spec["policy"], speeds=speeds, seconds=a.seconds,
                         seed=a.seed, rerun=False, out_dir=where, overrides=overrides)
    except EvalError as exc:
        raise AnalysisError(str(exc)) from None
    write_json({**key, "code": git_sha()}, key_path)
    return df


def run(a):
    from tqdm import tqdm

    from tsloco.eval.perturb import STEP_DT, Push

    speeds, pushes, phases, (vary_key, vary_values) = _sweep(a)
    specs = [_policy_spec(p, a.action) for p in a.policy]
    out = out_dir(a.out, "robustness")
    window = Push((1.0, 0.0, 0.0), a.push_time, a.duration)  # the steps every push of the sweep acts on
    push_start = window.first_step * STEP_DT
    push_end = push_start + window.n_steps * STEP_DT
    rows = []
    jobs = [(s, v, f, d, ph) for s in specs for v in vary_values for f, d in pushes for ph in phases]
    for spec, value, force, direction, phase in tqdm(jobs, desc="robustness", unit="eval"):
        ux, uy = DIRECTIONS.get(direction, (0.0, 0.0))
        ov = [*spec["overrides"], f"phase={phase}", f"perturb.push_force=[{force * ux},{force * uy},0.0]",
              f"perturb.push_time={a.push_time}", f"perturb.push_duration={a.duration}", f"workers={a.workers}",
              "log.progress=false", *a.fixed, *([f"{vary_key}={value}"] if vary_key else [])]
        tag = f"{spec['label'].replace(':', '_').replace(' ', '_')}_f{force:g}_{direction}_p{phase:g}"
        if vary_key:
            tag += f"_v{vary_values.index(value)}"  # the value's place in --vary
        df = _evaluate(spec, ov, speeds, a, os.path.join(out, "evals", tag))
        m = episode_metrics(df, a.tol, push_start, push_end)
        rows.append(m.assign(policy=spec["label"], vary=vary_key or "", value=value or "", force_N=force,
                             direction=direction, phase0=phase,
                             impulse_Ns=force * window.n_steps * STEP_DT))
    eps = pd.concat(rows, ignore_index=True)
    eps.to_csv(os.path.join(out, "episodes.csv"), index=False)
    summary = (eps.groupby(["policy", "vary", "value", "force_N", "direction"], sort=False)
               .agg(episodes=("fell", "size"), falls=("fell", "sum"), recover_s_median=("recover_s", "median"),
                    speed_error_after=("speed_error_after", "mean"), peak_side_speed=("peak_side_speed", "mean"))
               .reset_index())
    summary["survival"] = 1.0 - summary["falls"] / summary["episodes"]
    summary["survival_lo"], summary["survival_hi"] = survival_ci(summary["episodes"] - summary["falls"],
                                                                 summary["episodes"])
    summary.to_csv(os.path.join(out, "summary.csv"), index=False)
    doc = {"options": {k: getattr(a, k) for k in ("policy", "action", "speeds", "forces", "directions", "phases",
                                                   "push_time", "duration", "seconds", "tol", "seed", "vary",
                                                   "fixed", "fresh")},
           "push_end_s": float(push_end), "summary": summary.to_dict(orient="records")}
    write_json(doc, os.path.join(out, "robustness.json"))
    labels = [s["label"] for s in specs]
    first = summary[summary["value"] == summary["value"].iloc[0]]  # the heatmap: the first value of --vary
    _figure(first, labels, os.path.join(out, "robustness.png"))
    if vary_key:
        _vary_figure(summary, labels, vary_key, vary_values, os.path.join(out, "robustness_vary.png"))
    return {"out": out, "summary": summary}


def _figure(summary: pd.DataFrame, labels: list[str], path: str) -> str:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(labels), figsize=(4.6 * len(labels), 3.6), squeeze=False)
    for ax, label in zip(axes[0], labels):
        s = summary[summary["policy"] == label]
        forces = sorted(s["force_N"].unique())
        dirs = [d for d in [*DIRECTIONS, "none"] if d in set(s["direction"])]
        grid = np.full((len(forces), len(dirs)), np.nan)
        for _, r in s.iterrows():
            grid[forces.index(r["force_N"]), dirs.index(r["direction"])] = r["survival"]
        im = ax.imshow(grid, vmin=0, vmax=1, cmap="RdYlGn", origin="lower", aspect="auto")
        for i in range(len(forces)):
            for j in range(len(dirs)):
                if np.isfinite(grid[i, j]):
                    ax.text(j, i, f"{grid[i, j]:.0%}", ha="center", va="center", fontsize=8)
        ax.set_xticks(range(len(dirs)), dirs, rotation=30)
        ax.set_yticks(range(len(forces)), [f"{f:g}" for f in forces])
        ax.set(title=label, xlabel="push direction (heading frame)")
    axes[0][0].set_ylabel("push force (N)")
    fig.colorbar(im, ax=axes[0].tolist(), label="survival")
    return save_figure(fig, path)


def _vary_figure(summary: pd.DataFrame, labels, key: str, values: list[str], path: str) -> str:
    """Survival against the varied setting, one line per push magnitude (all directions pooled)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(labels), figsize=(4.2 * len(labels), 3.2), squeeze=False, sharey=True)
    for ax, label in zip(axes[0], labels):
        s = summary[summary["policy"] == label]
        for force, g in s.groupby("force_N", sort=True):
            pooled = g.groupby("value", sort=False)[["falls", "episodes"]].sum()
            pooled = pooled.reindex(values)
            ax.plot(range(len(values)), 1 - pooled["falls"] / pooled["episodes"], "o-", label=f"{force:g} N")
        ax.set_xticks(range(len(values)), values, rotation=20, fontsize=7)
        ax.set(title=label, xlabel=key, ylabel="survival", ylim=(-0.05, 1.05))
        ax.legend(fontsize=7)
    return save_figure(fig, path)


def report(res):
    s = res["summary"]
    with pd.option_context("display.width", 160):
        print(s[["policy", "vary", "value", "force_N", "direction", "episodes", "falls", "survival", "survival_lo",
                 "survival_hi", "recover_s_median", "speed_error_after"]].to_string(index=False))
    print(f"-> {res['out']}")


def main(argv=None):
    return cli(parse_args, run, report, argv)


if __name__ == "__main__":
    main()
