"""The Adam-step sweep's table and statistics (``analysis/step_sweep.py``) on synthetic runs with
hand-computed answers: which sweep point a run is (read from its configuration), samples to
first walk, each space's best step, the ratio of means, P(task first) and the exact
Mann–Whitney p."""

import os
import sys

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from analysis import step_sweep  # noqa: E402
from tsloco.config import compose  # noqa: E402


def _run(root, name, overrides, first_walk_it, n=200):
    """A run directory with the configuration of ``overrides``, metrics (5000 samples per
    iteration) and a walking-bar table on every 20th iteration, walking from ``first_walk_it``."""
    d = os.path.join(root, name)
    os.makedirs(os.path.join(d, ".hydra"))
    OmegaConf.save(compose("train", overrides), os.path.join(d, ".hydra", "config.yaml"))
    it = np.arange(1, n + 1)
    pd.DataFrame({"iteration": it, "samples": it * 5000, "wall_time_s": it * 10.0, "mean_reward": it * 0.1}
                 ).to_csv(os.path.join(d, "metrics.csv"), index=False)
    grid = np.arange(20, n + 1, 20)
    pd.DataFrame({"checkpoint": [f"model_{i}.pt" for i in grid], "iteration": grid, "samples": grid * 5000,
                  "walks": [first_walk_it is not None and i >= first_walk_it for i in grid]}
                 ).to_csv(os.path.join(d, "walking_bar.csv"), index=False)
    return d


def test_step_sweep_on_synthetic_runs(tmp_path):
    r = str(tmp_path)
    step = lambda space, lr, seed, *more: ["+experiment=step", f"action={space}", f"ppo.learning_rate={lr}",  # noqa: E731
                                           f"seed={seed}", *more]
    _run(r, "t0", step("task", 3.68e-4, 0), 60)       # first walk 0.3 M
    _run(r, "t1", step("task", 3.68e-4, 1), 80)       # 0.4 M
    _run(r, "t2", step("task", 1e-3, 0), None)        # not walked: not a best candidate
    _run(r, "j0", step("joint", 1e-3, 0), 100)        # 0.5 M
    _run(r, "j1", step("joint", 1e-3, 1), 120)        # 0.6 M
    _run(r, "j2", step("joint", 1e-4, 0, "ppo.learning_rate_steps=[]"), 40)  # no drop: not a best
    _run(r, "w0", ["+experiment=walk", "action=task", "env.max_tilt_deg=null"], 20)  # another recipe
    res = step_sweep.main([r, "--out", str(tmp_path / "out")])
    runs = pd.DataFrame(res["runs"]).set_index("run")
    assert res["left_out"] == ["w0"]
    assert runs.loc["t0", "step"] == 3.68e-4 and runs.loc["t0", "drop"] and not runs.loc["j2", "drop"]
    assert runs.loc["t1", "first_samples"] == 400000 and pd.isna(runs.loc["t2", "first_samples"])
    points = pd.DataFrame(res["points"])
    t = points[(points["space"] == "task") & (points["step"] == 3.68e-4)].iloc[0]
    assert (t["seeds"], t["walked"], t["mean"], t["median"]) == (2, 2, 350000, 350000)
    assert t["ci_low"] <= t["mean"] <= t["ci_high"]
    best = res["comparisons"]["best"]
    assert best["steps"] == [3.68e-4, 1e-3]
    assert best["ratio"] == pytest.approx(0.35 / 0.55)
    assert best["p_task_first"] == 1.0
    assert best["mannwhitney_p"] == pytest.approx(1 / 3)  # 2 of the 6 orderings are this extreme
    lo, hi = best["ratio_ci"]
    assert 0.3 / 0.6 - 1e-9 <= lo <= best["ratio"] <= hi <= 0.4 / 0.5 + 1e-9  # bounded by the resamples
    assert res["comparisons"]["shared"]["n_task"] == 0  # task at 1e-3 has not walked
    assert os.path.isfile(res["figure"]) and os.path.isfile(res["profile"])


def test_superiority_counts_ties_as_half():
    # pairs (task, joint): (1, 2) task first, (1, 3) task first, (3, 2) joint first, (3, 3) a tie
    assert step_sweep.superiority(np.array([1.0, 3.0]), np.array([2.0, 3.0])) == pytest.approx(2.5 / 4)


