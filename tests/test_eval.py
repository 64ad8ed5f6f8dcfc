"""Evaluation rollouts as tables: the CLI's files, the table's columns and
meaning against the environment's own observations, checkpoints and their errors."""

import os
import re
import pathlib
import subprocess
import sys

import mujoco
import numpy as np
import pandas as pd
import pytest
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]
# the walking library where it exists (paper: "References"), else the standing reference
REF = "default" if (ROOT / "conf" / "reference" / "default.yaml").is_file() else "standing"
TINY = ["env.num_envs=2", "env.workers=1", "ppo.samples_per_iteration=40", "ppo.minibatch_size=20",
        "train.iterations=2", "reference=standing", "log.rerun=false"]
XYZ = ("x", "y", "z")
DOCUMENTED = (["episode", "step", "t", "cmd_vx", "phase", "phi_l", "phi_r", "base_x", "base_y", "base_z",
               "base_vx", "base_vy", "base_vz", "base_qw", "base_qx", "base_qy", "base_qz"]
              + [f"{p}_{s}_{c}" for p in ("foot", "target", "xref", "grf", "fref") for s in "lr" for c in XYZ]
              + [f"action_{i}" for i in range(10)] + ["reward", "terminated"])
TERMS = ("lfoot", "rfoot", "base_xvel", "base_zvel", "base_zpos", "base_orientation", "base_straight",
         "foot_orientation", "base_linear_accel", "base_angular_vel", "action_smooth")


