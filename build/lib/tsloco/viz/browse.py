"""A sweep in the rerun viewer: every run's learning curves in one recording.

    python -m tsloco.viz.browse outputs/multirun/<date> [more runs or sweeps …] [--out sweep.rrd] [--open]

Reads each run's ``metrics.csv`` (so it works for runs trained with ``log.rerun=false``)
and its action space and seed from ``.hydra/config.yaml``, and writes one ``.rrd``:

* ``curves/<column>/<action>_s<seed>``: every metrics.csv column of every run, one
  series per run on the time lines ``iteration`` and ``samples``, coloured by action
  space (task blue, joint red, as the analysis figures); a second run with the same
  name gets its directory name appended;
* ``curves/<column>/mean_<action>``: per action space the mean and mean ± std
  (population std, NaN-ignoring) over its runs, on ``samples``: on the runs' own
  samples where they agree (over the iterations all have), else on the union of
  their samples inside the range every run covers, each run interpolated linearly;
* ``rollouts/<run>/<tag>/episodes/…``: the runs' evaluation rollouts
  (``<run>/eval/<tag>/rollout.rrd``), re-rooted, one tab per episode (``--no-rollouts``
  leaves them out).

The blueprint opens on the headline curves (mean episode reward, episode length, fall
rate, speed error) against ``samples``; further tabs hold the reward terms, the
remaining columns and the rollouts. Run directories come from run dirs,
``pretrained:<name>`` and sweep dirs (searched two levels deep, :func:`tsloco.runs.find_runs`);
bad input stops with one line (``error: …``, status 2).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import rerun as rr
import rerun.blueprint as rrb

from tsloco.viz.rollout import open_recording
from tsloco.viz.training import CURVES, TIME_LINES, curve_view, episode_tab

SPACE_COLORS = {"task": (31, 119, 180), "joint": (214, 39, 40)}  # matplotlib tab:blue, tab:red
OTHER_COLORS = [(44, 160, 44), (148, 103, 189), (140, 86, 75), (127, 127, 127)]
HEADLINE = ("mean_reward", "mean_episode_length", "fall_rate", "mean_speed_error")  # CURVES' columns
TITLES = dict(zip(HEADLINE, (t for _, t in CURVES)))


class BrowseError(ValueError):
    """Bad input (paths, run directories); the message says what and where."""


@dataclass
class Run:
    path: str
    action: str
    seed: int
    metrics: pd.DataFrame
    name: str = ""
    rollouts: list = field(default_factory=list)  # [(tag, rollout.rrd path)]


# --- run directories (tsloco.runs) -------------------------------------------------------
def find_runs(paths: list[str]) -> tuple[list[str], list[str]]:
    """(run directories holding metrics.csv, warnings for sweep members without one)."""
    from tsloco.runs import RunError, find_runs as _find_runs

    try:
        runs, skipped = _find_runs(paths)
    except RunError as exc:
        raise BrowseError(str(exc)) from None
    return runs, [f"warning: skipping {p}: no metrics.csv (the run has not finished an iteration)" for p in skipped]


def load_run(path: str) -> Run:
    """A run's metrics, action space and seed (``.hydra/config.yaml``) and eval rollouts."""
    from tsloco.runs import MetricsError, RunError, read_metrics, run_summary

    try:
        df = read_metrics(path, TIME_LINES)
        info = run_summary(path)
    except (MetricsError, RunError) as exc:
        raise BrowseError(str(exc)) from None
    eval_dir = os.path.join(path, "eval")
    tags = sorted(os.listdir(eval_dir)) if os.path.isdir(eval_dir) else []
    rollouts = [(t, os.path.join(eval_dir, t, "rollout.rrd")) for t in tags
                if os.path.isfile(os.path.join(eval_dir, t, "rollout.rrd"))]
    return Run(path, info["action"], info["seed"], df, rollouts=rollouts)


def name_runs(runs: list[Run]) -> list[Run]:
    """Sorted by action space and seed, named ``<action>_s<seed>`` (a repeated name gets its
    run directory's name appended)."""
    order = spaces(runs)
    runs = sorted(runs, key=lambda r: (order.index(r.action), r.seed, r.path))
    seen = set()
    for r in runs:
        r.name = f"{r.action}_s{r.seed}"
        if r.name in seen:
            r.name = f"{r.name}_{os.path.basename(r.path)}"
        seen.add(r.name)
    return runs


