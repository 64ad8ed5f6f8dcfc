"""Analysis scripts (paper: "Experiments to reproduce"): coverage measure on known point sets, stance/tracking maths on
synthetic tables, learning curves on synthetic metrics, and every script on tiny real inputs
(``--samples 500``; two 2-iteration training runs)."""

import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from cli import train

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from analysis import (grf, learning_curves, noise_coverage, reproduce, samples_to_walk, speed_tracking,  # noqa: E402
                      walking_bar)
from analysis.common import find_runs  # noqa: E402

TINY = ["env.num_envs=2", "env.workers=1", "ppo.samples_per_iteration=40", "ppo.minibatch_size=20",
        "train.iterations=2", "reference=default"]


# --- coverage measure ----------------------------------------------------------------------
def test_occupied_area_counts_distinct_cells():
    c = (np.arange(10) + 0.5) * 0.01  # centres of a 10 x 10 block of 1 cm cells
    a, b = np.meshgrid(c, c)
    assert noise_coverage.occupied_area(a, b) == pytest.approx(100e-4)
    assert noise_coverage.occupied_area(np.repeat(a.ravel(), 3), np.repeat(b.ravel(), 3)) == pytest.approx(100e-4)
    assert noise_coverage.occupied_area([0.001, 0.009], [0.002, 0.008]) == pytest.approx(1e-4)  # one cell
    assert noise_coverage.occupied_area([0.005, -0.005], [0.005, 0.005]) == pytest.approx(2e-4)  # sign boundary
    assert noise_coverage.occupied_area([0.005, 0.5], [0.005, np.nan]) == pytest.approx(1e-4)  # NaN ignored
    assert noise_coverage.occupied_area(a, b, cell=0.05) == pytest.approx(4 * 0.05 ** 2)
    rng = np.random.default_rng(0)
    u = rng.uniform(0, 0.2, (2, 200000))  # a dense 20 cm square fills its 400 cells
    assert noise_coverage.occupied_area(*u) == pytest.approx(0.04)
    with pytest.raises(ValueError):
        noise_coverage.occupied_area([0.0], [0.0, 1.0])


def test_range_5_95_and_pelvis_tilt():
    assert noise_coverage.range_5_95(np.linspace(0.0, 1.0, 100001)) == pytest.approx(0.9)
    assert noise_coverage.range_5_95(np.full(10, 3.0)) == 0.0
    s = np.sqrt(0.5)
    q = np.array([[1, 0, 0, 0], [s, s, 0, 0], [s, 0, s, 0], [s, 0, 0, s], [0, 1, 0, 0]])
    assert noise_coverage.pelvis_tilt_deg(q) == pytest.approx([0, 90, 90, 0, 180])


def test_summarize_ratios_of_known_sets():
    c = (np.arange(10) + 0.5) * 0.01
    rows = []
    for space, ls, k in (("task", -2.5, 10), ("joint", -1.5, 5)):  # a k x k block of cells each
        a, b = (v.ravel() for v in np.meshgrid(c[:k], c[:k]))
        for sc in noise_coverage.SCENARIOS:
            for foot in "lr":
                rows.append(pd.DataFrame({"space": space, "log_std": ls, "scenario": sc, "foot": foot, "x": a,
                                          "y": a, "z": b, "tilt_deg": 0.0, "sample": np.arange(len(a))}))
    df = pd.concat(rows, ignore_index=True)
    variants = [noise_coverage.Variant("task", -2.5), noise_coverage.Variant("joint", -1.5)]
    stats = {(v.key, sc): {} for v in variants for sc in noise_coverage.SCENARIOS}
    s = noise_coverage.summarize(df, variants, stats, 0.01)
    assert [p["area_xz_cm2"] for p in s["panels"]] == pytest.approx([100, 100, 25, 25])
    r = s["ratios"]["task(-2.5)/joint(-1.5)"]
    assert r["episode"]["area_xz_cm2"] == pytest.approx(4.0)
    assert r["single_step"]["upright_area_xz_cm2"] == pytest.approx(4.0)


# --- learning curves on synthetic metrics --------------------------------------------------
def _synthetic_sweep(root, n=30):
    for i, (space, seed, k) in enumerate([("task", 0, 8), ("task", 1, 10), ("joint", 0, 15), ("joint", 1, 40)]):
        d = os.path.join(root, f"{i}_{space}_s{seed}")
        os.makedirs(os.path.join(d, ".hydra"))
        with open(os.path.join(d, ".hydra", "config.yaml"), "w") as f:
            f.write(f"action:\n  name: {space}\nseed: {seed}\nenv:\n  episode_steps: 150\n")
        it = np.arange(1, n + 1)
        good = it >= k
        if space == "task" and seed == 0:
            good[k + 2] = False  # a relapse: the 5-iteration window starts after it
        pd.DataFrame({"iteration": it, "samples": it * 5000, "wall_time_s": it * 36.0, "mean_reward": it + seed,
                      "mean_episode_length": np.where(good, 150.0, np.nan if space == "joint" else 60.0),
                      "fall_rate": np.where(good, 0.0, 0.6), "mean_speed_error": np.where(good, 0.1, 0.4)}
                     ).to_csv(os.path.join(d, "metrics.csv"), index=False)
    return root


def test_first_held():
    f = learning_curves.first_held
    assert f([0, 1, 1, 0, 1, 1, 1], 3) == 4
    assert f([1, 1], 3) is None
    assert f([1], 1) == 0