def _run(module, args, cwd, check=True, timeout=300):
    r = subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, capture_output=True, text=True,
                       timeout=timeout, env=dict(os.environ))
    if check and r.returncode != 0:
        raise AssertionError(f"{module} failed ({r.returncode}):\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
    return r


@pytest.fixture(scope="module")
def joint_run(tmp_path_factory):
    """A 2-iteration training run with joint actions, the standing reference and odd gains."""
    tmp = tmp_path_factory.mktemp("train")
    _run("tsloco.train", [*TINY, "action=joint", "gains.kd_joint=[9.0,9.0,8.0,9.0,4.0]", f"hydra.run.dir={tmp / 'run'}"],
         tmp)
    return tmp / "run"


def test_zero_policy_cli_writes_documented_table_rrd_and_yaml(tmp_path):
    out = tmp_path / "ev"
    _run("tsloco.eval", ["policy=zero", "speeds=[0.5]", "seconds=2", f"reference={REF}", f"hydra.run.dir={out}"],
         tmp_path)
    df = pd.read_parquet(out / "rollouts.parquet")
    missing = [c for c in DOCUMENTED + [f"r_{k}" for k in TERMS] if c not in df.columns]
    assert not missing, missing
    assert 1 <= len(df) <= 80  # 2 s at 40 Hz, fewer if the baseline falls
    assert (df["step"].to_numpy() == np.arange(len(df))).all()
    np.testing.assert_allclose(df["t"], df["step"] * 0.025, atol=1e-12)
    assert (df[[f"action_{i}" for i in range(10)]].to_numpy() == 0).all()
    for s in "lr":  # zero residual: targets are the references
        for c in XYZ:
            np.testing.assert_allclose(df[f"target_{s}_{c}"], df[f"xref_{s}_{c}"], atol=1e-12)
    weights = yaml.safe_load((ROOT / "conf" / "reward" / "paper.yaml").read_text())["weights"]
    np.testing.assert_allclose(df["reward"], sum(w * df[f"r_{k}"] for k, w in weights.items()), rtol=1e-9)
    assert df["terminated"].iloc[:-1].sum() == 0
    r = subprocess.run(["rerun", "rrd", "verify", str(out / "rollout.rrd")], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    doc = yaml.safe_load((out / "eval.yaml").read_text())
    assert doc["eval"]["policy"] == "zero" and doc["eval"]["speeds"] == [0.5]
    assert doc["episodes"][0]["steps"] == len(df) and doc["action"] == "task" and doc["checkpoint"] is None


@pytest.mark.parametrize("frame", ["pelvis", "heading"])
def test_table_matches_what_the_policy_observed(tmp_path, frame):
    """Each row's state is the observation the policy acted on (independent code path);
    targets are x_ref + residual, rotated from the controller's frame into the heading frame."""
    from tsloco.config import compose, make_env
    from tsloco.eval import episode_table, rollout
    from tsloco.eval.api import run_config
    from tsloco.viz.robot import Kinematics

    cfg = compose("eval", ["policy=zero", "speeds=[0.8]", "seconds=0.5", f"reference={REF}",
                           f"action.frame={frame}"])
    base, info = run_config(cfg)
    env = make_env(base)
    env.reset_all([0.8], [0.3])
    seen, rng = [], np.random.default_rng(0)

    def policy(obs):
        seen.append(obs.copy())
        return 0.05 * rng.standard_normal((1, 10))

    ep = rollout(env, policy, info["steps"], progress=False)[0]
    df = episode_table(ep, Kinematics(env.loop.m))
    obs = np.concatenate(seen)[: len(df)]
    feet = df[[f"foot_{s}_{c}" for s in "lr" for c in XYZ]].to_numpy()
    np.testing.assert_allclose(feet, obs[:, 39:45], atol=1e-9)
    np.testing.assert_allclose(df[["base_vx", "base_vy", "base_vz"]], obs[:, 1:4], atol=1e-9)
    np.testing.assert_allclose(df[["base_qw", "base_qx", "base_qy", "base_qz"]], obs[:, 7:11], atol=1e-9)
    ph = 2 * np.pi * df["phase"].to_numpy()
    np.testing.assert_allclose(np.column_stack([np.sin(ph), np.cos(ph)]), obs[:, 45:47], atol=1e-9)
    assert df["phase"].iloc[0] == pytest.approx(0.3) and (df["cmd_vx"] == 0.8).all()
    target = df[[f"target_{s}_{c}" for s in "lr" for c in XYZ]].to_numpy()
    xref = df[[f"xref_{s}_{c}" for s in "lr" for c in XYZ]].to_numpy()
    acts = df[[f"action_{i}" for i in range(10)]].to_numpy()
    residual = acts[:, :6].reshape(-1, 2, 3)  # action.scale = 1: residual in metres
    if frame == "pelvis":  # H <- P: the heading's yaw undone from the pelvis rotation
        q = df[["base_qw", "base_qx", "base_qy", "base_qz"]].to_numpy()
        M = []
        for w, x, y, z in q:
            R = np.zeros(9)
            mujoco.mju_quat2Mat(R, np.array([w, x, y, z]))
            R = R.reshape(3, 3)
            yaw = np.arctan2(R[1, 0], R[0, 0])
            c, s_ = np.cos(yaw), np.sin(yaw)
            M.append(np.array([[c, s_, 0], [-s_, c, 0], [0, 0, 1]]) @ R)
        residual = np.einsum("nij,nkj->nki", np.array(M), residual)
        assert np.abs(residual - acts[:, :6].reshape(-1, 2, 3)).max() > 1e-4  # the pelvis does tilt
    np.testing.assert_allclose(target - xref, residual.reshape(-1, 6), atol=1e-9)


def test_control_rate_rows_are_the_ticks_of_the_policy_rows(tmp_path):
    from tsloco.eval import run_eval

    kw = dict(policy="zero", speeds=[0.4], seconds=0.25, rerun=False, overrides=[f"reference={REF}", "phase=0.1"])
    pol, _ = run_eval(out_dir=str(tmp_path / "p"), **kw)
    ctl, _ = run_eval(out_dir=str(tmp_path / "c"), rate="control", **kw)
    assert len(ctl) == 50 * len(pol)
    np.testing.assert_allclose(ctl["t"].diff().dropna(), 0.0005, atol=1e-12)
    first = ctl[ctl["tick"] % 50 == 0].reset_index(drop=True)
    inst = ["t", "phase", "phi_l", "phi_r", "base_x", "base_z", "base_vx", "foot_l_z", "xref_r_x", "reward"]
    pd.testing.assert_frame_equal(first[inst], pol[inst])
    np.testing.assert_allclose(ctl.groupby("step")[["grf_l_z", "grf_r_z", "fref_l_z"]].mean(),
                               pol[["grf_l_z", "grf_r_z", "fref_l_z"]], rtol=1e-9, atol=1e-9)


def test_checkpoint_eval_reloads_the_runs_configuration(joint_run, tmp_path):
    from tsloco.eval import run_eval

    df, out = run_eval(checkpoint=joint_run, speeds=[0.3], seconds=0.5, sim="hung", rerun=False)
    assert pathlib.Path(out).parent == joint_run / "eval" and os.path.isfile(os.path.join(out, "rollouts.parquet"))
    doc = yaml.safe_load(open(os.path.join(out, "eval.yaml")))
    assert doc["action"] == "joint" and doc["checkpoint_iteration"] == 2
    assert doc["config"]["reference"]["name"] == "standing"  # the run's, not eval.yaml's default
    assert doc["config"]["gains"]["kd_joint"] == [9.0, 9.0, 8.0, 9.0, 4.0] and doc["config"]["sim"]["name"] == "hung"
    assert len(df) == 20 and not df["terminated"].any() and df["time_out"].iloc[-1]
    assert df[[f"target_l_{c}" for c in XYZ]].isna().all().all()  # joint actions have no foot targets
    a = df[[f"action_{i}" for i in range(10)]].to_numpy()
    assert np.all(np.abs(a) <= 1) and np.abs(a).max() > 0
    np.testing.assert_allclose(df["base_z"], 1.5, atol=2e-3)  # hung: the pelvis weld holds it


def test_missing_or_invalid_checkpoints_give_clear_errors(tmp_path, joint_run):
    from tsloco.eval import EvalError, run_eval
    from tsloco.runs import CheckpointError

    with pytest.raises(CheckpointError, match="does not exist"):
        run_eval(checkpoint=tmp_path / "nope.pt")
    junk = tmp_path / "junk.pt"
    junk.write_text("not a checkpoint")
    with pytest.raises(CheckpointError, match="is not a checkpoint"):
        run_eval(checkpoint=junk)
    (tmp_path / "lone").mkdir()
    lone = tmp_path / "lone" / "model.pt"
    lone.write_bytes((joint_run / "checkpoints" / "latest.pt").read_bytes())
    with pytest.raises(CheckpointError, match="no .hydra/config.yaml"):
        run_eval(checkpoint=lone, out_dir=str(tmp_path / "x"))
    with pytest.raises(EvalError, match="give checkpoint="):
        run_eval()
    with pytest.raises(EvalError, match="rate must be"):
        run_eval(policy="zero", rate="sometimes")
    from tsloco.eval.__main__ import rewrite_argv  # the command line's check, before any directory

    for args, message in ((["policy=zero", "seconds=abc"], "seconds must be a number, got 'abc'"),
                          (["policy=zero", "episodes=1.5"], "episodes must be an integer, got 1.5"),
                          (["policy=zero", "log.rerun_layout=wide"],
                           "log.rerun_layout must be one of plots, 3d, got 'wide'"),
                          (["policy=zero", "log.rerun_open=middle"],
                           "log.rerun_open must be one of start, end, got 'middle'"),
                          (["policy=zero", "log.rerun_eye=above"],
                           "log.rerun_eye must be one of side, behind, got 'above'")):
        with pytest.raises(SystemExit, match=re.escape(message)):
            rewrite_argv(args)
    assert rewrite_argv(["policy=zero", "--cfg", "job"])[0].startswith("hydra.run.dir=")  # before the flags
    assert rewrite_argv(["--help"]) == ["--help"]  # help checks nothing
    r = _run("tsloco.eval", [f"checkpoint={tmp_path / 'nope'}", f"hydra.run.dir={tmp_path / 'out'}"], tmp_path,
             check=False)
    assert r.returncode != 0 and "does not exist" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "out").exists()


def test_walking_report_applies_the_walking_bar():
    """The bar on a table with known values: forward speed along the heading after 2 s,
    falls, and the pelvis tilt from its quaternion."""
    from tsloco.eval.walking import walking_report

    t = np.arange(0, 4, 0.025)
    rows = []
    yaw = np.radians(30.0)
    for ep, (cmd, v, tilt_deg, fell) in enumerate([(0.5, 0.6, 10.0, False), (0.5, 0.45, 5.0, False),
                                                    (1.0, 1.0, 14.0, False)]):
        half = np.radians(tilt_deg) / 2  # roll by tilt_deg, then yaw 30 deg: q = q_yaw * q_roll
        qw, qx, qy, qz = (np.cos(yaw / 2) * np.cos(half), np.cos(yaw / 2) * np.sin(half),
                          np.sin(yaw / 2) * np.sin(half), np.sin(yaw / 2) * np.cos(half))
        vx = np.where(t >= 2.0, v, 0.0)  # nothing counts before the first 2 s
        rows.append(pd.DataFrame({"episode": ep, "t": t, "cmd_vx": cmd, "base_vx": vx * np.cos(yaw),
                                  "base_vy": vx * np.sin(yaw), "base_qw": qw, "base_qx": qx, "base_qy": qy,
                                  "base_qz": qz, "terminated": np.r_[np.zeros(len(t) - 1, bool), [fell]]}))
    rep = walking_report(pd.concat(rows, ignore_index=True))
    assert rep["by_speed"]["0.50"]["speed_error"] == pytest.approx(0.075)  # mean of 0.1 and 0.05
    assert rep["by_speed"]["1.00"]["speed_error"] == pytest.approx(0.0, abs=1e-12)
    assert rep["max_tilt_deg"] == pytest.approx(14.0)
    assert rep["walks"] and rep["falls"] == 0
    rows[2]["terminated"] = True  # one fall in three episodes is more than 5 %
    rep = walking_report(pd.concat(rows, ignore_index=True))
    assert not rep["walks"] and not rep["no_fall_ok"] and rep["speed_ok"] and rep["tilt_ok"]
    assert not walking_report(pd.concat(rows, ignore_index=True), max_tilt=12.0)["tilt_ok"]


def test_walking_report_late_tilt_is_the_tilt_after_the_start_transient():
    """An episode tilted 20 deg for its first 0.5 s, then 8 deg: the bar misses on tilt, the
    late-tilt diagnostic (from 1 s) sees 8 deg and would pass; the verdict is unchanged."""
    from tsloco.eval.walking import format_report, walking_report

    t = np.arange(0, 4, 0.025)
    tilt = np.radians(np.where(t < 0.5, 20.0, 8.0))
    df = pd.DataFrame({"episode": 0, "t": t, "cmd_vx": 0.5, "base_vx": 0.5, "base_vy": 0.0,
                       "base_qw": np.cos(tilt / 2), "base_qx": 0.0, "base_qy": np.sin(tilt / 2), "base_qz": 0.0,
                       "terminated": False})
    rep = walking_report(df)
    assert rep["max_tilt_deg"] == pytest.approx(20.0) and rep["max_tilt_late_deg"] == pytest.approx(8.0)
    assert not rep["walks"] and not rep["tilt_ok"] and rep["walks_late_tilt"]
    assert rep["by_speed"]["0.50"]["max_tilt_late_deg"] == pytest.approx(8.0)
    assert "misses only in the first 1 s: 8.0 deg" in format_report(rep)
    assert not walking_report(df, late_s=0.25)["walks_late_tilt"]  # 20 deg still in the window
    slow = df.assign(base_vx=0.2)  # a speed miss is not forgiven by the late tilt
    assert not walking_report(slow)["walks_late_tilt"]
