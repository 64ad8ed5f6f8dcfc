"""Samples to walk: the walking bar over a training run's checkpoints (the project's measure of walking).

For every ``checkpoints/model_<it>.pt`` of each run (every ``--every`` iterations, from
``--start``) and its ``latest.pt``, the evaluation of the walking bar
(:mod:`tsloco.eval.walking`: ``python -m tsloco.eval checkpoint=<ckpt>
'speeds=[0.0,0.5,1.0,1.5,2.0]' seconds=10 episodes=4``, no recording). Checkpoints
already in the run's table are not evaluated again, so the script can be re-run while
a training goes on.

Outputs per run, in ``--out`` (default ``outputs/figures/walking_bar``):
``<run>.csv`` (one row per checkpoint: iteration, samples, walks, falls, the worst
speed error and tilt, and per commanded speed its error and tilt; with ``--in-run`` it is
the run's own ``<run>/walking_bar.csv``, read and written in place) and ``<run>.png``
(falls, speed error and tilt against samples, with the bar's limits). The report
gives the first checkpoint that walks and whether every later one does too.

A diagnostic beside the bar: ``max_tilt_late_deg`` (and per speed ``max_tilt_late_<v>``)
is the tilt after the first second, and ``walks_late_tilt`` the verdict with the tilt
limit applied only from then on (:func:`tsloco.eval.walking.walking_report`), so a
table shows which misses are the start transient alone. ``--fill-late`` evaluates again
the checkpoints of rows written before these columns existed (the evaluation is seeded,
so the other columns come out as they were; the script checks that they do).

A walk confirmed on fresh episodes: ``--confirm-seed N`` evaluates every walking checkpoint
once more, the same bar with the evaluation seed ``N`` instead of 0 (other initial phases,
speeds within the bins and base-velocity draws), into ``walks_confirmed`` and
``confirm_seed``. A walking row whose checkpoint file is not here keeps ``walks_confirmed``
empty: unconfirmed, not guessed. A row that walks only with the late tilt is evaluated again too,
and ``walks_late_tilt_confirmed`` keeps that second evaluation's late-tilt verdict (for every
row evaluated again). ``analysis/step_sweep.py --confirmed`` counts only confirmed walks,
and with ``--late-tilt`` the confirmed late-tilt walks.

    python analysis/walking_bar.py runs/task_fast_step_s0 --every 50
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile

import numpy as np
import pandas as pd

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from analysis.common import (AnalysisError, checkpoint_position, cli, find_runs, out_dir, save_figure,  # noqa: E402
                             write_json)

SPEEDS = (0.0, 0.5, 1.0, 1.5, 2.0)
TABLE = "walking_bar.csv"  # the run's own table (--in-run)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="training run directories (or pretrained:<name>)")
    p.add_argument("--every", type=int, default=50, help="evaluate model_<it>.pt with it a multiple of this")
    p.add_argument("--start", type=int, default=0, help="first iteration to evaluate")
    p.add_argument("--stop", type=int, default=None, help="last iteration to evaluate (default: all)")
    p.add_argument("--speeds", type=float, nargs="+", default=list(SPEEDS))
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--episodes", type=int, default=4, help="episodes per speed")
    p.add_argument("--skip-latest", action="store_true",
                   help="leave latest.pt out (a training still running: it changes every few iterations)")
    p.add_argument("--fill-late", action="store_true",
                   help="evaluate again the table's rows that lack the late-tilt columns (their checkpoint must exist)")
    p.add_argument("--confirm-seed", type=int, default=None, metavar="N",
                   help="evaluate every walking checkpoint again with evaluation seed N (walks_confirmed)")
    p.add_argument("--in-run", action="store_true",
                   help="keep each run's table in the run, <run>/walking_bar.csv (what samples_to_walk.py and "
                        "step_sweep.py read), instead of <out>/<run>.csv")
    p.add_argument("--out", default=None)
    a = p.parse_args(argv)
    if a.in_run and any(r.startswith("pretrained:") for r in a.runs):
        p.error("--in-run needs run directories: a shipped policy has no run to keep its table in")
    if a.confirm_seed == 0:
        p.error("--confirm-seed must differ from the bar's own evaluation seed, 0")
    if a.every < 1 or a.episodes < 1 or a.seconds <= 0:
        p.error("need --every >= 1, --episodes >= 1 and --seconds > 0")
    return a


def checkpoints(run: str, every: int, start: int, latest: bool = True, stop: int | None = None) -> list[str]:
    """``model_<it>.pt`` files of ``run`` at multiples of ``every`` from ``start`` to ``stop``, then ``latest.pt``."""
    from tsloco.runs import checkpoint_iteration

    folder = os.path.join(run, "checkpoints")
    if not os.path.isdir(folder):
        raise AnalysisError(f"{run} has no checkpoints/ folder")
    models = sorted((f for f in os.listdir(folder) if checkpoint_iteration(f) >= max(start, 0)
                     and checkpoint_iteration(f) % every == 0
                     and (stop is None or checkpoint_iteration(f) <= stop)), key=checkpoint_iteration)
    paths = [os.path.join(folder, f) for f in models]
    if latest and os.path.isfile(os.path.join(folder, "latest.pt")):
        paths.append(os.path.join(folder, "latest.pt"))
    return paths


def pending(run: str, a, done: set) -> list[str]:
    """The checkpoints of ``run`` (:func:`checkpoints` with ``a.every/start/stop/skip_latest``)
    whose iteration is not in ``done``, one per iteration."""
    done, todo = set(done), []
    for c in checkpoints(run, a.every, a.start, latest=not a.skip_latest, stop=a.stop):
        it = checkpoint_position(c)["iteration"]
        if it not in done and it >= a.start and (a.stop is None or it <= a.stop):
            todo.append(c)
            done.add(it)
    return todo


def bar_row(ckpt: str, a, seed: int = 0) -> dict:
    """One checkpoint's walking bar as a flat row (evaluation seed ``seed``)."""
    from tsloco.eval.api import EvalError, run_eval
    from tsloco.eval.walking import walking_report

    position = checkpoint_position(ckpt)
    tmp = tempfile.mkdtemp(prefix="walking_bar_")
    try:
        df, _ = run_eval(ckpt, speeds=a.speeds, seconds=a.seconds, episodes=a.episodes, out_dir=tmp,
                         seed=seed, rerun=False, overrides=["log.progress=false"])
    except EvalError as exc:
        raise AnalysisError(f"{ckpt}: {exc}") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    rep = walking_report(df)
    errs = [s["speed_error"] for s in rep["by_speed"].values()]
    row = {**position, "walks": rep["walks"],
           "falls": rep["falls"], "episodes": rep["episodes"],
           "max_speed_error": float(np.nanmax(errs)) if not all(np.isnan(errs)) else np.nan,
           "max_tilt_deg": rep["max_tilt_deg"], "walks_late_tilt": rep["walks_late_tilt"],
           "max_tilt_late_deg": rep["max_tilt_late_deg"]}
    for v, s in rep["by_speed"].items():
        row[f"speed_error_{v}"] = s["speed_error"]
        row[f"max_tilt_{v}"] = s["max_tilt_deg"]
        row[f"max_tilt_late_{v}"] = s["max_tilt_late_deg"]
        row[f"falls_{v}"] = s["falls"]
    return row