def test_learning_curves_on_synthetic_runs(tmp_path):
    sweep = _synthetic_sweep(str(tmp_path / "sweep"))
    res = learning_curves.main([sweep, "--out", str(tmp_path / "out")])
    walk = pd.read_csv(tmp_path / "out" / "time_to_walk.csv")
    runs = walk[walk.which != "seed mean"].set_index(["space", "seed"])
    assert runs.loc[("task", 0), "iteration"] == 12  # good from 8, relapse at 11
    assert runs.loc[("task", 1), "iteration"] == 10
    assert runs.loc[("joint", 0), "iteration"] == 15 and runs.loc[("joint", 0), "hours"] == pytest.approx(0.15)
    assert not runs.loc[("joint", 1), "walks_stably"] and pd.isna(runs.loc[("joint", 1), "iteration"])
    mean = walk[walk.which == "seed mean"].set_index("space")
    assert mean.loc["task", "iteration"] == 12 and mean.loc["task", "samples"] == 60000
    assert not mean.loc["joint", "walks_stably"]  # seed 1 never walks within 30 iterations
    curves = pd.read_csv(tmp_path / "out" / "learning_curves.csv")
    assert len(curves) == 60 and set(curves.space) == {"task", "joint"}
    task = curves[curves.space == "task"]
    assert task["mean_reward_mean"].to_numpy() == pytest.approx(np.arange(1, 31) + 0.5)
    assert task["mean_reward_std"].to_numpy() == pytest.approx(np.full(30, 0.5))
    assert task["hours"].iloc[-1] == pytest.approx(0.3)
    assert res["spaces"]["task"]["runs_walking"] == 2 and res["spaces"]["joint"]["runs_walking"] == 1
    assert os.path.getsize(tmp_path / "out" / "learning_curves.png") > 10000


def test_samples_to_walk_from_walking_bar_tables(tmp_path, capsys):
    sweep = _synthetic_sweep(str(tmp_path / "sweep"))
    walks = {"0_task_s0": [0, 0, 1, 0, 1, 1], "1_task_s1": [0, 0, 0, 0, 1, 0], "2_joint_s0": [0, 1, 1, 1, 1, 1],
             "3_joint_s1": [0, 0, 0, 0, 0, 0]}
    for name, w in walks.items():
        it = np.array([10, 20, 30, 35, 40, 50])
        pd.DataFrame({"checkpoint": [f"model_{i}.pt" for i in it], "iteration": it, "samples": it * 5000,
                      "walks": np.array(w, bool), "falls": 0}).to_csv(os.path.join(sweep, name, "walking_bar.csv"),
                                                                       index=False)
    res = samples_to_walk.main([sweep, "--out", str(tmp_path / "out")])
    runs = pd.read_csv(tmp_path / "out" / "runs.csv").set_index("run")
    assert runs.loc["0_task_s0", "first_iteration"] == 30 and runs.loc["0_task_s0", "bracket_iteration"] == 20
    assert runs.loc["0_task_s0", "holds_from_iteration"] == 40 and runs.loc["0_task_s0", "holds_checkpoints"] == 2
    assert runs.loc["1_task_s1", "first_samples"] == 200000 and pd.isna(runs.loc["1_task_s1", "holds_from_iteration"])
    assert runs.loc["2_joint_s0", "holds_from_iteration"] == 20 and runs.loc["2_joint_s0", "walking"] == 5
    assert pd.isna(runs.loc["3_joint_s1", "first_samples"]) and runs.loc["3_joint_s1", "last_iteration"] == 50
    spaces = pd.read_csv(tmp_path / "out" / "spaces.csv").set_index("space")
    assert spaces.loc["task", "mean_samples"] == pytest.approx(175000)
    assert spaces.loc["task", "std_samples"] == pytest.approx(np.std([150000, 200000], ddof=1))
    assert spaces.loc["joint", "runs_walking"] == 1 and spaces.loc["joint", "never_walk"] == "3_joint_s1"
    # exact Mann-Whitney U, 2 task against 1 joint: both task values above the joint one: U = 2 of 2,
    # and the two-sided p is 2 x P(U = 2) = 2 x 1/3
    assert res["rank_test"]["U_task"] == 2 and res["rank_test"]["p_two_sided"] == pytest.approx(2 / 3)
    assert "walks first at it 30" in capsys.readouterr().out
    os.remove(os.path.join(sweep, "1_task_s1", "walking_bar.csv"))
    with pytest.raises(SystemExit):
        samples_to_walk.main([sweep, "--out", str(tmp_path / "out")])
    assert "no walking-bar table" in capsys.readouterr().err