def test_confirmed_counts_a_walk_only_when_its_second_evaluation_walks(tmp_path):
    """``--confirmed``: a first walk whose second evaluation failed moves to the next confirmed
    one; a first walk with no second evaluation leaves the seed unconfirmed, not guessed."""
    r = str(tmp_path)
    step = ["+experiment=step", "action=task", "ppo.learning_rate=3.68e-4"]
    runs = {"a": _run(r, "a", [*step, "seed=0"], 60), "b": _run(r, "b", [*step, "seed=1"], 60),
            "c": _run(r, "c", [*step, "seed=2"], 60)}
    runs["d"] = _run(r, "d", [*step, "seed=3"], 60)
    for name, confirmed in (("a", {60: False, 80: True}), ("b", {}), ("c", {60: True}), ("d", {60: False})):
        path = os.path.join(runs[name], "walking_bar.csv")
        t = pd.read_csv(path)
        t["walks_confirmed"] = [confirmed.get(i, np.nan) if w else np.nan for i, w in zip(t.iteration, t.walks)]
        t.to_csv(path, index=False)
    e = _run(r, "e", [*step, "seed=4"], None)
    os.remove(os.path.join(e, "walking_bar.csv"))  # a run not yet put to the bar: not counted as a seed
    plain = pd.DataFrame(step_sweep.main([r, "--out", str(tmp_path / "o1")])["runs"]).set_index("run")
    assert list(plain["first_samples"]) == [300000] * 4 and "e" not in plain.index
    res = step_sweep.main([r, "--confirmed", "--out", str(tmp_path / "o2")])
    runs = pd.DataFrame(res["runs"]).set_index("run")
    assert runs.loc["a", "first_samples"] == 400000 and not runs.loc["a", "unconfirmed"]
    assert pd.isna(runs.loc["b", "first_samples"]) and runs.loc["b", "unconfirmed"]
    assert runs.loc["c", "first_samples"] == 300000
    # d: its first walk fails the second evaluation and its later ones have none: unconfirmed
    assert pd.isna(runs.loc["d", "first_samples"]) and runs.loc["d", "unconfirmed"]
    assert list(runs["hold_samples"]) == [300000] * 4  # the hold is the bar's own: 5 in a row
    assert res["points"][0]["per_seed"] == "0.40 / unconfirmed / 0.30 / unconfirmed"


def test_late_tilt_view_counts_the_bar_with_its_tilt_limit_from_one_second(tmp_path):
    """``--late-tilt``: first walk and hold from ``walks_late_tilt``; with ``--confirmed`` from
    ``walks_late_tilt_confirmed``."""
    r = str(tmp_path)
    d = _run(r, "t0", ["+experiment=step", "action=task", "ppo.learning_rate=3.68e-4"], 100)  # the bar: 0.5 M
    path = os.path.join(d, "walking_bar.csv")
    t = pd.read_csv(path)
    t["walks_late_tilt"] = [i >= 40 for i in t.iteration]  # 0.2 M
    t["walks_late_tilt_confirmed"] = [np.nan if i < 60 else i >= 60 for i in t.iteration]
    t["walks_confirmed"] = [True if w else np.nan for w in t.walks]
    t.to_csv(path, index=False)

    def runs(*flags):
        return pd.DataFrame(step_sweep.main([r, *flags, "--out", str(tmp_path / "o")])["runs"]).iloc[0]

    bar, late = runs(), runs("--late-tilt")
    assert bar["first_samples"] == 500000 and late["first_samples"] == 200000
    assert late["hold_samples"] == 200000 and bar["hold_samples"] == 500000
    confirmed = runs("--late-tilt", "--confirmed")  # 40 walks late but has no second evaluation
    assert pd.isna(confirmed["first_samples"]) and confirmed["unconfirmed"]
    t.assign(walks_late_tilt_confirmed=[np.nan if i < 40 else i >= 60 for i in t.iteration]).to_csv(path, index=False)
    confirmed = runs("--late-tilt", "--confirmed")  # 40 and 50 fail it: the first confirmed is 60
    assert confirmed["first_samples"] == 300000 and not confirmed["unconfirmed"]
    assert runs("--confirmed")["first_samples"] == 500000


def test_late_tilt_view_of_a_table_written_before_the_late_columns(tmp_path):
    """A row that meets the bar walks in the late view too; a row that misses it without the
    late-tilt columns is unknown: the seed's first walk and hold are not guessed."""
    r = str(tmp_path)
    d = _run(r, "t0", ["+experiment=step", "action=task", "ppo.learning_rate=3.68e-4"], 100)
    path = os.path.join(d, "walking_bar.csv")
    t = pd.read_csv(path)
    t.to_csv(path, index=False)  # no late-tilt column at all
    res = step_sweep.main([r, "--late-tilt", "--out", str(tmp_path / "o")])
    run = pd.DataFrame(res["runs"]).iloc[0]
    assert run["unknown"] and pd.isna(run["first_samples"]) and pd.isna(run["hold_samples"])
    assert res["points"][0]["per_seed"] == "unknown"
    t["walks_late_tilt"] = [False if i < 100 else np.nan for i in t.iteration]  # known where the bar misses
    t.to_csv(path, index=False)
    run = pd.DataFrame(step_sweep.main([r, "--late-tilt", "--out", str(tmp_path / "o")])["runs"]).iloc[0]
    assert not run["unknown"] and run["first_samples"] == 500000 and run["hold_samples"] == 500000
