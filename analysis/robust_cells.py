"""Is a robust policy done? The robust recipe's cells on one or more candidate checkpoints, in one command.

For every ``--policy`` (``pretrained:NAME``, a run directory or ``.pt``), through
:mod:`analysis.robustness` (commanded speeds 0.5 / 1 / 1.5 m/s, a 0.1 s push 1.5 s into a
5 s episode, one episode per initial gait phase of ``--phases``) and
:mod:`analysis.walking_bar`:

- ``lateral``: 200 N to the left and to the right on evaluation seeds 1 and 2 (96 episodes
  with the default 8 phases); done at ≥ 95 % survival;
- ``all300``: 300 N forward, backward, left and right on seed 1 (96 episodes); ≥ 75 %;
- ``sensors``: the lateral cell on seed 1 under the recipe's sensor noise and latency
  (``randomize=sensors``), against the same episodes without: at most 5 points lost;
- ``bar``: the walking bar (``tsloco.eval``, 0–2 m/s, 10 s, 4 episodes per speed), its worst
  speed error and tilt with margin (≤ 0.12 m/s, ≤ 13°), and walking again on evaluation
  seed 11 (``walking_bar.py --confirm-seed``).

Written to ``--out`` (default ``outputs/figures/robust_cells``): per policy and cell the
sweep's folder (``<policy>/<cell>/``, its ``episodes.csv``), and ``cells.csv`` and
``cells.md`` (a row per policy: each cell's count with its 95 % Clopper–Pearson interval and
whether it is met). With ``--in-run`` each checkpoint's row is also kept in its run, in
``<run>/robust_cells.csv`` (a row per checkpoint, replaced when measured again), so a
committed run carries its cells. A sweep already in ``--out`` is reused (``robustness.py``'s
``sweep_key.json``), so a policy measured once costs nothing the second time.

    python analysis/robust_cells.py --policy runs/robust_joint_s0/checkpoints/model_2000.pt
"""

from __future__ import annotations

import argparse
import os
import sys

import pandas as pd

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from analysis import robustness, walking_bar  # noqa: E402
from analysis.common import AnalysisError, cli, out_dir  # noqa: E402

PHASES8 = "0,0.125,0.25,0.375,0.5,0.625,0.75,0.875"
# the done-when bars of the robust recipe (docs/evaluation.md, "The recipe")
LATERAL_MIN, ALL300_MIN, SENSOR_LOSS_MAX = 0.95, 0.75, 0.05
BAR_SPEED_MAX, BAR_TILT_MAX, CONFIRM_SEED = 0.12, 13.0, 11


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n")[-1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", action="append", required=True, help="pretrained:NAME, a run directory or .pt (repeat)")
    p.add_argument("--phases", default=PHASES8, help="initial gait phases, one episode each (default 8)")
    p.add_argument("--speeds", default="0.5,1.0,1.5", help="the push cells' commanded speeds, m/s")
    p.add_argument("--seconds", type=float, default=5.0, help="the push cells' episode length, s (default 5)")
    p.add_argument("--push-time", type=float, default=1.5, help="s after the start (default 1.5)")
    p.add_argument("--bar-seconds", type=float, default=10.0, help="the walking bar's episode length (default 10)")
    p.add_argument("--bar-episodes", type=int, default=4, help="the walking bar's episodes per speed (default 4)")
    p.add_argument("--workers", type=int, default=1, help="threads stepping the simulations")
    p.add_argument("--in-run", action="store_true",
                   help="also keep each checkpoint's row in its run's robust_cells.csv")
    p.add_argument("--out", default=None, help="output folder (default outputs/figures/robust_cells)")
    a = p.parse_args(argv)
    if a.in_run and any(x.startswith("pretrained:") for x in a.policy):
        p.error("--in-run needs run checkpoints: a shipped policy has no run to keep its row in")
    return a


def _sweep(a, policy: str, out: str, forces: str, directions: str, seed: int, fixed=()) -> tuple[int, int]:
    """(survived, episodes) of one push cell."""
    args = ["--policy", policy, "--speeds", a.speeds, "--forces", forces, "--directions", directions,
            "--phases", a.phases, "--seconds", str(a.seconds), "--push-time", str(a.push_time), "--seed", str(seed),
            "--workers", str(a.workers), "--out", out, *[x for s in fixed for x in ("--set", s)]]
    s = robustness.run(robustness.parse_args(args))["summary"]
    return int((s["episodes"] - s["falls"]).sum()), int(s["episodes"].sum())


def _cell(k: int, n: int) -> dict:
    lo, hi = robustness.survival_ci([k], [n])
    return {"survived": k, "episodes": n, "survival": k / n, "lo": float(lo[0]), "hi": float(hi[0])}


