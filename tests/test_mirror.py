"""Left–right mirror symmetry (tsloco/env/mirror.py), checked against the simulator: a robot
started half a gait cycle later and driven by the mirrored actions observes the mirror image
of the first; and the mirror loss trains through rsl-rl's symmetry extension."""

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from tsloco.config import ConfigError, compose, ppo_config, reference_table
from tsloco.env.cassie_env import CassieVecEnv, EnvConfig
from tsloco.env.mirror import OBS_PERM, OBS_SIGN, action_map, augment, mirror, mirror_obs
from tsloco.env.observation import OBS_SLICES


@pytest.fixture(scope="module")
def walking():
    return reference_table(OmegaConf.create({"reference": {"name": "default"}}))


VELOCITIES = [OBS_SLICES[k] for k in ("base_linvel", "base_angvel", "motor_vel", "passive_vel")]


def _errors(obs, mirrored):
    """max |obs - mirrored| over the velocities (m/s, rad/s) and over everything else."""
    d = np.abs(obs - mirrored)
    vel = np.zeros(d.shape, bool)
    for sl in VELOCITIES:
        vel[sl] = True
    return float(d[vel].max()), float(d[~vel].max())


@pytest.mark.parametrize("action", ["task", "joint", "task_ik"])
def test_the_mirrored_robot_observes_the_mirror_image(walking, action):
    """Episode 1 from phase p + 0.5 with actions mirror(a) against episode 0 from p with a: the
    reference gait is mirror-periodic and the model symmetric, so obs_1 = mirror(obs_0)
    through 0.3 s of contact dynamics and a touchdown (phases 0.15-0.45 and 0.65-0.95)."""
    env = CassieVecEnv(action, walking, EnvConfig(num_envs=2, workers=1, task_frame="pelvis",
                                                  init_base_vel_std=[0.0] * 6), seed=0)
    obs = env.reset_all([1.0, 1.0], [0.15, 0.65]).get("policy").numpy().astype(float)
    assert max(_errors(obs[1], mirror_obs(obs[0]))) < 1e-5  # the reset (float32 observations)
    perm, sign = action_map(action, 10)
    rng = np.random.default_rng(3)
    scale = 0.05 if action == "joint" else 0.03
    vel, pos, vel_bad, pos_bad = [], [], [], []
    bad = OBS_SIGN.copy()
    bad[OBS_SLICES["motor_pos"].start] *= -1  # hip roll not negated
    bad[OBS_SLICES["motor_vel"].start + 1] *= -1  # hip yaw velocity not negated
    for step in range(12):
        a = rng.uniform(-1, 1, 10) * scale
        obs, _, terminated, *_ = env.step_numpy(np.stack([a, mirror(a, perm, sign)]))
        obs = obs.astype(float)
        assert not terminated.any()
        v, p = _errors(obs[1], mirror_obs(obs[0]))
        vb, pb = _errors(obs[1], mirror(obs[0], OBS_PERM, bad))
        vel, pos, vel_bad, pos_bad = vel + [v], pos + [p], vel_bad + [vb], pos_bad + [pb]
    # the model is symmetric to float precision; contact events spread it to ~1e-3 in
    # positions and ~0.1 rad/s in joint velocities at the touchdown
    assert max(pos) < 1e-3 and max(vel) < 0.15, (pos, vel)
    assert max(pos_bad) > 10 * max(pos) and max(vel_bad) > 2 * max(vel), (pos_bad, vel_bad)  # a wrong sign shows


def test_the_maps_are_involutions_and_augment_stacks_the_mirror():
    from tensordict import TensorDict

    o = np.random.default_rng(0).normal(size=(5, OBS_PERM.size))
    np.testing.assert_array_equal(mirror_obs(mirror_obs(o)), o)
    for action, n in (("task", 10), ("joint", 10), ("task", 11)):
        perm, sign = action_map(action, n)
        a = np.random.default_rng(1).normal(size=(4, n))
        np.testing.assert_array_equal(mirror(mirror(a, perm, sign), perm, sign), a)
    with pytest.raises(ValueError, match="10 or 11"):
        action_map("task", 9)

    class Env:
        action = "task"

    obs = TensorDict({"policy": torch.as_tensor(o, dtype=torch.float32)}, batch_size=[5])
    acts = torch.zeros(5, 11)
    acts[:, 1], acts[:, 10] = 0.2, 0.5  # left foot y, clock
    obs2, acts2 = augment(Env(), obs, acts)
    assert obs2.batch_size[0] == 10 and acts2.shape == (10, 11)
    torch.testing.assert_close(obs2["policy"][5:], mirror_obs(obs["policy"]))
    assert torch.all(acts2[5:, 4] == -0.2) and torch.all(acts2[5:, 1] == 0) and torch.all(acts2[5:, 10] == 0.5)


def test_a_resume_switches_the_mirror_loss_on_and_it_trains(tmp_path):
    """The paper has none; ``resume=RUN ppo.mirror_loss_coeff=c`` adds rsl-rl's mirror loss,
    recorded in the manifest, its value logged per iteration (loss_symmetry in metrics.csv)."""
    import csv
    import json

    from test_train import TINY, _train

    assert ppo_config(compose("train", []), 2)["algorithm"]["symmetry_cfg"] is None  # the paper: none
    sym = ppo_config(compose("train", ["ppo.mirror_loss_coeff=0.5", "ppo.mirror_augment=true"]), 2)
    assert sym["algorithm"]["symmetry_cfg"]["use_data_augmentation"]
    with pytest.raises(ConfigError, match="mirror_loss_coeff"):
        ppo_config(compose("train", ["ppo.mirror_loss_coeff=-1"]), 2)
    run = tmp_path / "run"
    _train([*TINY, f"hydra.run.dir={run}"], tmp_path)
    _train([f"resume={run}", "ppo.mirror_loss_coeff=2.0", "train.iterations=2"], tmp_path)
    rows = list(csv.DictReader(open(run / "metrics.csv")))
    assert [r["loss_symmetry"] for r in rows][0] == "" and all(float(r["loss_symmetry"]) > 0 for r in rows[1:])
    manifest = json.load(open(run / "manifest.json"))
    assert manifest["resumes"][-1]["changed"] == {"ppo.mirror_loss_coeff": [0.0, 2.0]}
