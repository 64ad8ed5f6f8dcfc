"""The clock action (``action.clock``): an 11th output that sets the phase rate of its step,
checked against the reference library's own period; zero clock action is the paper's env
bit for bit; a 10-output checkpoint widens into it on resume and acts as before."""

import json
import os

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from tsloco.config import ConfigError, build, compose, ppo_config, reference_table
from tsloco.env.cassie_env import TICK_DT, TICKS, CassieVecEnv, EnvConfig

from test_train import TINY, _train


@pytest.fixture(scope="module")
def walking():
    return reference_table(OmegaConf.create({"reference": {"name": "default"}}))


def _env(table, clock, n=3):
    return CassieVecEnv("task", table, EnvConfig(num_envs=n, workers=1, clock=clock), seed=4)


def test_the_clock_action_sets_the_phase_rate_and_zero_is_the_paper(walking):
    speeds, phases = [0.4, 1.1, 1.8], [0.05, 0.3, 0.6]
    env, paper = _env(walking, 0.5), _env(walking, None)
    assert env.num_actions == 11 and paper.num_actions == 10
    env.reset_all(speeds, phases)
    paper.reset_all(speeds, phases)
    a = np.zeros((3, 11))
    a[:, 10] = [-1.0, 0.0, 0.6]
    obs, *_, info = env.step_numpy(a)
    obs_paper, *_ = paper.step_numpy(np.zeros((3, 10)))
    T = np.interp(speeds, walking.speeds, walking.periods)  # the library's period at v_cmd
    rate = 1.0 + 0.5 * a[:, 10]
    np.testing.assert_allclose(info["period"], T / rate, rtol=1e-12)
    np.testing.assert_allclose(env.loop.phase, (np.array(phases) + TICKS * TICK_DT * rate / T) % 1.0, atol=1e-9)
    assert np.array_equal(obs[1], obs_paper[1])  # a_c = 0: the paper's env, bit for bit
    assert not np.allclose(obs[[0, 2]], obs_paper[[0, 2]])  # another phase rate: another reference played
    with pytest.raises(ValueError, match="rows of 11 values"):
        env.step_numpy(np.zeros((3, 10)))
    with pytest.raises(ValueError, match=r"action.clock must be in \(0, 1\)"):
        EnvConfig(num_envs=1, clock=1.5)


def test_a_rollout_records_each_steps_period_and_its_ticks_phase(walking):
    from tsloco.eval.rollout import episode_table, rollout
    from tsloco.viz.robot import Kinematics

    env = _env(walking, 0.4, n=2)
    env.reset_all([1.0, 1.0], [0.1, 0.1])
    steps = iter([0.0, 1.0, -1.0, 0.5])

    def policy(obs):
        a = np.zeros((len(obs), 11))
        a[:, 10] = next(steps)
        return a

    ep = rollout(env, policy, 4, progress=False)[0]
    T = float(np.interp(1.0, walking.speeds, walking.periods))
    np.testing.assert_allclose(ep.step_period, T / (1.0 + 0.4 * np.array([0.0, 1.0, -1.0, 0.5])), rtol=1e-12)
    df = episode_table(ep, Kinematics(env.loop.m), rate="control")
    last = df.groupby("step").tail(1)  # each step's last tick: one tick before the next step's phase
    np.testing.assert_allclose((last["phase"].to_numpy()[:-1] + TICK_DT / last["period"].to_numpy()[:-1]) % 1.0,
                               ep.phase0[1:], atol=1e-9)
    assert list(df.groupby("step")["action_clock"].first()) == [0.0, 1.0, -1.0, 0.5]