def measure(a, policy: str, out: str) -> dict:
    from tsloco.runs import CheckpointError, open_run

    try:
        ckpt = open_run(policy).checkpoint
    except CheckpointError as exc:
        raise AnalysisError(f"--policy {policy}: {exc}") from None
    where = os.path.join(out, policy.replace(":", "_").replace(os.sep, "_").strip("._"))
    lat = [_sweep(a, policy, os.path.join(where, f"lateral_seed{s}"), "200", "left,right", s) for s in (1, 2)]
    lateral = _cell(lat[0][0] + lat[1][0], lat[0][1] + lat[1][1])
    all300 = _cell(*_sweep(a, policy, os.path.join(where, "all300"), "300", "forward,backward,left,right", 1))
    sensors = _cell(*_sweep(a, policy, os.path.join(where, "sensors"), "200", "left,right", 1, ["randomize=sensors"]))
    without = lat[0][0] / lat[0][1]
    bar_args = walking_bar.parse_args([policy, "--seconds", str(a.bar_seconds), "--episodes", str(a.bar_episodes)])
    bar = walking_bar.bar_row(ckpt, bar_args)
    again = walking_bar.bar_row(ckpt, bar_args, seed=CONFIRM_SEED)
    row = {"policy": policy, "iteration": bar["iteration"], "samples": bar["samples"],
           "phases": a.phases, "seconds": a.seconds, "bar_seconds": a.bar_seconds, "bar_episodes": a.bar_episodes}
    for name, c in (("lateral", lateral), ("all300", all300), ("sensors", sensors)):
        row.update({f"{name}_{k}": v for k, v in c.items()})
    row.update(lateral_met=lateral["survival"] >= LATERAL_MIN, all300_met=all300["survival"] >= ALL300_MIN,
               sensors_without=without, sensors_loss=without - sensors["survival"],
               sensors_met=without - sensors["survival"] <= SENSOR_LOSS_MAX + 1e-12,
               bar_walks=bool(bar["walks"]), bar_falls=int(bar["falls"]), bar_speed_error=bar["max_speed_error"],
               bar_tilt_deg=bar["max_tilt_deg"], bar_confirmed=bool(again["walks"]))
    row["bar_met"] = bool(row["bar_walks"] and row["bar_confirmed"] and row["bar_speed_error"] <= BAR_SPEED_MAX
                          and row["bar_tilt_deg"] <= BAR_TILT_MAX)
    row["done"] = all(row[f"{c}_met"] for c in ("lateral", "all300", "sensors", "bar"))
    return row


def markdown(table: pd.DataFrame) -> str:
    yes = lambda b: "**met**" if b else "not met"  # noqa: E731
    head = ("| policy | it | lateral 200 N (≥ 95 %) | 300 N, all directions (≥ 75 %) | lateral 200 N with sensors "
            "(≤ 5 points lost) | walking bar (≤ 0.12 m/s, ≤ 13°, confirmed) |")
    rows = [head, "|---|---|---|---|---|---|"]
    for r in table.itertuples():
        cells = [f"{getattr(r, f'{c}_survived')} of {getattr(r, f'{c}_episodes')} ({getattr(r, f'{c}_lo'):.2f}–"
                 f"{getattr(r, f'{c}_hi'):.2f}), {yes(getattr(r, f'{c}_met'))}" for c in ("lateral", "all300")]
        cells.append(f"{r.sensors_survived} of {r.sensors_episodes} against {r.sensors_without:.0%} without, "
                     f"{yes(r.sensors_met)}")
        cells.append(f"{r.bar_speed_error:.3f} m/s, {r.bar_tilt_deg:.1f}°, {'walks' if r.bar_walks else 'fails'}"
                     f"{', confirmed' if r.bar_confirmed else ', not confirmed'}; {yes(r.bar_met)}")
        rows.append(f"| `{r.policy}` | {r.iteration} | " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


TABLE = "robust_cells.csv"  # a run's own rows (--in-run)


def keep_in_run(policy: str, row: dict) -> str:
    """``row`` into ``<run>/robust_cells.csv``, replacing that iteration's row; its path."""
    from tsloco.runs import resolve

    path = os.path.join(resolve(policy)[0], TABLE)  # measure() opened the run already: no second load
    old = pd.read_csv(path) if os.path.isfile(path) else pd.DataFrame(columns=["iteration"])
    old = old[old["iteration"].astype(int) != int(row["iteration"])]
    table = pd.concat([old, pd.DataFrame([row])], ignore_index=True) if len(old) else pd.DataFrame([row])
    table.sort_values("iteration", kind="stable").to_csv(path, index=False)
    return path


def run(a):
    out = out_dir(a.out, "robust_cells")
    rows = [measure(a, p, out) for p in a.policy]
    if a.in_run:
        for p, r in zip(a.policy, rows):
            keep_in_run(p, r)
    table = pd.DataFrame(rows)
    table.to_csv(os.path.join(out, "cells.csv"), index=False)
    md = markdown(table)
    with open(os.path.join(out, "cells.md"), "w") as f:
        f.write(md)
    return {"out": out, "table": table, "markdown": md}


def report(res):
    print(res["markdown"])
    for r in res["table"].itertuples():
        print(f"{r.policy}: {'done: every cell met' if r.done else 'not done'}")
    print(f"-> {res['out']}")


def main(argv=None):
    return cli(parse_args, run, report, argv)


if __name__ == "__main__":
    main()
