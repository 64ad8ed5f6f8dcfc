"""Training entry point: Hydra groups, seed ranges, validation before any run
directory, determinism, resume, Ctrl-C checkpoints (small configs, subprocesses)."""

import csv
import os
import re
import signal
import subprocess
import sys
import time

import pytest
import torch
from cli import train

TINY = ["env.num_envs=2", "env.workers=1", "ppo.samples_per_iteration=40", "ppo.minibatch_size=20",
        "train.iterations=1", "reference=standing"]


def _train(args, tmp_path, check=True):
    return train(args, tmp_path, check=check)


def _train_shell(args, tmp_path, timeout=300):
    """``python -m tsloco.train ARGS`` in a new interpreter (for what only a shell shows)."""
    r = subprocess.run([sys.executable, "-m", "tsloco.train", *args], cwd=tmp_path, capture_output=True,
                       text=True, timeout=timeout, env=dict(os.environ))
    if r.returncode != 0:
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
    skip = {"wall_time_s", "iteration_time_s", "samples_per_s", "collect_time_s", "learn_time_s"}
    assert {k: v for k, v in rows[0].items() if k not in skip} == {k: v for k, v in rows[1].items() if k not in skip}
    _train([*TINY, "action=joint", "seed=8", f"hydra.run.dir={tmp_path / 'c'}"], tmp_path)
    assert _rows(tmp_path / "c")[0]["mean_step_reward"] != rows[0]["mean_step_reward"]


@pytest.mark.parametrize("args, message", [
    (["action=torque"], "unknown action 'torque'; valid choices: joint, task, task_ik"),
    (["env.num_envs=0"], "env.num_envs must be >= 1"),
    (["gains.kp_swing=[1,2]"], "kp_swing must have 3 entries"),
    (["ppo.schedule=sometimes"], "ppo.schedule must be fixed or adaptive"),
    (["log.rerun_rollout_every=-1"], "log.rerun_rollout_every must be >= 0"),
    (["train.update_threads=0"], "train.update_threads must be >= 1 or null"),
    (["action.frame=world"], "unknown task-space frame 'world'; valid: heading, pelvis"),
    (["env.max_tilt_deg=0"], "env.max_tilt_deg must be in (0, 180] or null"),
    (["ppo.learning_rate_steps=[[100,1e-3],[50,1e-4]]"], "ppo.learning_rate_steps must be [[samples, rate], ...]"),
    (["env.init_joint_vel=random"], "unknown env.init_joint_vel 'random'; valid: reference, zero"),
    (["env.num_envs=abc"], "env.num_envs must be an integer, got 'abc'"),
])
def test_bad_configuration_fails_before_any_run_directory(tmp_path, monkeypatch, args, message):
    """The command's own ``main`` in this process (the shell's path is the next test's)."""
    from tsloco.train import main

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", ["tsloco.train", *TINY, *args, f"hydra.run.dir={tmp_path / 'run'}"])
    with pytest.raises(SystemExit) as exc:
        main()
    assert exc.value.code != 0 and message in str(exc.value.code)
    assert not (tmp_path / "run").exists() and not (tmp_path / "outputs").exists()


def test_the_command_line_answers_a_bad_choice_without_a_traceback(tmp_path):
    r = _train([*TINY, "action=torque", f"hydra.run.dir={tmp_path / 'run'}"], tmp_path, check=False)
    assert r.returncode != 0
    assert "unknown action 'torque'; valid choices: joint, task, task_ik" in r.stderr + r.stdout
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "run").exists() and not (tmp_path / "outputs").exists()