_BAR = ("walks", "falls", "episodes", "max_speed_error", "max_tilt_deg")


def _save(rows: list[dict], path: str) -> pd.DataFrame:
    """The table of ``rows``, one per iteration (the last written wins), sorted, written to ``path``."""
    table = pd.DataFrame(rows).sort_values("iteration").drop_duplicates("iteration", keep="last")
    table = table.reset_index(drop=True)
    table.to_csv(path, index=False)
    return table


def fill_late(run: str, a, rows: list[dict], path: str) -> list[dict]:
    """Rows without ``max_tilt_late_deg`` evaluated again (:func:`bar_row`), from their
    checkpoint ``model_<it>.pt``, from ``a.start`` to ``a.stop``; the bar's own columns must
    come out unchanged. The table at ``path`` is written after every row."""
    from tqdm import tqdm

    folder = os.path.join(run, "checkpoints")
    todo, missing = [], []
    for i, r in enumerate(rows):
        it = int(r["iteration"])
        if pd.isna(r.get("max_tilt_late_deg", np.nan)) and it >= a.start and (a.stop is None or it <= a.stop):
            ckpt = os.path.join(folder, f"model_{it}.pt")
            if os.path.isfile(ckpt):
                todo.append((i, ckpt))
            else:
                missing.append(str(it))
    if missing:
        print(f"{run}: --fill-late skips {len(missing)} rows whose model_<it>.pt is not here "
              f"(iterations {', '.join(missing[:8])}{' ...' if len(missing) > 8 else ''})")
    for i, ckpt in tqdm(todo, desc="late tilt", unit="ckpt"):
        new, old = bar_row(ckpt, a), rows[i]
        for k in _BAR:  # walks as 0/1, the rest as numbers; nan equals nan
            if not np.isclose(float(new[k]), float(old[k]), rtol=1e-6, atol=1e-6, equal_nan=True):
                raise AnalysisError(f"{run} iteration {int(old['iteration'])}: {k} evaluated again is {new[k]}, "
                                    f"the table has {old[k]}; the evaluation is not reproducing the table")
        rows[i] = {**old, **new}
        _save(rows, path)  # after every row: a killed fill keeps its rows
    return rows


