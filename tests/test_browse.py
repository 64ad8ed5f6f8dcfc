"""python -m tsloco.viz.browse: a sweep of real tiny runs as one recording —
one series per run plus the mean ± std per action space (aligned on samples), colours
by action space, eval rollouts as tabs, the blueprint; bad input in one line."""

import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from cli import train
from test_rerun import column, read_blueprint, read_rrd

TINY = ["env.num_envs=2", "env.workers=1", "ppo.samples_per_iteration=40", "ppo.minibatch_size=20",
        "train.iterations=3", "reference=standing"]
HEADLINE = ("mean_reward", "mean_episode_length", "fall_rate", "mean_speed_error")


def _train(args, cwd):
    train(args, cwd)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """A real sweep (task, joint × seeds 0, 1), a joint seed-2 run at 60 samples per iteration
    without train.rrd, and one eval rollout of task_s0."""
    from tsloco.eval import run_eval

    tmp = tmp_path_factory.mktemp("browse")
    _train([*TINY, "seed=0..1", "action=task,joint", f"hydra.sweep.dir={tmp / 'sweep'}"], tmp)
    _train([*TINY, "ppo.samples_per_iteration=60", "action=joint", "seed=2", "log.rerun=false",
            f"hydra.run.dir={tmp / 'extra'}"], tmp)
    run_eval(checkpoint=str(tmp / "sweep" / "0_task_s0"), speeds=[0.5], seconds=0.5,
             out_dir=str(tmp / "sweep" / "0_task_s0" / "eval" / "t1"), overrides=["log.rerun_hz=40"])
    return tmp


def _metrics(sweep, run):
    return pd.read_csv(sweep / run / "metrics.csv")


def test_sweep_rrd_has_one_series_per_run_plus_the_means(sweep, capsys):
    from tsloco.viz.browse import SPACE_COLORS, main

    out = sweep / "sweep.rrd"
    assert main([str(sweep / "sweep"), str(sweep / "extra"), "--out", str(out)]) == str(out)
    assert "task: 2 run(s) (task_s0, task_s1)" in capsys.readouterr().out
    assert not (sweep / "extra" / "train.rrd").exists()  # metrics.csv alone is enough
    assert subprocess.run(["rerun", "rrd", "verify", str(out)], capture_output=True, timeout=120).returncode == 0
    ents = read_rrd(out)
    runs = {"task_s0": "sweep/0_task_s0", "task_s1": "sweep/2_task_s1", "joint_s0": "sweep/1_joint_s0",
            "joint_s1": "sweep/3_joint_s1", "joint_s2": "extra"}
    for c in (*HEADLINE, "mean_step_reward", "r_lfoot", "loss_value", "samples_per_s"):
        children = {e.rsplit("/", 1)[1] for e in ents if e.startswith(f"/curves/{c}/")}
        assert children == {*runs, "mean_task", "mean_joint"}, c
    for name, rel in runs.items():  # each run's series = its metrics.csv, on iteration and samples
        df = _metrics(sweep, rel)
        batches = ents[f"/curves/mean_step_reward/{name}"]
        np.testing.assert_allclose(np.ravel(column(batches, "Scalars:scalars")), df["mean_step_reward"], rtol=1e-12)
        assert column(batches, "iteration") == [1, 2, 3] and column(batches, "samples") == df["samples"].tolist()
        style = [b for b in batches if "SeriesLines:colors" in b.schema.names][0]
        rgba = style.column("SeriesLines:colors").to_pylist()[0][0]
        assert rgba >> 8 == int.from_bytes(bytes(SPACE_COLORS[name.split("_")[0]]), "big"), name
        assert style.column("SeriesLines:names").to_pylist()[0] == [name]

    def mean(space):  # the means are on samples only
        b = [b for b in ents[f"/curves/mean_step_reward/mean_{space}"] if "samples" in b.schema.names]
        assert not any("iteration" in x.schema.names for x in b)
        return (np.array([t for x in b for t in x.column("samples").to_pylist()]),
                np.array([t for x in b for t in x.column("Scalars:scalars").to_pylist()]))

    # task: the same samples per iteration, no interpolation; mean, mean + std, mean − std
    s, v = mean("task")
    vals = np.vstack([_metrics(sweep, runs[n])["mean_step_reward"] for n in ("task_s0", "task_s1")])
    assert s.tolist() == [40, 80, 120]
    np.testing.assert_allclose(v, np.stack([vals.mean(0), vals.mean(0) + vals.std(0), vals.mean(0) - vals.std(0)], 1),
                               rtol=1e-12)
    # joint: 40/80/120 and 60/120/180 samples -> the union inside the range all cover, interpolated
    s, v = mean("joint")
    assert s.tolist() == [60, 80, 120]
    vals = np.vstack([np.interp(s, _metrics(sweep, runs[n])["samples"], _metrics(sweep, runs[n])["mean_step_reward"])
                      for n in ("joint_s0", "joint_s1", "joint_s2")])
    np.testing.assert_allclose(v[:, 0], vals.mean(0), rtol=1e-12)
    np.testing.assert_allclose(v[:, 1] - v[:, 0], vals.std(0), rtol=1e-9, atol=1e-12)
    # the eval rollout, re-rooted, and the blueprint: curves first (on samples), then the rollout tab
    ep = "/rollouts/task_s0/t1/episodes/00_v0.50"
    assert any("Transform3D:translation" in b.schema.names for b in ents[f"{ep}/world/robot/cassie-pelvis"])
    bp = read_blueprint(out)
    assert bp["timeline"] == "samples" and bp["active_tab"] == "learning curves"
    assert bp["tabs"] == ["learning curves", "reward terms", "training", "task_s0 00_v0.50"]
    origins = {o for cls, _, o in bp["views"] if cls == "TimeSeries"}
    assert {f"curves/{c}" for c in (*HEADLINE, "r_lfoot", "r_action_smooth", "loss_value")} <= origins
    assert ("3D", "3D", ep[1:] + "/world") in bp["views"]