def spaces(runs: list[Run]) -> list[str]:
    """Action spaces in a fixed order: task, joint, then others alphabetically."""
    known = [s for s in SPACE_COLORS if any(r.action == s for r in runs)]
    return known + sorted({r.action for r in runs} - set(known))


def space_color(space: str, all_spaces: list[str]) -> tuple[int, int, int]:
    if space in SPACE_COLORS:
        return SPACE_COLORS[space]
    others = [s for s in all_spaces if s not in SPACE_COLORS]
    return OTHER_COLORS[others.index(space) % len(OTHER_COLORS)]


# --- mean ± std over seeds ---------------------------------------------------------------
def seed_mean(runs: list[Run], column: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(samples, mean, std) of ``column`` over ``runs`` (one action space), aligned on samples."""
    series = [(r.metrics["samples"].to_numpy(float), r.metrics[column].to_numpy(float)) for r in runs]
    n = min(len(s) for s, _ in series)
    if all(np.array_equal(s[:n], series[0][0][:n]) for s, _ in series):
        grid = series[0][0][:n]
        stack = np.vstack([v[:n] for _, v in series])
    else:
        lo, hi = max(s[0] for s, _ in series), min(s[-1] for s, _ in series)
        grid = np.unique(np.concatenate([s for s, _ in series]))
        grid = grid[(grid >= lo) & (grid <= hi)]
        stack = np.full((len(series), len(grid)), np.nan)
        for k, (s, v) in enumerate(series):
            ok = np.isfinite(v)
            if ok.any():
                stack[k] = np.interp(grid, s[ok], v[ok], left=np.nan, right=np.nan)
    with warnings.catch_warnings():  # all-NaN points (e.g. no episode ended yet) stay NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        return grid, np.nanmean(stack, 0), np.nanstd(stack, 0)


def _lighter(color, f: float = 0.45):
    return tuple(int(c + (255 - c) * f) for c in color)


def _darker(color, f: float = 0.35):
    return tuple(int(c * (1 - f)) for c in color)


# --- the recording -----------------------------------------------------------------------
def metric_columns(runs: list[Run]) -> list[str]:
    """Numeric metrics.csv columns (any run's), headline first, in file order otherwise."""
    cols = []
    for r in runs:
        for c in r.metrics.columns:
            if c not in TIME_LINES and c not in cols and pd.api.types.is_numeric_dtype(r.metrics[c]):
                cols.append(c)
    return [c for c in HEADLINE if c in cols] + [c for c in cols if c not in HEADLINE]


def _log_run(rec, run: Run, columns: list[str], color) -> None:
    m = run.metrics
    for c in columns:
        if c not in m.columns:
            continue
        v = m[c].to_numpy(float)
        ok = np.isfinite(v)
        if not ok.any():
            continue
        path = f"curves/{c}/{run.name}"
        rec.log(path, rr.SeriesLines(colors=[(*color, 170)], names=[run.name], widths=[1.5]), static=True)
        rec.send_columns(path, indexes=[rr.TimeColumn(t, sequence=m[t].to_numpy(np.int64)[ok]) for t in TIME_LINES],
                         columns=rr.Scalars.columns(scalars=v[ok]))


def _log_mean(rec, space: str, runs: list[Run], columns: list[str], color) -> None:
    for c in columns:
        have = [r for r in runs if c in r.metrics.columns]
        if not have:
            continue
        grid, mean, std = seed_mean(have, c)
        ok = np.isfinite(mean)
        if not ok.any():
            continue
        path = f"curves/{c}/mean_{space}"
        label = f"{space} mean (n={len(have)})"
        rec.log(path, rr.SeriesLines(colors=[_darker(color), _lighter(color), _lighter(color)], widths=[3.0, 1.0, 1.0],
                                     names=[label, f"{space} mean + std", f"{space} mean − std"]), static=True)
        vals = np.stack([mean, mean + std, mean - std], 1)[ok]
        rec.send_columns(path, indexes=[rr.TimeColumn("samples", sequence=grid[ok].astype(np.int64))],
                         columns=rr.Scalars.columns(scalars=vals))


def _log_rollouts(rec, run: Run) -> tuple[list, list[str]]:
    """Re-root the run's rollout.rrd files under ``rollouts/<run>/<tag>``: (tabs, warnings)."""
    from rerun.chunk import RrdReader

    tabs, notes = [], []
    for tag, path in run.rollouts:
        try:
            chunks = [c for c in RrdReader(path).stream().to_chunks() if not c.entity_path.startswith("/__properties")]
        except Exception as exc:  # noqa: BLE001 - a truncated file, another rerun version, …
            notes.append(f"warning: skipping {path}: cannot read ({exc})")
            continue
        root = f"/rollouts/{run.name}/{tag}"
        rec.send_chunks([c.with_entity_path(root + c.entity_path) for c in chunks])
        episodes = sorted({p[1] for c in chunks if len(p := c.entity_path.strip("/").split("/")) > 1
                           and p[0] == "episodes"})
        label = run.name if len(run.rollouts) == 1 else f"{run.name} {tag}"
        tabs += [episode_tab(f"{root[1:]}/episodes/{ep}", f"{label} {ep}") for ep in episodes]
    return tabs, notes


def sweep_blueprint(columns: list[str], rollout_tabs=()) -> rrb.Blueprint:
    """Headline curves, reward terms, the other columns, then the rollouts; time line ``samples``."""
    def view(c):
        return curve_view(f"curves/{c}", TITLES.get(c, c))

    headline = [c for c in HEADLINE if c in columns]
    terms = [c for c in columns if c.startswith("r_") or c == "mean_step_reward"]
    rest = [c for c in columns if c not in headline and c not in terms]
    tabs = [rrb.Grid(*map(view, headline), grid_columns=2, name="learning curves")]
    if terms:
        tabs.append(rrb.Grid(*map(view, terms), grid_columns=4, name="reward terms"))
    if rest:
        tabs.append(rrb.Grid(*map(view, rest), grid_columns=4, name="training"))
    return rrb.Blueprint(rrb.Tabs(*tabs, *rollout_tabs, active_tab=0),
                         rrb.TimePanel(timeline="samples", play_state="paused", state="collapsed"),
                         rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"))


def write_sweep(runs: list[Run], out: str, rollouts: bool = True) -> list[str]:
    """Write the sweep recording to ``out``; returns notes (runs of unequal length, unreadable
    rollout files)."""
    columns = metric_columns(runs)
    order = spaces(runs)
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    rec = open_recording(out, "tsloco_sweep", recording_id="sweep")
    notes, tabs = [], []
    for space in order:
        group = [r for r in runs if r.action == space]
        color = space_color(space, order)
        lengths = sorted({len(r.metrics) for r in group})
        if len(lengths) > 1:
            notes.append(f"note: the {space} runs have {'/'.join(map(str, lengths))} iterations; the means cover "
                         "the samples every run reaches")
        for r in group:
            _log_run(rec, r, columns, color)
        _log_mean(rec, space, group, columns, color)
    if rollouts:
        for r in runs:
            t, n = _log_rollouts(rec, r)
            tabs, notes = tabs + t, notes + n
    rec.send_blueprint(sweep_blueprint(columns, tabs))
    rec.flush()
    rec.disconnect()
    return notes


# --- command line ------------------------------------------------------------------------
def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="python -m tsloco.viz.browse", description=__doc__.split("\n\n")[0],
        epilog="Per run: one series <action>_s<seed> per metrics.csv column; per action space: mean and "
               "mean ± std over its runs on the time line samples. Open the file with `rerun <out>`.")
    p.add_argument("paths", nargs="+", metavar="DIR", help="run directories or sweep directories holding runs")
    p.add_argument("--out", help="the .rrd to write (default: DIR/sweep.rrd for one DIR, else ./sweep.rrd)")
    p.add_argument("--open", action="store_true", help="spawn the rerun viewer on the file")
    p.add_argument("--no-rollouts", action="store_true", help="leave out the runs' eval/<tag>/rollout.rrd")
    return p.parse_args(argv)


def main(argv=None) -> str:
    a = parse_args(argv)
    try:
        paths, notes = find_runs(a.paths)
        runs = name_runs([load_run(p) for p in paths])
    except BrowseError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    out = a.out or (os.path.join(a.paths[0], "sweep.rrd") if len(a.paths) == 1 else "sweep.rrd")
    notes += write_sweep(runs, out, rollouts=not a.no_rollouts)
    for n in notes:
        print(n, file=sys.stderr)
    for space in spaces(runs):
        names = [r.name for r in runs if r.action == space]
        print(f"{space}: {len(names)} run(s) ({', '.join(names)})")
    print(f"wrote {out}")
    if a.open:
        viewer = [shutil.which("rerun")] if shutil.which("rerun") else [sys.executable, "-m", "rerun"]
        subprocess.Popen([*viewer, out])
    return out


if __name__ == "__main__":
    main()
