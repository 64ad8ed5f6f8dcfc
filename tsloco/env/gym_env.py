"""One Cassie environment with the Gymnasium API, for users of other RL libraries.

``gymnasium.make("tsloco.env:tsloco/Cassie-v0", action="task")`` (Gymnasium imports
``tsloco.env``, which registers the id; after ``import tsloco.env`` the plain
``"tsloco/Cassie-v0"`` works too).
Same simulation, controller, observation (47) and reward as the training
environment; ``info`` carries every unweighted reward term ``r_<term>``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from tsloco.env.cassie_env import OBS_DIM, CassieVecEnv, EnvConfig


class CassieGymEnv(gym.Env):
    metadata = {"render_modes": []}

    def __init__(self, action: str = "task", reference: str = "default", speed_range=None,
                 episode_steps: int | None = None, **env_kwargs):
        """``speed_range``, ``episode_steps`` and further :class:`EnvConfig` fields; None: the
        training configuration's (``env`` of ``conf/train.yaml``)."""
        self._spec = dict(action=action, reference=reference)
        if speed_range is not None:
            env_kwargs["speed_range"] = tuple(speed_range)
        if episode_steps is not None:
            env_kwargs["episode_steps"] = episode_steps
        self._cfg = EnvConfig(num_envs=1, workers=1, **env_kwargs)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (OBS_DIM,), np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (self._cfg.num_actions,), np.float32)
        self._env: CassieVecEnv | None = None

    def _make(self, seed: int) -> CassieVecEnv:
        from omegaconf import OmegaConf

        from tsloco.config import reference_table

        cfg = OmegaConf.create({"reference": {"name": self._spec["reference"]}})
        table = reference_table(cfg)
        return CassieVecEnv(self._spec["action"], table, self._cfg, seed=seed)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if self._env is None:
            self._env = self._make(0 if seed is None else seed)
        elif seed is not None:
            self._env.rng = np.random.default_rng(seed)
        opts = options or {}
        self._env.reset_all([opts["speed"]] if "speed" in opts else None,
                            [opts["phase"]] if "phase" in opts else None)
        return self._env.observation_array()[0], {"cmd_vx": float(self._env.loop.speed[0])}

    def step(self, action):
        obs, reward, terminated, time_out, info = self._env.step_numpy(np.asarray(action, float)[None])
        out = {f"r_{k}": float(v[0]) for k, v in info["terms"].items()}
        out.update(cmd_vx=float(info["cmd_vx"][0]), nan_action=bool(info["nan_action"][0]),
                   diverged=bool(info["diverged"][0]))
        return obs[0], float(reward[0]), bool(terminated[0]), bool(time_out[0]), out