@pytest.mark.parametrize("override, message", [
    ("env.num_envs=abc", "env.num_envs must be an integer, got 'abc'"),
    ("env.num_envs=3.5", "env.num_envs must be an integer, got 3.5"),
    ("train.iterations=1.5", "train.iterations must be an integer, got 1.5"),
    ("ppo.epochs=abc", "ppo.epochs must be an integer, got 'abc'"),
    ("env.max_tilt_deg=abc", "env.max_tilt_deg must be a number or null, got 'abc'"),
    ("env.workers=two", "env.workers must be an integer or null, got 'two'"),
    ("reward.scales.base_xvel=abc", "reward.scales.base_xvel must be a number, got 'abc'"),
    ("log.rerun=3", "log.rerun must be true or false, got 3"),
    ("env.speed_range=1", "env.speed_range must be a list of numbers, got 1"),
    ("gains.kp_swing=abc", "gains.kp_swing must be a number or a list of numbers, got 'abc'"),
    ("gains.kp_swing=[1,2]", "gains.kp_swing must have 3 entries, got 2: [1.0, 2.0]"),  # plain numbers
    ("gains.kp_swing=[-1,2,3]", "gains.kp_swing must be finite and non-negative, got [-1.0, 2.0, 3.0]"),
    ("reference.library=springy", "unknown reference.library 'springy'; valid: default, bouncing"),
])
def test_a_bad_value_names_its_key_in_plain_numbers(override, message):
    """What the command line answers before anything is written (``validate_overrides``)."""
    from tsloco.train import validate_overrides

    with pytest.raises(SystemExit) as exc:
        validate_overrides([override])
    assert message in str(exc.value) and "np." not in str(exc.value)


def test_values_of_their_kind_pass():
    from tsloco.train import validate_overrides

    validate_overrides(["env.max_tilt_deg=30", "env.max_tilt_deg=null", "env.workers=null", "action.scale=0.5",
                        "action.scale=[1,1,1,1,1,1,1,1,1,2]", "gains.xd_ref_swing=1", "log.rerun_hz=100.5",
                        "+experiment=walk"])


def test_sweep_values_as_hydra_reads_them():
    from tsloco.train import _sweep_values

    assert _sweep_values("range(5)") == ["0", "1", "2", "3", "4"]
    assert _sweep_values("range(2,5)") == ["2", "3", "4"]
    assert _sweep_values("range(0, 10, 5)") == ["0", "5"]
    assert _sweep_values("task,joint") == ["task", "joint"]
    assert _sweep_values("[0.5,1.0]") == ["[0.5,1.0]"]


def test_a_two_seed_sweep_through_submitit_runs_as_on_a_cluster(tmp_path):
    """``hydra/launcher=submitit_local``: submitit's machinery (pickled jobs, subprocesses,
    its own working directory) that ``hydra/launcher=slurm`` uses on a cluster."""
    sweep = tmp_path / "sweep"
    _train_shell(["hydra/launcher=submitit_local", *TINY, "seed=0..1", f"hydra.sweep.dir={sweep}",
                  "hydra.launcher.timeout_min=20"], tmp_path, timeout=1200)
    runs = sorted(p for p in os.listdir(sweep) if (sweep / p).is_dir() and not p.startswith("."))
    assert runs == ["0_task_s0", "1_task_s1"]
    for r in runs:
        assert len(_rows(sweep / r)) == 1
        assert os.path.isfile(sweep / r / "checkpoints" / "latest.pt")
    assert (sweep / ".submitit").is_dir()  # the jobs went through submitit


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


def test_learning_rate_steps_switch_the_adam_step_by_samples(tmp_path):
    run = tmp_path / "run"
    _train([*TINY, "train.iterations=3", "ppo.learning_rate_steps=[[40,2e-4]]", f"hydra.run.dir={run}"], tmp_path)
    assert [float(r["learning_rate"]) for r in _rows(run)] == [1e-4, 2e-4, 2e-4]
    ck = torch.load(run / "checkpoints" / "latest.pt", weights_only=False)
    assert ck["optimizer_state_dict"]["param_groups"][0]["lr"] == 2e-4


