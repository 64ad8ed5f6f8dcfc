"""Training entry point: Hydra groups, seed ranges, validation before any run
directory, determinism, resume, Ctrl-C checkpoints (small configs, subprocesses)."""

import csv
import os
import signal
import subprocess
import sys
import time

import pytest
import torch

TINY = ["env.num_envs=2", "env.workers=1", "ppo.samples_per_iteration=40", "ppo.minibatch_size=20",
        "train.iterations=1", "reference=standing"]


def _train(args, tmp_path, timeout=300, check=True):
    r = subprocess.run([sys.executable, "-m", "tsloco.train", *args], cwd=tmp_path, capture_output=True,
                       text=True, timeout=timeout, env=dict(os.environ))
    if check and r.returncode != 0:
        raise AssertionError(f"train failed ({r.returncode}):\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
    return r


def _rows(run_dir):
    with open(os.path.join(run_dir, "metrics.csv")) as f:
        return list(csv.DictReader(f))


def test_seed_range_runs_a_multirun_of_inclusive_seeds(tmp_path):
    sweep = tmp_path / "sweep"
    _train([*TINY, "seed=0..2", f"hydra.sweep.dir={sweep}"], tmp_path)
    runs = sorted(p for p in os.listdir(sweep) if os.path.isdir(sweep / p) and not p.startswith("."))
    assert runs == ["0_task_s0", "1_task_s1", "2_task_s2"]
    for r in runs:
        rows = _rows(sweep / r)
        assert len(rows) == 1 and int(rows[0]["samples"]) == 40
        assert os.path.isfile(sweep / r / "checkpoints" / "latest.pt")
        assert os.path.isfile(sweep / r / "manifest.json")
        assert os.path.isfile(sweep / r / ".hydra" / "config.yaml")


def test_same_seed_gives_identical_first_iteration(tmp_path):
    rows = []
    for name in ("a", "b"):
        _train([*TINY, "action=joint", "seed=7", f"hydra.run.dir={tmp_path / name}"], tmp_path)
        rows.append(_rows(tmp_path / name)[0])
    skip = {"wall_time_s", "iteration_time_s", "samples_per_s"}
    assert {k: v for k, v in rows[0].items() if k not in skip} == {k: v for k, v in rows[1].items() if k not in skip}
    _train([*TINY, "action=joint", "seed=8", f"hydra.run.dir={tmp_path / 'c'}"], tmp_path)
    assert _rows(tmp_path / "c")[0]["mean_step_reward"] != rows[0]["mean_step_reward"]


@pytest.mark.parametrize("args, message", [
    (["action=torque"], "unknown action 'torque'; valid choices: joint, task"),
    (["env.num_envs=0"], "env.num_envs must be >= 1"),
    (["gains.kp_swing=[1,2]"], "kp_swing must have 3 entries"),
    (["ppo.schedule=sometimes"], "ppo.schedule must be fixed or adaptive"),
    (["log.rerun_rollout_every=-1"], "log.rerun_rollout_every must be >= 0"),
])
def test_bad_configuration_fails_before_any_run_directory(tmp_path, args, message):
    r = _train([*TINY, *args, f"hydra.run.dir={tmp_path / 'run'}"], tmp_path, check=False)
    assert r.returncode != 0
    assert message in r.stderr + r.stdout
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "run").exists() and not (tmp_path / "outputs").exists()


def test_resume_continues_the_iteration_count(tmp_path):
    run = tmp_path / "run"
    _train([*TINY, f"hydra.run.dir={run}"], tmp_path)
    _train([f"resume={run}", "train.iterations=2"], tmp_path)
    rows = _rows(run)
    assert [int(r["iteration"]) for r in rows] == [1, 2, 3]
    assert [int(r["samples"]) for r in rows] == [40, 80, 120]
    ck = torch.load(run / "checkpoints" / "latest.pt", weights_only=False)
    assert ck["iter"] == 3 and os.path.isfile(run / "checkpoints" / "model_3.pt")
    r = _train(["resume=/nonexistent/run"], tmp_path, check=False)
    assert r.returncode != 0 and "does not exist" in r.stderr


def test_ctrl_c_saves_a_checkpoint(tmp_path):
    run = tmp_path / "run"
    p = subprocess.Popen([sys.executable, "-m", "tsloco.train", *TINY, "train.iterations=1000",
                          f"hydra.run.dir={run}"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 240
    while time.time() < deadline and not (run / "metrics.csv").exists():
        time.sleep(0.5)
    time.sleep(1.0)
    p.send_signal(signal.SIGINT)
    p.communicate(timeout=120)
    ck = torch.load(run / "checkpoints" / "latest.pt", weights_only=False)
    assert ck["iter"] >= 1 and ck["iter"] == len(_rows(run))
