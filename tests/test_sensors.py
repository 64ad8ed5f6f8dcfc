"""Sensor noise and latency (``randomize.obs_noise``, ``obs_delay``; tsloco/env/sensors.py): the
policy and the controller read one noisy estimate, seeded; ``none`` is the nominal simulator
(its golden trajectories: tests/test_randomize.py); bad values are refused by name."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from tsloco.env.observation import CMD, MOTOR_POS, PHASE, QUAT

NOISE = ["randomize=sensors", "randomize.obs_delay=null"]


def _env(overrides, n=3, seed=5, action="task"):
    from tsloco.config import compose, make_env

    return make_env(compose("train", [f"action={action}", f"env.num_envs={n}", "env.workers=1",
                                      "reference=standing", *overrides]), seed=seed)


def _estimated_state(env, e):
    """(qpos, qvel) of simulation ``e``'s estimate, built here from its error (mju_mulQuat)."""
    d, est = env.loop.datas[e], env.loop.est
    qpos, qvel = d.qpos + est.dq[e], d.qvel + est.dv[e]
    quat = np.empty(4)
    mujoco.mju_mulQuat(quat, d.qpos[3:7], est.rot[e])
    qpos[3:7] = quat
    return qpos, qvel


def _loop_at(env, states, actuator=None):
    """A noiseless loop of ``env``'s kind whose true state is ``states`` (per simulation)."""
    from tsloco.sim.batch import BatchLoop

    loop = BatchLoop(env.num_envs, env.action, "floor", env.loop.gains, actuator, env.reference, threads=1,
                     frame=env.loop.frame)
    for e, (qpos, qvel) in enumerate(states):
        loop.reset(e, qpos, qvel, float(env.loop.speed[e]), float(env.loop.phase[e]))
    return loop


@pytest.mark.parametrize("action", ["task", "joint"])
def test_noise_reaches_the_policy_and_the_controller_alike(action):
    """The observation under noise is the noiseless observation of the estimated state, and the
    controller's first torque of the step is the noiseless loop's at that state."""
    from tsloco.env.observation import observe
    from tsloco.sim.actuator import ActuatorConfig

    actuator = ActuatorConfig(delay_ticks=0, speed_limit=False)
    env = _env(NOISE + ["sim.actuator.delay_ticks=0", "sim.actuator.speed_limit=false"], action=action)
    for _ in range(3):
        env.step_numpy(np.zeros((env.num_envs, 10)))
    obs = env.observation_array()
    states = [_estimated_state(env, e) for e in range(env.num_envs)]
    assert np.abs(env.loop.est.dv).max() > 0.1 and np.abs(env.loop.est.rot[:, 1:]).max() > 1e-3
    twin = _loop_at(env, states, actuator)
    np.testing.assert_allclose(obs, observe(twin), rtol=0, atol=1e-12)
    truth = observe(env.loop)  # the simulator's own state: not what the policy saw
    assert np.abs(truth[:, MOTOR_POS:MOTOR_POS + 10] - obs[:, MOTOR_POS:MOTOR_POS + 10]).max() > 1e-3
    residual = np.random.default_rng(1).uniform(-0.05, 0.05, (env.num_envs, 10))
    noisy = env.loop.run(residual, 1, log=True)["tau"][:, 0]
    clean = twin.run(residual, 1, log=True)["tau"][:, 0]
    np.testing.assert_allclose(noisy, clean, rtol=1e-9, atol=1e-9)
    # the same first tick from the true state: the noise did change the torque
    plain = _loop_at(env, [(d.qpos.copy(), d.qvel.copy()) for d in env.loop.datas], actuator)
    assert np.abs(plain.run(residual, 1, log=True)["tau"][:, 0] - clean).max() > 0.1


