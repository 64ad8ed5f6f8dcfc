"""Why and when episodes end: a policy (or zero residuals) from the training initial states.

Diagnosis for the walking work (paper, "RL problem": termination, initial states).
``N`` simulations start as in training (commanded speed uniform in
``env.speed_range``, random phase, the base-velocity disturbance) and run the policy's
mean action until their first episode ends. Per episode: its length, how it ended
(``time_out``, ``height`` — pelvis below ``env.fall_height`` —, ``tilt`` —
``env.max_tilt_deg`` —, ``diverged``, ``nan_action``), the first step and the share of
steps with the pelvis tilted more than ``--tilt`` degrees, the largest tilt, and
whether the legs touched each other (a left-leg geom in contact with a right-leg one,
sampled at the end of each policy step: simulator-side, for diagnosis only).

    python analysis/episode_ends.py --policy zero --action task              # the controller alone
    python analysis/episode_ends.py --policy zero --action task --frame heading
    python analysis/episode_ends.py --policy outputs/runs/<run> --episodes 64
    python analysis/episode_ends.py --policy pretrained:task

Writes ``episodes.csv`` (one row per episode) and ``summary.json`` to ``--out``
(default ``outputs/figures/episode_ends/<label>``) and prints the summary by speed
and by initial phase.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np
import pandas as pd

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from analysis.common import AnalysisError, cli, out_dir, train_config, write_json  # noqa: E402

CAUSES = ("time_out", "height", "tilt", "diverged", "nan_action")


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", default="zero", help="'zero', a training run (dir or .pt) or pretrained:<name>")
    p.add_argument("--action", choices=("task", "joint", "task_ik"), default="task",
                   help="action space for --policy zero")
    p.add_argument("--frame", choices=("pelvis", "heading"), default=None,
                   help="task-space frame for --policy zero (default: conf/action/task.yaml's)")
    p.add_argument("--override", action="append", default=[],
                   help="further training-config override (repeatable), e.g. env.max_tilt_deg=30 or, for a "
                        "trained policy, env.init_joint_vel=reference")
    p.add_argument("--episodes", type=int, default=40, help="episodes (simulations run in parallel)")
    p.add_argument("--tilt", type=float, default=30.0, help="tilt (deg) counted as 'tilted'")
    p.add_argument("--seed", type=int, default=123)
    p.add_argument("--out", default=None, help="output directory")
    a = p.parse_args(argv)
    if a.episodes < 1 or not 0 < a.tilt < 180:
        p.error("need --episodes >= 1 and 0 < --tilt < 180")
    return a


def build(a):
    """(environment with --episodes simulations, policy(obs) -> actions, label, configuration)."""
    from tsloco.config import ConfigError, make_env, validate

    run = None
    if a.policy == "zero":
        ov = [f"action={a.action}", *([f"action.frame={a.frame}"] if a.frame else []), *a.override]
        cfg = train_config(ov)
        label = f"zero_{a.action}" + (f"_{cfg.action.frame}" if a.action != "joint" else "")
    else:
        from tsloco.runs import CheckpointError, open_run

        try:
            run = open_run(a.policy)
        except CheckpointError as exc:
            raise AnalysisError(f"--policy: {exc}") from None
        from omegaconf import OmegaConf

        cfg = OmegaConf.merge(run.config_copy(), OmegaConf.from_dotlist(a.override))
        label = f"{os.path.basename(run.run_dir)}_it{run.iteration}"
    cfg.env.num_envs, cfg.env.workers = int(a.episodes), None
    try:
        validate(cfg)
    except ConfigError as exc:
        raise AnalysisError(f"invalid configuration: {exc}") from None
    env = make_env(cfg, seed=a.seed)
    if run is None:
        policy = lambda obs: np.zeros((len(obs), env.num_actions))  # noqa: E731
    else:
        from tsloco.eval.rollout import policy_fn

        policy = policy_fn(run.actor())
    return env, policy, label, cfg


def _leg_geoms(m) -> tuple[np.ndarray, np.ndarray]:
    """Masks of the geoms on the left and the right leg (bodies named left-… / right-…)."""
    left, right = np.zeros(m.ngeom, bool), np.zeros(m.ngeom, bool)
    for g in range(m.ngeom):
        b = m.geom_bodyid[g]
        while b > 0:
            name = m.body(b).name
            if name.startswith("left"):
                left[g] = True
                break
            if name.startswith("right"):
                right[g] = True
                break
            b = m.body_parentid[b]
    return left, right


def legs_touch(d, left: np.ndarray, right: np.ndarray) -> bool:
    for i in range(d.ncon):
        g1, g2 = d.contact.geom1[i], d.contact.geom2[i]
        if (left[g1] and right[g2]) or (right[g1] and left[g2]):
            return True
    return False


def run(a) -> dict:
    import torch

    env, policy, label, cfg = build(a)
    n, horizon = env.num_envs, env.max_episode_length
    left, right = _leg_geoms(env.loop.m)
    speed, phase = env.loop.speed.copy(), env.loop.phase.copy()
    alive = np.ones(n, bool)
    length, cause = np.zeros(n, int), np.array([""] * n, dtype=object)
    first_tilt, tilted, max_tilt = np.full(n, np.nan), np.zeros(n, int), env.tilt_deg()
    touched = np.zeros(n, bool)
    obs = env.observation_array()
    with torch.inference_mode():
        for t in range(horizon):
            obs, _, term, tout, info = env.step_numpy(policy(obs))
            tilt = env.tilt_deg()  # ended simulations are already reset: only the live ones count
            for e in np.where(alive)[0]:
                length[e] = t + 1
                if term[e] or tout[e]:
                    alive[e] = False
                    cause[e] = ("nan_action" if info["nan_action"][e] else "diverged" if info["diverged"][e]
                                else "height" if info["fell"][e] else "tilt" if info["tilted"][e] else "time_out")
                    continue
                max_tilt[e] = max(max_tilt[e], tilt[e])
                if tilt[e] > a.tilt:
                    tilted[e] += 1
                    if np.isnan(first_tilt[e]):
                        first_tilt[e] = t + 1
                touched[e] |= legs_touch(env.loop.datas[e], left, right)
            if not alive.any():
                break
    df = pd.DataFrame({"episode": np.arange(n), "cmd_vx": speed, "phase0": phase, "steps": length, "end": cause,
                       "first_tilt_step": first_tilt, "tilted_share": tilted / np.maximum(length, 1),
                       "max_tilt_deg": max_tilt, "legs_touched": touched})
    out = out_dir(a.out, os.path.join("episode_ends", label))
    df.to_csv(os.path.join(out, "episodes.csv"), index=False)

    def group(g):
        return {"episodes": len(g), "mean_steps": float(g["steps"].mean()),
                **{f"end_{c}": int((g["end"] == c).sum()) for c in CAUSES},
                "tilted_share": float(g["tilted"].sum() / g["steps"].sum()) if "tilted" in g else None,
                "legs_touched": int(g["legs_touched"].sum())}

    df["tilted"] = df["tilted_share"] * df["steps"]
    summary = {"label": label, "policy": a.policy, "action": str(cfg.action.name),
               "frame": str(cfg.action.get("frame", "heading")), "episodes": n, "horizon": horizon,
               "tilt_threshold_deg": a.tilt, "all": group(df),
               "median_first_tilt_step": float(np.nanmedian(first_tilt)) if np.isfinite(first_tilt).any() else None,
               "by_speed": {}, "by_phase": {}, "out": out}
    lo, hi = [float(v) for v in cfg.env.speed_range]
    edges = np.linspace(lo, hi, 5) if hi > lo else np.array([lo, lo + 1e-9])
    for i in range(len(edges) - 1):
        g = df[(df.cmd_vx >= edges[i]) & ((df.cmd_vx < edges[i + 1]) | (i == len(edges) - 2))]
        if len(g):
            summary["by_speed"][f"{edges[i]:.1f}-{edges[i + 1]:.1f}"] = group(g)
    for i in range(4):
        g = df[(df.phase0 >= i / 4) & (df.phase0 < (i + 1) / 4)]
        if len(g):
            summary["by_phase"][f"{i / 4:.2f}-{(i + 1) / 4:.2f}"] = group(g)
    write_json(summary, os.path.join(out, "summary.json"))
    return summary


def report(res: dict) -> None:
    a = res["all"]
    print(f"{res['label']}: {res['episodes']} episodes, mean {a['mean_steps']:.1f} of {res['horizon']} steps, "
          f"{a['tilted_share'] * 100:.0f} % of steps tilted > {res['tilt_threshold_deg']:.0f} deg "
          f"(median first at step {res['median_first_tilt_step']}), legs touched in {a['legs_touched']}")
    print("  " + "  ".join(f"{c}: {a['end_' + c]}" for c in CAUSES))
    for key in ("by_speed", "by_phase"):
        for k, g in res[key].items():
            print(f"  {key[3:]} {k}: n={g['episodes']:3d} mean {g['mean_steps']:6.1f} steps, "
                  + ", ".join(f"{c} {g['end_' + c]}" for c in CAUSES if g['end_' + c]))
    print(f"-> {res['out']}")


def main(argv=None) -> dict:
    return cli(parse_args, run, report, argv)


if __name__ == "__main__":
    main()