def test_resume_may_lower_the_learning_rate_and_nothing_of_the_recipe_else(tmp_path):
    import json

    from omegaconf import OmegaConf

    run = tmp_path / "run"
    _train([*TINY, "ppo.learning_rate=1e-3", f"hydra.run.dir={run}"], tmp_path)
    r = _train([f"resume={run}", "ppo.learning_rate=2.5e-4", "train.iterations=1"], tmp_path)
    assert "ppo.learning_rate 0.001 -> 0.00025" in r.stderr
    rows = _rows(run)
    assert [float(r["learning_rate"]) for r in rows] == [1e-3, 2.5e-4]
    ck = torch.load(run / "checkpoints" / "latest.pt", weights_only=False)
    assert ck["optimizer_state_dict"]["param_groups"][0]["lr"] == 2.5e-4
    assert OmegaConf.load(run / ".hydra" / "config.yaml").ppo.learning_rate == 2.5e-4
    resumes = json.loads((run / "manifest.json").read_text())["resumes"]
    assert resumes == [{"iteration": 1, "changed": {"ppo.learning_rate": [1e-3, 2.5e-4]}}]
    _train([f"resume={run}", "train.iterations=1"], tmp_path)  # a plain resume keeps the lowered step, and the history
    assert float(_rows(run)[-1]["learning_rate"]) == 2.5e-4
    assert json.loads((run / "manifest.json").read_text())["resumes"] == resumes
    for bad in ("env.num_envs=4", "ppo.learning_rate=-1"):
        r = _train([f"resume={run}", bad], tmp_path, check=False)
        assert r.returncode != 0 and "Traceback" not in r.stderr, r.stderr
        assert ("env.num_envs cannot change on resume (saved 2, requested 4)" in r.stderr if bad.startswith("env")
                else "learning_rate" in r.stderr), r.stderr
    assert len(_rows(run)) == 3


def test_resume_records_the_value_an_older_config_was_read_with():
    """A run saved before a recipe key existed was read with that key's fallback; a resume
    that sets the key records that fallback as the old value, not None."""
    from omegaconf import OmegaConf

    from tsloco.config import compose
    from tsloco.training.resume import applied_value, resumed_config

    given = compose("train", ["gains.xd_ref_swing=[1.0]", "env.init_joint_vel=reference",
                              "ppo.learning_rate_steps=[[1000,1e-4]]"])
    saved = OmegaConf.create(OmegaConf.to_container(compose("train", []), resolve=True))  # as a run's file
    for key in ("gains.xd_ref_swing", "env.init_joint_vel", "ppo.learning_rate_steps"):
        group, name = key.split(".")
        del saved[group][name]
    assert applied_value(saved, "env.init_joint_vel") == "zero"  # what config.env_config reads for old runs
    cfg, changed = resumed_config(saved, given, ["gains.xd_ref_swing", "env.init_joint_vel",
                                                 "ppo.learning_rate_steps", "env.max_tilt_deg"])
    assert changed == {"gains.xd_ref_swing": [0.0, [1.0]], "env.init_joint_vel": ["zero", "reference"],
                       "ppo.learning_rate_steps": [[], [[1000, 1e-4]]]}
    assert OmegaConf.select(cfg, "gains.xd_ref_swing") == [1.0]


def test_resume_accepts_the_runs_own_command_line_and_names_real_changes():
    """``resume=RUN`` appended to the run's own command line (group choices and
    ``+experiment`` included) is accepted; a real change of a key that cannot change is
    refused with its saved and requested values, in plain numbers."""
    from omegaconf import OmegaConf

    from tsloco.config import ConfigError, compose
    from tsloco.training.resume import override_keys, resumed_config

    command = ["+experiment=walk", "action=task", "seed=3", "env.num_envs=32"]
    saved = OmegaConf.create(OmegaConf.to_container(compose("train", command), resolve=True))
    cfg, changed = resumed_config(saved, compose("train", command), override_keys(command))
    assert changed == {} and cfg == saved
    arm = ["+experiment=ablate_vref_swing", "action=task", "seed=3"]  # a curriculum key, through an experiment
    cfg, changed = resumed_config(saved, compose("train", arm), override_keys(arm))
    assert changed == {"gains.xd_ref_swing": [0.0, 1.0]} and cfg.gains.xd_ref_swing == 1.0
    for bad, expect in (([*command, "action=joint"], "action.name cannot change on resume (saved 'task', requested "
                                                      "'joint')"),
                        ([*command, "env.num_envs=4"], "env.num_envs cannot change on resume (saved 32, requested 4)"),
                        (["+experiment=ablate_logstd-2.0", "action=task"], "action.log_std cannot change on resume "
                                                                           "(saved -2.5, requested -2.0)")):
        with pytest.raises(ConfigError, match=re.escape(expect)):
            resumed_config(saved, compose("train", bad), override_keys(bad))