def _walks_late(r: dict) -> bool:
    v = r.get("walks_late_tilt", np.nan)
    return not pd.isna(v) and bool(v)


def confirm(run: str, a, rows: list[dict], path: str) -> list[dict]:
    """Every row that walks (by the bar, or with the late tilt) and is not yet confirmed with
    ``a.confirm_seed`` evaluated again with that seed (:func:`bar_row`): ``walks_confirmed``
    and ``walks_late_tilt_confirmed`` are that evaluation's verdicts. A row whose checkpoint
    is not in ``checkpoints/`` stays unconfirmed. Written after every row."""
    from tqdm import tqdm

    folder = os.path.join(run, "checkpoints")
    todo = []
    for i, r in enumerate(rows):
        same = r.get("confirm_seed") == a.confirm_seed
        done = same and not pd.isna(r.get("walks_confirmed", np.nan)) and \
            (not _walks_late(r) or not pd.isna(r.get("walks_late_tilt_confirmed", np.nan)))
        ckpt = os.path.join(folder, os.path.basename(str(r["checkpoint"])))
        # latest.pt moves on while a training runs: only model_<it>.pt files are confirmed
        if (bool(r["walks"]) or _walks_late(r)) and not done and os.path.basename(ckpt) != "latest.pt" \
                and os.path.isfile(ckpt):
            todo.append((i, ckpt))
    for i, ckpt in tqdm(todo, desc=f"confirming with seed {a.confirm_seed}", unit="ckpt"):
        again = bar_row(ckpt, a, seed=a.confirm_seed)
        rows[i] = {**rows[i], "walks_confirmed": again["walks"], "walks_late_tilt_confirmed": again["walks_late_tilt"],
                   "confirm_seed": a.confirm_seed}
        _save(rows, path)
    return rows


def sweep(run: str, a, folder: str, path: str) -> pd.DataFrame:
    """The run's walking-bar table, with the checkpoints it lacks evaluated: kept at ``path``
    (``<folder>/<run>.csv``, or the run's own with ``--in-run``), its figure in ``folder``."""
    from tqdm import tqdm

    name = os.path.basename(os.path.abspath(run))
    old = pd.read_csv(path) if os.path.isfile(path) else pd.DataFrame(columns=["checkpoint", "iteration"])
    done = set(old["iteration"].astype(int)) if len(old) else set()
    rows = old.to_dict("records")
    if a.fill_late and rows:
        rows = fill_late(run, a, rows, path)
    for c in tqdm(pending(run, a, done), desc=f"walking bar {name}", unit="ckpt"):
        rows.append(bar_row(c, a))
        _save(rows, path)  # after every checkpoint: a killed sweep keeps its rows
    if not rows:
        raise AnalysisError(f"{run}: no checkpoint at a multiple of --every {a.every} from --start {a.start}")
    if a.confirm_seed is not None:
        rows = confirm(run, a, rows, path)
    table = _save(rows, path)
    _plot(table, name, folder)
    return table