def test_the_noise_is_seeded_and_its_own_stream():
    """Same seed, same noise; another seed, another; the episodes' own draws (speed, phase) are
    those without noise."""
    a, b, c, plain = _env(NOISE), _env(NOISE), _env(NOISE, seed=6), _env([])
    np.testing.assert_array_equal(a.loop.speed, plain.loop.speed)
    np.testing.assert_array_equal(a.loop.phase, plain.loop.phase)
    zero = np.zeros((3, 10))
    for _ in range(2):
        oa, ob, oc = (env.step_numpy(zero)[0] for env in (a, b, c))
    np.testing.assert_array_equal(oa, ob)
    assert np.abs(oa - oc).max() > 1e-3
    stds = a.sensors.stds
    assert stds["motor_vel"] == 0.45 and set(stds) == {"base_orient", "base_angvel", "base_linvel", "motor_pos",
                                                      "motor_vel", "passive_pos", "passive_vel"}


def test_the_noise_scale_multiplies_every_std_and_zero_is_the_truth():
    env = _env(NOISE + ["randomize.obs_noise_scale=2"])
    assert env.sensors.stds["base_angvel"] == pytest.approx(0.1)
    off = _env(NOISE + ["randomize.obs_noise_scale=0"])
    assert off.sensors is None and not off.loop.est.on


def test_a_late_observation_is_of_the_state_ticks_before_with_current_command_and_phase():
    """``obs_delay=20``: the policy sees the state 20 ticks (10 ms) before the step's end, with
    the commanded speed and phase clock of now; a new episode first sees its initial state."""
    from tsloco.env.observation import observe

    late, now = _env(["randomize.obs_delay=20"], n=2), _env([], n=2)
    np.testing.assert_array_equal(late.observation_array(), now.observation_array())
    logs = late.loop.run(np.zeros((2, 10)), 50, log=True)
    obs = late._observe()
    twin = _loop_at(late, [(logs["qpos"][e, 30], logs["qvel"][e, 30]) for e in range(2)])
    np.testing.assert_allclose(obs, observe(twin), rtol=0, atol=1e-12)
    assert np.abs(obs[:, QUAT:PHASE] - observe(late.loop)[:, QUAT:PHASE]).max() > 1e-4
    np.testing.assert_array_equal(obs[:, PHASE:], observe(late.loop)[:, PHASE:])
    np.testing.assert_array_equal(obs[:, CMD], late.loop.speed)
    ranged = _env(["randomize.obs_delay=[0,20]"], n=8)
    assert ranged.loop.est.late.min() >= 0 and ranged.loop.est.late.max() <= 20
    assert len(set(ranged.loop.est.late)) > 1


@pytest.mark.parametrize("override, message", [
    ("+randomize.obs_noise.magnetometer=0.1",
     "unknown randomize.obs_noise group 'magnetometer'; valid: base_orient, base_angvel"),
    ("randomize.obs_noise.motor_pos=-0.01", "randomize.obs_noise.motor_pos must be a std >= 0 (rad), got -0.01"),
    ("randomize.obs_delay=-1", "randomize.obs_delay must be [low, high] with 0 <= low <= high, got [-1, -1]"),
    ("randomize.obs_delay=[0,1.5]", "randomize.obs_delay must be whole ticks, got [0, 1.5]"),
    ("randomize.obs_delay=[0,60]", "randomize.obs_delay must be at most 50 ticks (one policy step), got [0, 60]"),
    ("randomize.obs_noise_scale=-2", "randomize.obs_noise_scale must be a number >= 0, got -2"),
])
def test_bad_sensor_values_are_refused_before_any_run_directory(tmp_path, monkeypatch, override, message):
    import sys

    from tsloco.train import main

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", ["tsloco.train", "env.num_envs=2", "train.iterations=1", override,
                                      f"hydra.run.dir={tmp_path / 'run'}"])
    with pytest.raises(SystemExit) as exc:
        main()
    assert exc.value.code != 0 and message in str(exc.value.code), exc.value.code
    assert not (tmp_path / "run").exists() and not (tmp_path / "outputs").exists()


def test_the_robust_recipe_senses_what_the_sensors_choice_does():
    """randomize=robust trains with the sensors the sweep's ``randomize=sensors`` evaluates."""
    from tsloco.config import compose

    robust, sensors = (compose("train", [f"randomize={r}"]).randomize for r in ("robust", "sensors"))
    assert robust.obs_noise == sensors.obs_noise and robust.obs_delay == sensors.obs_delay
    assert robust.push_interval == 1.0 and robust.mass_scale == [0.85, 1.15]