def test_a_fine_tune_takes_every_key_its_experiment_sets_also_where_it_equals_the_default():
    """``resume=<walking run> +experiment=robust``: the recipe's Adam step (task space's 1e-4 is
    conf/train.yaml's default), its empty step table and ``env.init_joint_vel=reference`` (the
    default too) replace the parent's 1e-3 with its drop and its ``zero``."""
    from omegaconf import OmegaConf

    from tsloco.config import compose
    from tsloco.training.resume import experiment_keys, override_keys, resumed_config

    parent = ["+experiment=walk", "action=task"]  # pretrained:task's recipe: 1e-3, 3e-4 from 3.01 M, zero
    saved = OmegaConf.create(OmegaConf.to_container(compose("train", parent), resolve=True))
    assert saved.ppo.learning_rate == 1e-3 and saved.ppo.learning_rate_steps and saved.env.init_joint_vel == "zero"
    fine = ["+experiment=robust", "action=task"]
    given = compose("train", fine)
    assert given.ppo.learning_rate == compose("train", []).ppo.learning_rate  # the value that was dropped
    cfg, changed = resumed_config(saved, given, override_keys(fine))
    assert cfg.ppo.learning_rate == given.ppo.learning_rate and list(cfg.ppo.learning_rate_steps) == []
    assert cfg.env.init_joint_vel == "reference" and cfg.randomize.name == "robust"
    assert {"ppo.learning_rate", "ppo.learning_rate_steps", "env.init_joint_vel"} <= set(changed)
    # the keys of included experiments and of group overrides count too
    assert {"ppo", "env.max_tilt_deg", "env.init_joint_vel"} <= set(experiment_keys("ablate_adam_paper"))
    assert "experiment_name" not in experiment_keys("robust") and experiment_keys("no_such_recipe") == []