def first_walking(table: pd.DataFrame) -> dict:
    """The first walking checkpoint and whether the bar holds at every later one."""
    w = table["walks"].astype(bool).to_numpy()
    if not w.any():
        return {"first_iteration": None, "first_samples": None, "holds_after": False,
                "walking": 0, "evaluated": int(len(w)), **_late(table)}
    i = int(np.argmax(w))
    return {"first_iteration": int(table["iteration"].iloc[i]), "first_samples": int(table["samples"].iloc[i]),
            "holds_after": bool(w[i:].all()), "walking": int(w.sum()), "evaluated": int(len(w)),
            **_late(table)}


def _late(table: pd.DataFrame) -> dict:
    """How many checkpoints miss the bar on the start transient's tilt alone (rows with the column)."""
    if "walks_late_tilt" not in table:
        return {"late_only": None}
    known = table["max_tilt_late_deg"].notna()
    late = table["walks_late_tilt"].where(known, False).astype(bool) & ~table["walks"].astype(bool)
    return {"late_only": int(late.sum()), "late_known": int(known.sum())}


def _plot(table: pd.DataFrame, name: str, folder: str) -> None:
    import matplotlib.pyplot as plt

    x = table["samples"] / 1e6
    fig, ax = plt.subplots(1, 3, figsize=(14, 3.8))
    for k, (col, lim, label) in enumerate((("falls", 1, "falls of the episodes"),
                                           ("max_speed_error", 0.15, "worst |v − cmd| over speeds (m/s)"),
                                           ("max_tilt_deg", 15.0, "max pelvis tilt (deg)"))):
        ax[k].plot(x, table[col], "o-", ms=3)
        ax[k].axhline(lim, color="k", ls="--", lw=0.8)
        w = table["walks"].astype(bool)
        ax[k].plot(x[w], table[col][w], "*", color="tab:green", ms=10, label="walks")
        ax[k].set_xlabel("samples (M)")
        ax[k].set_ylabel(label)
        ax[k].grid(alpha=0.3)
    ax[0].legend()
    fig.suptitle(f"{name}: walking bar per checkpoint (dashed: limit; ★ all three criteria met)")
    fig.tight_layout()
    save_figure(fig, os.path.join(folder, f"{name}.png"))


def run(a) -> dict:
    folder = out_dir(a.out, "walking_bar")
    res = {}
    for r in find_runs(a.runs):
        name = os.path.basename(os.path.abspath(r))
        path = os.path.join(r, TABLE) if a.in_run else os.path.join(folder, f"{name}.csv")
        table = sweep(r, a, folder, path)
        res[name] = {**first_walking(table), "table": path}
    write_json(res, os.path.join(folder, "walking_bar.json"))
    return res


def report(res: dict) -> None:
    for name, r in res.items():
        if r["first_iteration"] is None:
            print(f"{name}: no evaluated checkpoint walks ({r['evaluated']} evaluated) -> {r['table']}")
        else:
            print(f"{name}: walks first at iteration {r['first_iteration']} ({r['first_samples']:,} samples); "
                  f"{r['walking']} of {r['evaluated']} evaluated checkpoints walk, "
                  f"{'every' if r['holds_after'] else 'not every'} later one -> {r['table']}")
        if r.get("late_only"):
            print(f"  {r['late_only']} of the {r['late_known']} checkpoints with the late-tilt columns miss only on "
                  f"the tilt of the first second")


def main(argv=None):
    return cli(parse_args, run, report, argv)


if __name__ == "__main__":
    main()