def test_learning_curves_bad_inputs(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    with pytest.raises(SystemExit):
        learning_curves.main([str(tmp_path / "empty"), "--out", str(tmp_path / "o")])
    assert "holds no training run" in capsys.readouterr().err
    run = tmp_path / "run"
    (run / ".hydra").mkdir(parents=True)
    (run / ".hydra" / "config.yaml").write_text("action:\n  name: task\n")
    (run / "metrics.csv").write_text("iteration,samples\n1,10\n")
    with pytest.raises(SystemExit):
        learning_curves.main([str(run), "--out", str(tmp_path / "o")])
    assert "missing columns wall_time_s, mean_reward" in capsys.readouterr().err
    r = subprocess.run([sys.executable, "analysis/learning_curves.py", str(tmp_path / "nope")], cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 2 and "is not a directory" in r.stderr


# --- stance and tracking maths on synthetic rollout tables ----------------------------------
def _table(n=2000, dt=0.0005, yaw=0.0):
    t = np.arange(n) * dt
    phase = (np.arange(n) % 800) / 800.0  # 0.4 s cycles
    phi_l = (phase < 0.5).astype(float)  # stance for the first half of each 0.4 s cycle
    fref = np.where(phi_l > 0, 300 * np.sin(np.pi * phase / 0.5), 0.0)
    d = {"episode": 0, "tick": np.arange(n), "t": t, "cmd_vx": 1.0, "phi_l": phi_l, "phi_r": 1.0 - phi_l,
         "base_qw": np.cos(yaw / 2), "base_qx": 0.0, "base_qy": 0.0, "base_qz": np.sin(yaw / 2),
         "base_vx": -np.sin(yaw) * 0.7 + np.cos(yaw) * 1.2, "base_vy": np.cos(yaw) * 0.7 + np.sin(yaw) * 1.2,
         "terminated": False}
    for f, ph in (("l", phi_l), ("r", 1 - phi_l)):
        fz = fref if f == "l" else np.roll(fref, 400)
        d.update({f"fref_{f}_z": fz, f"grf_{f}_z": 2 * fz, f"fref_{f}_x": 0.1 * fz,
                  f"grf_{f}_x": np.cos(yaw) * 0.1 * fz, f"grf_{f}_y": np.sin(yaw) * 0.1 * fz})
    return pd.DataFrame(d)


def test_stance_profiles_and_similarity():
    df = _table(yaw=0.6)
    segs = grf.stance_segments(df.phi_l.to_numpy(), df.t.to_numpy(), settle=0.1)
    assert segs == [(800, 1200)]  # the first starts before settle, the last runs to the table's end
    sim = grf.similarity(grf.mean_profiles(grf.stance_profiles(df, settle=0.1, grid=40)))
    both = sim[sim.foot == "both"].iloc[0]
    assert both.pearson_z == pytest.approx(1.0) and both.pearson_x == pytest.approx(1.0, abs=1e-9)
    assert both.peak_grf_z_N == pytest.approx(2 * both.peak_fref_z_N, rel=1e-3)
    assert both.rms_z_N == pytest.approx(300 / np.sqrt(2), rel=0.02)  # rms of 300 sin over a half period
    assert both.rms_x_N == pytest.approx(0.0, abs=1e-9)  # rotated into the heading frame


def test_steady_speed_in_heading_frame():
    df = _table(yaw=1.1)
    eps = speed_tracking.steady_speeds(df, settle=0.5)
    t = speed_tracking.per_speed(eps)
    assert t.loc[0, "speed_mean"] == pytest.approx(1.2) and t.loc[0, "speed_std"] == pytest.approx(0, abs=1e-6)
    assert t.loc[0, "abs_error"] == pytest.approx(0.2) and t.loc[0, "fell"] == 0
    assert speed_tracking.tracking_error(t)["mean_abs_error_mps"] == pytest.approx(0.2)


# --- real inputs ------------------------------------------------------------------------------
def test_noise_coverage_500_samples(tmp_path):
    out = tmp_path / "nc"
    res = noise_coverage.main(["--samples", "500", "--num-envs", "16", "--workers", "1", "--init-states", "4",
                               "--out", str(out)])
    df = pd.read_parquet(out / "noise_samples.parquet")
    assert {"space", "log_std", "scenario", "foot", "x", "y", "z"} <= set(df.columns)
    assert len(df) == 3 * 2 * 2 * 500 and df[["x", "y", "z"]].notna().all().all()
    assert set(zip(df.space.astype(str), df.log_std)) == {("task", -2.5), ("joint", -1.5), ("joint", -1.0)}
    assert (df[df.foot == "l"].y > df[df.foot == "r"].y.to_numpy()).mean() > 0.9  # left foot on the left
    doc = json.loads((out / "noise_coverage.json").read_text())
    assert len(doc["panels"]) == 6 and set(doc["ratios"]) == {"task(-2.5)/joint(-1.5)", "task(-2.5)/joint(-1)"}
    for p in doc["panels"]:
        assert p["samples"] == 500 and p["area_xz_cm2"] > 0 and p["range_x_m"] > 0
    single = [p for p in doc["panels"] if p["scenario"] == "single_step"]
    assert all(0 < v < 0.05 for p in single for v in p["displacement_std_m"].values())
    assert res["wall_time_s"] > 0 and len(pd.read_csv(out / "noise_coverage.csv")) == 12
    assert os.path.getsize(out / "noise_coverage.png") > 50000


def test_noise_coverage_bad_arguments(capsys):
    with pytest.raises(SystemExit):
        noise_coverage.main(["--samples", "0"])
    assert "--samples must be >= 1" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        noise_coverage.main(["--variants", "torque:-1"])
    assert "unknown action space 'torque'" in capsys.readouterr().err


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """One 2-iteration run per action space, as a sweep directory."""
    sweep = tmp_path_factory.mktemp("runs")
    for i, space in enumerate(("task", "joint")):
        train([*TINY, f"action={space}", f"hydra.run.dir={sweep / f'{i}_{space}_s0'}"], ROOT)
    return sweep


SWEEP = ["--speeds", "0.5,1.5", "--seconds", "1", "--settle", "0.25"]


def test_speed_tracking_and_grf_on_trained_runs(trained, tmp_path, capsys):
    task, joint = find_runs([str(trained)])
    args = ["--task", task, "--joint", joint, *SWEEP]
    st = speed_tracking.main([*args, "--out", str(tmp_path / "st")])
    table = pd.read_csv(tmp_path / "st" / "speed_tracking.csv")
    assert len(table) == 4 and list(table.cmd_vx) == [0.5, 1.5, 0.5, 1.5]
    assert set(st["spaces"]) == {"task", "joint"}
    parquet = os.path.join(st["spaces"]["task"]["eval_dir"], "rollouts.parquet")
    assert parquet.startswith(task) and os.path.isfile(parquet)
    mtime = os.path.getmtime(parquet)
    g = grf.main([*args, "--out", str(tmp_path / "grf")])  # reuses the sweep
    assert os.path.getmtime(parquet) == mtime
    sim = pd.read_csv(tmp_path / "grf" / "grf_similarity.csv")
    assert {"space", "cmd_vx", "foot", "pearson_z", "rms_z_N", "pearson_x", "rms_x_N"} <= set(sim.columns)
    assert set(g["spaces"]) == {"task", "joint"} and os.path.isfile(tmp_path / "grf" / "grf.png")
    with pytest.raises(SystemExit):
        speed_tracking.main(["--task", joint, "--joint", joint, *SWEEP, "--out", str(tmp_path / "x")])
    assert "is a joint-space run" in capsys.readouterr().err


def test_reproduce_on_trained_runs(trained, tmp_path, capsys, monkeypatch):
    res = reproduce.main([str(trained), "--noise-samples", "50", "--workers", "1", *SWEEP,
                          "--out", str(tmp_path / "rep")])
    md = (tmp_path / "rep" / "summary.md").read_text()
    for part in ("Sample efficiency", "velocity tracking", "Ground reaction forces", "Exploration noise"):
        assert part in md
    for f in ("learning_curves/learning_curves.png", "speed_tracking/speed_tracking.png", "grf/grf.png",
              "noise_coverage/noise_coverage.png"):
        assert os.path.isfile(tmp_path / "rep" / f)
    assert res["learning_curves"]["spaces"]["task"]["iterations"] == 2
    monkeypatch.setenv("TSLOCO_POLICY_DIR", str(tmp_path / "no_policies"))
    with pytest.raises(SystemExit):
        reproduce.main([])
    assert "--quick" in capsys.readouterr().err
    from tsloco.policies import ship  # with both spaces shipped, no arguments means the shipped policies

    task, joint = find_runs([str(trained)])
    ship(task, "task", root=str(tmp_path / "lib"))
    ship(joint, "joint", root=str(tmp_path / "lib"))
    monkeypatch.setenv("TSLOCO_POLICY_DIR", str(tmp_path / "lib"))
    assert reproduce.parse_args([]).runs == ["pretrained:task", "pretrained:joint"]


# --- episode ends ----------------------------------------------------------------------------
@pytest.mark.parametrize("override, end, steps", [
    ("env.episode_steps=4", "time_out", 4),      # nothing falls in 0.1 s
    ("env.fall_height=2.0", "height", 1),        # the pelvis is always below 2 m
    ("env.max_tilt_deg=0.001", "tilt", 1),       # the initial angular-velocity disturbance tilts it
])
def test_episode_ends_classifies_how_episodes_end(tmp_path, override, end, steps):
    from analysis import episode_ends

    res = episode_ends.main(["--policy", "zero", "--action", "task", "--episodes", "4", "--override", override,
                             "--override", "reference=standing", "--out", str(tmp_path)])
    df = pd.read_csv(tmp_path / "episodes.csv")
    assert len(df) == 4 and (df["end"] == end).all() and (df["steps"] == steps).all()
    assert res["all"][f"end_{end}"] == 4 and res["frame"] == "pelvis"
    assert json.load(open(tmp_path / "summary.json"))["all"]["mean_steps"] == steps


def test_episode_ends_leg_geoms_and_bad_policy(capsys):
    from analysis import episode_ends
    from tsloco.robot.model import build_model

    m = build_model("floor")
    left, right = episode_ends._leg_geoms(m)
    assert left.sum() > 0 and right.sum() > 0 and not (left & right).any()
    with pytest.raises(SystemExit):
        episode_ends.main(["--policy", "/nonexistent/run"])
    assert "error: --policy: checkpoint /nonexistent/run does not exist" in capsys.readouterr().err


def test_walking_bar_over_checkpoints(trained, tmp_path, capsys):
    from tsloco.eval.api import run_eval
    from tsloco.eval.walking import walking_report

    task = find_runs([str(trained)])[0]
    args = [task, "--every", "1", "--speeds", "0.5", "1.0", "--seconds", "2.5", "--episodes", "1",
            "--out", str(tmp_path / "wb")]
    res = walking_bar.main(args)
    name = os.path.basename(task)
    table = pd.read_csv(tmp_path / "wb" / f"{name}.csv")
    metrics = pd.read_csv(os.path.join(task, "metrics.csv"))
    assert list(table.iteration) == [2] and list(table.samples) == [int(metrics.samples.iloc[-1])]
    df, _ = run_eval(os.path.join(task, "checkpoints", "model_2.pt"), speeds=(0.5, 1.0), seconds=2.5,
                     out_dir=str(tmp_path / "ev"), rerun=False)
    direct = walking_report(df)
    assert bool(table.walks.iloc[0]) == direct["walks"] and int(table.falls.iloc[0]) == direct["falls"]
    assert table.max_tilt_deg.iloc[0] == pytest.approx(direct["max_tilt_deg"])
    assert res[name]["evaluated"] == 1 and os.path.isfile(tmp_path / "wb" / f"{name}.png")
    walking_bar.main(args)  # again: nothing new to evaluate, the table is unchanged
    assert pd.read_csv(tmp_path / "wb" / f"{name}.csv").equals(table)
    assert table.max_tilt_late_deg.iloc[0] == pytest.approx(direct["max_tilt_late_deg"])
    late = [c for c in table.columns if "late" in c]
    assert len(late) == 4 and table.max_tilt_late_deg.iloc[0] <= table.max_tilt_deg.iloc[0]
    table.drop(columns=late).to_csv(tmp_path / "wb" / f"{name}.csv", index=False)  # a table from before
    walking_bar.main([*args, "--fill-late"])  # evaluated again: the same row, now with its late columns
    filled = pd.read_csv(tmp_path / "wb" / f"{name}.csv")
    pd.testing.assert_frame_equal(filled[table.columns], table)
    table.drop(columns=late).assign(falls=table.falls + 1).to_csv(tmp_path / "wb" / f"{name}.csv", index=False)
    with pytest.raises(SystemExit):  # a row the evaluation does not reproduce is an error, not overwritten
        walking_bar.main([*args, "--fill-late"])
    assert "falls evaluated again" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        walking_bar.main([str(tmp_path), "--out", str(tmp_path / "x")])
    assert "error:" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # --stop before the only checkpoint: nothing to evaluate
        walking_bar.main([task, "--every", "1", "--stop", "1", "--out", str(tmp_path / "y")])
    assert "no checkpoint" in capsys.readouterr().err


def test_walking_bar_confirms_a_walk_on_fresh_episodes(trained, tmp_path):
    """``--confirm-seed N``: a walking row is evaluated again with evaluation seed N, and
    ``walks_confirmed`` is that evaluation's verdict (checked against it directly); done once."""
    from tsloco.eval.api import run_eval
    from tsloco.eval.walking import walking_report

    task = find_runs([str(trained)])[0]
    name = os.path.basename(task)
    args = [task, "--every", "1", "--speeds", "0.5", "--seconds", "1.0", "--episodes", "1",
            "--out", str(tmp_path / "wb")]
    walking_bar.main(args)
    path = tmp_path / "wb" / f"{name}.csv"
    table = pd.read_csv(path)
    assert "walks_confirmed" not in table  # nothing asked for
    table.assign(walks=True).to_csv(path, index=False)  # as if the first evaluation had walked
    walking_bar.main([*args, "--confirm-seed", "5"])
    confirmed = pd.read_csv(path)
    df, _ = run_eval(os.path.join(task, "checkpoints", "model_2.pt"), speeds=(0.5,), seconds=1.0, seed=5,
                     out_dir=str(tmp_path / "ev"), rerun=False)
    again = walking_report(df)
    assert bool(confirmed.walks_confirmed.iloc[0]) == again["walks"]
    assert bool(confirmed.walks_late_tilt_confirmed.iloc[0]) == again["walks_late_tilt"]
    assert int(confirmed.confirm_seed.iloc[0]) == 5
    walking_bar.main([*args, "--confirm-seed", "5"])  # again: already confirmed, nothing evaluated
    assert pd.read_csv(path).equals(confirmed)
    # a row that walks only with the late tilt is evaluated again as well
    table.assign(walks=False, walks_late_tilt=True).to_csv(path, index=False)
    walking_bar.main([*args, "--confirm-seed", "5"])
    late = pd.read_csv(path)
    assert bool(late.walks_late_tilt_confirmed.iloc[0]) == again["walks_late_tilt"]
    assert bool(late.walks_confirmed.iloc[0]) == again["walks"] and int(late.confirm_seed.iloc[0]) == 5
    with pytest.raises(SystemExit):
        walking_bar.main([*args, "--confirm-seed", "0"])  # the bar's own seed confirms nothing
    import shutil

    copy = shutil.copytree(task, tmp_path / "runs" / name)  # --in-run: the table is the run's own, in place
    shutil.copyfile(path, copy / "walking_bar.csv")
    res = walking_bar.main([str(copy), *args[1:-2], "--in-run", "--confirm-seed", "5", "--out", str(tmp_path / "w2")])
    assert res[name]["table"] == str(copy / "walking_bar.csv") and not (tmp_path / "w2" / f"{name}.csv").exists()
    assert pd.read_csv(copy / "walking_bar.csv").equals(late)  # already confirmed there: nothing evaluated
    with pytest.raises(SystemExit):
        walking_bar.main(["pretrained:task", "--in-run"])  # a shipped policy has no run to keep it in


def test_robustness_curve_over_checkpoints(trained, tmp_path, capsys):
    """The push sweep per checkpoint: its rows are the sweep's own on that checkpoint, ``all``
    pools the directions, a re-run evaluates nothing new, other sweep options are refused."""
    from analysis import robustness, robustness_curve

    task = find_runs([str(trained)])[0]
    sweep = ["--speeds", "0.5", "--forces", "150", "--directions", "left,right", "--phases", "0",
             "--seconds", "1", "--push-time", "0.25"]
    res = robustness_curve.main([task, "--every", "1", *sweep, "--out", str(tmp_path / "rc")])
    name = os.path.basename(task)
    table = pd.read_csv(tmp_path / "rc" / f"{name}.csv")
    assert list(table.iteration) == [2, 2, 2] and list(table.direction) == ["left", "right", "all"]
    direct = robustness.main(["--policy", os.path.join(task, "checkpoints", "model_2.pt"), *sweep,
                              "--out", str(tmp_path / "direct")])["summary"].set_index("direction")
    for d in ("left", "right"):
        row = table[table.direction == d].iloc[0]
        assert row.falls == direct.loc[d, "falls"] and row.episodes == direct.loc[d, "episodes"] == 1
    pooled = table[table.direction == "all"].iloc[0]
    assert pooled.episodes == 2 and pooled.falls == direct["falls"].sum()
    assert pooled.survival == pytest.approx(1 - pooled.falls / 2)
    assert os.path.isfile(tmp_path / "rc" / f"{name}.png") and name in res
    robustness_curve.main([task, "--every", "1", *sweep, "--out", str(tmp_path / "rc")])  # nothing new
    assert pd.read_csv(tmp_path / "rc" / f"{name}.csv").equals(table)
    with pytest.raises(SystemExit):
        robustness_curve.main([task, "--every", "1", *sweep[:-2], "--push-time", "0.5", "--out", str(tmp_path / "rc")])
    assert "other sweep options" in capsys.readouterr().err
    both = robustness_curve.main([*find_runs([str(trained)]), "--every", "1", *sweep, "--out", str(tmp_path / "rc")])
    assert len(both) == 2 and both[name]["table"].equals(table)  # the task run's rows reused
    assert os.path.isfile(tmp_path / "rc" / "robustness_curve.png")  # the runs side by side


def test_robustness_sweep_reuses_an_episode_set_only_for_the_same_checkpoint_and_settings(trained, tmp_path):
    """A second sweep with one more policy evaluates only that policy; a checkpoint file whose
    weights changed, another setting or ``--fresh`` are evaluated again."""
    import shutil

    import torch

    from analysis import robustness

    task, joint = find_runs([str(trained)])
    run = shutil.copytree(task, tmp_path / "task_copy")
    ckpt = str(run / "checkpoints" / "model_2.pt")
    sweep = ["--speeds", "0.5", "--forces", "150", "--directions", "left", "--phases", "0", "--seconds", "0.5",
             "--push-time", "0.25", "--out", str(tmp_path / "o")]
    table = tmp_path / "o" / "evals" / "task_copy_f150_left_p0" / "rollouts.parquet"

    def stamp():
        return os.stat(table).st_mtime_ns

    first = robustness.main(["--policy", ckpt, *sweep])["summary"]
    t0 = stamp()
    both = robustness.main(["--policy", ckpt, "--policy", os.path.join(joint, "checkpoints", "model_2.pt"), *sweep])
    assert stamp() == t0  # reused
    assert both["summary"].iloc[:1].reset_index(drop=True).equals(first)
    assert len(both["summary"]) == 2  # the joint policy evaluated
    state = torch.load(ckpt, weights_only=False)
    for k, v in state["actor_state_dict"].items():
        if v.is_floating_point():
            v.mul_(1.5)
    torch.save(state, ckpt)
    robustness.main(["--policy", ckpt, *sweep])
    t1 = stamp()
    assert t1 != t0  # new weights: evaluated again
    robustness.main(["--policy", ckpt, *sweep[:-2], "--seed", "3", "--out", str(tmp_path / "o")])
    t2 = stamp()
    assert t2 != t1  # another seed
    robustness.main(["--policy", ckpt, *sweep[:-2], "--seed", "3", "--workers", "2", "--out", str(tmp_path / "o")])
    assert stamp() == t2  # the number of threads changes no episode
    robustness.main(["--policy", ckpt, *sweep[:-2], "--seed", "3", "--fresh", "--out", str(tmp_path / "o")])
    assert stamp() != t2


def test_analysis_without_the_cassie_model_says_so(tmp_path):
    r = subprocess.run([sys.executable, os.path.join(ROOT, "analysis", "episode_ends.py"), "--episodes", "1",
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=300,
                       env={**os.environ, "MENAGERIE_ROOT": str(tmp_path / "no_menagerie")})
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "error: cannot load Cassie" in r.stderr


# --- robustness to pushes ----------------------------------------------------------------
def test_recovery_time_from_a_synthetic_table():
    from analysis import robustness

    t = np.arange(0, 4.0, 0.025)
    v = np.where((t >= 1.0) & (t < 2.0), 1.6, 1.0)  # knocked 0.6 m/s off a 1 m/s command for 1 s
    df = pd.DataFrame({"episode": 0, "t": t, "cmd_vx": 1.0, "base_vx": v, "base_vy": 0.0, "base_qw": 1.0,
                       "base_qx": 0.0, "base_qy": 0.0, "base_qz": 0.0, "phase": (t / 0.8) % 1.0,
                       "terminated": False, "push_x": np.where((t >= 1.0) & (t < 1.1), 200.0, 0.0),
                       "push_y": 0.0, "push_z": 0.0})
    m = robustness.episode_metrics(df, tol=0.15, push_start=1.0, push_end=1.1).iloc[0]
    # the 20-sample (0.5 s) trailing mean is within 0.15 m/s of 1 m/s once at most 5 of its samples
    # are 1.6: from the sample at t = 2.0 + 14 × 0.025 = 2.35 s on
    assert m["recover_s"] == pytest.approx(2.35 - 1.1)
    assert m["phase_at_push"] == pytest.approx((1.0 / 0.8) % 1.0)
    assert m["peak_forward_change"] == pytest.approx(0.6) and not m["fell"]
    fell = df.assign(terminated=np.r_[np.zeros(len(t) - 1, bool), True])
    assert np.isnan(robustness.episode_metrics(fell, 0.15, 1.0, 1.1).iloc[0]["recover_s"])


def test_robustness_sweep_pushes_the_robot_the_way_it_says(tmp_path, capsys):
    """Zero residuals, one speed: a 300 N push to the left (heading frame) for 0.1 s moves the
    pelvis sideways, to the left, faster than the same episode without it."""
    from analysis import robustness

    res = robustness.main(["--policy", "zero", "--forces", "0,300", "--directions", "left,right", "--phases", "0",
                           "--speeds", "0.5", "--seconds", "0.8", "--push-time", "0.25", "--out", str(tmp_path)])
    for f in ("episodes.csv", "summary.csv", "robustness.json", "robustness.png"):
        assert (tmp_path / f).is_file()
    eps = pd.read_csv(tmp_path / "episodes.csv").set_index("direction")
    assert list(eps.index) == ["none", "left", "right"] and list(eps["impulse_Ns"]) == [0.0, 30.0, 30.0]
    assert eps.loc["none", "phase_at_push"] == pytest.approx(eps.loc["left", "phase_at_push"])  # same state
    assert eps.loc["left", "peak_side_speed"] > eps.loc["none", "peak_side_speed"] + 0.3
    side = {}
    for d in ("left", "right"):
        df = pd.read_parquet(tmp_path / "evals" / f"zero_(task)_f300_{d}_p0" / "rollouts.parquet")
        from analysis.common import to_heading

        _, vy = to_heading(df, "base_vx", "base_vy")
        side[d] = vy[(df["t"] > 0.3).to_numpy() & (df["t"] < 0.45).to_numpy()].mean()
    assert side["left"] > 0.3 and side["right"] < -0.3
    assert set(res["summary"]["direction"]) == {"none", "left", "right"}
    with pytest.raises(SystemExit):
        robustness.main(["--policy", "zero", "--directions", "up", "--out", str(tmp_path)])
    assert "unknown ['up']" in capsys.readouterr().err


def test_robustness_vary_repeats_the_sweep_per_value(tmp_path, capsys):
    import yaml

    from analysis import robustness

    res = robustness.main(["--policy", "zero", "--forces", "0", "--phases", "0", "--speeds", "0.5", "--seconds", "0.6",
                           "--push-time", "0.2", "--vary", "sim.actuator.delay_ticks=0,12", "--out", str(tmp_path)])
    s = res["summary"]
    assert list(s["value"]) == ["0", "12"] and set(s["vary"]) == {"sim.actuator.delay_ticks"}
    assert (tmp_path / "robustness_vary.png").is_file()
    delays = [yaml.safe_load(open(tmp_path / "evals" / f"zero_(task)_f0_none_p0_v{i}" / "eval.yaml"))
              ["config"]["sim"]["actuator"]["delay_ticks"] for i in (0, 1)]
    assert delays == [0, 12]  # the value reached the simulation
    robustness.main(["--policy", "zero", "--forces", "0", "--phases", "0", "--speeds", "0.5", "--seconds", "0.3",
                     "--push-time", "0.1", "--vary", "randomize=none,dynamics", "--out", str(tmp_path / "r")])
    drawn = [yaml.safe_load(open(tmp_path / "r" / "evals" / f"zero_(task)_f0_none_p0_v{i}" / "eval.yaml"))
             ["episodes"][0]["dynamics"] for i in (0, 1)]
    assert drawn[0]["delay_ticks"] == 6 and drawn[1]["mass_kg"] != drawn[0]["mass_kg"]  # nominal, then drawn
    with pytest.raises(SystemExit):
        robustness.main(["--policy", "zero", "--vary", "env.num_envs=1,2", "--out", str(tmp_path)])
    assert "only sim.*" in capsys.readouterr().err


def test_robustness_sensor_noise_sweep_and_survival_intervals(tmp_path):
    """``--set randomize=sensors --vary randomize.obs_noise_scale=0,2``: the noise reaches the
    episodes (another trajectory); survival has its exact binomial CI."""
    import yaml
    from scipy.stats import beta

    from analysis import robustness

    res = robustness.main(["--policy", "zero", "--forces", "0", "--phases", "0", "--speeds", "0.5", "--seconds", "0.3",
                           "--push-time", "0.1", "--set", "randomize=sensors",
                           "--vary", "randomize.obs_noise_scale=0,2", "--out", str(tmp_path)])
    evals = [tmp_path / "evals" / f"zero_(task)_f0_none_p0_v{i}" for i in (0, 1)]
    cfg = [yaml.safe_load(open(e / "eval.yaml"))["config"]["randomize"] for e in evals]
    assert [c["name"] for c in cfg] == ["sensors", "sensors"] and [c["obs_noise_scale"] for c in cfg] == [0, 2]
    base = [pd.read_parquet(e / "rollouts.parquet").filter(like="base_").to_numpy() for e in evals]
    assert np.abs(base[0] - base[1]).max() > 1e-3
    s = res["summary"]
    k, n = (s["episodes"] - s["falls"]).iloc[0], s["episodes"].iloc[0]
    lo = beta.ppf(0.025, k, n - k + 1) if k > 0 else 0.0  # Clopper-Pearson, from the beta quantiles
    hi = beta.ppf(0.975, k + 1, n - k) if k < n else 1.0
    assert s["survival_lo"].iloc[0] == pytest.approx(lo) and s["survival_hi"].iloc[0] == pytest.approx(hi)
    assert hi - lo > 0.5  # one episode says little


def test_robust_compare_pools_the_push_sweep_and_the_axes(tmp_path):
    """One command: the push sweep and an axis, their directions pooled per magnitude with
    exact binomial intervals, and the figure."""
    from analysis import robust_compare

    res = robust_compare.main(["--policy", "zero", "--speeds", "0.5", "--forces", "0,300", "--phases", "0",
                               "--axes", "delay", "--axis-force", "300", "--seconds", "1.7", "--out", str(tmp_path)])
    t = res["table"]
    for f in ("compare.csv", "compare.png", "pushes/robustness.png", "axes/delay/summary.csv"):
        assert (tmp_path / f).is_file(), f
    push = t[t["axis"] == "push"].set_index("force_N")
    assert push.loc[0.0, "episodes"] == 1 and push.loc[300.0, "episodes"] == 4  # 4 directions pooled
    delay = t[t["axis"] == "delay"]
    assert list(delay["value"].astype(str).unique()) == ["0", "6", "12"]
    assert set(delay["episodes"]) == {1, 2}  # unpushed, and left + right
    assert (t["survival_lo"] <= t["survival"]).all() and (t["survival"] <= t["survival_hi"]).all()
    eps = pd.read_csv(tmp_path / "pushes" / "episodes.csv")
    assert push.loc[300.0, "falls"] == eps[eps["force_N"] == 300]["fell"].sum()
    md = (tmp_path / "compare.md").read_text().splitlines()
    assert md[0].startswith("| cell | `zero (task)` |") and len(md) == 2 + 2 + 3  # 2 magnitudes, 3 delays
    k = int(push.loc[300.0, "episodes"] - push.loc[300.0, "falls"])
    assert md[3].startswith(f"| push 300 N, all directions | {k}/4 (")


def test_robust_cells_count_each_cell_as_its_own_sweep_and_judge_it(trained, tmp_path):
    """The candidate's cells: the lateral count is seeds 1 and 2 of the sweep together, each cell
    as robustness.py counts it, the bar as walking_bar.py evaluates it (seed 0, then 11), and
    each verdict against its bar; a second call reuses every sweep."""
    from analysis import robust_cells, robustness

    task = find_runs([str(trained)])[0]
    ckpt = os.path.join(task, "checkpoints", "model_2.pt")
    small = ["--phases", "0", "--speeds", "0.5", "--seconds", "0.6", "--push-time", "0.25"]
    res = robust_cells.main(["--policy", ckpt, *small, "--bar-seconds", "2.2", "--bar-episodes", "1",
                             "--out", str(tmp_path / "c")])
    row = res["table"].iloc[0]
    lateral = [robustness.main(["--policy", ckpt, *small, "--forces", "200", "--directions", "left,right",
                                "--seed", str(s), "--out", str(tmp_path / f"l{s}")])["summary"] for s in (1, 2)]
    k = sum(int((t["episodes"] - t["falls"]).sum()) for t in lateral)
    assert (row.lateral_survived, row.lateral_episodes) == (k, 4) and row.all300_episodes == 4
    assert row.lateral_met == (k / 4 >= 0.95) and row.sensors_episodes == 2
    assert row.sensors_loss == pytest.approx(row.sensors_without - row.sensors_survived / 2)
    bar = walking_bar.bar_row(ckpt, walking_bar.parse_args([task, "--seconds", "2.2", "--episodes", "1"]))
    assert np.isclose(row.bar_speed_error, bar["max_speed_error"], equal_nan=True) and row.bar_walks == bar["walks"]
    assert row.bar_falls == bar["falls"] and row.bar_tilt_deg == pytest.approx(bar["max_tilt_deg"])
    assert row.done == (row.lateral_met and row.all300_met and row.sensors_met and row.bar_met)
    md = (tmp_path / "c" / "cells.md").read_text().splitlines()
    assert md[2].startswith(f"| `{ckpt}` | 2 | {k} of 4 (")
    stamp = os.stat(next((tmp_path / "c").rglob("rollouts.parquet"))).st_mtime_ns
    robust_cells.main(["--policy", ckpt, *small, "--bar-seconds", "2.2", "--bar-episodes", "1",
                       "--out", str(tmp_path / "c")])
    assert os.stat(next((tmp_path / "c").rglob("rollouts.parquet"))).st_mtime_ns == stamp
    import shutil

    copy = shutil.copytree(task, tmp_path / "runs" / os.path.basename(task))  # --in-run: the row kept in the run
    for _ in range(2):  # measured again: the row replaced, not repeated
        robust_cells.main(["--policy", str(copy / "checkpoints" / "model_2.pt"), *small, "--bar-seconds", "2.2",
                           "--bar-episodes", "1", "--out", str(tmp_path / "c"), "--in-run"])
    kept = pd.read_csv(copy / "robust_cells.csv")
    assert list(kept.iteration) == [2] and kept.lateral_survived.iloc[0] == k and kept.phases.iloc[0] == 0
    with pytest.raises(SystemExit):
        robust_cells.main(["--policy", "pretrained:task", "--in-run"])


def test_robust_stop_rule_fires_at_the_first_checkpoint_no_better_while_the_bar_holds():
    from analysis.robust_progress import stop_rule

    lateral = pd.Series({1100: 0.2, 1200: 0.6, 1300: 0.6, 1400: 0.9, 1500: 0.8, 1600: 1.0})
    # 1300 is no better than 1200 but 1200 misses the bar; 1500 is no better and 1400 and 1500 walk
    walks = pd.Series({1200: False, 1300: True, 1400: True, 1500: True, 1600: True})
    rule = stop_rule(lateral, walks, 100)
    assert rule["fires_at"] == 1500 and rule["candidates"] == [1400] and rule["best_survival"] == 0.9
    rule = stop_rule(lateral, walks.drop(1500), 100)  # 1500 not put to the bar: it does not walk
    assert rule["fires_at"] is None and rule["candidates"] == [1600]
    empty = stop_rule(lateral, pd.Series(dtype=bool), 100)
    assert empty["fires_at"] is None and empty["candidates"] == []


def test_robust_progress_keeps_its_tables_in_the_run_and_evaluates_only_new_checkpoints(trained, tmp_path):
    import shutil

    from analysis import robust_progress

    run = shutil.copytree(find_runs([str(trained)])[0], tmp_path / "robust_task_s0")
    args = [str(run), "--every", "1", "--start", "1", "--phases", "0", "--seconds", "0.6", "--push-time", "0.25",
            "--bar-seconds", "0.5", "--bar-episodes", "1", "--out", str(tmp_path / "o")]
    res = robust_progress.main(args)
    for f in ("robustness_curve.csv", "robustness_curve_all300.csv", "walking_bar.csv"):
        assert (run / f).is_file(), f
    lateral = pd.read_csv(run / "robustness_curve.csv")
    its = sorted(lateral["iteration"].unique())
    assert its and set(pd.read_csv(run / "walking_bar.csv")["iteration"]) == set(its)
    assert set(lateral["direction"]) == {"left", "right", "all"}
    assert set(pd.read_csv(run / "robustness_curve_all300.csv")["direction"]) == {"forward", "backward", "left",
                                                                                 "right", "all"}
    v = res["runs"]["robust_task_s0"]
    assert v["cap"] is None  # not a fork: no recipe cap
    assert v["verdict"].startswith("the stop rule fires" if v["fires_at"] is not None else "the stop rule has not")
    before = {f: pd.read_csv(run / f) for f in ("robustness_curve.csv", "walking_bar.csv")}
    robust_progress.main(args)  # nothing new to evaluate: the same tables
    for f, t in before.items():
        assert pd.read_csv(run / f).equals(t), f
    assert "### robust_task_s0" in (tmp_path / "o" / "progress.md").read_text()
    fresh = shutil.copytree(find_runs([str(trained)])[0], tmp_path / "early" / "robust_task_s1")
    res = robust_progress.main([str(fresh), *args[1:-2], "--bar-start", "99", "--all300-start", "99",
                                "--out", str(tmp_path / "o2")])  # no checkpoint from their start yet: not an error
    assert not (fresh / "walking_bar.csv").exists() and (fresh / "robustness_curve.csv").is_file()
    assert res["runs"]["robust_task_s1"]["candidates"] == []


# --- policy steps (analysis/policy_steps.py) --------------------------------------------------
@pytest.fixture(scope="module")
def saved_every_iteration(tmp_path_factory):
    """A 2-iteration task-space run with a checkpoint after each iteration."""
    d = tmp_path_factory.mktemp("steps") / "task_s0"
    train([*TINY, "action=task", "train.save_interval=1", f"hydra.run.dir={d}"], ROOT)
    return str(d)


def test_policy_step_kl_is_the_gaussian_kl_of_the_two_policies_means(saved_every_iteration):
    """The KL between two checkpoints on the same observations equals the closed form
    sum (mu_b - mu_a)^2 / (2 sigma^2) from the deterministic actions and the configured sigma;
    a checkpoint against itself moves nothing."""
    from analysis import policy_steps
    from tsloco.config import ppo_config
    from tsloco.eval.rollout import policy_fn
    from tsloco.runs import load_actor, load_checkpoint, saved_config

    cfg = saved_config(saved_every_iteration)
    train_cfg = ppo_config(cfg, int(cfg.env.num_envs))
    a, b = (load_actor(train_cfg, load_checkpoint(os.path.join(saved_every_iteration, "checkpoints", f"model_{i}.pt")))
            for i in (1, 2))
    obs = np.random.default_rng(0).normal(size=(64, 47))
    sigma = float(np.exp(cfg.action.log_std))
    dmu = policy_fn(b)(obs) - policy_fn(a)(obs)
    s = policy_steps.step_size(a, b, obs)
    assert s["kl"] == pytest.approx(np.mean(np.sum(dmu ** 2, axis=1)) / (2 * sigma ** 2), rel=1e-4)
    assert s["sigma"] == pytest.approx(sigma, rel=1e-6) and s["kl"] > 0
    assert s["dmu_over_sigma"] == pytest.approx(np.sqrt(np.mean(dmu ** 2)) / sigma, rel=1e-4)
    assert policy_steps.step_size(a, a, obs)["kl"] == 0.0


def test_policy_steps_over_checkpoints(saved_every_iteration, tmp_path, capsys):
    from analysis import policy_steps

    args = [saved_every_iteration, "--every", "1", "--gap", "1", "--envs", "2", "--steps", "4",
            "--out", str(tmp_path / "ps")]
    res = policy_steps.main(args)
    table = pd.read_csv(tmp_path / "ps" / "policy_steps.csv")
    metrics = pd.read_csv(os.path.join(saved_every_iteration, "metrics.csv"))
    assert list(zip(table.iteration, table.next_iteration)) == [(1, 2)] and res["evaluated"] == 1
    assert table.samples.iloc[0] == metrics.samples.iloc[0] and table.observations.iloc[0] == 8
    assert table.learning_rate.iloc[0] == pytest.approx(metrics.learning_rate.iloc[1])
    assert table.kl.iloc[0] > 0 and os.path.isfile(tmp_path / "ps" / "policy_steps.png")
    assert "task" in capsys.readouterr().out
    assert policy_steps.main(args)["evaluated"] == 0  # already in the table
    with pytest.raises(SystemExit):
        policy_steps.main([saved_every_iteration, "--gap", "5", "--out", str(tmp_path / "x")])
    assert "no pair of checkpoints" in capsys.readouterr().err