def _start(args, run, tmp_path):
    return subprocess.Popen([sys.executable, "-m", "tsloco.train", *TINY, "train.iterations=1000", *args,
                             f"hydra.run.dir={run}"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _wait_rows(p, run, n, timeout=240):
    deadline = time.time() + timeout
    while time.time() < deadline and p.poll() is None:
        if (run / "metrics.csv").exists() and len(_rows(run)) >= n:
            return
        time.sleep(0.05)
    raise AssertionError(f"training did not log {n} iterations: {p.poll()}")


def _iterations(run):
    return [int(r["iteration"]) for r in _rows(run)]


@pytest.mark.parametrize("sig, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_sigint_and_sigterm_save_the_last_completed_iteration(tmp_path, sig, status):
    run = tmp_path / "run"
    p = _start([], run, tmp_path)
    _wait_rows(p, run, 2)
    p.send_signal(sig)
    _, err = p.communicate(timeout=120)
    assert p.returncode == status, err[-2000:]
    assert "Traceback" not in err and f"interrupted by {signal.Signals(sig).name}" in err
    ck = torch.load(run / "checkpoints" / "latest.pt", weights_only=False)
    assert ck["iter"] >= 2 and ck["iter"] == len(_rows(run))
    assert os.path.isfile(run / "checkpoints" / f"model_{ck['iter']}.pt")


def test_sigkill_then_resume_keeps_one_row_per_iteration(tmp_path):
    """A SIGKILL after the last checkpoint: resume cuts metrics.csv, train.rrd and
    TensorBoard back to the checkpoint, so every iteration appears exactly once."""
    run = tmp_path / "run"
    p = _start(["train.save_interval=5"], run, tmp_path)
    _wait_rows(p, run, 6)  # checkpoint at 5; the next one (10) is 4 iterations away
    p.kill()
    p.communicate(timeout=60)
    logged = _iterations(run)
    ck = torch.load(run / "checkpoints" / "latest.pt", weights_only=False)["iter"]
    assert ck % 5 == 0 and ck < max(logged)  # some logged iterations are past the checkpoint
    r = _train([f"resume={run}", "train.iterations=2"], tmp_path)
    assert f"cut back from {len(logged)} to {ck} rows" in r.stderr
    assert _iterations(run) == list(range(1, ck + 3))
    assert [int(x["samples"]) for x in _rows(run)] == [40 * i for i in range(1, ck + 3)]

    from rerun.chunk import RrdReader

    steps = {}
    for c in RrdReader(str(run / "train.rrd")).stream().to_chunks():
        if c.entity_path.startswith("/metrics/"):
            rb = c.to_record_batch()
            if "iteration" in rb.schema.names:
                steps.setdefault(c.entity_path, []).extend(rb.column("iteration").to_pylist())
    assert steps and all(sorted(v) == list(range(1, ck + 3)) for v in steps.values()), steps

    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(run))
    acc.Reload()
    tag = acc.Tags()["scalars"][0]
    assert [e.step for e in acc.Scalars(tag)] == list(range(0, ck + 2))


def test_corrupt_latest_checkpoint_falls_back_to_the_newest_intact_one(tmp_path):
    run = tmp_path / "run"
    _train([*TINY, "train.iterations=3", "train.save_interval=1", f"hydra.run.dir={run}"], tmp_path)
    ckpts = run / "checkpoints"
    for name in ("latest.pt", "model_3.pt"):
        data = (ckpts / name).read_bytes()
        (ckpts / name).write_bytes(data[: len(data) // 2])  # truncated, as by a full disk
    r = _train([f"resume={run}", "train.iterations=1"], tmp_path)
    assert "is truncated or corrupt; falling back to model_2.pt (iteration 2)" in r.stderr
    assert _iterations(run) == [1, 2, 3]
    assert torch.load(ckpts / "latest.pt", weights_only=False)["iter"] == 3
    r = _train([f"resume={ckpts / 'model_9.pt'}"], tmp_path, check=False)
    assert r.returncode != 0 and "does not exist" in r.stderr


def test_metrics_truncate_drops_later_repeated_and_half_written_rows(tmp_path):
    from tsloco.training.run_files import MetricsCSV

    path = tmp_path / "metrics.csv"
    path.write_text("iteration,samples,mean_reward\n1,40,1.0\n2,80,2.0\n2,80,2.0\n3,120,3.0\n4,16")
    assert MetricsCSV(str(path)).truncate(3) == (5, 3)
    assert path.read_text().splitlines() == ["iteration,samples,mean_reward", "1,40,1.0", "2,80,2.0", "3,120,3.0"]


def test_metrics_a_row_with_new_columns_extends_the_header(tmp_path):
    from tsloco.training.run_files import MetricsCSV

    path = tmp_path / "metrics.csv"
    m = MetricsCSV(str(path))
    m.write({"iteration": 1, "samples": 40})
    MetricsCSV(str(path)).write({"iteration": 2, "samples": 80, "pushes": 3})  # a resume with pushes on
    assert path.read_text().splitlines() == ["iteration,samples,pushes", "1,40,", "2,80,3"]


def test_resume_may_switch_on_pushes(tmp_path):
    """``resume=<run> randomize=push``: a curriculum change, recorded like a learning-rate change;
    the resumed iterations count their pushes."""
    import json

    run = tmp_path / "run"
    _train([*TINY, f"hydra.run.dir={run}"], tmp_path)
    _train([f"resume={run}", "train.iterations=1", "randomize=push", "randomize.push_time=[0,0.1]"], tmp_path)
    rows = _rows(run)
    assert [r["iteration"] for r in rows] == ["1", "2"] and rows[0]["pushes"] == "" and int(rows[1]["pushes"]) >= 2
    man = json.load(open(run / "manifest.json"))
    changed = {k for r in man["resumes"] for k in r.get("changed", r)}
    assert "randomize.name" in changed, man["resumes"]


def test_resume_may_reweight_the_reward_and_the_new_weights_pay(tmp_path):
    """``resume=<run> reward.weights.base_xvel=…``: a recipe change, recorded; each row's mean
    step reward is the weighted sum of its logged terms, with the old weights before the
    resume and the new ones after (the env is rebuilt with them, the critic keeps training)."""
    import json

    from omegaconf import OmegaConf

    from tsloco.env.rewards import TERMS

    run = tmp_path / "run"
    _train([*TINY, f"hydra.run.dir={run}"], tmp_path)
    r = _train([f"resume={run}", "train.iterations=1", "reward.weights.base_xvel=0.6",
                "reward.scales.base_xvel=6"], tmp_path)
    assert "reward.weights.base_xvel 0.15 -> 0.6" in r.stderr, r.stderr
    saved = OmegaConf.load(run / ".hydra" / "config.yaml").reward
    assert saved.weights.base_xvel == 0.6 and saved.scales.base_xvel == 6
    old = OmegaConf.to_container(saved.weights)
    old["base_xvel"] = 0.15
    for row, weights in zip(_rows(run), (old, saved.weights)):
        step = sum(weights[k] * float(row[f"r_{k}"]) for k in TERMS)
        assert float(row["mean_step_reward"]) == pytest.approx(step, rel=1e-6)
    assert float(_rows(run)[1]["mean_step_reward"]) > float(_rows(run)[1]["r_base_xvel"]) * 0.6
    changed = json.load(open(run / "manifest.json"))["resumes"][0]["changed"]
    assert changed == {"reward.weights.base_xvel": [0.15, 0.6], "reward.scales.base_xvel": [3.0, 6]}
    r = _train([f"resume={run}", "train.iterations=1", "reward.swing_height=0.2"], tmp_path, check=False)
    assert r.returncode != 0 and "reward.swing_height cannot change on resume" in r.stderr


def test_fork_continues_a_run_in_a_new_directory_and_leaves_it_untouched(tmp_path):
    """``resume=<run> fork=<dir>``: a new run directory at the checkpoint (config, metrics up to
    it, the checkpoint, manifest with ``forked_from``) that goes on from there; the source
    keeps its files; a shipped policy resumes only into a fork; an occupied fork is refused."""
    import hashlib
    import json

    run, fork = tmp_path / "run", tmp_path / "fork"
    _train([*TINY, "train.iterations=2", f"hydra.run.dir={run}"], tmp_path)
    digest = {p: hashlib.sha256(open(run / p, "rb").read()).hexdigest()
              for p in ("metrics.csv", "manifest.json", "checkpoints/latest.pt")}
    _train([f"resume={run}", f"fork={fork}", "train.iterations=1", "randomize=push"], tmp_path)
    assert [r["iteration"] for r in _rows(fork)] == ["1", "2", "3"]
    man = json.load(open(fork / "manifest.json"))
    assert man["forked_from"]["run"] == str(run) and man["forked_from"]["iteration"] == 2
    assert any("randomize.name" in r["changed"] for r in man["resumes"])
    for p, h in digest.items():  # the source run is untouched
        assert hashlib.sha256(open(run / p, "rb").read()).hexdigest() == h, p
    _train([f"resume={fork}", "train.iterations=1"], tmp_path)  # a plain resume of the fork keeps its origin
    assert json.load(open(fork / "manifest.json"))["forked_from"]["iteration"] == 2
    r = _train([f"resume={run}", f"fork={fork}", "train.iterations=1"], tmp_path, check=False)
    assert r.returncode != 0 and "exists and is not empty" in r.stderr
    r = _train(["resume=pretrained:task", "train.iterations=1"], tmp_path, check=False)
    assert r.returncode != 0 and "shipped policy (read-only)" in r.stderr and "fork=" in r.stderr
    r = _train([f"fork={tmp_path / 'x'}", "train.iterations=1"], tmp_path, check=False)
    assert r.returncode != 0 and "give resume=" in r.stderr
    # a fine-tune's second seed: the same fork with seed=1 draws other episodes, and says so
    _train([f"resume={run}", f"fork={tmp_path / 's1'}", "train.iterations=1", "randomize=push", "seed=1"], tmp_path)
    man = json.load(open(tmp_path / "s1" / "manifest.json"))
    assert man["seed"] == 1 and man["resumes"][-1]["changed"]["seed"] == [0, 1]
    assert _rows(tmp_path / "s1")[-1]["mean_step_reward"] != _rows(fork)[2]["mean_step_reward"]
