"""Does a policy walk? The walking bar of the project, from an evaluation table.

A policy *walks* when its evaluation (``python -m tsloco.eval checkpoint=<run>
'speeds=[0.0,0.5,1.0,1.5,2.0]' seconds=10 episodes=4``) has

* no fall in at least 95 % of the episodes (19 of 20);
* at each commanded speed, mean |forward speed − command| ≤ 0.15 m/s, the forward
  speed being each episode's mean pelvis velocity along its heading after the first
  2 s (as in Figure 2, ``analysis/speed_tracking.py``), averaged over the episodes;
* the pelvis tilt (angle of its z axis from the vertical) under 15° throughout.

The report also gives, as a diagnostic that does not change the verdict, the tilt after
the start transient (``late_s``, 1 s: the first steps from the initial state, where some
policies tilt past 15° and then walk upright) and ``walks_late_tilt``, the verdict with
the tilt limit applied only from ``late_s`` on.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from tsloco.robot.state import heading_yaw, pelvis_tilt_deg


def walking_report(df: pd.DataFrame, settle: float = 2.0, speed_tol: float = 0.15, max_tilt: float = 15.0,
                   no_fall: float = 0.95, late_s: float = 1.0) -> dict:
    """Per-speed numbers and the verdict for a rollout table (``rollouts.parquet``).

    ``max_tilt_late_deg`` (overall and per speed) is the tilt from ``late_s`` on, and
    ``walks_late_tilt`` the verdict with that tilt in place of the whole-episode one: how
    much of a miss is the start transient. ``walks`` is the bar itself."""
    q = df[["base_qw", "base_qx", "base_qy", "base_qz"]].to_numpy()
    tilt = pelvis_tilt_deg(q)
    psi = heading_yaw(q)
    fwd = np.cos(psi) * df["base_vx"].to_numpy() + np.sin(psi) * df["base_vy"].to_numpy()
    d = df.assign(tilt_deg=tilt, v_forward=fwd)
    per_ep = []
    for ep, g in d.groupby("episode"):
        late = g[g["t"] >= settle]
        after = g.loc[g["t"] >= late_s, "tilt_deg"]
        per_ep.append({"episode": int(ep), "cmd_vx": float(g["cmd_vx"].iloc[0]),
                       "fell": bool(g["terminated"].any()), "max_tilt_deg": float(g["tilt_deg"].max()),
                       "max_tilt_late_deg": float(after.max()) if len(after) else math.nan,
                       "v_forward": float(late["v_forward"].mean()) if len(late) else math.nan})
    eps = pd.DataFrame(per_ep)
    speeds = {}
    for v, g in eps.groupby("cmd_vx"):
        err = (g["v_forward"] - v).abs()
        speeds[f"{v:.2f}"] = {"episodes": len(g), "falls": int(g["fell"].sum()),
                              "speed_error": float(err.mean()) if err.notna().all() else math.nan,
                              "max_tilt_deg": float(g["max_tilt_deg"].max()),
                              "max_tilt_late_deg": float(g["max_tilt_late_deg"].max())}
    n, falls = len(eps), int(eps["fell"].sum())
    ok_falls = falls <= math.floor((1.0 - no_fall) * n + 1e-9)
    ok_speed = all(s["speed_error"] <= speed_tol for s in speeds.values())
    ok_tilt = float(eps["max_tilt_deg"].max()) < max_tilt
    late_tilt = float(eps["max_tilt_late_deg"].max())  # nan when no episode lasts late_s
    return {"walks": bool(ok_falls and ok_speed and ok_tilt), "episodes": n, "falls": falls,
            "no_fall_ok": bool(ok_falls), "speed_ok": bool(ok_speed), "tilt_ok": bool(ok_tilt),
            "max_tilt_deg": float(eps["max_tilt_deg"].max()), "max_tilt_late_deg": late_tilt,
            "walks_late_tilt": bool(ok_falls and ok_speed and late_tilt < max_tilt), "by_speed": speeds,
            "criteria": {"settle_s": settle, "speed_tol": speed_tol, "max_tilt_deg": max_tilt, "no_fall": no_fall,
                         "late_s": late_s}}


def format_report(rep: dict) -> str:
    lines = [f"{'cmd m/s':>8} {'episodes':>8} {'falls':>5} {'|v - cmd| m/s':>13} {'max tilt deg':>12}"]
    for v, s in rep["by_speed"].items():
        lines.append(f"{v:>8} {s['episodes']:>8} {s['falls']:>5} {s['speed_error']:>13.3f} {s['max_tilt_deg']:>12.1f}")
    c = rep["criteria"]
    lines.append(f"walks: {'yes' if rep['walks'] else 'no'} (no fall in >= {c['no_fall']:.0%} of episodes: "
                 f"{'ok' if rep['no_fall_ok'] else 'no'}, {rep['falls']}/{rep['episodes']} fell; "
                 f"|v - cmd| <= {c['speed_tol']} m/s after {c['settle_s']:g} s at every speed: "
                 f"{'ok' if rep['speed_ok'] else 'no'}; tilt < {c['max_tilt_deg']:g} deg: "
                 f"{'ok' if rep['tilt_ok'] else 'no'})")
    if not rep["walks"] and rep["walks_late_tilt"]:
        lines.append(f"(the tilt limit misses only in the first {c['late_s']:g} s: "
                     f"{rep['max_tilt_late_deg']:.1f} deg after it)")
    return "\n".join(lines)