def test_widen_actions_keeps_the_policy_and_adds_a_zero_output():
    from rsl_rl.utils import resolve_class
    from tensordict import TensorDict

    from tsloco.training.policy import widen_actions

    def actor(clock):
        cfg = compose("train", [f"action.clock={clock}"])
        tc = ppo_config(cfg, 2)
        cls, kwargs = resolve_class(tc["actor"])
        obs = TensorDict({"policy": torch.zeros(1, 47)}, batch_size=[1])
        return cls(obs, {"actor": ["policy"]}, "actor", tc["num_actions"], **kwargs)

    torch.manual_seed(0)
    old, new = actor("null"), actor(0.3)
    opt_old = torch.optim.Adam(old.parameters(), lr=1e-3)
    obs = TensorDict({"policy": torch.randn(5, 47)}, batch_size=[5])
    old.train()
    old(obs).sum().backward()  # one Adam step, so that the moments exist
    opt_old.step()
    old.eval()
    state = {"actor_state_dict": old.state_dict(), "optimizer_state_dict": opt_old.state_dict()}
    opt_new = torch.optim.Adam(new.parameters(), lr=1e-3)
    widened, added = widen_actions(state, new, opt_new)
    assert added == 1
    new.load_state_dict(widened["actor_state_dict"], strict=True)
    opt_new.load_state_dict(widened["optimizer_state_dict"])
    new.eval()
    with torch.inference_mode():
        a_old, a_new = old(obs), new(obs)
    assert a_new.shape == (5, 11)
    torch.testing.assert_close(a_new[:, :10], a_old, rtol=0, atol=0)
    assert torch.all(a_new[:, 10] == 0)
    log_std = widened["actor_state_dict"]["distribution.log_std_param"]
    assert torch.allclose(log_std[10], torch.tensor(float(compose("train").action.log_std)))
    new.train()
    new(obs).sum().backward()
    opt_new.step()  # the widened moments have the parameters' shapes
    assert widen_actions(widened, new, opt_new)[1] == 0
    with pytest.raises(ValueError, match="cannot be removed"):
        widen_actions(widened, actor("null"), opt_old)


def test_bad_clock_values_are_refused_by_key():
    with pytest.raises(ConfigError, match="action.clock"):
        build(compose("train", ["action.clock=abc"]), reference=False)
    with pytest.raises(ConfigError, match=r"action.clock must be in \(0, 1\)"):
        build(compose("train", ["action.clock=0"]), reference=False)


def test_resume_adds_the_clock_action_and_refuses_to_remove_it(tmp_path):
    from tsloco.runs import open_run

    run, fork = tmp_path / "run", tmp_path / "fork"
    _train([*TINY, f"hydra.run.dir={run}"], tmp_path)
    r = _train([f"resume={run}", f"fork={fork}", "action.clock=0.3", "train.iterations=1"], tmp_path)
    assert "widened from 10 to 11 outputs" in r.stderr
    assert open_run(str(fork)).actor()(
        __import__("tensordict").TensorDict({"policy": torch.zeros(2, 47)}, batch_size=[2])).shape == (2, 11)
    man = json.load(open(fork / "manifest.json"))
    assert any("action.clock" in r["changed"] for r in man["resumes"])
    assert os.path.isfile(run / "checkpoints" / "latest.pt")
    r = _train([f"resume={fork}", "action.clock=null", "train.iterations=1"], tmp_path, check=False)
    assert r.returncode != 0 and "cannot be removed" in r.stderr
    from tsloco.export import export

    doc = export(str(fork), str(tmp_path / "export"), onnx=False)  # the deployment sidecar names the 11th output
    assert doc["output"]["shape"] == [None, 11] and doc["output"]["order"][-1] == "phase_rate"
    assert "1 + 0.3 * action[10]" in doc["control"]["phase"]


def test_the_gym_env_takes_the_clock_action():
    import gymnasium as gym

    env = gym.make("tsloco.env:tsloco/Cassie-v0", action="task", reference="standing", clock=0.25, episode_steps=5)
    assert env.action_space.shape == (11,)
    env.reset(seed=0, options={"speed": 1.0, "phase": 0.0})
    env.step(np.zeros(11, np.float32))