def test_bad_input_gives_one_line(sweep, tmp_path, capsys):
    from tsloco.viz.browse import main

    # a run directory before its first iteration: .hydra but no metrics.csv
    fresh = tmp_path / "fresh"
    shutil.copytree(sweep / "extra" / ".hydra", fresh / ".hydra")
    r = subprocess.run([sys.executable, "-m", "tsloco.viz.browse", str(fresh)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr == f"error: {fresh}: no metrics.csv (the run has not finished an iteration)\n"
    assert not (fresh / "sweep.rrd").exists()
    (tmp_path / "empty").mkdir()
    header = tmp_path / "header_only"
    shutil.copytree(sweep / "extra" / ".hydra", header / ".hydra")
    (header / "metrics.csv").write_text((sweep / "extra" / "metrics.csv").read_text().splitlines()[0] + "\n")
    cases = ((tmp_path / "empty", "holds no training run (no metrics.csv in it or its subdirectories)"),
             (tmp_path / "missing", "is not a directory"), (header, "metrics.csv: no iterations"))
    for path, message in cases:
        with pytest.raises(SystemExit) as exc:
            main([str(path)])
        err = capsys.readouterr().err
        assert exc.value.code == 2 and err.startswith("error: ") and message in err and err.count("\n") == 1, err
    # inside a sweep, a run without metrics.csv yet is skipped with a warning
    shutil.copytree(sweep / "extra", tmp_path / "partial" / "a")
    shutil.copytree(fresh, tmp_path / "partial" / "b")
    main([str(tmp_path / "partial"), "--no-rollouts"])
    captured = capsys.readouterr()
    assert f"warning: skipping {tmp_path / 'partial' / 'b'}: no metrics.csv" in captured.err
    assert "joint: 1 run(s) (joint_s2)" in captured.out and (tmp_path / "partial" / "sweep.rrd").is_file()
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0 and "--out" in capsys.readouterr().out
